"""Swing modes and the weak-mode slice rule, against closed-form answers."""

import numpy as np
import pytest

from certroa.errors import ModelError
from certroa.systems.modes import swing_modes, weak_mode_slices
from certroa.systems.network import Line, Unit, network


def test_two_unit_mode_frequency_is_the_closed_form():
    """Lossless line X, E = 1, P = +-p: the relative angle obeys s^2 + g s + mu = 0 with g = D/M and
    mu = cos(d*) (1/M1 + 1/M2) / X, sin(d*) = p X; so omega = sqrt(mu - g^2/4)."""
    X, p, g = 0.5, 0.6, 0.1
    s = network([Unit(4.0, g * 8.0, 1.0, p), Unit(2.0, g * 4.0, 1.0, -p)], [Line(1, 2, 0.0, X)])
    mu = np.cos(np.arcsin(p * X)) * (1 / 8 + 1 / 4) / X
    (m,) = swing_modes(s)
    assert abs(m["freq"] - np.sqrt(mu - g ** 2 / 4)) < 1e-12 and abs(m["decay"] - g / 2) < 1e-12
    assert m["unit_participation"].tolist() == pytest.approx([1.0])


def test_weak_mode_slices_pick_the_units_of_the_softest_modes(cases):
    s = cases["case3"]
    modes = swing_modes(s)
    assert [m["freq"] for m in modes] == sorted(m["freq"] for m in modes)
    assert all(abs(m["unit_participation"].sum() - 1) < 1e-12 for m in modes)
    pairs, notes = weak_mode_slices(s, n_units=2, per_mode=2)
    top = np.argsort(-modes[0]["unit_participation"])[:2]
    assert pairs == [(int(top[0]), int(top[0]) + 3), (int(top[1]), int(top[1]) + 3), tuple(sorted(map(int, top)))]
    assert notes[0].startswith("mode 1: omega =")


def test_weak_mode_slices_refuse_a_non_network(cases):
    with pytest.raises(ModelError, match="network"):
        weak_mode_slices(cases["case1"])
