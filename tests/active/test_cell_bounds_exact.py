"""`lcb_cell_bounds` against a plain per-cell reference of its documented formulas, and each bound where it is tight.

The reference (`_reference`) recomputes, one cell at a time in numpy, every bound the module docstring of
`certroa.active.cell_bounds` states (three bounds of the mean's variation, two of sigma's, the slack), from the
posterior's arrays and an SVD of the scaled basis: the torch code's batching, einsums, in-place updates and cheap
decisions must reproduce it to round-off.  Soundness of the formulas themselves is checked where they are tight:
a one-centre posterior whose mean's variation attains the first-order bound, a posterior whose sigma varies as fast
as the prior allows, and `_m` against a dense grid.
"""

import numpy as np
import pytest
import torch

from certroa.active import GPPosterior
from certroa.active.cell_bounds import ROUNDOFF, CentreBounds, _m, _sym_norm, lcb_cell_bounds, round_off

EPS = np.finfo(np.float64).eps
LS = np.array([0.3, 0.5, 0.4])


def _posterior(n=3, kind="exact", m=60, seed=0, s2=0.3):  # s2 not a float32: a float32 s2 I would show
    rng = np.random.default_rng(seed)
    if kind == "bumps":  # a few bumps of one sign: the first-order bound is the smallest at middle radii
        Z = rng.uniform(-0.05, 0.05, (4, n))
        return GPPosterior(Z, rng.uniform(0.5, 1.0, 4), 0.5 * np.eye(4), s2, LS[:n], 1e-3, 1e-12)
    X = rng.uniform(-1, 1, (m, n))
    y = np.tanh(3 * (0.6 - np.linalg.norm(X, axis=1)))
    if kind == "exact":
        return GPPosterior.from_data(X, y, s2, LS[:n], 1e-3)
    return GPPosterior.from_sparse(X, y, X[::2], s2, LS[:n], 1e-3)


def _reference(post, C, r, beta, B):
    """Per cell, from the module docstring's formulas (numpy, no batching): a dict of `(m,)` arrays `lo`, `hi`,
    `centre` (`mu(c) - beta sigma(c)`), `slope`, `mu`, `dmu`, `sd`, `s` (`sqrt(lambda_max(S))`), `rs` (the scaled
    radius), `stretch`, `which` (0, 1, 2: the first-order, Taylor or RKHS bound is the smallest), `slack`."""
    ls, s2 = post.lengthscales, post.outputscale
    Z, a, W = post.Z / ls, post.a, post.W
    M = len(a)
    K = s2 * np.exp(-0.5 * ((Z[:, None] - Z[None]) ** 2).sum(-1))
    rkhs = np.sqrt(max(a @ K @ a, 0.0)) * (1 + 1e-9)
    slack = beta * np.sqrt(post.var_err) + 64 * EPS * M * s2 * np.abs(a).sum() + ROUNDOFF
    rows = []
    for i, c in enumerate(C):
        Bi = B if B.ndim == 2 else B[i]
        U, sv, _ = np.linalg.svd(Bi / ls[:, None], full_matrices=False)
        rs = r[i] * sv[0]
        z = c / ls - Z                                   # (M, n)
        dist = np.linalg.norm(z, axis=1)
        kv = s2 * np.exp(-0.5 * dist**2)
        mu = kv @ a
        p = z @ U                                        # (M, k) in-plane offsets
        g = -(a * kv) @ p                                # in-plane gradient of mu
        H = np.einsum("m,mi,mj->ij", a * kv, p, p) - mu * np.eye(U.shape[1])
        u_lo, u_hi = np.maximum(dist - rs, 0.0), dist + rs
        T = s2 * np.sum(np.abs(a) * np.exp(-0.5 * u_lo**2) * _m_exact(u_hi))
        dk = np.sqrt(2 * s2 * (1 - np.exp(-0.5 * rs**2)))
        three = [rs * np.abs(a).sum() * s2 * np.exp(-0.5),
                 rs * np.linalg.norm(g) + 0.5 * rs**2 * np.linalg.norm(H, 2) + rs**3 / 6 * T, rkhs * dk]
        dmu = min(three)
        sd = np.sqrt(max(s2 - np.sum((W @ kv) ** 2), 0.0))
        G = -(kv[:, None] * p)                           # in-plane gradient of k(c, z_i)
        WG = W @ G
        lam = max(np.linalg.eigvalsh(s2 * np.eye(U.shape[1]) - WG.T @ WG).max(), 0.0)
        dsig = min(dk, rs * np.sqrt(lam) + 0.5 * np.sqrt(3 * s2) * rs**2)
        rows.append(dict(lo=mu - dmu - beta * (sd + dsig) - slack, hi=mu + dmu - beta * max(sd - dsig, 0.0) + slack,
                         centre=mu - beta * sd, slope=(np.linalg.norm(g) + beta * np.sqrt(lam)) * sv[0], mu=mu,
                         dmu=dmu, sd=sd, s=np.sqrt(lam), rs=rs, stretch=sv[0], which=int(np.argmin(three)),
                         slack=slack))
    return {key: np.array([row[key] for row in rows]) for key in rows[0]}


def _m_exact(u):
    u = np.asarray(u, np.float64)
    return np.where(u <= 1, 3 * u - u**3, np.where(u <= 2, 2.0, u**3 - 3 * u))


def _close(got, want, tol=1e-9):
    np.testing.assert_allclose(got, want, rtol=tol, atol=1e-13)


def test_m_is_the_max_of_the_cubic():
    u = np.r_[0.0, np.linspace(0.01, 3.5, 350), 1.0, 2.0]
    t = np.c_[u[:, None] * np.linspace(-1, 1, 2001), u, np.minimum(u, 1.0)]  # the ends and the peak t = 1
    grid = np.abs(3 * t - t**3).max(axis=1)
    got = _m(torch.as_tensor(u)).numpy()
    assert np.all(got >= grid - 1e-12) and np.all(got <= grid + 1e-12)


def test_sym_norm_is_the_spectral_norm():
    rng = np.random.default_rng(0)
    A = rng.standard_normal((20, 3, 3))
    A = A + A.transpose(0, 2, 1)
    A[0] = -np.diag([5.0, 1.0, 2.0])  # the norm comes from the most negative eigenvalue
    _close(_sym_norm(torch.as_tensor(A)).numpy(), np.linalg.norm(A, 2, axis=(1, 2)), 1e-12)


@pytest.mark.parametrize("k,per_cell,kind", [(1, True, "exact"), (2, True, "sparse"), (2, False, "bumps"),
                                             (3, False, "exact"), (1, False, "bumps"), (3, True, "bumps")])
def test_bounds_are_the_documented_formulas(k, per_cell, kind):
    """Every output of the full computation, at radii where each of the mean's three bounds is the smallest."""
    rng = np.random.default_rng(k)
    post = _posterior(kind=kind)
    m = 24
    C = rng.uniform(-0.9, 0.9, (m, 3))
    r = np.geomspace(1e-3, 3.0, m)  # small: Taylor; middle / large: first-order or RKHS
    Q = np.linalg.qr(rng.standard_normal((m if per_cell else 1, 3, 3)))[0][..., :k]
    B = Q if per_cell else Q[0]
    beta = 2.5
    lo, hi, cv, slope, cb, stretch = lcb_cell_bounds(post, C, r, beta, basis=B, centre=True, batch=7, info=True)
    ref = _reference(post, C, r, beta, B)
    # each branch of the mean's minimum decides some cells (the first-order one for bumps of one sign)
    assert set(ref["which"]) == ({0, 1, 2} if kind == "bumps" else {1, 2})
    for got, key in zip((lo, hi, cv, slope, stretch), ("lo", "hi", "centre", "slope", "stretch"), strict=True):
        _close(got, ref[key])
    err = round_off(post)
    top = np.sqrt(post.outputscale)
    for got, want in zip(cb, (ref["sd"] - err, ref["sd"] + err, ref["s"] - err, ref["s"] + err), strict=True):
        _close(got, np.clip(want, 0.0, top))


def test_first_order_bound_is_attained_by_one_bump():
    """`mu = a k(., 0)` (one centre): over a tiny cell at the inflection point `|x| = l` the mean moves by
    `r |a| s2 exp(-1/2) / l` to first order; the bound with beta = 0 encloses it with only the slack to spare."""
    s2, ls = 0.7, 0.4
    post = GPPosterior(np.zeros((1, 1)), [2.0], [[0.0]], s2, ls, 1e-3, 0.0)
    r = 1e-4
    lo, hi = lcb_cell_bounds(post, [[ls]], r, 0.0)
    xs = ls + np.linspace(-r, r, 2001)
    vals = post.mean(xs[:, None])
    assert lo[0] <= vals.min() and vals.max() <= hi[0]
    room = min(vals.min() - lo[0], hi[0] - vals.max())
    assert room < ROUNDOFF + 1e-10  # the whole variation is used: a halved bound would miss


def test_sigma_bound_is_tight_where_the_posterior_forgets():
    """Far from data sigma is flat at sqrt(s2); beside a single noise-free-ish observation it rises as fast as
    the prior allows: the bounds enclose sampled sigma on a ray with little room."""
    s2, ls = 0.5, 0.3
    post = GPPosterior.from_data(np.zeros((1, 1)), [0.0], s2, ls, 1e-9)
    beta, r = 1.0, 0.05
    C = np.array([[0.05], [0.1], [0.15]])
    lo, hi = lcb_cell_bounds(post, C, r, beta)
    for c, lo_i, hi_i in zip(C[:, 0], lo, hi, strict=True):
        xs = c + np.linspace(-r, r, 1001)
        v = post.lcb(xs[:, None], beta)
        assert lo_i <= v.min() and v.max() <= hi_i
        assert hi_i - lo_i < 1.25 * (v.max() - v.min())  # not vacuous: within 25 % of the range


def _cheap_case():
    """60 ray cells of a sparse posterior, hints of random widths around the exact sigma and s, and the reference
    bounds at the ends of the intervals: `(post, C, U, r, beta, hints, full reference, ends)`, `ends` a dict of
    `lo_min, lo_max, hi_max, hi_min`."""
    post = _posterior(kind="sparse")
    rng = np.random.default_rng(3)
    m = 60
    C = rng.uniform(-0.9, 0.9, (m, 3))
    U = rng.standard_normal((m, 3))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    r = rng.uniform(0.002, 0.05, m)
    beta = 2.0
    f = _reference(post, C, r, beta, U[:, :, None])
    err, s2 = round_off(post), post.outputscale
    w = rng.uniform(0, 0.02, m)  # hint widths
    hints = CentreBounds(np.maximum(f["sd"] - w, 0), f["sd"] + w, np.maximum(f["s"] - w, 0), f["s"] + w)
    sd_lo, sd_hi = np.maximum(hints.sd_lo - err, 0), hints.sd_hi + err
    sl_lo, sl_hi = np.maximum(hints.sl_lo - err, 0), hints.sl_hi + err
    base, top, rs = f["mu"] - f["dmu"] - f["slack"], f["mu"] + f["dmu"] + f["slack"], f["rs"]
    ends = dict(lo_min=base - beta * (sd_hi + _dsig(rs, s2, sl_hi)),
                lo_max=base - beta * (sd_lo + _dsig(rs, s2, sl_lo)),
                hi_max=top - beta * np.maximum(sd_lo - _dsig(rs, s2, sl_hi), 0),
                hi_min=top - beta * np.maximum(sd_hi - _dsig(rs, s2, sl_lo), 0))
    return post, C, U, r, beta, hints, f, ends


def _decisions(e, gamma):
    return {"accept": e["lo_min"] >= gamma, "refuse": e["hi_max"] < gamma,
            "split": (e["lo_max"] < gamma) & (e["hi_min"] >= gamma)}


def test_cheap_decisions_take_the_interval_ends():
    """With hints and gamma, a decided cell gets the bounds at the ends of the intervals (never tighter than the
    full bounds, the same decision), an undecided one the full bounds; `info` passes the hints of the first."""
    post, C, U, r, beta, hints, f, e = _cheap_case()
    gamma = float(np.median(f["lo"]))
    lo, hi, cb, _ = lcb_cell_bounds(post, C, r, beta, basis=U[:, :, None], gamma=gamma, hints=hints, info=True)
    sel = _decisions(e, gamma)
    decided = sel["accept"] | sel["refuse"] | sel["split"]
    assert decided.sum() < len(C) - 5 and all(v.any() for v in sel.values())  # all three cheap decisions occur
    _close(lo, np.where(decided, e["lo_min"], f["lo"]), 1e-8)
    _close(hi, np.where(decided, e["hi_max"], f["hi"]), 1e-8)
    err, cap = round_off(post), np.sqrt(post.outputscale)
    for got, h, v, sign in zip(cb, hints, (f["sd"], f["sd"], f["s"], f["s"]), (-1, 1, -1, 1), strict=True):
        _close(got, np.where(decided, h, np.clip(v + sign * err, 0, cap)))


def test_cheap_decisions_at_their_thresholds():
    """gamma a hair (1e-8, below the slack 1e-6) inside each decision's threshold of one cell: that cell is decided
    cheaply (its bounds are the interval ends); a hair outside (and no other decision): it gets the full bounds.
    So every term of each threshold is the documented one."""
    post, C, U, r, beta, hints, f, e = _cheap_case()
    delta = 1e-8
    cases = [("accept", "lo_min", -1), ("refuse", "hi_max", 1), ("split", "lo_max", 1), ("split", "hi_min", -1)]
    checked = {True: 0, False: 0}
    for kind, key, sign in cases:
        for inside in (True, False):
            for j in np.argsort(np.abs(f["lo"] - np.median(f["lo"])))[:30]:
                gamma = e[key][j] + (sign if inside else -sign) * delta
                # the cell is decided by this threshold alone: `kind` a hair inside, nothing a hair outside
                near = _decisions(e, e[key][j] + sign * delta)[kind][j]
                far = not any(v[j] for v in _decisions(e, e[key][j] - sign * delta).values())
                if np.isclose(e["lo_min"][j], f["lo"][j], rtol=1e-7) or not (near and far):
                    continue
                lo, hi = lcb_cell_bounds(post, C[j:j + 1], r[j:j + 1], beta, basis=U[j:j + 1, :, None],
                                         gamma=gamma, hints=hints.take(slice(j, j + 1)))
                _close(lo, (e["lo_min"] if inside else f["lo"])[j:j + 1], 1e-8)
                _close(hi, (e["hi_max"] if inside else f["hi"])[j:j + 1], 1e-8)
                checked[inside] += 1
                break
    assert checked == {True: 4, False: 4}


def _dsig(rs, s2, s):
    dk = np.sqrt(2 * s2 * (1 - np.exp(-0.5 * rs**2)))
    return np.minimum(dk, rs * s + 0.5 * np.sqrt(3 * s2) * rs**2)


def test_centre_bounds_constructors_and_widen():
    s2 = 0.36
    u = CentreBounds.unknown(3, s2)
    assert [v.tolist() for v in u] == [[0.0] * 3, [0.6] * 3, [0.0] * 3, [0.6] * 3]
    a = CentreBounds.around(np.array([0.001, 0.3, 0.599]), 0.002, s2)
    _close(a.sd_lo, [0.0, 0.298, 0.597])
    _close(a.sd_hi, [0.003, 0.302, 0.6])
    assert a.sl_lo.tolist() == [0.0] * 3 and a.sl_hi.tolist() == [0.6] * 3
    t = a.take(np.array([2, 0]))
    _close(t.sd_lo, [0.597, 0.0])
    # cell 0: the linear term of sigma's change is the smaller; cell 1: the prior d_k; cell 2: clipped at 0, sqrt(s2)
    h = CentreBounds(np.array([0.2, 0.2, 0.2]), np.array([0.3, 0.3, 0.3]), np.array([0.1, 0.5, 0.1]),
                     np.array([0.2, 0.6, 0.2]))
    d = np.array([0.01, 0.3, 2.0])
    wd = h.widen(d, s2)
    dk = np.sqrt(2 * s2 * (1 - np.exp(-0.5 * d**2)))
    lin = d * h.sl_hi + 0.5 * np.sqrt(3 * s2) * d**2
    assert lin[0] < dk[0] and dk[1] < lin[1]
    dsd = np.minimum(dk, lin)
    dsl = np.sqrt(3 * s2) * d
    _close(wd.sd_lo, np.maximum(0.2 - dsd, 0), 1e-10)
    _close(wd.sd_hi, np.minimum(0.3 + dsd, 0.6), 1e-10)
    _close(wd.sl_lo, np.maximum(h.sl_lo - dsl, 0), 1e-10)
    _close(wd.sl_hi, np.minimum(h.sl_hi + dsl, 0.6), 1e-10)
    # outward by a relative 1e-12 and 1e-15: resolvable to 4 ulps of 0.3 (2.2e-16)
    pad_sd, pad_sl = dsd[0] * 1e-12 + 1e-15, dsl[0] * 1e-12 + 1e-15
    for got, want in ((wd.sd_hi[0] - (0.3 + dsd[0]), pad_sd), ((0.2 - dsd[0]) - wd.sd_lo[0], pad_sd),
                      (wd.sl_hi[0] - (0.2 + dsl[0]), pad_sl), ((0.1 - dsl[0]) - wd.sl_lo[0], pad_sl)):
        assert abs(got - want) < 2.5e-16
    assert round_off(post := _posterior()) == pytest.approx(np.sqrt(post.var_err) + 1e-12, rel=1e-15)


def test_empty_and_single_batch():
    post = _posterior()
    lo, hi, cv, sl, cb, st = lcb_cell_bounds(post, np.zeros((0, 3)), 0.1, 2.0, centre=True, info=True)
    assert lo.shape == hi.shape == cv.shape == sl.shape == st.shape == (0,) and cb.sd_hi.shape == (0,)
    C = np.random.default_rng(0).uniform(-1, 1, (5, 3))
    a = lcb_cell_bounds(post, C, 0.1, 2.0, batch=1)
    b = lcb_cell_bounds(post, C, 0.1, 2.0, batch=1024)
    _close(a[0], b[0])
    _close(a[1], b[1])


def test_slack_covers_the_accumulated_sums_of_large_weights():
    """Weights +-1e8 on two centres 1e-6 apart: `mu` stays small, but its float sum has errors of order
    eps |a| s2, which the slack `64 eps M s2 sum|a|` (2.8e-6, above ROUNDOFF) covers; a tiny cell isolates it."""
    s2 = 0.5
    post = GPPosterior(np.array([[0.0], [1e-6]]), [1e8, -1e8], np.zeros((2, 2)), s2, 1.0, 1e-3, 0.0)
    lo, hi = lcb_cell_bounds(post, [[0.3]], 1e-10, 0.0)
    ref = _reference(post, np.array([[0.3]]), np.array([1e-10]), 0.0, np.eye(1))
    slack = 64 * EPS * 2 * s2 * 2e8 + ROUNDOFF
    assert slack > 3 * ROUNDOFF and ref["dmu"][0] < 1e-3 * slack
    np.testing.assert_allclose(0.5 * (hi - lo), ref["dmu"] + slack, rtol=1e-6)


def test_outputs_follow_the_flags_and_info_is_clipped():
    """No cells: two outputs unless `centre` / `info` ask for more.  At a nearly noise-free observation sigma is
    below its round-off (1e-5 < 1.5e-5) and the gradient's std is the prior's: `info` clips to [0, sqrt(s2)]."""
    post = _posterior()
    assert len(lcb_cell_bounds(post, np.zeros((0, 3)), 0.1, 2.0)) == 2
    assert len(lcb_cell_bounds(post, np.zeros((0, 3)), 0.1, 2.0, centre=True)) == 4
    assert len(lcb_cell_bounds(post, np.zeros((0, 3)), 0.1, 2.0, info=True)) == 4
    one = GPPosterior.from_data(np.zeros((1, 1)), [0.5], 0.3, 0.4, 1e-10)
    cb = lcb_cell_bounds(one, [[0.0]], 1e-3, 2.0, info=True)[2]
    assert round_off(one) > one.mean_std([[0.0]])[1][0]
    assert cb.sd_lo[0] == 0.0 and cb.sl_hi[0] == np.sqrt(0.3)
