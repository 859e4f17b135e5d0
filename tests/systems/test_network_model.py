"""The COI-reduced network model against an independent absolute-frame computation."""

import numpy as np
import pytest

from certroa.systems.network import recover_full_state


def _absolute_frame(system):
    units = system.meta["units"]
    M = np.array([2.0 * u["H"] for u in units])
    D = np.array([u["D"] for u in units])
    E = np.array([u["E"] for u in units])
    P = np.array([u["P"] for u in units])
    G, B = np.array(system.meta["Y"]["G"]), np.array(system.meta["Y"]["B"])
    return M, D, E, P, G, B


def _pe(E, G, B, delta):
    d = delta[:, :, None] - delta[:, None, :]
    return np.einsum("i,j,mij->mi", E, E, G * np.cos(d) + B * np.sin(d))


@pytest.mark.parametrize("name", ["case2", "case3"])
def test_recovered_unit_satisfies_coi_constraints(cases, name, rng):
    s = cases[name]
    X = rng.uniform(-0.8, 0.8, (50, s.n))
    dd, nu = recover_full_state(s, X)
    M = _absolute_frame(s)[0]
    assert np.max(np.abs(dd @ M)) < 1e-12
    assert np.max(np.abs(nu @ M)) < 1e-12


@pytest.mark.parametrize("name", ["case2", "case3"])
def test_sep_residual_in_the_absolute_frame(cases, name):
    s = cases[name]
    M, D, E, P, G, B = _absolute_frame(s)
    delta = np.array(s.meta["sep_angles"])[None, :]
    acc = P - _pe(E, G, B, delta)[0]
    # at the SEP every unit accelerates with the COI: acc_i / M_i equal for all i
    assert np.ptp(acc / M) < 1e-10
    assert abs(float(np.dot(M, delta[0]))) < 1e-12


@pytest.mark.parametrize("name", ["case2", "case3"])
def test_reduced_dynamics_equal_coi_referenced_swing_equations(cases, name, rng):
    """nu_i' from f equals omega_i' - omega_COI' of the original swing equations, whatever omega_COI is."""
    s = cases[name]
    M, D, E, P, G, B = _absolute_frame(s)
    X = rng.uniform(-0.8, 0.8, (40, s.n))
    dd, nu = recover_full_state(s, X)
    delta = dd + np.array(s.meta["sep_angles"])
    for w_coi in (0.0, 0.37):
        omega = nu + w_coi
        omega_dot = (P - _pe(E, G, B, delta) - D * omega) / M
        coi_dot = omega_dot @ M / M.sum()
        N = len(M)
        expected = omega_dot[:, : N - 1] - coi_dot[:, None]
        assert np.max(np.abs(s.f(X)[:, N - 1:] - expected)) < 1e-12
        assert np.max(np.abs(s.f(X)[:, : N - 1] - nu[:, : N - 1])) < 1e-15


def test_every_paper_mode_decays_at_the_damping_rate(case):
    """Uniform D/M = 0.1: each mode solves s^2 + 0.1 s + mu_k = 0 with mu_k > 0.0025, so Re(s) = -0.05."""
    ev = case.eigenvalues
    assert np.max(np.abs(ev.real + 0.05)) < 1e-8
    assert np.min(np.abs(ev.imag)) > 0


def test_smib_sep_matches_arcsin(cases):
    s = cases["case1"]
    assert abs(s.meta["sep_angles"][0] - np.arcsin(2.0 / 2.5)) < 1e-15
