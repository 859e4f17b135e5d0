"""The tape's other readers (issue #20, mutation survivors of tape.py): the torch backend on a non-square matrix
output with constant entries, squares and a batch; the exported instruction list, replayed by a separate
interpreter; and the error for an operation the evaluators do not have."""

import casadi as ca
import numpy as np
import pytest
import torch

from certroa.errors import ModelError
from certroa.systems.tape import Tape


@pytest.fixture(scope="module")
def matrix_tape():
    x = ca.SX.sym("x", 2)
    # (2, 3), column-major in CasADi: constant entries (0.1 is not a float32), x^2 (OP_SQ), a variable power
    expr = ca.vertcat(ca.horzcat(x[0] ** 2, 0.1, x[1] * x[0]), ca.horzcat(ca.sin(x[0]), x[1] ** 2, -3.0))
    return x, expr, Tape(x, expr)


X = np.array([[1.0, 2.0], [0.5, -1.0], [3.0, 0.25]])
EXPECTED = np.array([[[x0 * x0, 0.1, x1 * x0], [np.sin(x0), x1 * x1, -3.0]] for x0, x1 in X])


def test_torch_backend_on_a_matrix_with_constants_equals_the_float_values(matrix_tape):
    _, _, tape = matrix_tape
    for m in (3, 1):
        out = tape.torch(torch.tensor(X[:m], dtype=torch.float64))
        assert out.dtype == torch.float64 and tuple(out.shape) == (m, 2, 3)
        assert np.array_equal(out.numpy(), EXPECTED[:m])       # exact: the constants stay float64
    assert np.array_equal(tape.numpy(X), EXPECTED)
    vec = Tape(matrix_tape[0], ca.vertcat(matrix_tape[0][0] ** 2, 0.1))  # a column vector: (m, n_out)
    assert np.array_equal(vec.torch(torch.tensor(X, dtype=torch.float64)).numpy(), np.stack([X[:, 0] ** 2,
                                                                                             np.full(3, 0.1)], 1))


def test_torch_backend_keeps_constants_on_the_input_device_and_dtype(matrix_tape):
    _, _, tape = matrix_tape
    out = tape.torch(torch.zeros((4, 2), dtype=torch.float64, device="meta"))  # shapes and devices only
    assert out.device.type == "meta" and tuple(out.shape) == (4, 2, 3) and out.dtype == torch.float64
    out32 = tape.torch(torch.tensor(X, dtype=torch.float32))
    assert out32.dtype == torch.float32


def _replay(instructions, x):
    """A separate interpreter of the exported instruction list (`[op name, inputs, outputs, constant]`)."""
    unary = {"sin": np.sin, "cos": np.cos, "sq": np.square, "neg": np.negative, "twice": lambda a: 2 * a,
             "assign": lambda a: a}
    binary = {"add": np.add, "sub": np.subtract, "mul": np.multiply, "div": np.divide, "pow": np.power,
              "constpow": np.power}
    w, out = {}, {}
    for op, inp, outp, c in instructions:
        assert all(type(i) is int for i in inp + outp) and (c is None) == (op != "const")
        if op == "input":
            w[outp[0]] = x[inp[1]]
        elif op == "output":
            out[outp[1]] = w[inp[0]]
        elif op == "const":
            assert type(c) is float
            w[outp[0]] = c
        elif op in binary:
            w[outp[0]] = binary[op](w[inp[0]], w[inp[1]])
        else:
            w[outp[0]] = unary[op](w[inp[0]])
    return np.array([out[k] for k in range(len(out))])


def test_exported_instructions_replay_to_the_same_values(matrix_tape):
    x, expr, tape = matrix_tape
    ins = tape.instructions()
    assert {"input", "output", "const", "sq", "sin", "mul"} <= {i[0] for i in ins}
    e2 = ca.vertcat(x[0] / x[1] - x[1], -x[0] + (1.5 + ca.cos(x[1])) ** 3.5, 2 * x[0])
    for e in (expr, e2):
        t = Tape(x, e)
        F = ca.Function("ref", [x], [ca.densify(e)])
        for pt in X:
            ref = np.asarray(F(pt)).ravel(order="F")
            assert np.array_equal(_replay(t.instructions(), pt), ref)


def test_an_unsupported_operation_is_refused_with_what_to_write():
    x = ca.SX.sym("x", 2)
    with pytest.raises(ModelError, match=r"operation code \d+ in the model is not supported by certroa's "
                                         r"evaluators; write the vector field with \+ - \* / sin cos"):
        Tape(x, ca.floor(x[0]))
