"""Same model, two simulators: ANDES (GENCLS build) against certroa's model and oracle on Cases I-III and a
user case, 10 stable + 10 unstable states each (`conftest.stable_and_unstable`)."""

import numpy as np
import pytest
from conftest import CASES
from scipy.integrate import solve_ivp

pytest.importorskip("andes", reason="ANDES is not installed: pip install 'certroa[andes]' to run the cross-check")

from certroa.interop.andes import AndesOracle, AndesSimulator  # noqa: E402
from certroa.oracle import SimulationOracle  # noqa: E402

#: Trajectory tolerance over 30 s at the trapezoidal step h = 0.01 certroa s (0.51 ms of ANDES time):
#: max_t ||x_andes(t) - x_ref(t)||_inf <= ATOL + RTOL * max_t ||x_ref(t)||_inf.  The trapezoidal rule's
#: global error is O(h^2); measured at h = 0.01 it is at most 3.3e-3 on trajectories that stay in the
#: rho_max ball and 5e-5 relative on pole-slipping ones (benchmarks/results/andes.md).
H, ATOL, RTOL = 0.01, 1e-2, 1e-3


def _reference(system, X0, t):
    """certroa's model integrated tightly (DOP853, rtol 1e-10) at the ANDES sample times."""
    return np.stack([solve_ivp(lambda _, x: system.f(x[None])[0], (0, t[-1]), x0, method="DOP853", rtol=1e-10,
                               atol=1e-12, t_eval=t).y.T for x0 in X0])


@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_trajectories_agree_over_30_s(andes_systems, crosscheck_states, name):
    system = andes_systems[name]
    X0, labels = crosscheck_states[name]
    t, X, _ = AndesSimulator(system, copies=len(X0), h=H).simulate(X0, 30.0)
    assert t[-1] == pytest.approx(30.0) and np.allclose(np.diff(t), H)
    np.testing.assert_allclose(X[:, 0], X0, atol=1e-12)  # the initial states are set exactly
    ref = _reference(system, X0, t)
    dev = np.abs(X - ref).max(axis=(1, 2))
    size = np.abs(ref).max(axis=(1, 2))
    print(f"{name}: max deviation stable {dev[labels == 1].max():.2e}, unstable {dev[labels == 0].max():.2e}")
    assert np.all(dev <= ATOL + RTOL * size)


@pytest.mark.parametrize("name", CASES)
def test_linearisation_is_certroas(andes_systems, name):
    # ANDES' state matrix at the SEP, in certroa time: certroa's modes, plus for a network the common angle
    # (0) and the common speed (-D/M): tests the M and D mapping including the time scale
    system = andes_systems[name]
    ev = AndesSimulator(system, copies=1).eigenvalues()
    u = system.meta.get("units", [{}])[0]
    extra = [] if system.meta["kind"] == "smib" else [0.0, -u["D"] / (2 * u["H"])]
    want = np.concatenate([system.eigenvalues, extra])
    assert len(ev) == len(want)
    np.testing.assert_allclose(np.sort_complex(np.round(ev, 8)), np.sort_complex(np.round(want, 8)), atol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_labels_agree_over_the_oracle_horizon(andes_systems, crosscheck_states, name):
    system = andes_systems[name]
    X0, labels = crosscheck_states[name]
    ours = SimulationOracle(system).label(X0)
    andes = AndesOracle(system, copies=len(X0)).label(X0)
    assert andes.settings["t_max"] == ours.settings["t_max"] > 140
    np.testing.assert_array_equal(andes.labels, labels)
    np.testing.assert_array_equal(andes.reasons, ours.reasons)
    # both test the rho_max ball at step ends: ANDES every 0.02 s, the oracle at its adaptive steps (up to a few
    # tenths of a second on a fast pole slip), so the exit times differ by up to about one oracle step
    div = ours.reasons == "diverged"
    np.testing.assert_allclose(andes.t_decide[div], ours.t_decide[div], atol=0.5)
