"""High-precision reference solutions for the flow enclosure tests (test-only helper).

`check_trace` integrates sample points of each box with scipy's DOP853 at rtol 1e-12, atol 1e-14 (one vectorised
solve for the points of each box, dense output) and checks, for every step of `integrate(..., trace=True)`:

* at the step end `t0 + h`: each point lies in the box hull of the enclosure, and its doubleton coordinates
  `B^-1 (x - xhat - C r0(x0) - Q[r0(x0), r0(x0)] / 2)` lie in `[r_lo, r_hi]`, or with a ball part the residual
  lies in `B [r] + {W^-1 y : |y| <= rho}` (bounded least squares; slack `1e-9`, for the float evaluation);
* at times inside the step: each point lies in the a-priori box Y of the step.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import lsq_linear


def sample_points(lo, hi, k_random: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """`(points (N, n), box index (N,))`: the 2^n corners (n <= 4, else 16 random corners), the centre and
    `k_random` uniform interior points of each box."""
    lo, hi = np.atleast_2d(lo), np.atleast_2d(hi)
    m, n = lo.shape
    if n <= 4:
        signs = np.array(np.meshgrid(*[[0, 1]] * n, indexing="ij")).reshape(n, -1).T
    else:
        signs = rng.integers(0, 2, (16, n))
    pts, owner = [], []
    for b in range(m):
        corners = lo[b] + signs * (hi[b] - lo[b])
        interior = rng.uniform(lo[b], hi[b], (k_random, n))
        P = np.vstack([corners, 0.5 * (lo[b] + hi[b])[None], interior])
        pts.append(P)
        owner.append(np.full(P.shape[0], b))
    return np.vstack(pts), np.concatenate(owner)


def reference(system, X0: np.ndarray, t_end: float):
    """Dense DOP853 solution of all points at once; returns `sol(t) -> (N, n)`."""
    N, n = X0.shape

    def rhs(_t, y):
        return system.f(y.reshape(N, n)).reshape(-1)

    sol = solve_ivp(rhs, (0.0, max(t_end, 1e-9)), X0.reshape(-1), method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True)
    assert sol.success, sol.message
    return lambda t: sol.sol(t).reshape(N, n)


def check_trace(system, lo, hi, out, points, owner, interior_times: int = 2) -> dict:
    """Check every traced step against the reference (module docstring); returns counts of the checks done."""
    n = system.n
    xhat0 = 0.5 * (np.atleast_2d(lo) + np.atleast_2d(hi))
    r0 = points - xhat0[owner]
    # exact times: the sum of the float steps, per box
    clock: dict[int, Fraction] = {}
    by_box_end: list = []
    by_box_in: list = []
    for rec in out.trace:
        for j, b in enumerate(rec["idx"]):
            t0 = clock.get(int(b), Fraction(0))
            h = Fraction(float(rec["h"][j]))
            clock[int(b)] = t0 + h
            by_box_end.append((float(t0 + h), int(b), rec, j))
            for q in range(1, interior_times + 1):
                by_box_in.append((float(t0 + h * Fraction(q, interior_times + 1)), int(b), rec, j))
    # one solve per box, up to its own last step (a box that escapes in finite time stops early)
    sols = {b: reference(system, points[owner == b], float(clock[b])) for b in clock}
    n_end = n_in = 0
    for t, b, rec, j in by_box_end:
        sel = owner == b
        x = sols[b](t)
        assert np.all(x >= rec["hull_lo"][j]) and np.all(x <= rec["hull_hi"][j]), (
            f"box {b}: reference outside the hull at t = {t}")
        S = rec["set"]
        resid = x - S.xhat[j] - r0[sel] @ S.C[j].T
        if S.Q is not None:
            resid -= 0.5 * np.einsum("ijk,pj,pk->pi", S.Q[j], r0[sel], r0[sel])
        slack = 1e-9 * (1 + np.abs(x).max())
        rho = 0.0 if S.rho is None else float(S.rho[j])
        if rho == 0.0:
            coords = np.linalg.solve(S.B[j], resid.T).T
            assert np.all(coords >= S.r_lo[j] - slack) and np.all(coords <= S.r_hi[j] + slack), (
                f"box {b}: reference outside the doubleton set at t = {t}")
        else:  # resid in B [r] + W^-1 (ball of radius rho): min over the box of |W (resid - B r)|_2 <= rho
            W = np.linalg.inv(S.Wi)
            lo_r, hi_r = S.r_lo[j] - slack, S.r_hi[j] + slack
            coords = np.clip(np.linalg.solve(S.B[j], resid.T).T, lo_r, hi_r)   # a feasible r: enough mostly
            left = np.linalg.norm((resid - coords @ S.B[j].T) @ W.T, axis=1) > rho * (1 + 1e-9) + slack
            for d in resid[left]:                                             # else the exact minimum
                fit = lsq_linear(W @ S.B[j], W @ d, bounds=(lo_r, hi_r))
                assert np.linalg.norm(fit.fun) <= rho * (1 + 1e-9) + slack, (
                    f"box {b}: reference outside the doubleton set with its ball at t = {t}")
        n_end += x.shape[0]
    for t, b, rec, j in by_box_in:
        x = sols[b](t)
        assert np.all(x >= rec["Y_lo"][j]) and np.all(x <= rec["Y_hi"][j]), (
            f"box {b}: reference outside the a-priori box inside the step at t = {t}")
        n_in += x.shape[0]
    assert n == points.shape[1]
    return {"end_checks": n_end, "inside_checks": n_in}
