"""The neural certificate is never worse than its warm start: R from the warm-start set, grown while the proven
level is limited by the box, and the union `S ∪ E` of kind verified (both proven) through the certifier contract."""

from pathlib import Path

import numpy as np
import pytest

import certroa
from certroa.certificates import (
    QuadraticCandidate,
    VerifierSettings,
    certificate_region,
    certify_quadratic,
    lqr_matrix,
    sep_neighbourhood,
    verify_level,
)
from certroa.certificates.neural import NeuralCandidate, NeuralSettings, NeuralSublevel, certify_neural, radius
from certroa.certificates.recheck import recheck
from certroa.certificates.records import verifier_record
from certroa.regions import QuadraticSublevel, Union
from certroa.testing import check_certifier

DATA = Path(__file__).resolve().parents[2] / "data"
USER = Path(__file__).resolve().parents[3] / "benchmarks" / "cases"


def test_initial_radius_holds_the_warm_start_set(cases, rng):
    system = cases["case2"]
    E = QuadraticSublevel(np.diag([4.0, 1.0, 9.0, 2.0]), 0.5)
    s = NeuralSettings(training="lyapunov", R_window=0.0)  # the warm-start rule alone
    R = radius.initial(system, E, s)
    X = rng.standard_normal((20_000, 4))
    X = X / np.sqrt(np.einsum("mi,ij,mj->m", X, E.P, X))[:, None] * np.sqrt(E.c)  # on the boundary of E
    assert np.max(np.abs(X)) <= R / s.R_scale * (1 + 1e-9) and np.max(np.abs(X)) > 0.95 * R / s.R_scale
    w = system.evaluation.window
    zubov = NeuralSettings(training="zubov", R_window=1.5)
    assert radius.initial(system, E, zubov) == pytest.approx(max(zubov.R_window * w, R))
    # the lyapunov training's window rule: R_window windows where the true ROA meets the window's faces (no
    # oracle: assumed to), the warm-start radius where the oracle finds no stable state on them
    wide = NeuralSettings(training="lyapunov", R_window=2.0)
    assert radius.initial(system, E, wide) == pytest.approx(max(2.0 * w, R)) and 2.0 * w > R

    class _NoneStable:
        @staticmethod
        def label(X):
            return type("Res", (), {"labels": np.zeros(len(X), int)})()

    assert radius.initial(system, E, wide, _NoneStable()) == pytest.approx(R)
    assert radius.initial(system, E, NeuralSettings(training="zubov", R_window=1.5), _NoneStable()) == \
        pytest.approx(max(w, R))
    assert radius.largest(system, s) == pytest.approx(2 * np.sqrt(4) * system.evaluation.window)


def test_limited_reads_the_box_limited_level():
    class Fake:
        def __init__(self, level, c_limit):
            self.evidence = {"level": level, "c_limit": c_limit}
    assert radius.limited(Fake(0.95, 1.0)) and not radius.limited(Fake(0.5, 1.0))


def _stored_union(system, bounds="crown"):
    """S (the stored Case I network at its level) and E (its stored quadratic exclusion), both proven here: E by
    the verifier outside the SEP neighbourhood, S with E excluded on its box, with the cell bounds `bounds`."""
    S0 = certroa.load_region(DATA / "neural_case1_R1.npz")
    info = S0.evidence["exclude"]
    if info.get("type") != "quadratic_sublevel":
        pytest.skip("stored certificate was not verified with a quadratic exclusion")
    P = np.asarray(info["P"], float)
    E = certificate_region(P, verify_level(system, QuadraticCandidate(P), float(info["c"]),
                                           exclude=sep_neighbourhood(system),
                                           settings=VerifierSettings(max_cells=1_000_000)), method="warm start")
    v = verify_level(system, NeuralCandidate(S0.net, bounds=bounds), S0.c, exclude=E, domain=(S0.lo, S0.hi),
                     settings=VerifierSettings(max_cells=300_000, roundoff=1e-9))
    assert v.proven
    S = NeuralSublevel(S0.net, S0.c, S0.lo, S0.hi, name="neural", kind="verified", status="verified",
                       evidence=dict(S0.evidence), proof=verifier_record(v, NeuralSublevel(S0.net, S0.c, S0.lo, S0.hi)))
    return S, E


def test_union_with_the_warm_start_passes_the_contract(cases):
    system = cases["case1"]
    S, E = _stored_union(system)
    U = radius.compose(system, S, E, {"how": "given"}, NeuralSettings())
    assert isinstance(U, Union) and U.kind == "verified" and U.evidence["members"] == ["neural", "warm start"]
    report = check_certifier(system, U, n=4_000, n_boundary=1_000)
    assert report.n_unstable == 0 and report.lie is not None
    X = np.random.default_rng(0).uniform(-1, 1, (20_000, 2))
    assert np.all(U.contains(X) == (S.contains(X) | E.contains(X)))
    # no neural level proven: the union is E alone, still of kind verified; union=False gives S itself
    ref = NeuralSublevel(S.net, S.c, S.lo, S.hi, kind="reference", status="inconclusive", evidence=dict(S.evidence))
    U0 = radius.compose(system, ref, E, {"how": "given"}, NeuralSettings())
    assert U0.kind == "verified" and len(U0.members) == 1 and np.all(U0.contains(X) == E.contains(X))
    assert radius.compose(system, S, E, {}, NeuralSettings(union=False)) is S
    # an E that passes no trust check (a hand-made set labelled nothing) gives S alone, never a union with it
    assert radius.compose(system, S, QuadraticSublevel(E.P, E.c), {}, NeuralSettings()) is S


def test_union_record_names_the_cell_bounds_and_rechecks(cases, tmp_path):
    system = cases["case1"]
    S, E = _stored_union(system, bounds="crown")
    U = radius.compose(system, S, E, {"how": "given"}, NeuralSettings())
    assert U.proof.kind == "union" and [c.kind for c in U.proof.children] == ["verifier", "verifier"]
    assert U.proof.children[0].claim["candidate"]["bounds"] == "crown"
    back = certroa.load_region(U.save(tmp_path / "u.npz"))
    res = recheck(back, system)
    assert res.status == "verified", res.steps
    # the neural step re-proven with the recorded crown bounds: the cells it used are the crown verdict's
    neural_steps = [st for st in res.steps if st[0] == "verifier" and "cells" in st[2]]
    assert any(f"({S.proof.details['n_cells']} cells)" in st[2] for st in neural_steps), res.steps


@pytest.mark.slow
@pytest.mark.parametrize("case", ["smib_user.toml", "pendulum.toml", "vanderpol.toml"])
def test_user_certificate_is_at_least_its_quadratic(case, rng):
    # the cases a new user tried (issue 17): default R would have capped the neural set below the quadratic
    # (SMIB M = 0.8, D = 0.2, Pm = 1, Pmax = 1.8: 24 % against 65 %; the damped pendulum: 1.9 % against 33 %);
    # Van der Pol: a ROA inside the window (limit cycle), where the zubov box is the window itself
    system = certroa.load_case(USER / case)
    q = certify_quadratic(system, lqr_matrix(system), settings=system.settings.certificate.override(rel_tol=0.1))
    region = certify_neural(system, P=q.P, exclude=q, widths=(8, 8), steps=300, warm_steps=150, samples=2048,
                            sphere_samples=256, cegis_rounds=1, levels=3, verify_max_cells=200_000,
                            falsify_samples=20_000, R_rounds=1, zubov_trajectories=2000, progress=False)
    assert isinstance(region, Union) and region.kind == "verified"
    w = system.evaluation.window
    X = rng.uniform(-w, w, (20_000, 2))
    assert np.all(region.contains(X[q.contains(X)]))  # never smaller than the warm start, state by state
    rounds = region.evidence["radius_rounds"]
    from certroa.oracle import SimulationOracle

    s = NeuralSettings().resolve(system)  # n = 2: zubov training, R from the window and the oracle
    R0 = radius.initial(system, q, s, SimulationOracle(system))
    assert rounds[0]["R"] == pytest.approx(min(R0, radius.largest(system, s)))
    if region.evidence["neural_status"] == "verified":  # the neural member re-verifies on its own
        S = region.members[0]
        v = verify_level(system, NeuralCandidate(S.net), S.c, exclude=q, domain=(S.lo, S.hi),
                         settings=VerifierSettings(max_cells=1_000_000, roundoff=1e-9))
        assert v.proven
    check_certifier(system, region, n=3_000, n_boundary=500)


class _Attempt:
    """A stand-in attempt: a verified box `[-r, r]^2` (no level set) with the evidence `radius.stop` reads."""

    def __init__(self, r, level=1.0, c_limit=1.0, kind="verified"):
        self.lo, self.hi, self.kind = -r * np.ones(2), r * np.ones(2), kind
        self.status = "verified" if kind == "verified" else "inconclusive"
        self.evidence = {"level": level, "c_limit": c_limit, "R": r, "cells": 0}

    def contains(self, X):
        return np.all((X >= self.lo) & (X <= self.hi), axis=1)


def test_better_reports_the_gain_of_the_later_attempt(rng):
    E = QuadraticSublevel(np.eye(2), 0.01)
    a, b = _Attempt(1.0), _Attempt(1.2)
    kept, gain = radius.better(a, b, E, rng)
    assert kept is b and gain == pytest.approx(1.44 - 1, rel=0.05)
    kept, gain = radius.better(b, a, E, rng)  # a smaller later attempt: the earlier one kept, negative gain
    assert kept is b and gain < 0
    kept, gain = radius.better(a, _Attempt(2.0, kind="reference"), E, rng)
    assert kept is a and gain == 0.0
    assert radius.better(None, a, E, rng) == (a, np.inf)


def test_stop_rule_ends_the_growth_at_the_first_round_without_gain():
    s = NeuralSettings(R_rounds=3, R_min_gain=0.02)
    box_limited, decrease_limited = _Attempt(1.0), _Attempt(1.0, level=0.5)
    assert radius.stop(box_limited, np.inf, 0, 1.0, 3.0, s) is None  # round 0: grow while box-limited
    assert radius.stop(box_limited, 0.05, 1, 1.5, 3.0, s) is None  # a round that gained 5 %: grow on
    assert "gain" in radius.stop(box_limited, 0.01, 1, 1.5, 3.0, s)  # gained 1 % < 2 %: stop
    assert "gain" in radius.stop(box_limited, -0.2, 2, 2.25, 3.0, s)
    assert "decrease" in radius.stop(decrease_limited, np.inf, 0, 1.0, 3.0, s)
    assert "not verified" in radius.stop(_Attempt(1.0, kind="reference"), 0.0, 0, 1.0, 3.0, s)
    assert "R_max" in radius.stop(box_limited, 0.5, 1, 3.0, 3.0, s)
    assert "spent" in radius.stop(box_limited, 0.5, 3, 2.0, 9.0, s)


def test_growth_loop_stops_after_one_round_without_gain(cases, monkeypatch):
    # certify_neural's loop with the training and the attempts replaced by stand-ins: R = 1 is box-limited,
    # R = 1.5 gains 21 %, R = 2.25 gains nothing: exactly three attempts, the R = 1.5 one kept
    from certroa.certificates.neural import certify as cn

    sizes = {1.0: 1.0, 1.5: 1.1, 2.25: 1.1}
    calls = []

    class _Net:
        def arrays(self):
            return None

    class _T:
        net = _Net()

        def train(self, *a, **k):
            pass

    monkeypatch.setattr(cn, "_trainer", lambda *a, **k: _T())
    cegis = []
    monkeypatch.setattr(cn, "_attempt", lambda system, s, *a, **k: calls.append(s.R)
                        or cegis.append((s.cegis_rounds, s.levels)) or _Attempt(sizes[s.R]))
    monkeypatch.setattr(cn, "NeuralCandidate", lambda *a, **k: None)
    monkeypatch.setattr(radius, "box_limits", lambda *a, **k: {"limited": True})
    monkeypatch.setattr(radius, "compose", lambda system, best, *a: best)
    E = QuadraticSublevel(np.eye(2), 1e-4)
    lyap = dict(training="lyapunov", cegis_rounds=6)  # the growth of the lyapunov training (n >= 3's default)
    out = certify_neural(cases["case1"], exclude=E, R=1.0, R_rounds=3, R_max=10.0, progress=False, **lyap)
    assert calls == [1.0, 1.5, 2.25]
    # a growth round only tests whether the bigger box pays (R_cegis_rounds, R_levels)
    assert cegis == [(6, 12), (1, 3), (1, 3)]
    assert out.hi[0] == pytest.approx(1.1)
    rounds = out.evidence["radius_rounds"]
    assert "gain" in rounds[-1]["stop"] and rounds[1]["gain"] == pytest.approx(0.21, abs=0.03)
    # the box not the limit (no stable state beyond where the set meets it): no growth round at all
    calls.clear()
    monkeypatch.setattr(radius, "box_limits", lambda *a, **k: {"limited": False})
    out = certify_neural(cases["case1"], exclude=E, R=1.0, R_rounds=3, R_max=10.0, progress=False, **lyap)
    assert calls == [1.0] and "no stable state" in out.evidence["radius_rounds"][0]["stop"]


def test_box_limits_reads_the_truth_beyond_the_touching_states(cases, rng):
    # Case I's true ROA ends before x1 = 1.29 (the UEP) and before x1 = -1 (oracle): a set meeting the box
    # [-1, 1]^2 only near (-1, 0) is not carried further by a bigger box ((-1.1, 0) unstable), one meeting it only
    # near (1, 0) is ((1.1, 0) stable)
    from certroa.oracle import SimulationOracle

    system = cases["case1"]

    class _V:
        n = 2

        def __init__(self, side):
            self.side = side

        def value(self, X):
            return 10.0 * X[:, 1] ** 2 + (X[:, 0] - self.side) ** 2

    oracle = SimulationOracle(system)
    assert list(oracle.label(np.array([[-1.1, 0.0], [1.1, 0.0]])).labels) == [0, 1]
    left = radius.box_limits(system, _V(-1.0), 0.01, 1.0, oracle, rng, faces=True, m=4000)
    assert left["touching"] > 0 and left["stable_beyond"] == 0 and not left["limited"]
    right = radius.box_limits(system, _V(1.0), 0.01, 1.0, oracle, rng, faces=True, m=4000)
    assert right["stable_beyond"] > 0 and right["limited"]


def test_default_rule_reads_the_dimension_the_window_and_the_oracle_not_the_case(cases, monkeypatch):
    # certify_neural with the stand-ins of the growth test and no settings given: a 2-D system trains by Zubov,
    # with the by-dimension budget, in a box R_window times its window where the true ROA meets the window's faces
    # (Case I) and in the window's own box where it does not (Van der Pol: the ROA ends at a limit cycle inside
    # [-3, 3]^2); the case file's own numbers win over the rule (Case II's [neural] levels)
    from certroa.certificates.neural import certify as cn
    from certroa.oracle import SimulationOracle
    from certroa.settings.neural import DEFAULTS_BY_DIMENSION

    seen = []

    class _T:
        class net:
            @staticmethod
            def arrays():
                return None

        def train(self, *a, **k):
            pass

    monkeypatch.setattr(cn, "_trainer", lambda system, s, *a, **k: seen.append(s) or _T())
    monkeypatch.setattr(cn, "_attempt", lambda system, s, *a, **k: _Attempt(s.R, level=0.5))
    monkeypatch.setattr(radius, "compose", lambda system, best, *a: best)
    E = QuadraticSublevel(np.eye(2), 1e-4)
    vdp = certroa.load_case(USER / "vanderpol.toml")
    rng = np.random.default_rng(0)
    assert radius.meets_faces(cases["case1"], SimulationOracle(cases["case1"]), rng)
    assert not radius.meets_faces(vdp, SimulationOracle(vdp), rng)
    for system, windows in ((cases["case1"], DEFAULTS_BY_DIMENSION[1]["R_window"]), (vdp, 1.0)):
        seen.clear()
        out = certify_neural(system, exclude=E, settings=NeuralSettings(), progress=False)
        s = seen[0]
        assert s.resolved and s.training == "zubov" and s.widths == DEFAULTS_BY_DIMENSION[1]["widths"]
        assert s.R == pytest.approx(windows * system.evaluation.window) and out.evidence["R"] == s.R
        assert len(out.evidence["radius_rounds"]) == 1  # no growth round at n <= 2 (R_rounds 0)
    seen.clear()
    certify_neural(cases["case2"], exclude=QuadraticSublevel(np.eye(4), 1e-4), progress=False)
    s = seen[0]  # n = 4: lyapunov in a ball of R_window windows (Case II's true ROA meets its window's faces)
    assert s.training == "lyapunov" and s.widths == DEFAULTS_BY_DIMENSION[3]["widths"] and s.levels == 2
    assert s.R == pytest.approx(DEFAULTS_BY_DIMENSION[3]["R_window"] * cases["case2"].evaluation.window)
