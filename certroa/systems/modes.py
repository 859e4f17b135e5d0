"""Electromechanical modes of a network system and the slice rule built on them.

The linearisation `A = Df(0)` of a swing network has complex pairs `lambda = -D/(2M) +- j omega_k`.  With a
uniform D/M every pair decays at the same rate, so the modes differ only in their frequency `omega_k`, i.e. in
their synchronising stiffness `mu_k = omega_k^2 + (D/2M)^2`.  The softest modes (lowest `omega_k`) are the
directions of weakest synchronising torque: in the linear picture a displacement of size `r` along mode k stores
potential energy `mu_k r^2 / 2`, so the least energy moves the units furthest apart along them; the units that
take part most in these modes are the ones most likely to lose synchronism.

Participation factor of state i in mode k (Perez-Arriaga et al. 1982): `p_ik = |l_ik r_ik| / sum_i |l_ik r_ik|`
with right and left eigenvectors `r_k`, `l_k` of A.  The participation of unit i is that of its angle plus
its frequency coordinate.
"""

from __future__ import annotations

import numpy as np

from certroa.errors import ModelError


def swing_modes(system) -> list[dict]:
    """Oscillatory modes of a network system, softest first: `freq` (rad/s), `decay` (1/s), `zeta`, and
    `unit_participation` `(N-1,)` over the units with coordinates (unit N is eliminated by the COI)."""
    if system.meta.get("kind") != "network":
        raise ModelError(f"{system.name}: swing modes need a network system (state [dd_1..dd_N-1, nu_1..nu_N-1])")
    lam, R = np.linalg.eig(system.A)
    L = np.linalg.inv(R).T  # columns: left eigenvectors with l_k^T r_k = 1
    half = system.n // 2
    modes = []
    for k in np.flatnonzero(lam.imag > 1e-9):
        p = np.abs(L[:, k] * R[:, k])
        p = p / p.sum()
        modes.append({"freq": float(lam[k].imag), "decay": float(-lam[k].real),
                      "zeta": float(-lam[k].real / abs(lam[k])), "unit_participation": p[:half] + p[half:]})
    return sorted(modes, key=lambda m: m["freq"])


def weak_mode_slices(system, n_units: int = 4, per_mode: int = 2) -> tuple[list[tuple[int, int]], list[str]]:
    """Evaluation slices by the module's rule.  Going through the modes softest first, take each mode's
    `per_mode` units of largest participation until `n_units` distinct units are chosen; each chosen unit gives
    its angle-frequency plane `(dd_i, nu_i)`, and each visited mode the angle-angle plane of its top two units
    `(dd_a, dd_b)` (their relative swing).  Returns 0-based coordinate pairs (duplicates dropped; angle-frequency
    planes first) and one line of explanation per visited mode, for the case file's comments."""
    modes = swing_modes(system)
    half = system.n // 2
    units: list[int] = []
    angle_pairs: list[tuple[int, int]] = []
    notes = []
    for k, m in enumerate(modes, 1):
        if len(units) >= n_units:
            break
        top = [int(i) for i in np.argsort(-m["unit_participation"], kind="stable")[:per_mode]]
        share = ", ".join(f"unit {i + 1}: {m['unit_participation'][i]:.3f}" for i in top)
        notes.append(f"mode {k}: omega = {m['freq']:.4f} rad/s, zeta = {m['zeta']:.4f}; largest participation {share}")
        units += [i for i in top if i not in units][: n_units - len(units)]
        pair = tuple(sorted(top[:2]))
        if len(pair) == 2 and pair not in angle_pairs:
            angle_pairs.append(pair)
    if len(units) < n_units:
        raise ModelError(f"{system.name}: the oscillatory modes name only {len(units)} units, {n_units} asked for")
    return [(i, i + half) for i in units] + angle_pairs, notes
