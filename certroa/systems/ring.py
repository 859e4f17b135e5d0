"""Ring networks of N GFM units with lossy lines: the scaling family n = 2(N-1) = 2, 4, 6, ... of the benchmarks.

Unit i (1-based) has `H_i = H[(i-1) mod len(H)]` (default the Case III inertias 8, 6, 5, 4), `D_i = d_over_m M_i`,
`E_i = E` and the setpoint `P_i = +P` for odd i, `-P` for even i (0 for the last unit of an odd ring), so the
power circulates around the ring and the net setpoint is about zero.  Lines `(i, i+1)` and the closing
`(N, 1)` (N >= 3; N = 2 is a single line), all `R + jX`.  The defaults (R/X = 0.1, P = 0.5) give a stable
SEP with the same decay rate D/2M = 0.05 1/s as the paper's cases for every N tested (2..12).
"""

from __future__ import annotations

from certroa.errors import CaseError
from certroa.systems.case_file import from_dict
from certroa.systems.system import System


def ring_case(N: int, H: tuple[float, ...] = (8.0, 6.0, 5.0, 4.0), d_over_m: float = 0.1, E: float = 1.0,
              P: float = 0.5, R: float = 0.05, X: float = 0.5, window: float = 0.8, samples: int = 100_000,
              name: str | None = None) -> dict:
    """The case document (README schema as a dict) of the N-unit ring; `certroa.systems.from_dict` loads it."""
    if int(N) < 2:
        raise CaseError(f"a ring needs N >= 2 units, got {N}")
    N = int(N)
    units = []
    for i in range(1, N + 1):
        h = float(H[(i - 1) % len(H)])
        p = 0.0 if (N % 2 and i == N) else (P if i % 2 else -P)
        units.append({"H": h, "D": d_over_m * 2.0 * h, "E": E, "P": p})
    pairs = [(i, i + 1) for i in range(1, N)] + ([(N, 1)] if N >= 3 else [])
    lines = [{"from": a, "to": b, "R": R, "X": X} for a, b in pairs]
    return {"name": name or f"ring{N}", "description": f"{N} GFM units on a lossy ring (n = {2 * (N - 1)})",
            "system": {"kind": "network", "unit": units, "line": lines},
            "evaluation": {"window": window, "samples": samples, "slices": "all"}}


def ring_network(N: int, **kwargs) -> System:
    """The N-unit ring as a System (n = 2(N-1)); keyword arguments as in `ring_case`."""
    doc = ring_case(N, **kwargs)
    return from_dict(doc, default_name=doc["name"])


def ring_case_text(N: int, **kwargs) -> str:
    """The N-unit ring as TOML case-file text, for `certroa run PATH` and the other commands."""
    from certroa.systems.case_writer import Block, render

    doc = ring_case(N, **kwargs)
    blocks = [Block(None).add("name", doc["name"]).add("description", doc["description"]),
              Block("[system]").add("kind", "network")]
    for k, u in enumerate(doc["system"]["unit"], 1):
        b = Block("[[system.unit]]", comment=f"unit {k}")
        for key, v in u.items():
            b.add(key, v)
        blocks.append(b)
    for ln in doc["system"]["line"]:
        b = Block("[[system.line]]")
        for key, v in ln.items():
            b.add(key, v)
        blocks.append(b)
    ev = Block("[evaluation]")
    for key, v in doc["evaluation"].items():
        ev.add(key, v)
    args = ", ".join([str(N)] + [f"{k}={v!r}" for k, v in kwargs.items()])
    header = [f"{doc['name']}: written by certroa.systems.ring.ring_case_text({args}) (the ring family of "
              "benchmarks/network_scaling.py)."]
    return render(header, blocks + [ev])
