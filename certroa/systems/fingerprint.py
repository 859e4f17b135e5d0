"""`System.fingerprint`: the identity of a vector field, exact to the last bit of every constant.

    sha256( canonical({schema, n, instructions of the CasADi graph of f, model parameters}) )

The instructions are CasADi's own (`Function.instruction_id/input/output`, as replayed by `Tape`), with the
constants of `OP_CONST` written as `float.hex`; the parameters are `System.meta` (kind, physical parameters,
equations, a change of coordinates and its `field_rel_error`...), floats as `float.hex` (`certroa.digest`).  No
printed expression is hashed: CasADi prints 6 significant digits and its printing may change between versions,
while a one-ulp change of a parameter changes a proof.  The name, state names, evaluation windows and stage
settings are not part of the dynamics and are left out (two files with the same field share a fingerprint).
"""

from __future__ import annotations

import casadi as ca

from certroa.digest import digest

SCHEMA = "certroa.system/1"


def system_fingerprint(system) -> str:
    """64-digit hex fingerprint of `system`'s vector field (module docstring)."""
    tape = system._tape_f
    code = []
    for op, inp, outp, c in tape.code:
        row = [int(op), [int(i) for i in inp], [int(o) for o in outp]]
        if op == ca.OP_CONST:  # other instructions carry an unused (uninitialised) constant slot
            row.append(float(c))
        code.append(row)
    return digest({"schema": SCHEMA, "n": int(system.n), "shape": list(tape.shape), "code": code,
                   "params": system.meta})
