"""`Settings`: the one mechanism that builds a stage's settings from a case-file table and checks them.

A stage's settings class is a frozen dataclass deriving from `Settings`, with the TOML table name in `table`,
the type of each field in its annotation and its range in `ranged(default, ...)`:

    @dataclass(frozen=True)
    class ExpansionSettings(Settings):
        table: ClassVar[str] = "expansion"
        gamma: float = ranged(0.9, gt=0, lt=1)
        budget: int = ranged(220, gt=0)

Checks, every mistake collected (never only the first):
  * unknown keys (`from_table`, `override`), with the known ones listed;
  * types: `int` (not bool), `float` (an int is taken as a float), `bool`, `str`, `Literal[...]` (one of the
    choices), `X | None`, `tuple[T, ...]` and `tuple[T, T]` (a TOML array; it becomes a tuple);
  * ranges `gt`, `ge`, `lt`, `le` (elementwise on tuples);
  * relations between fields (`_relations`, checked once every field passed).
Construction itself (`ExpansionSettings(gamma=2)`, `dataclasses.replace`) runs the same checks, so no settings
object with a bad number exists.  Each failure is a `ConfigError` whose `problems` lists every mistake.
"""

from __future__ import annotations

import operator
import types
import typing
from dataclasses import field, fields, replace
from typing import Any, ClassVar, Literal, Union, get_args, get_origin

import numpy as np

from certroa.errors import ConfigError

_BOUNDS = {"gt": (operator.gt, ">"), "ge": (operator.ge, ">="), "lt": (operator.lt, "<"), "le": (operator.le, "<=")}


def ranged(default, *, gt=None, ge=None, lt=None, le=None):
    """A dataclass field with a default and a range, e.g. `gamma: float = ranged(0.9, gt=0, lt=1)`."""
    bounds = {k: v for k, v in (("gt", gt), ("ge", ge), ("lt", lt), ("le", le)) if v is not None}
    return field(default=default, metadata={"range": bounds})


def _hints(cls) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(value, hint) -> tuple[Any, str | None]:
    """`(value in its field's type, None)` or `(value, what is wrong)`."""
    origin, args = get_origin(hint), get_args(hint)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None, None
        inner = [a for a in args if a is not type(None)]
        return _coerce(value, inner[0]) if len(inner) == 1 else (value, None)
    if origin is Literal:
        return (value, None) if value in args else (value, f"must be one of {list(args)}")
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            return value, "must be an array"
        if len(args) == 2 and args[1] is Ellipsis:
            elems = [args[0]] * len(value)
        elif len(value) != len(args):
            return value, f"must have {len(args)} entries"
        else:
            elems = list(args)
        out = []
        for v, h in zip(value, elems, strict=True):
            c, why = _coerce(v, h)
            if why is not None:
                return value, f"entry {v!r} {why}"
            out.append(c)
        return tuple(out), None
    if hint is bool:
        return (value, None) if isinstance(value, bool) else (value, "must be true or false")
    if hint is int:
        ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
        return (int(value), None) if ok else (value, "must be an integer")
    if hint is float:
        ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
        return (float(value), None) if ok else (value, "must be a number")
    if hint is str:
        return (value, None) if isinstance(value, str) else (value, "must be a string")
    return value, None


def _flat(value) -> list:
    return [x for v in value for x in _flat(v)] if isinstance(value, tuple) else [value]


def _out_of_range(value, bounds: dict) -> str | None:
    if not bounds or value is None:
        return None
    for v in _flat(value):
        for key, bound in bounds.items():
            op, sym = _BOUNDS[key]
            if not op(v, bound):
                return f"must be {sym} {bound}"
    return None


def _jsonable(v):
    return [_jsonable(x) for x in v] if isinstance(v, (tuple, list)) else v


class Settings:
    """Base of every stage's settings (module docstring); subclasses are frozen dataclasses."""

    table: ClassVar[str] = "settings"

    def __post_init__(self):
        problems = self._problems()
        if problems:
            raise ConfigError(problems=problems)

    def _problems(self) -> list[str]:
        """Every type and range mistake of the fields, then (if none) every failed relation."""
        problems, hints = [], _hints(type(self))
        for f in fields(self):
            raw = getattr(self, f.name)
            value, why = _coerce(raw, hints[f.name])
            why = why or _out_of_range(value, f.metadata.get("range"))
            if why:
                problems.append(f"[{self.table}] {f.name} = {raw!r}: {why}")
            else:
                object.__setattr__(self, f.name, value)  # frozen: store the coerced value (tuple, float)
        if not problems:
            problems += [f"[{self.table}] {p}" for p in self._relations()]
        return problems

    def _relations(self) -> list[str]:
        """Mistakes between fields (e.g. `eps_s < rho_max`), each a sentence that says the fix."""
        return []

    @classmethod
    def _read(cls, table: dict, problems: list[str], **context) -> dict:
        """Hook: turn TOML spellings into field values (e.g. `"x1,x3"` into a pair); default: as given."""
        return table

    @classmethod
    def names(cls) -> set[str]:
        return {f.name for f in fields(cls)}

    @classmethod
    def _unknown(cls, keys) -> list[str]:
        unknown = sorted(set(keys) - cls.names())
        if not unknown:
            return []
        return [f"[{cls.table}] unknown key(s) {unknown}; known: {sorted(cls.names())}"]

    @classmethod
    def from_table(cls, table: dict | None, *, problems: list[str] | None = None, **context):
        """The settings of a case file's table (None: the defaults).

        Args:
            table: the parsed TOML table.
            problems: collect every mistake into this list and return the defaults, instead of raising.
            **context: what `_read` needs (e.g. `n` for the evaluation slices).
        Raises:
            ConfigError: listing every mistake of the table (when `problems` is None).
        """
        found: list[str] = []
        if table is None:
            table = {}
        if not isinstance(table, dict):
            found.append(f"[{cls.table}] must be a table, got {table!r}")
            table = {}
        table = cls._read(dict(table), found, **context)
        found += cls._unknown(table)
        obj = None
        try:
            obj = cls(**{k: v for k, v in table.items() if k in cls.names()})
        except ConfigError as exc:
            found += exc.problems
        if not found:
            return obj
        if problems is None:
            raise ConfigError(problems=found)
        problems.extend(found)
        return cls()

    @classmethod
    def from_system(cls, system, **overrides):
        """The system's built settings of this stage (`system.settings.<table>`), with `overrides` on top."""
        built = getattr(getattr(system, "settings", None), cls.table, None)
        return (built if isinstance(built, cls) else cls()).override(**overrides)

    def override(self, **overrides):
        """A checked copy with `overrides` (None values ignored); unknown keys are a `ConfigError`."""
        given = {k: v for k, v in overrides.items() if v is not None}
        unknown = self._unknown(given)
        if unknown:
            raise ConfigError(problems=unknown)
        return replace(self, **given) if given else self

    def to_dict(self) -> dict:
        """JSON-able `{field: value}` (tuples as lists)."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in fields(self)}
