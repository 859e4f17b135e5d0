"""Zubov training of the neural V from trajectory values (proposing, not proving; `NeuralSettings.training = "zubov"`).

Zubov's function of `x' = f(x)` with weight `omega(x) = ||x||^2` is

    W(x0) = 1 - exp(-mu J(x0)),   J(x0) = int_0^inf ||x(t; x0)||^2 dt     for x0 in the ROA,   W = 1 outside,

and it solves the Zubov PDE `grad W . f = -mu ||x||^2 (1 - W)` (Liu, Meng, Fitzsimmons, Zhou, "Physics-informed
neural network Lyapunov functions: PDE characterization, learning, and verification", Automatica 2025; LyZNet).
With `W = 1 - exp(-V)` the network V is `mu J` itself (V -> inf at the ROA's boundary), the PDE becomes
`grad V . f = -mu ||x||^2`, and every sublevel set of W is one of V: `{W <= 1 - e^-c} = {V <= c}`.  So the
verifier proves the network V unchanged (the level set of the transform is the level set of V).

Recipe (the published one: trajectory data, PDE residual on collocation points, a quadratic local certificate
first, then the verifier on the annulus beyond it):
1. Targets: `zubov_trajectories` states uniform in `[-R, R]^n`, labelled by the oracle (the truth every method is
   measured against); for the stable ones J by a fixed-step RK4 of `(x, J)` until the trajectory enters the
   verified warm-start set E (then the linearisation's cost to go `x^T L x`, `A^T L + L A = -I`, is added) -
   training data only, never part of a proof.  Unstable states get W = 1.
2. Loss per step on collocation states X_c (uniform in the box) and the data (X_d, W_d):

       L = mean (W(X_d) - W_d)^2 + zubov_pde_weight * mean ((1 - W) (grad V . f + mu ||x||^2) / s(x))^2 (X_c)
           + cex_weight * mean relu(grad V . f / V + rate)(counterexamples),

   the last term the CEGIS feedback of the verifier, as in the lyapunov training.  `s(x) = 1` is the published
   residual (`zubov_residual = "absolute"`); the default `s(x) = mu ||x||^2` ("relative") makes it scale-free:
   near the SEP both terms of the residual are O(|x|^2), so the absolute form leaves V's decrease there
   unconstrained, and measured on Case I (R = 1, 1500 steps) 3 % of the sampled states of the trained set,
   at |x| = 0.16 - 0.38, had `Vdot >= 0`.
3. The first level tried is a low quantile of V over the unstable training states (`zubov_level_quantile`),
   capped by the sampled minimum of V on the box's faces; every level is then proven by the shared verifier.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tqdm.auto import tqdm

from certroa.certificates.neural.train import Trainer
from certroa.certificates.sep_neighbourhood import lyapunov_matrix


@dataclass
class ZubovData:
    """Trajectory targets: states `X` `(m, n)`, oracle labels `(m,)` (1 stable), `J` `(m,)` (inf where unstable or
    not integrated), `W = 1 - exp(-mu J)` `(m,)`."""

    X: np.ndarray
    labels: np.ndarray
    J: np.ndarray
    W: np.ndarray


def default_dt(system) -> float:
    """RK4 step: 0.1 / the fastest linear rate, at most 0.05 s."""
    return float(min(0.05, 0.1 / max(np.abs(np.linalg.eigvals(system.A)).max(), 1e-9)))


def trajectory_costs(system, X: np.ndarray, *, dt: float, t_max: float, rho_max: float, stop=None) -> np.ndarray:
    """`(m,)` `J = int ||x||^2 dt` along the trajectories from the rows of X (fixed-step RK4, trapezoidal J), each
    integrated until it enters `stop` (a region; then the cost to go `x^T L x` of the linearisation is added) or
    the eps-ball of the SEP; `inf` where it leaves `||x|| < rho_max` or has not stopped at `t_max`."""
    X = np.asarray(X, float)
    m = X.shape[0]
    L = lyapunov_matrix(system.A, np.eye(system.n))
    J = np.full(m, np.inf)
    ids, x, acc = np.arange(m), X.copy(), np.zeros(m)

    def settled(x):
        small = np.einsum("mi,ij,mj->m", x, L, x) <= 1e-6
        return small | (stop.contains(x) if stop is not None else False)

    for _ in range(int(np.ceil(t_max / dt)) + 1):
        done = settled(x)
        if done.any():
            J[ids[done]] = acc[done] + np.einsum("mi,ij,mj->m", x[done], L, x[done])
            keep = ~done
            ids, x, acc = ids[keep], x[keep], acc[keep]
        if not ids.size:
            break
        k1 = system.f(x)
        k2 = system.f(x + 0.5 * dt * k1)
        k3 = system.f(x + 0.5 * dt * k2)
        k4 = system.f(x + dt * k3)
        nxt = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        acc = acc + 0.5 * dt * (np.sum(x * x, 1) + np.sum(nxt * nxt, 1))
        x = nxt
        gone = ~np.all(np.isfinite(x), 1) | (np.linalg.norm(x, axis=1) >= rho_max)
        if gone.any():
            ids, x, acc = ids[~gone], x[~gone], acc[~gone]
    return J


def zubov_data(system, s, R: float, rng: np.random.Generator, oracle, stop=None) -> ZubovData:
    """Step 1 of the module docstring, on `s.zubov_trajectories` states uniform in `[-R, R]^n`."""
    n = system.n
    X = rng.uniform(-R, R, (int(s.zubov_trajectories), n))
    res = oracle.label(X, safe_region=stop)
    labels = np.asarray(res.labels)
    st = oracle.settings
    J = np.full(X.shape[0], np.inf)
    ok = labels == 1
    if ok.any():
        dt = s.zubov_dt or default_dt(system)
        J[ok] = trajectory_costs(system, X[ok], dt=dt, t_max=float(st.t_max), rho_max=float(st.rho_max), stop=stop)
    W = np.where(np.isfinite(J), 1.0 - np.exp(-s.zubov_mu * np.where(np.isfinite(J), J, 0.0)), 1.0)
    return ZubovData(X, labels, J, W)


class ZubovTrainer(Trainer):
    """`Trainer` with the Zubov loss (module docstring); the network, optimiser, counterexample pool and curve are
    the lyapunov trainer's.  `data`: the `ZubovData` targets (replace with `set_data` when R grows)."""

    def __init__(self, system, settings, P=None, progress: bool = True, data: ZubovData | None = None):
        super().__init__(system, settings, P, progress)
        self.data = data

    def set_data(self, data: ZubovData) -> None:
        self.data = data

    def _collocation(self):
        s, n = self.s, self.system.n
        X = self.rng.uniform(-s.R, s.R, (int(s.zubov_collocation), n))
        return torch.as_tensor(X), torch.as_tensor(self.system.f(X))

    def train(self, steps: int | None = None, desc: str = "neural V (zubov)"):
        s = self.s
        steps = s.steps if steps is None else steps
        keep = np.isfinite(self.data.W)
        Xd, Wd = torch.as_tensor(self.data.X[keep]), torch.as_tensor(self.data.W[keep])
        Xc = Fc = None
        if len(self.cex):
            Xc, Fc = torch.as_tensor(self.cex), torch.as_tensor(self.system.f(self.cex))
        bar = tqdm(range(steps), desc=desc, disable=not self.progress, leave=False)
        for k in bar:
            if k % s.resample == 0:
                Xp, Fp = self._collocation()
            self.opt.zero_grad()
            fit = ((1.0 - torch.exp(-self.net(Xd)) - Wd) ** 2).mean()
            v, g = self.net.value_and_grad(Xp)
            w2 = s.zubov_mu * (Xp * Xp).sum(1)
            res = (g * Fp).sum(1) + w2
            if s.zubov_residual == "relative":  # scale-free near the SEP, where both terms are O(|x|^2)
                res = res / (w2 + 1e-12)
            pde = (torch.exp(-v) * res) ** 2
            loss = fit + s.zubov_pde_weight * pde.mean()
            if Xc is not None:
                loss = loss + s.cex_weight * self._decrease(Xc, Fc)[0].mean()
            loss.backward()
            self.opt.step()
            self.step_count += 1
            if k % 25 == 0 or k == steps - 1:
                row = {"step": self.step_count, "loss": float(loss.detach()), "violations": float(fit.detach()),
                       "outside": float(pde.mean().detach()), "level": 0.0}
                self.log.rows.append(row)
                bar.set_postfix(fit=f"{row['violations']:.3g}", pde=f"{row['outside']:.3g}")
        return self.log

    def first_level(self, cand) -> float:
        """Step 3: the level tried first (a search start; the verifier proves whatever is claimed)."""
        bad = self.data.labels != 1
        q = float(np.quantile(cand.value(self.data.X[bad]), self.s.zubov_level_quantile)) if bad.any() else np.inf
        return min(q, 0.999 * face_minimum(cand, self.s.R, self.rng))


def face_minimum(cand, R: float, rng: np.random.Generator, m: int = 20_000) -> float:
    """Sampled `min V` on the faces of `[-R, R]^n` (a search bound only)."""
    n = cand.n
    F = rng.uniform(-R, R, (m, n))
    axis, side = rng.integers(0, n, m), rng.integers(0, 2, m)
    F[np.arange(m), axis] = np.where(side == 1, R, -R)
    return float(cand.value(F).min())
