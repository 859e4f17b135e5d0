"""A small TOML writer that keeps a comment beside every number (case files state where each value came from).

A document is a header (comment lines) and a sequence of `Block`s: a table header such as `[system]` or
`[[system.bus]]` with `(key, value, comment)` entries.  Floats are written with `repr`, which reads back
bit for bit; the only types are int, float, str and lists of str (all a case file needs).
"""

from __future__ import annotations

import json
import textwrap
from dataclasses import dataclass, field


@dataclass
class Block:
    header: str | None                       # None: top-level keys
    entries: list[tuple[str, object, str]] = field(default_factory=list)
    comment: str = ""                        # beside the header
    before: list[str] = field(default_factory=list)  # comment lines above the header

    def add(self, key: str, value, comment: str = "") -> Block:
        self.entries.append((key, value, comment))
        return self


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to a case file")


def _comment_lines(lines: list[str], width: int = 110) -> list[str]:
    out = []
    for ln in lines:
        wrapped = textwrap.wrap(ln, width - 2, subsequent_indent="  ") or [""]
        out += [("# " + w).rstrip() for w in wrapped]
    return out


def render(header: list[str], blocks: list[Block], width: int = 32) -> str:
    """TOML text: the header comment, then each block; comments aligned after column `width`."""
    out = _comment_lines(header)
    for b in blocks:
        out.append("")
        out += _comment_lines(b.before)
        if b.header is not None:
            out.append(f"{b.header:<{width}}# {b.comment}".rstrip() if b.comment else b.header)
        for key, value, comment in b.entries:
            text = f"{key} = {_value(value)}"
            out.append(f"{text:<{width}}# {comment}" if comment else text)
    return "\n".join(out) + "\n"
