"""Compiled outward-rounded interval evaluation of `Tape` instruction lists, with the numpy replay as fallback.

A CasADi instruction list (`certroa.systems.tape.Tape.code`) is assembled into a program for the one compiled
interval interpreter (`ckernel.py`): opcode, operand slots, output slot, constant per instruction.  The assembler
specialises operations with a point constant (`k * x`, `x + k`, `k - x`, `x / k`: the constant's slot is known
when the instruction is reached), fuses `sin` and `cos` of the same argument into one `SINCOS`, and writes
non-integer powers as `exp(y log x)` (as `Interval.pow`).  The interpreter is compiled once per machine with the
system C compiler (`$CC`, else `cc`; flags `FLAGS`), cached in the user cache directory (`$CERTROA_CACHE`, else
`$XDG_CACHE_HOME/certroa`, else `~/.cache/certroa`; subfolder `ctape`) under the SHA-256 of its source and the
compiler command, loaded with ctypes and run on numpy buffers.

Measured (benchmarks/results/flow.md): per interval instruction and box about 1.5 ns compiled against 45 ns for
the numpy replay; C generated per tape as straight-line code was 4x slower than this interpreter (scalar code,
no vector lanes) and took 10-20 s of compiler time per 6-D tape set, this interpreter compiles once in < 1 s.

`interval_evaluator(tapes, backend)`: "c" (compiled; an error if that fails), "numpy" (`Tape.interval`, the
documented fallback: same rules, slower) or "auto" (compiled when a compiler works, else the replay, with a
warning).  The two agree up to a few ulps (one outward step to the neighbouring double instead of one
`np.spacing`, tighter quotients by constants); both contain the exact ranges (tested against mpmath / Fraction).

Why by hand: no package on PyPI evaluates a CasADi graph in batched, outward-rounded interval arithmetic in
compiled code (CasADi's code generator emits float code; the interval packages are scalar Python or C++
libraries without a batched numpy interface), and a validated step replays thousands of interval instructions
per box.  Objects pickle without the loaded library (executor workers load it from the cache or rebuild it).
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

from certroa.certificates.flow.ckernel import BLOCK, OPCODE, SOURCE
from certroa.errors import ModelError

FLAGS = ("-O3", "-shared", "-fPIC", "-fno-fast-math", "-fno-trapping-math", "-ffp-contract=off")
BACKENDS = ("auto", "c", "numpy")

_PLAIN = {ca.OP_ASSIGN: "ASSIGN", ca.OP_NEG: "NEG", ca.OP_TWICE: "TWICE", ca.OP_SQ: "SQ", ca.OP_SQRT: "SQRT",
          ca.OP_EXP: "EXP", ca.OP_LOG: "LOG", ca.OP_TANH: "TANH", ca.OP_ATAN: "ATAN", ca.OP_FABS: "FABS",
          ca.OP_SIGN: "SIGN", ca.OP_SIN: "SIN", ca.OP_COS: "COS", ca.OP_INV: "RECIP"}  # OP_INV: CasADi's 1 / x


class CompileError(ModelError):
    """No C compiler, or it rejected the interpreter's source."""


def cache_dir() -> Path:
    base = os.environ.get("CERTROA_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "certroa")
    return Path(base) / "ctape"


def build(source: str = SOURCE) -> Path:
    """Path of the shared object for `source`, compiled now unless cached."""
    cc = shutil.which(os.environ.get("CC") or "cc")
    if cc is None:
        raise CompileError("no C compiler found (set $CC or install cc); FlowSettings(backend='numpy') runs "
                           "the same interval rules in numpy, slower")
    key = hashlib.sha256((" ".join((cc,) + FLAGS) + "\n" + source).encode()).hexdigest()[:24]
    folder = cache_dir()
    so = folder / f"interval_{key}.so"
    if so.exists():
        return so
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            src, out = Path(tmp) / "kernel.c", Path(tmp) / "kernel.so"
            src.write_text(source)
            proc = subprocess.run([cc, *FLAGS, "-o", str(out), str(src), "-lm"], capture_output=True, text=True)
            if proc.returncode != 0:
                raise CompileError(f"{cc} failed on the interval interpreter:\n{proc.stderr[-2000:]}")
            os.replace(out, so)  # atomic; concurrent builders write the same bytes
    except OSError as err:
        raise CompileError(f"cannot build the interval interpreter in {folder} ({err}); set $CERTROA_CACHE to a "
                           "writable folder") from err
    return so


_LIBS: dict[str, ctypes.CDLL] = {}


def library() -> ctypes.CDLL:
    """The loaded interpreter (built on first use, once per process and cache folder)."""
    folder = str(cache_dir())
    if folder in _LIBS:
        return _LIBS[folder]
    path = build()
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as err:
        raise CompileError(f"cannot load the interval interpreter {path} ({err})") from err
    ip, dp, i, lg = (ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_double), ctypes.c_int,
                     ctypes.c_long)
    lib.certroa_tape_run.restype = None
    lib.certroa_tape_run.argtypes = [i, ip, ip, ip, ip, dp, i, i, i, lg, dp, dp, dp, dp, dp]
    lib.certroa_round.restype = None
    lib.certroa_round.argtypes = [lg, dp, dp, dp]
    _LIBS[folder] = lib
    return lib


def _finite_constant(c: float) -> float:
    if not math.isfinite(c):
        raise ModelError(f"the model holds the non-finite constant {c!r}; the interval evaluators need finite "
                         "constants")
    return float(c)


def assemble(tape) -> tuple[np.ndarray, ...]:
    """Program `(op, a, b, o, k)` (int32 arrays and a float64 array) and the number of slots for `tape`."""
    code = list(tape.code)
    prog: list[tuple[str, int, int, int, float]] = []
    const: dict[int, float] = {}
    spare = [tape.n_work]            # next free extra slot
    pending: dict[int, int] = {}     # index of a paired second sin/cos -> slot holding its value already

    def extra() -> int:
        spare[0] += 1
        return spare[0] - 1

    def written_between(slot: int, i: int, j: int) -> bool:
        return any(code[q][2] and code[q][0] != ca.OP_OUTPUT and code[q][2][0] == slot for q in range(i, j))

    for i, (op, inp, outp, c) in enumerate(code):
        if op == ca.OP_INPUT:
            prog.append(("IN", inp[1], 0, outp[0], 0.0))
        elif op == ca.OP_OUTPUT:
            prog.append(("OUT", inp[0], outp[1], 0, 0.0))
            continue
        elif op == ca.OP_CONST:
            prog.append(("CONST", 0, 0, outp[0], _finite_constant(c)))
            const[outp[0]] = float(c)
            continue
        elif i in pending:
            prog.append(("ASSIGN", pending.pop(i), 0, outp[0], 0.0))
        elif op in (ca.OP_SIN, ca.OP_COS):
            a, o = inp[0], outp[0]
            other = ca.OP_COS if op == ca.OP_SIN else ca.OP_SIN
            j = next((q for q in range(i + 1, len(code)) if code[q][0] == other and code[q][1][0] == a), None)
            if j is not None and o != a and not written_between(a, i + 1, j) and j not in pending:
                t = extra()
                pending[j] = t
                prog.append(("SINCOS", a, t, o, 0.0) if op == ca.OP_SIN else ("SINCOS", a, o, t, 0.0))
            else:
                prog.append((_PLAIN[op], a, 0, o, 0.0))
        elif op in _PLAIN:
            prog.append((_PLAIN[op], inp[0], 0, outp[0], 0.0))
        elif op in (ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_DIV):
            (a, b), o = inp, outp[0]
            ka, kb = const.get(a), const.get(b)
            name = {ca.OP_ADD: "ADD", ca.OP_SUB: "SUB", ca.OP_MUL: "MUL", ca.OP_DIV: "DIV"}[op]
            if name in ("ADD", "MUL") and (ka is not None or kb is not None):
                x, k = (b, ka) if ka is not None else (a, kb)
                prog.append(("K" + name, x, 0, o, k))
            elif name == "SUB" and kb is not None:
                prog.append(("KSUBR", a, 0, o, kb))
            elif name == "SUB" and ka is not None:
                prog.append(("KSUBL", b, 0, o, ka))
            elif name == "DIV" and kb is not None and kb != 0.0:
                prog.append(("KDIV", a, 0, o, kb))
            else:
                prog.append((name, a, b, o, 0.0))
        elif op in (ca.OP_POW, ca.OP_CONSTPOW):
            (a, b), o = inp, outp[0]
            kb = const.get(b)
            if kb is not None and kb == round(kb) and abs(kb) <= 64:
                if kb == 0:
                    prog.append(("CONST", 0, 0, o, 1.0))
                elif kb > 0:
                    prog.append(("POWI", a, 0, o, float(kb)))
                else:
                    t = extra()
                    prog += [("POWI", a, 0, t, float(-kb)), ("RECIP", t, 0, o, 0.0)]
            else:  # x^y = exp(y log x), as Interval.pow
                t = extra()
                prog += [("LOG", a, 0, t, 0.0), ("MUL", t, b, t, 0.0), ("EXP", t, 0, o, 0.0)]
        else:
            raise ModelError(f"operation code {op} has no outward-rounded interval rule (the vector field may use "
                             "+ - * / sin cos exp log sqrt tanh atan fabs pow)")
        const.pop(outp[0], None)
    ops = np.array([OPCODE[p[0]] for p in prog], np.int32)
    cols = [np.array([p[q] for p in prog], np.int32) for q in (1, 2, 3)]
    return (ops, *cols, np.array([p[4] for p in prog], float)), spare[0]


class CompiledTapes:
    """`interval(name, lo, hi)` for several tapes through the compiled interpreter (module docstring).

    Args:
        tapes: `{name: Tape}`.
    """

    backend = "c"

    def __init__(self, tapes: dict):
        library()  # fails here, not later, when no compiler works
        self.tapes = dict(tapes)
        self.programs = {k: assemble(t) for k, t in self.tapes.items()}

    def interval(self, name: str, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Enclosure over the boxes `[lo, hi]` (`(m, n)` each); `(lo, hi)` shaped as `Tape.interval`."""
        tape = self.tapes[name]
        (op, a, b, o, k), nslot = self.programs[name]
        lo = np.ascontiguousarray(lo, dtype=np.float64)
        hi = np.ascontiguousarray(hi, dtype=np.float64)
        m = lo.shape[0]
        if lo.shape != (m, tape.n) or hi.shape != lo.shape:
            raise ValueError(f"boxes must be (m, {tape.n}) arrays, got {lo.shape} and {hi.shape}")
        olo, ohi = np.empty((m, tape.n_out)), np.empty((m, tape.n_out))
        if m:
            work = np.empty(2 * nslot * BLOCK)
            p = [x.ctypes.data_as(ctypes.POINTER(ctypes.c_int)) for x in (op, a, b, o)]
            d = [x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for x in (k, lo, hi, olo, ohi, work)]
            library().certroa_tape_run(len(op), *p, d[0], tape.n, tape.n_out, nslot, m, *d[1:])
        return tape._reshape(olo, m), tape._reshape(ohi, m)


class ReplayTapes:
    """The numpy replay (`Tape.interval`) behind the same interface: the fallback."""

    backend = "numpy"

    def __init__(self, tapes: dict):
        self.tapes = dict(tapes)

    def interval(self, name: str, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.tapes[name].interval(np.asarray(lo, float), np.asarray(hi, float))


def interval_evaluator(tapes: dict, backend: str = "auto"):
    """`CompiledTapes` or `ReplayTapes` for `{name: Tape}` (module docstring)."""
    if backend not in BACKENDS:
        raise ModelError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "numpy":
        return ReplayTapes(tapes)
    try:
        return CompiledTapes(tapes)
    except CompileError as err:
        if backend == "c":
            raise
        warnings.warn(f"compiled interval tapes unavailable ({str(err).splitlines()[0]}); using the numpy replay "
                      "(the same rules, slower)", RuntimeWarning, stacklevel=2)
        return ReplayTapes(tapes)


def round_steps(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`(up, down)`: the compiled interpreter's outward steps applied to x (for tests)."""
    x = np.ascontiguousarray(x, dtype=np.float64).ravel()
    up, dn = np.empty_like(x), np.empty_like(x)
    dp = ctypes.POINTER(ctypes.c_double)
    library().certroa_round(x.size, x.ctypes.data_as(dp), up.ctypes.data_as(dp), dn.ctypes.data_as(dp))
    return up, dn
