"""`AndesOracle`: certroa's label rule on ANDES trajectories, the REGCV1 detailed model, and the plug-in points
(`expand`, any caller of `Oracle.label`)."""

import numpy as np
import pytest

pytest.importorskip("andes", reason="ANDES is not installed: pip install 'certroa[andes]' to run the cross-check")

from certroa.active import ExpansionSettings, expand  # noqa: E402
from certroa.certificates import sep_neighbourhood  # noqa: E402
from certroa.interop.andes import REGCV1_TUNING, AndesOracle, AndesSimulator  # noqa: E402
from certroa.oracle import OracleSettings, SimulationOracle  # noqa: E402

SHORT = OracleSettings(rho_max=5.0, eps_s=0.2, t_max=40.0)


def test_safe_region_exit_and_inherited_points(andes_systems):
    s = andes_systems["case2"]
    core = sep_neighbourhood(s)
    rng = np.random.default_rng(3)  # small states reach the (small) SEP neighbourhood within 80 s
    X = np.concatenate([rng.uniform(-0.1, 0.1, (8, s.n)), rng.uniform(-0.8, 0.8, (4, s.n))])
    st = OracleSettings(rho_max=5.0, eps_s=0.2, t_max=80.0)
    ora = AndesOracle(s, st, copies=6)  # two chunks
    res = ora.label(X, safe_region=core, n_traj=5)
    ref = SimulationOracle(s, st).label(X, safe_region=core)
    np.testing.assert_array_equal(res.labels, ref.labels)
    np.testing.assert_array_equal(res.reasons, ref.reasons)
    assert res.queries == 12 and res.settings["oracle"] == "andes" and res.settings["use_safe_region"]
    entered = res.reasons == "entered_certified"
    assert entered.any() and np.all(res.t_decide[entered] < st.t_max)
    assert len(res.inherited) > 0 and set(res.inherited_from) <= set(np.flatnonzero(res.labels == 1))
    assert np.all(SimulationOracle(s, st).label(res.inherited, safe_region=core).labels == 1)


def test_regcv1_inner_loops_start_at_rest(andes_systems):
    # the fast-subsystem solve puts every inner-loop state at rest: bus voltage = E at the unit's angle
    s = andes_systems["user"]
    sim = AndesSimulator(s, copies=3, unit="REGCV1", converter=REGCV1_TUNING)
    X = np.random.default_rng(5).uniform(-0.6, 0.6, (3, s.n))
    t, traj, _ = sim.simulate(X, 0.0 + sim.h)
    np.testing.assert_allclose(traj[:, 0], X, atol=1e-12)
    ss, dyn = sim.ss, sim.ss.REGCV1
    sim._set_initial(ss, X)
    swing = np.concatenate([dyn.delta.a, dyn.dw.a])
    fast = np.setdiff1d(np.arange(ss.dae.n), swing)
    assert np.max(np.abs(np.asarray(ss.dae.f)[fast])) < 1e-10
    E = np.tile([u["E"] for u in s.meta["units"]], 3)
    np.testing.assert_allclose(dyn.vd.v, E, atol=1e-10)
    np.testing.assert_allclose(dyn.vq.v, 0.0, atol=1e-10)


@pytest.mark.parametrize("name", ["case1", "case2", "case3", "user"])
def test_regcv1_tuning_is_small_signal_stable(andes_systems, name):
    s = andes_systems[name]
    ev = AndesSimulator(s, copies=1, unit="REGCV1", converter=REGCV1_TUNING).eigenvalues()
    ev = ev[np.abs(ev) > 1e-7]  # the common angle of a network has no restoring force
    assert np.max(ev.real) < -0.03
    # the swing modes are still there, shifted by the inner loops
    dist = max(np.min(np.abs(ev - lam)) for lam in s.eigenvalues)
    assert dist < 0.2


def test_regcv1_stays_at_the_sep_and_ignores_reduced_model_safe_regions(andes_systems):
    s = andes_systems["case1"]
    ora = AndesOracle(s, SHORT, unit="REGCV1", copies=2)
    assert not ora.use_safe_region and ora.settings_dict()["converter"] == REGCV1_TUNING
    res = ora.label(np.array([[0.0, 0.0], [0.05, 0.0]]), safe_region=sep_neighbourhood(s))
    assert res.labels.tolist() == [1, 1] and res.reasons.tolist() == ["converged", "converged"]


def test_andes_oracle_plugs_into_expand(andes_systems):
    s = andes_systems["case1"]
    st = ExpansionSettings(budget=4, batch=4, iterations=3, n_init_probes=200, n_core=10, n_far=8, n_traj=5,
                           fit_iters=10, n_core_boundary=10, history_samples=0, readout_max_depth=4, seed=0)
    res = expand(s, sep_neighbourhood(s), AndesOracle(s, copies=4), st)
    assert res.queries == 4
    assert sum(len(r["labels"]) for r in res.history) == 4


def test_worker_processes_give_the_same_labels(andes_systems):
    # each worker rebuilds its ANDES system (the codegen lock serialises a first-use code generation)
    s = andes_systems["case2"]
    X = np.random.default_rng(9).uniform(-0.8, 0.8, (4, s.n))
    st = OracleSettings(rho_max=5.0, eps_s=0.2, t_max=10.0)
    serial = AndesOracle(s, st, copies=2).label(X)
    with AndesOracle(s, st, copies=2, n_jobs=2) as pooled:
        par = pooled.label(X)
    np.testing.assert_array_equal(par.labels, serial.labels)
    np.testing.assert_array_equal(par.t_decide, serial.t_decide)


def test_audit_command_labels_with_andes(tmp_path, capsys):
    # `certroa audit --oracle andes-gencls`: the ANDES classical-machine build labels the samples; a tiny ball
    # around the SEP is stable in both simulators
    from certroa.cli import main
    from certroa.regions import Ball

    path = Ball(0.05, 2, name="tiny", kind="reference", status="estimated").save(tmp_path / "tiny.npz")
    code = main(["audit", str(path), "--case", "case1", "--samples", "6", "--confidence", "0.9",
                 "--oracle", "andes-gencls", "--json", str(tmp_path / "a.json")])
    out = capsys.readouterr().out
    assert code == 0 and "0 unstable of 6" in out and "oracle andes-gencls" in out
    import json

    rec = json.loads((tmp_path / "a.json").read_text())
    assert rec["oracle"] == "andes-gencls" and rec["unstable"] == 0 and sum(rec["reasons"].values()) == 6


def test_audit_oracle_choice_builds_the_detailed_model(andes_systems):
    from certroa.commands.audit import _oracle

    ora = _oracle("andes-regcv1", andes_systems["case1"], 1)
    assert isinstance(ora, AndesOracle) and ora.settings_dict()["unit"] == "REGCV1"
    assert not ora.use_safe_region  # reduced-model proofs are no early exit on the detailed model
    assert type(_oracle("simulation", andes_systems["case1"], 1)) is SimulationOracle
