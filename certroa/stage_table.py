"""`stage_table`: a stage's settings from the case file's table plus explicit overrides, unknown keys rejected.

Precedence, the same for every stage: dataclass defaults < the case file's `[stage]` table
(`System.settings[stage]`) < keyword overrides (None values ignored).
"""

from __future__ import annotations

from dataclasses import fields

from certroa.errors import ConfigError


def stage_table(system, stage: str, cls, overrides: dict) -> dict:
    """The merged `{field: value}` for settings dataclass `cls`; raises `ConfigError` naming unknown keys."""
    table = dict((getattr(system, "settings", {}) or {}).get(stage, {}) or {})
    table.update({k: v for k, v in overrides.items() if v is not None})
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(f"unknown {stage} settings {unknown} (case file table [{stage}] or keyword arguments); "
                          f"known: {sorted(known)}")
    return table
