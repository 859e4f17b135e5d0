"""The readout's n-D radial rule against dense sampling along the segments it accepts, in 3-D and 4-D (issue #20).

A state x outside the core is in the readout iff the segment `[t_c x, x]` (`t_c x` the core exit the rule starts
from, `core_exit`) is certified piece by piece: every
piece `[a, b]` of the parameter is a ball of radius `(b - a) ||x|| / 2` around its midpoint on the ray, with a
rigorous LCB lower bound `>= gamma`.  Two checks of an accepted x, at 400 points y of its segment:
* coverage: y lies in a recorded certified ball (`Recorder` keeps every `cell_bounds` call of the rule);
* value: `mu(y) - beta sigma(y) >= gamma` (the contract's rule 6, `certroa.testing.radial_segments_hold`).
Mutants (injected here, never in production): `Half` (the rule's balls get half the segment radius) and
`accept_undecided` (pieces still undecided at `max_depth` are accepted).

The posterior: positives filling a ball of radius 0.75, negatives on the unit sphere and at six "holes" at radius
0.35 on the axes, so that some rays dip below gamma and come back (the states behind a hole are refused).
"""

import numpy as np
import pytest

import certroa.active.readout as readout_module
from certroa.active import GPPosterior, LCBReadout
from certroa.regions import Ball
from certroa.testing import radial_segments_hold

BETA, GAMMA = 1.0, 0.5


def posterior(n, m=200, seed=0):
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(20 * m, n))
    P *= (0.75 * rng.uniform(0, 1, (20 * m, 1)) ** (1 / n)) / np.linalg.norm(P, axis=1)[:, None]
    holes = np.vstack([0.35 * np.eye(n), -0.35 * np.eye(n)])
    P = P[np.min(np.linalg.norm(P[:, None] - holes[None], axis=2), axis=1) > 0.1][:m]
    S = rng.normal(size=(40, n))
    S /= np.linalg.norm(S, axis=1)[:, None]
    X = np.vstack([P, holes, S])
    y = np.concatenate([np.ones(len(P)), np.zeros(len(holes) + len(S))])
    return GPPosterior.from_data(X, y, 0.5, 0.3, 1e-4)


class Recorder:
    """A `GPPosterior` that records `(centres, radii, directions, lower bounds)` of every `cell_bounds` call."""

    def __init__(self, post, scale=1.0):
        self.post, self.scale, self.calls = post, scale, []

    def __getattr__(self, name):
        return getattr(self.post, name)

    def cell_bounds(self, C, r, beta, basis=None, **kw):
        r = self.scale * np.broadcast_to(np.asarray(r, float), (len(C),))
        out = self.post.cell_bounds(C, r, beta, basis=basis, **kw)
        self.calls.append((np.array(C), r.copy(), np.asarray(basis)[..., 0], out[0].copy()))
        return out


class Half(Recorder):
    """MUTANT: the rule's balls get half the segment radius."""

    def __init__(self, post):
        super().__init__(post, scale=0.5)


def accept_undecided(post, core, X, half_width, beta, gamma, max_depth=14):
    """MUTANT of `certify_points_radial`: pieces still undecided at max_depth are accepted (the last line dropped)."""
    m = X.shape[0]
    ok = np.all(np.abs(X) <= half_width, axis=1)
    ok &= post.lcb(X, beta) >= gamma if m else ok
    t_star, found = readout_module.core_exit(core, X)
    ok &= found
    live = np.flatnonzero(ok)
    pts, a, b = live, t_star[live], np.ones(live.size)
    norms = np.linalg.norm(X, axis=1)
    for _ in range(max_depth + 1):
        if pts.size == 0:
            break
        mid = 0.5 * (a + b)
        ray = (X[pts] / norms[pts, None])[:, :, None]
        lo, hi = post.cell_bounds(X[pts] * mid[:, None], 0.5 * (b - a) * norms[pts], beta, basis=ray)
        ok[np.unique(pts[hi < gamma])] = False
        split = (lo < gamma) & (hi >= gamma) & ok[pts]
        pts, a, b, mid = pts[split], a[split], b[split], mid[split]
        pts, a, b = np.concatenate([pts, pts]), np.concatenate([a, mid]), np.concatenate([mid, b])
    return ok


def states(n, m=40, seed=1):
    """`(m, n)` states at radii 0.15 .. 0.6 in random directions."""
    rng = np.random.default_rng(seed)
    U = rng.normal(size=(m, n))
    return U / np.linalg.norm(U, axis=1)[:, None] * rng.uniform(0.15, 0.6, (m, 1))


def readout(n, max_depth=14):
    core = Ball(0.1, n, name="core")  # the radial rule reads only its `contains`, never its proof
    return LCBReadout(posterior(n), core, 1.0, BETA, GAMMA, max_depth=max_depth)


def uncovered(rec: Recorder, ro: LCBReadout, X: np.ndarray, dense: int = 400) -> int:
    """How many accepted states have a point of their segment in no recorded certified ball (module docstring)."""
    C, r, d, lo = (np.concatenate(v) for v in zip(*rec.calls, strict=True))
    good = lo >= ro.gamma
    C, r, d = C[good], r[good], d[good]
    bad = 0
    for x in X:
        u = x / np.linalg.norm(x)
        on_ray = np.abs(d @ u - 1) < 1e-12
        t_star = readout_module.core_exit(ro.core, x[None])[0][0]
        assert ro.core.contains((t_star * x)[None])[0]  # the segment starts in the core
        Y = np.linspace(t_star, 1.0, dense)[:, None] * x
        dist = np.linalg.norm(Y[:, None] - C[on_ray][None], axis=2)
        bad += int(not np.all(np.any(dist <= r[on_ray][None] * (1 + 1e-9), axis=1)))
    return bad


def _accepted(ro, X):
    """`(states held by the radial rule, states with LCB >= gamma refused)`: contains minus the core."""
    held = ro.contains(X) & ~ro.core.contains(X)
    refused = ~held & (ro.posterior.lcb(X, BETA) >= GAMMA) & ~ro.core.contains(X)
    return X[held], X[refused]


@pytest.mark.parametrize("n", [3, 4])
def test_accepted_segments_are_covered_and_above_gamma(n):
    ro = readout(n)
    X = states(n)
    rec = ro.posterior = Recorder(ro.posterior)
    held, refused = _accepted(ro, X)
    assert len(held) >= 10 and len(refused) >= 1  # some rays dip below gamma behind a hole and come back
    assert uncovered(rec, ro, held) == 0
    ro.posterior = rec.post
    assert radial_segments_hold(ro, held) == len(held)


def test_half_segment_radius_is_caught():
    """Kills the mutant "half the segment radius": its certified balls leave gaps in the accepted segments."""
    ro = readout(3)
    X = states(3)
    rec = ro.posterior = Half(ro.posterior)
    held, _ = _accepted(ro, X)
    assert len(held) >= 10 and uncovered(rec, ro, held) == len(held)


@pytest.mark.parametrize("n", [3, 4])
def test_undecided_segments_are_refused(n, monkeypatch):
    """Kills the mutant "undecided segments accepted": at max_depth 3 many pieces are still undecided; the production
    rule refuses those states, the mutant accepts states whose segments then dip below gamma."""
    ro = readout(n, max_depth=3)
    X = states(n)
    rec = ro.posterior = Recorder(ro.posterior)
    held, _ = _accepted(ro, X)
    assert uncovered(rec, ro, held) == 0
    monkeypatch.setattr(readout_module, "certify_points_radial", accept_undecided)
    rec = ro.posterior = Recorder(rec.post)
    held_mutant, _ = _accepted(ro, X)
    assert len(held_mutant) > len(held) and uncovered(rec, ro, held_mutant) > 0
    ro.posterior = rec.post
    with pytest.raises(AssertionError, match="radial rule accepted"):
        radial_segments_hold(ro, held_mutant)


def test_the_readout_passes_the_certifier_contract():
    """The readout through `check_certifier`: kind/status rules, round trip, and rule 6 (the radial claim) on its
    uniform and near-boundary samples."""
    from certroa.systems import generic
    from certroa.testing import check_certifier

    system = generic(lambda x: -x, 3, name="linear3")
    report = check_certifier(system, readout(3), n=20, n_boundary=10, seed=0)
    assert report.labels is None and report.radial_checked >= 15
