"""One Dormand-Prince 5(4) step for a whole batch, written once for numpy and torch arrays.

Coefficients of Dormand & Prince (1980) with scipy's RK45 error weights; the error norm is the RMS over
the n components of `h * sum_j e_j k_j / (atol + rtol * max(|x|, |y|))`, one value per trajectory.
"""

from __future__ import annotations

A = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
]
#: 5th-order minus embedded 4th-order weights over the 7 (FSAL) stages.
E = [71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40]


def dopri_step(f, x, k1, h, rtol, atol, xp):
    """`(y, k7, err_norm)` for states `x` `(n, a)`, FSAL slope `k1 = f(x)`, step sizes `h` `(a,)`.

    `y` is the 5th-order solution, `k7 = f(y)` the next step's `k1`, `err_norm` `(a,)`; `xp` is `numpy`
    or `torch` (for `abs`, `maximum`, `sqrt`).
    """
    K = [k1]
    for i in range(1, 7):
        inc = A[i][0] * K[0]
        for j in range(1, i):
            if A[i][j]:
                inc = inc + A[i][j] * K[j]
        K.append(f(x + h * inc))
    y = x + h * inc  # stage 7's argument is the 5th-order solution
    err = E[0] * K[0]
    for j in range(2, 7):
        err = err + E[j] * K[j]
    scale = atol + rtol * xp.maximum(xp.abs(x), xp.abs(y))
    r = h * err / scale
    return y, K[6], xp.sqrt((r * r).sum(0) / x.shape[0])
