"""Training of the neural Lyapunov candidate on the verification ball B_R (proposing, not proving).

Loss, on states `x` drawn uniformly in B_R and on counterexample states `x_c` fed back by the verifier:

    L = mean w(x) relu(Vdot(x)/V(x) + rate) + cex_weight * mean relu(Vdot(x_c)/V(x_c) + rate)
        + fill * mean T softplus(log(V(x) / c_R) / T),   c_R = softmin_{||y|| = R} V(y),  T = temperature,
    w(x) = sigmoid(((1 + collar) c_R - V(x)) / (temperature c_R)),

the first two terms a scale-free decrease margin `Vdot <= -rate V`, asked only on the sublevel set the
certificate will claim (weight w: states of the ball beyond the level need no decrease), the last the
log-excess of V over the level on the ball, which pulls the ball into the sublevel set `{V <= c_R}` the base
ROA is taken from (paper eq. base).  Training starts from a least-squares fit of V to a quadratic warm start
`x^T P x` (the quadratic certificate's P or the Lyapunov function of the linearisation), and every random
draw takes the settings' seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from tqdm.auto import tqdm

from certroa.certificates.neural.network import LyapunovNet
from certroa.errors import ConfigError
from certroa.settings import NeuralSettings


def ball_samples(rng: np.random.Generator, m: int, n: int, R: float) -> np.ndarray:
    """`(m, n)` states uniform in the l2 ball of radius R."""
    d = rng.standard_normal((m, n))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * R * rng.uniform(0, 1, (m, 1)) ** (1.0 / n)


def sphere_samples(rng: np.random.Generator, m: int, n: int, R: float) -> np.ndarray:
    d = rng.standard_normal((m, n))
    return R * d / np.linalg.norm(d, axis=1, keepdims=True)


@dataclass
class TrainingLog:
    """Training curve: one row per logged step (`step`, `loss`, `violations`, `fill`, `level`)."""

    rows: list[dict] = field(default_factory=list)

    def as_arrays(self) -> dict[str, np.ndarray]:
        keys = self.rows[0].keys() if self.rows else []
        return {k: np.array([r[k] for r in self.rows], float) for k in keys}

    def save(self, path) -> None:
        np.savez(path, **self.as_arrays())


class Trainer:
    """Holds the network, its optimiser, the counterexample pool and the training curve.

    Args:
        system: the system (its numpy `f` gives the field on the fixed training states).
        settings: `NeuralSettings`.
        P: `(n, n)` quadratic warm start; None skips the warm-start fit.
        progress: show a tqdm bar.
    """

    def __init__(self, system, settings: NeuralSettings, P: np.ndarray | None = None, progress: bool = True):
        if settings.R is None:
            raise ConfigError("Trainer needs a radius: NeuralSettings(R=...) (certify_neural chooses one from the "
                              "warm-start set when R is None)")
        settings = settings if settings.resolved else settings.resolve(system)  # widths, steps: by dimension
        self.system, self.s, self.progress = system, settings, progress
        n = system.n
        torch.manual_seed(settings.seed)
        self.net = LyapunovNet(n, settings.widths, settings.out, settings.eps, seed=settings.seed)
        self.rng = np.random.default_rng(settings.seed)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=settings.lr)
        self.cex = np.zeros((0, n))
        self.log = TrainingLog()
        self.step_count = 0
        if P is not None and settings.warm_steps > 0:
            self.warm_start(np.asarray(P, float))

    # -- data ----------------------------------------------------------------------------------
    def _draw(self):
        s, n = self.s, self.system.n
        X = ball_samples(self.rng, s.samples, n, s.R)
        S = sphere_samples(self.rng, s.sphere_samples, n, s.R)
        return (torch.as_tensor(X), torch.as_tensor(self.system.f(X)), torch.as_tensor(S))

    def add_counterexamples(self, X: np.ndarray) -> None:
        """Append `(k, n)` counterexample states (kept inside B_R, where the loss lives)."""
        X = np.asarray(X, float).reshape(-1, self.system.n)
        nrm = np.linalg.norm(X, axis=1, keepdims=True)
        X = np.where(nrm > self.s.R, X * self.s.R / np.maximum(nrm, 1e-300), X)
        self.cex = np.vstack([self.cex, X])[-20000:]

    # -- warm start ----------------------------------------------------------------------------
    def warm_start(self, P: np.ndarray) -> None:
        """Least-squares fit of V to `x^T P x` on B_R (relative error), `warm_steps` Adam steps."""
        X = torch.as_tensor(ball_samples(self.rng, self.s.samples, self.system.n, self.s.R))
        q = torch.einsum("mi,ij,mj->m", X, torch.as_tensor(P), X)
        q = q / q.max()
        opt = torch.optim.Adam(self.net.parameters(), lr=self.s.lr)
        for _ in range(self.s.warm_steps):
            opt.zero_grad()
            loss = (((self.net(X) - q) / (q + 1e-3)) ** 2).mean()
            loss.backward()
            opt.step()

    # -- Lyapunov loss -------------------------------------------------------------------------
    def _decrease(self, X: torch.Tensor, F: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        v, g = self.net.value_and_grad(X)
        rel = (g * F).sum(1) / (v + 1e-12)
        return torch.relu(rel + self.s.rate), v

    def train(self, steps: int | None = None, desc: str = "neural V") -> TrainingLog:
        steps = self.s.steps if steps is None else steps
        s = self.s
        Xc = Fc = None
        if len(self.cex):
            Xc = torch.as_tensor(self.cex)
            Fc = torch.as_tensor(self.system.f(self.cex))
        bar = tqdm(range(steps), desc=desc, disable=not self.progress, leave=False)
        for k in bar:
            if k % s.resample == 0:
                X, F, S = self._draw()
            self.opt.zero_grad()
            dec, v = self._decrease(X, F)
            vs = self.net(S)
            scale = vs.mean().detach()
            # soft minimum between min(vs) and mean(vs) (a log-mean-exp, so it stays positive)
            tau = s.temperature * scale
            level = -tau * (torch.logsumexp(-vs / tau, 0) - np.log(vs.shape[0]))
            width = s.temperature * level.detach().abs() + 1e-12
            # the decrease is only needed on the sublevel set the certificate claims (plus a collar)
            inside = torch.sigmoid(((1 + s.collar) * level.detach() - v.detach()) / width)
            loss = (inside * dec).mean()
            if Xc is not None:
                loss = loss + s.cex_weight * self._decrease(Xc, Fc)[0].mean()
            # log-excess of V over the level: keeps a gradient even when most of the ball lies outside (a thin
            # sublevel set in 6-D), where a sigmoid indicator saturates
            log_ratio = torch.log(v.clamp_min(1e-300) / level)
            excess = s.temperature * torch.nn.functional.softplus(log_ratio / s.temperature).mean()
            outside = (v > level).double().mean()
            # V's scale is free (every term above is scale-invariant); pin it so Adam's steps stay meaningful
            loss = loss + s.fill * excess + 0.1 * torch.log(vs.mean()) ** 2
            loss.backward()
            self.opt.step()
            self.step_count += 1
            if k % 25 == 0 or k == steps - 1:
                viol = float(((dec > 0) & (inside > 0.5)).float().mean())
                row = {"step": self.step_count, "loss": float(loss.detach()), "violations": viol,
                       "outside": float(outside.detach()), "level": float(vs.min().detach())}
                self.log.rows.append(row)
                bar.set_postfix(loss=f"{row['loss']:.3g}", viol=f"{row['violations']:.3f}",
                                out=f"{row['outside']:.2f}")
        return self.log


def falsify(net, system, c: float, R: float, rng: np.random.Generator, m: int, chunk: int = 20000,
            box: bool = False) -> np.ndarray:
    """States of `{V <= c}` in B_R (or, with `box`, in `[-R, R]^n`) where `Vdot >= 0`, among `m` uniform draws (a
    cheap search, not a proof)."""
    bad = []
    for k in range(0, m, chunk):
        size = min(chunk, m - k)
        X = rng.uniform(-R, R, (size, system.n)) if box else ball_samples(rng, size, system.n, R)
        X = X[net.value(X) <= c]
        if X.shape[0]:
            g = np.einsum("mi,mi->m", net.grad(X), system.f(X))
            bad.append(X[g >= 0])
    return np.vstack(bad) if bad else np.zeros((0, system.n))
