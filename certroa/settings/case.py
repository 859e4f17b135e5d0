"""`CaseSettings`: every stage's settings of one case, built from the case file's tables when it is loaded.

One attribute per table, named after it; the attribute's type builds it (`from_table`).  Adding a stage is one
module in `certroa/settings/` and one field here.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass, field, fields, replace

from certroa.errors import ConfigError
from certroa.settings.certificate import CertificateSettings
from certroa.settings.evaluation import EvaluationSettings
from certroa.settings.expansion import ExpansionSettings
from certroa.settings.expression import ExpressionSettings
from certroa.settings.neural import NeuralSettings
from certroa.settings.oracle import OracleSettings
from certroa.settings.paper import PaperSettings
from certroa.settings.pipeline import PipelineSettings
from certroa.settings.sos import SOSSettings


@dataclass(frozen=True)
class CaseSettings:
    """The built settings of every table of a case file (defaults where a table is absent)."""

    evaluation: EvaluationSettings = field(default_factory=EvaluationSettings)
    oracle: OracleSettings = field(default_factory=OracleSettings)
    certificate: CertificateSettings = field(default_factory=CertificateSettings)
    neural: NeuralSettings = field(default_factory=NeuralSettings)
    expansion: ExpansionSettings = field(default_factory=ExpansionSettings)
    sos: SOSSettings = field(default_factory=SOSSettings)
    expression: ExpressionSettings = field(default_factory=ExpressionSettings)
    pipeline: PipelineSettings = field(default_factory=PipelineSettings)
    paper: PaperSettings = field(default_factory=PaperSettings)

    @classmethod
    def tables(cls) -> tuple[str, ...]:
        """The case-file tables that hold settings, in build order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_doc(cls, doc: dict, *, problems: list[str] | None = None, **context) -> "CaseSettings":
        """Build every table of the parsed case file `doc` (absent tables: defaults).

        Args:
            problems: collect every mistake of every table into this list (the defaults stand in for a bad
                table) instead of raising.
            **context: passed to each table's `from_table` (`n`, the state dimension, checks the slices).
        Raises:
            ConfigError: listing every mistake of every table (when `problems` is None).
        """
        found: list[str] = []
        hints = typing.get_type_hints(cls)
        built = {name: hints[name].from_table(doc.get(name), problems=found, **context) for name in cls.tables()}
        if found and problems is None:
            raise ConfigError(problems=found)
        if problems is not None:
            problems.extend(found)
        return cls(**built)

    def replace(self, **stages) -> "CaseSettings":
        """A copy with some stages' settings replaced (each a built settings object)."""
        return replace(self, **stages)

    def to_dict(self) -> dict:
        """`{table: {field: value}}`, JSON-able."""
        return {name: getattr(self, name).to_dict() for name in self.tables()}

    def describe(self, tables: tuple[str, ...] | None = None) -> str:
        """The settings in force as TOML a case file could hold: every key of every table, a value that differs
        from the class default marked `# default ...` (e.g. the case file's, or a flag's)."""
        defaults, out = CaseSettings(), []
        for name in tables or self.tables():
            st, ref = getattr(self, name).to_dict(), getattr(defaults, name).to_dict()
            if name == "paper":  # published numbers: summarised, not a setting
                if st["methods"]:
                    out += ["[paper]", f"source = {st['source']!r}", f"columns = {st['columns']!r}   # for "
                            f"{st['methods']!r}, {len(st['slices'])} slice(s)", ""]
                continue
            out.append(f"[{name}]")
            for key, value in st.items():
                if name == "evaluation" and key == "slices":  # 0-based pairs -> the case file's names
                    value = [f"x{a + 1},x{b + 1}" for a, b in value]
                    ref[key] = value if not ref[key] else ref[key]
                text = f"{key} = {_toml(value)}" if value is not None else f"# {key} = (not set)"
                out.append(text if value == ref[key] else f"{text:<40} # default {_toml(ref[key])}")
            out.append("")
        return "\n".join(out).rstrip() + "\n"


def _toml(v) -> str:
    if v is None:
        return "not set"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(v)
