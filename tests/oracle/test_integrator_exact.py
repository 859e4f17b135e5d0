"""The batched integrator (`certroa.oracle.integrator.integrate`) against closed-form solutions (issue #20 item 4).

Each field is plain numpy (no tape), wrapped so that it counts its evaluations; every expected label, decision
time and recorded state comes from the exact solution:
* decay `x' = -x`: `x(t) = x0 e^-t`;  growth `x' = x`: `||x|| = rho_max` at `t = ln(rho_max / ||x0||)`;
* the logistic-type `x' = x^2 - x`: `x(t) = 1 / (1 - (1 - 1/x0) e^t)`, stable for x0 < 1, blow-up for x0 > 1;
* the linear spiral `x' = [[-a, w], [-w, -a]] x`: `||x(t)|| = ||x0|| e^-at` (entry time into a ball);
* the zero field, with dyadic states on `||x|| = rho_max` and `||x|| = eps_s` exactly (the `>=` / `<` rules).
The first step is compared with scipy's `select_initial_step` (the same Hairer-Norsett-Wanner II.4 rule).
"""

import numpy as np
import pytest
from scipy.integrate._ivp.common import select_initial_step

from certroa.errors import OracleError
from certroa.oracle.dopri import dopri_step
from certroa.oracle.integrator import _initial_step, _Recorder, integrate
from certroa.regions import Ball
from certroa.settings import OracleSettings


class Field:
    """`integrate`'s field protocol for a numpy `f((n, m)) -> (n, m)`, counting state evaluations and step calls."""

    def __init__(self, f):
        self.f, self.evals, self.step_columns = f, 0, 0

    def __call__(self, X):
        self.evals += X.shape[1]
        return self.f(X)

    def step(self, x, k1, h, rtol, atol):
        self.step_columns += x.shape[1]
        return dopri_step(self, x, k1, h, rtol, atol, np)


def settings(**kw):
    return OracleSettings(**{"rho_max": 5.0, "eps_s": 0.05, "t_max": 3.0, "backend": "numpy", **kw})


def test_decay_labels_times_and_recorded_states_are_exact():
    # x' = -x, T = 3: converged iff ||x0|| e^-3 < 0.05, i.e. ||x0|| < 1.00428; the rest end inside rho_max (horizon)
    field = Field(lambda X: -X)
    r0 = np.array([0.3, 0.9, 0.99, 1.02, 1.1, 2.0, 4.9])
    X0 = np.stack([r0 * 0.6, -r0 * 0.8], 1)
    s = settings()
    res = integrate(field, X0, s, n_traj=5, n_traj_unstable=3)
    truth = r0 * np.exp(-3.0) < 0.05
    assert truth.tolist() == [True] * 3 + [False] * 4
    assert res.labels.tolist() == truth.astype(int).tolist()
    assert res.reasons.tolist() == ["converged"] * 3 + ["horizon"] * 4
    assert np.all(res.t_decide == 3.0)
    # recorded states lie on the exact solution at their recorded times (the path, not only the end)
    assert np.bincount(res.inherited_from, minlength=7).tolist() == [5] * 3 + [3] * 4
    exact = X0[res.inherited_from] * np.exp(-res.inherited_t)[:, None]
    np.testing.assert_allclose(res.inherited, exact, rtol=0, atol=1e-6)
    assert np.all((res.inherited_t > 0) & (res.inherited_t <= 3.0))
    # bookkeeping: two evaluations per state for the start (f(x0), the first-step trial), six per attempted step
    assert res.stats["steps"] + res.stats["rejected"] == field.step_columns
    assert res.stats["f_evals"] == field.evals == 2 * 7 + 6 * field.step_columns
    assert res.stats["steps"] > 0


def test_growth_diverges_at_the_first_step_end_past_rho_max():
    field = Field(lambda X: X)
    r0 = np.array([0.5, 1.0, 2.5, 4.0])
    X0 = np.stack([np.zeros(4), r0], 1)
    res = integrate(field, X0, settings(t_max=10.0), n_traj_unstable=4)
    t_cross = np.log(5.0 / r0)  # ||x(t)|| = rho_max
    assert res.reasons.tolist() == ["diverged"] * 4 and res.labels.tolist() == [0] * 4
    assert np.all(res.t_decide >= t_cross - 1e-9) and np.all(res.t_decide < t_cross + 0.2)
    # the step that left the ball is not recorded: every handed-back state is inside it, on the exact path
    assert len(res.inherited) > 0 and np.all(np.linalg.norm(res.inherited, axis=1) < 5.0)
    np.testing.assert_allclose(res.inherited, X0[res.inherited_from] * np.exp(res.inherited_t)[:, None], atol=1e-6)


def logistic_path(x0, t):
    return 1.0 / (1.0 - (1.0 - 1.0 / x0) * np.exp(t))


def test_logistic_threshold_at_the_unstable_equilibrium():
    """x' = x^2 - x in 1-D: 0 is stable, 1 unstable; the labels split at x0 = 1 and at ||x(T)|| = eps_s."""
    field = Field(lambda X: X * X - X)
    x0 = np.array([-2.0, -0.5, 0.5, 0.99, 0.999, 0.9995, 1.0, 1.001, 1.01, 1.5])
    s = settings(t_max=10.0)
    res = integrate(field, x0[:, None], s)
    end = np.where(x0 <= 1.0, logistic_path(x0, 10.0), np.inf)
    assert np.all(np.abs(np.abs(end[np.isfinite(end)]) / 0.05 - 1) > 0.1)  # no state near a label threshold
    expected = np.where(x0 > 1.0, "diverged", np.where(np.abs(end) < 0.05, "converged", "horizon"))
    assert expected.tolist().count("converged") == 5 and expected.tolist().count("horizon") == 2
    assert res.reasons.tolist() == expected.tolist()
    assert res.labels.tolist() == (expected == "converged").astype(int).tolist()
    up = x0 > 1.0
    t_cross = np.log((1 - 1 / 5.0) / (1 - 1 / x0[up]))  # x(t) = rho_max on the blow-up branch
    assert np.all(res.t_decide[up] >= t_cross - 1e-9) and np.all(res.t_decide[up] < t_cross + 0.05)
    assert np.all(res.t_decide[~up] == 10.0)
    # nothing handed back unless asked; the result's types and settings
    assert res.labels.dtype == np.int8 and res.inherited.shape == (0, 1) and res.inherited_from.dtype == np.int64
    assert res.inherited_from.shape == (0,) and res.inherited_t.shape == (0,) and res.settings == s.to_dict()
    one = integrate(Field(lambda X: X * X - X), x0[:, None], s, n_traj=1)
    assert np.bincount(one.inherited_from, minlength=10).tolist() == (expected == "converged").astype(int).tolist()
    one = integrate(Field(lambda X: X * X - X), x0[:, None], s, n_traj_unstable=1)
    assert np.bincount(one.inherited_from, minlength=10).tolist() == (expected != "converged").astype(int).tolist()


def spiral(a=0.5, w=3.0):
    return Field(lambda X: np.stack([-a * X[0] + w * X[1], -w * X[0] - a * X[1]]))


def test_spiral_enters_the_safe_region_at_its_exact_entry_time():
    r0 = np.array([0.2, 1.0, 2.0, 4.0])
    ang = np.array([0.1, 1.0, 2.0, 3.0])
    X0 = r0[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
    safe = Ball(0.25, 2)
    res = integrate(spiral(), X0, settings(t_max=20.0), safe_region=safe, n_traj=4)
    assert res.reasons.tolist() == ["entered_certified"] * 4 and res.labels.tolist() == [1] * 4
    t_entry = np.log(r0 / 0.25) / 0.5
    assert res.t_decide[0] == 0.0  # started inside: decided before any step
    assert np.all(res.t_decide[1:] >= t_entry[1:] - 1e-9) and np.all(res.t_decide[1:] < t_entry[1:] + 0.3)
    assert np.all(res.inherited_from > 0)  # the one decided at t = 0 has no path
    np.testing.assert_allclose(np.linalg.norm(res.inherited, axis=1),
                               r0[res.inherited_from] * np.exp(-0.5 * res.inherited_t), atol=1e-6)
    # a trajectory that enters on its first step has one recorded state: it is handed back
    res = integrate(spiral(), np.array([[0.2501, 0.0]]), settings(t_max=20.0), safe_region=safe, n_traj=4)
    assert res.reasons.tolist() == ["entered_certified"] and len(res.inherited) == 1
    # an eps_s ball larger than the safe region changes nothing before T; a start outside rho_max is decided first
    res = integrate(spiral(), np.vstack([X0, [[6.0, 0.0]]]), settings(t_max=20.0, eps_s=0.5), safe_region=safe)
    assert res.reasons.tolist() == ["entered_certified"] * 4 + ["diverged"] and res.t_decide[4] == 0.0
    assert np.all(res.t_decide[1:4] >= t_entry[1:] - 1e-9) and np.all(res.t_decide[1:4] < t_entry[1:] + 0.3)
    # without the safe region: ||x(T)|| = r0 e^-aT against eps_s (T = 7: r0 = 1 ends at 0.030, r0 = 2 at 0.060)
    res = integrate(spiral(), X0, settings(t_max=7.0))
    assert res.reasons.tolist() == ["converged"] * 2 + ["horizon"] * 2 and np.all(res.t_decide == 7.0)


def test_threshold_equalities_on_the_zero_field():
    """Dyadic states on the thresholds exactly: ||(3, 4)|| = rho_max is outside, ||(0.75, 1)|| = eps_s is not in."""
    field = Field(np.zeros_like)
    X0 = np.array([[3.0, 4.0], [0.75, 1.0], [0.75, 0.99], [0.0, 0.0]])
    res = integrate(field, X0, settings(eps_s=1.25, t_max=2.0))
    assert res.reasons.tolist() == ["diverged", "horizon", "converged", "converged"]
    assert res.labels.tolist() == [0, 0, 1, 1]
    assert res.t_decide.tolist() == [0.0, 2.0, 2.0, 2.0]
    assert field.evals == 2 * 3 + 6 * field.step_columns  # the state outside never reaches the field


def test_undefined_start_and_undefined_wall():
    """f NaN at the start: `undefined` at t = 0; f NaN beyond x1 = 0.5 on x' = x: the steps shrink onto the wall
    at t = ln 5 and the trajectory is `undefined` there (never `diverged`, never an error)."""
    def f(X):
        return np.where(X[:1] < 0.5, X, np.nan)

    res = integrate(Field(f), np.array([[0.6, 0.0], [0.1, 0.0], [-0.2, 0.1]]), settings(t_max=4.0))
    assert res.reasons.tolist() == ["undefined", "undefined", "diverged"] and res.labels.tolist() == [0, 0, 0]
    assert res.t_decide[0] == 0.0
    assert np.log(5.0) - 1e-3 < res.t_decide[1] <= np.log(5.0) + 1e-6
    assert abs(res.t_decide[2] - np.log(5.0 / np.hypot(0.2, 0.1))) < 0.2
    field = Field(f)
    res = integrate(field, np.array([[0.6, 0.0]]), settings(t_max=4.0))
    assert res.reasons.tolist() == ["undefined"] and field.step_columns == 0  # no step from an undefined start
    assert res.stats["steps"] + res.stats["rejected"] == 0


def test_an_infinite_field_at_the_first_trial_point_still_starts():
    """f = -x for x1 >= 0.45, +inf below: from x1 = 0.452 the first-step heuristic's Euler point lies in the inf
    region (its h is 0); the integrator starts with a small step, ends `undefined` at the wall t = ln(0.452/0.45)."""
    def f(X):
        return np.where(X[:1] >= 0.45, -X, np.inf)

    res = integrate(Field(f), np.array([[0.452, 0.0]]), settings(t_max=4.0))
    assert res.reasons.tolist() == ["undefined"]
    assert abs(res.t_decide[0] - np.log(0.452 / 0.45)) < 1e-4


@pytest.mark.parametrize("kind", ["converged", "diverged", "entered_certified"])
def test_max_steps_counts_every_attempted_step(kind):
    """A trajectory that ends (converges at T, leaves the ball, enters the safe region) on its N-th attempted step
    passes with max_steps = N and raises with N - 1: the step that ends a trajectory is never "stuck"."""
    f = {"converged": lambda X: -X, "diverged": lambda X: X, "entered_certified": lambda X: -X}[kind]
    safe = Ball(0.2, 2) if kind == "entered_certified" else None
    X0 = np.array([[1.0, 0.5]])
    field = Field(f)
    integrate(field, X0, settings(t_max=20.0), safe_region=safe)
    n = field.step_columns
    assert n > 5
    res = integrate(Field(f), X0, settings(t_max=20.0, max_steps=n), safe_region=safe)
    assert res.reasons[0] == kind
    with pytest.raises(OracleError, match="max_steps"):
        integrate(Field(f), X0, settings(t_max=20.0, max_steps=n - 1), safe_region=safe)


class Steps(Field):
    """A field that also records every attempted step of a single trajectory: `(x, y, err_norm)`."""

    def __init__(self, f):
        super().__init__(f)
        self.log = []

    def step(self, x, k1, h, rtol, atol):
        y, k7, en = super().step(x, k1, h, rtol, atol)
        self.log.append((x.copy(), y.copy(), float(en[0])))
        return y, k7, en


def test_a_step_is_accepted_exactly_when_its_error_norm_is_at_most_one():
    """x' = diag(-1, -50) x to T = 20: the step size hovers at the fast mode's stability limit, so the control
    rejects many steps.  A step was accepted iff the next one starts from its end: that must be exactly the steps
    with err_norm <= 1, and `stats` must count them."""
    field = Steps(lambda X: X * np.array([[-1.0], [-50.0]]))
    res = integrate(field, np.array([[1.0, 1.0]]), settings(t_max=20.0))
    assert res.reasons.tolist() == ["converged"]
    acc = [np.array_equal(nxt[0], cur[1]) and not np.array_equal(cur[0], cur[1])
           for cur, nxt in zip(field.log[:-1], field.log[1:], strict=True)] + [True]  # the last step ends at T
    en = np.array([e for _, _, e in field.log])
    assert np.array_equal(np.array(acc), en <= 1.0)
    assert res.stats["steps"] == sum(acc) and res.stats["rejected"] == len(acc) - sum(acc)
    assert np.sum((en > 1.0) & (en <= 2.0)) >= 3  # rejected steps only just over the tolerance happened


def test_stiff_step_collapse_is_an_error_not_a_label():
    """x' = -1e100 x: every step is finite but h ~ 1e-100 < 1e-13 max(t, 1): an OracleError, never a label."""
    with pytest.raises(OracleError, match="stiff"):
        integrate(Field(lambda X: -1e100 * X), np.array([[0.3, 0.2]]), settings())


def test_initial_step_is_scipys_rule():
    rng = np.random.default_rng(0)
    X = np.hstack([rng.normal(size=(3, 6)), np.zeros((3, 1)), 1e-8 * np.ones((3, 1))])

    def f(X):
        return np.stack([X[1], -np.sin(X[0]) - 0.3 * X[1] + X[2] ** 2, np.cos(X[0]) - 2 * X[2]])

    rtol, atol, T = 1e-7, 1e-9, 1e3
    got = _initial_step(f, X, f(X), rtol, atol, T)
    want = [select_initial_step(lambda t, y: f(y[:, None])[:, 0], 0.0, X[:, k], T, np.inf, f(X[:, k:k + 1])[:, 0],
                                1.0, 4, rtol, atol) for k in range(X.shape[1])]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    # x' = -x at tiny states: d0 = d1 ~ 0.1 (between the rule's 1e-5 switch and 1)
    Y = np.array([[1e-10, 3e-10, 2e-9, 1e-12], [2e-10, -1e-10, 5e-10, 0.0]])
    want = [select_initial_step(lambda t, y: -y, 0.0, Y[:, k], T, np.inf, -Y[:, k], 1.0, 4, rtol, atol)
            for k in range(Y.shape[1])]
    np.testing.assert_allclose(_initial_step(lambda X: -X, Y, -Y, rtol, atol, T), want, rtol=1e-12)
    # the zero field: d1 = d2 = 0, h = min(100 h0, max(1e-6, 1e-3 h0)) with h0 = 1e-6
    z = np.zeros((2, 2))
    np.testing.assert_array_equal(_initial_step(np.zeros_like, z + [[1.0], [2.0]], z, rtol, atol, T), [1e-6, 1e-6])
    # a horizon shorter than the guess caps it
    assert _initial_step(f, X, f(X), rtol, atol, 1e-9).tolist() == [1e-9] * X.shape[1]


def held_steps(k, slots):
    """The steps 1..k a recorder of `slots` holds: those with (s - 1) % stride == 0, stride the least power of two
    with ceil((k - 1) / stride) < slots (the buffer is thinned on the add that finds it full)."""
    stride = 1
    while -(-(k - 1) // stride) >= slots:
        stride *= 2
    return [s for s in range(1, k + 1) if (s - 1) % stride == 0]


def test_recorder_keeps_states_evenly_spread_in_step_count():
    rec = _Recorder(3, 2, 4)
    k = np.zeros(3, int)
    for call in range(1, 26):
        rid = np.array([0, 1]) if call % 2 else np.array([0])  # trajectory 1 gets every other step, 2 none
        k[rid] += 1
        rec.add(rid, np.stack([k[rid], -k[rid]], 1).astype(float), 0.5 * k[rid])
        for r in (0, 1):
            want = held_steps(k[r], 4)
            c = rec.count[r]
            assert rec.x[r, :c, 0].tolist() == want and rec.x[r, :c, 1].tolist() == [-w for w in want]
            assert rec.t[r, :c].tolist() == [0.5 * w for w in want]
            assert np.all(np.isnan(rec.x[r, c:]))
    assert rec.count[2] == 0 and rec.steps.tolist() == [25, 13, 0]
    # pick: a stable trajectory (k = 2 points) and an unstable one (none asked); straight path from x0 = 0
    X0 = np.zeros((3, 2))
    pts, frm, tim = rec.pick(X0, np.array([1, 0, 1]), 2, 0)
    held = held_steps(25, 4)  # [1, 9, 17, 25]: cumulative lengths sqrt(2) * held; targets L/2 and L
    assert held == [1, 9, 17, 25]
    assert frm.tolist() == [0, 0] and pts[:, 0].tolist() == [9.0, 25.0] and tim.tolist() == [4.5, 12.5]
    empty = rec.pick(X0, np.array([0, 0, 0]), 2, 0)
    assert empty[0].shape == (0, 2) and empty[1].shape == (0,) and empty[1].dtype == np.int64
    assert empty[2].shape == (0,)
