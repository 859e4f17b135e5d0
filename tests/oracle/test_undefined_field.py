"""A field that is NaN/inf at a state (the issue's overflow example) ends the trajectory at once, labelled 0 with
reason `undefined`; before, the integrator looped on NaN step sizes for minutes."""

from __future__ import annotations

import time

import numpy as np

from certroa.oracle import OracleSettings, SimulationOracle
from certroa.oracle.result import REASONS
from certroa.systems.generic import from_equations


def test_nan_field_is_labelled_undefined_promptly():
    s = from_equations(["-x1 + 1e-300*(exp(800*x1) - 0.5*exp(800*x1))", "-x2"], name="overflow")
    assert np.isnan(s.f(np.array([[0.9, 0.0]]))[0, 0])  # inf - inf in float64
    X = np.array([[0.9, 0.0], [0.88, 0.0], [0.2, 0.1]])  # f NaN at x0; f finite at x0, NaN ahead; converges
    for backend in ("torch", "numpy"):
        oracle = SimulationOracle(s, OracleSettings.from_system(s, backend=backend))
        t0 = time.perf_counter()
        res = oracle.label(X)
        assert time.perf_counter() - t0 < 60  # measured ~1 s; before: more than 300 s
        assert res.labels.tolist() == [0, 0, 1] and res.reasons.tolist()[:2] == ["undefined", "undefined"]
        assert res.t_decide[0] == 0.0 and 0 < res.t_decide[1] < 1e-3
    assert "undefined" in REASONS
