"""Vdot sampled on the SEP neighbourhood E, the set both the verifier (exclusion) and the oracle (early stable exit)
rely on (issue #20).  E = {x^T P x <= c0} is proven by a Taylor bound; here it is checked against its own V on
uniform and near-boundary samples, and labelled by the oracle run to T_max (never with E as its own safe region).
"""

import dataclasses
import importlib

import casadi as ca
import numpy as np
import pytest

from certroa.certificates import sep_neighbourhood
from certroa.systems import generic
from certroa.testing import check_certifier

# the module (the package re-exports a function of the same name)
sep_module = importlib.import_module("certroa.certificates.sep_neighbourhood")


def cubic():
    """`x1' = -x1 + x1^3, x2' = -x2`: W = x^T P x (P = I/2) decreases iff |x1| < 1; the Taylor bound (B2 = 6 r on the
    ball of radius r) gives r* = 1 / (3 r): from rho = 1 the radius is 0.98 / 3 = 0.327, a third of the true limit."""
    return generic(lambda x: ca.vertcat(-x[0] + x[0] ** 3, -x[1]), 2, name="cubic")


@pytest.mark.parametrize("name", ["case1", "case2", "case3", "cubic"])
def test_vdot_is_negative_on_the_sep_neighbourhood(cases, name):
    system = cubic() if name == "cubic" else cases[name]
    E = sep_neighbourhood(system)
    report = check_certifier(system, E, n=3_000, n_boundary=1_000, seed=5)
    assert report.lie.shape == (4_000,) and np.all(report.lie < 0)  # E's evidence records no exclusion: all samples
    assert set(report.reasons) == {"converged"}  # run to T_max: E was not its own safe region
    if name == "cubic":
        assert np.sqrt(E.c / np.linalg.eigvalsh(E.P)[-1]) == pytest.approx(0.98 / 3, rel=1e-3)


def test_an_underestimated_second_derivative_bound_is_caught(monkeypatch):
    """Kills the mutant "B2 taken 10 times too small" (the Taylor remainder of the SEP neighbourhood): from rho = 2
    E then reaches radius 1.63 > 1, where W grows and trajectories leave (production: radius 0.16)."""
    real = sep_module.bounds_ball
    monkeypatch.setattr(sep_module, "bounds_ball", lambda system, r: dataclasses.replace(real(system, r),
                                                                                          d2f=real(system, r).d2f / 10))
    system = cubic()
    E = sep_neighbourhood(system, rho=2.0)
    assert np.sqrt(E.c / np.linalg.eigvalsh(E.P)[-1]) > 1.5
    with pytest.raises(AssertionError, match="unstable|decrease claim is false"):
        check_certifier(system, E, n=3_000, n_boundary=1_000, seed=5)
