"""The equilibrium is proven, not assumed: an interval Krawczyk test encloses the unique zero of f near 0."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest

from certroa.errors import ModelError
from certroa.systems.equilibrium import enclose_equilibrium
from certroa.systems.generic import from_equations


def test_shipped_cases_have_a_proven_equilibrium_within_round_off(case):
    lo, hi = case.equilibrium_box
    assert np.all(lo <= hi) and case.equilibrium_radius < 1e-12
    assert case.equilibrium_radius >= np.sqrt(np.sum(np.maximum(np.abs(lo), np.abs(hi)) ** 2))
    flo, fhi = case.f_interval(lo[None], hi[None])  # a zero inside: the enclosure of f over the box holds 0
    assert np.all(flo <= 0) and np.all(fhi >= 0)


def test_an_offset_equilibrium_is_enclosed_exactly():
    s = from_equations(["-x1 + 1e9*x1**2 + 1e-10", "-x2 + sin(x1)"], name="offset")
    mp = mpmath.MPContext()
    mp.prec = 200
    x1 = (1 - mp.sqrt(1 - mp.mpf(4) * mp.mpf(1e9) * mp.mpf(1e-10))) / (2 * mp.mpf(1e9))  # the root near 0
    x2 = mp.sin(x1)
    lo, hi = s.equilibrium_box
    assert lo[0] <= x1 <= hi[0] and lo[1] <= x2 <= hi[1]
    assert hi[0] - lo[0] < 1e-20 and s.equilibrium_radius < 2e-10


def test_no_equilibrium_near_the_origin_is_a_model_error():
    s = from_equations(["-x1 + 1e9*x1**2 + 5e-10", "-x2"], name="no_equilibrium")
    with pytest.raises(ModelError, match="no_equilibrium: .*equilibrium.*SEP-shifted"):
        _ = s.equilibrium_box
    with pytest.raises(ModelError):
        enclose_equilibrium(s, max_radius=1.0)  # none at all: discriminant 1 - 2 < 0


def test_equilibrium_too_far_from_the_origin_is_refused():
    s = from_equations(["-(x1 - 1e-10)", "-x2"], name="shifted")  # |f(0)| = 1e-10 passes System's check
    with pytest.raises(ModelError, match="within 1e-11"):
        enclose_equilibrium(s, max_radius=1e-11)
    box = enclose_equilibrium(s)
    assert box.lo[0] <= 1e-10 <= box.hi[0]


def test_lipschitz_field_with_fabs():
    s = from_equations(["-x1 + 0.1*fabs(x2)", "-x2"], name="kink")
    lo, hi = s.equilibrium_box
    assert np.all(lo <= 0) and np.all(hi >= 0) and s.equilibrium_radius < 1e-250
