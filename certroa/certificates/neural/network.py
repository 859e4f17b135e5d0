"""The neural Lyapunov candidate `V(x) = ||phi(x) - phi(0)||^2 + eps ||x||^2` (paper Section III-B).

`phi` is a float64 tanh MLP `R^n -> R^p`: `z_1 = W_1 x + b_1, a_k = tanh(z_k), z_{k+1} = W_{k+1} a_k + b_{k+1}`,
`phi(x) = z_L` (linear output layer).  V is positive definite by construction: `V(0) = 0` and
`V(x) >= eps ||x||^2`, so every sublevel set is bounded (inside the ball of radius `sqrt(c / eps)`).

Two views of the same weights:
* `LyapunovNet` (torch module) for training;
* `NetworkArrays` (plain numpy arrays) for evaluation, rigorous bounds (`bounds.py`) and storage in a Region.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from certroa.digest import digest
from certroa.errors import ConfigError


@dataclass(frozen=True)
class NetworkArrays:
    """Weights `Ws[k]` `(out_k, in_k)`, biases `bs[k]` `(out_k,)` of phi, and the regulariser `eps`."""

    Ws: tuple[np.ndarray, ...]
    bs: tuple[np.ndarray, ...]
    eps: float

    @property
    def n(self) -> int:
        return int(self.Ws[0].shape[1])

    @property
    def widths(self) -> tuple[int, ...]:
        return tuple(int(W.shape[0]) for W in self.Ws[:-1])

    # -- storage ----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, np.ndarray]:
        out = {f"W{k}": W for k, W in enumerate(self.Ws)}
        out.update({f"b{k}": b for k, b in enumerate(self.bs)})
        out["eps"] = np.array(self.eps)
        return out

    def digest(self) -> str:
        """Exact digest of the weights, biases and eps (`certroa.digest`: dtype, shape and bytes of each)."""
        return digest(self.to_dict())

    @classmethod
    def from_dict(cls, arrays: dict[str, np.ndarray]) -> "NetworkArrays":
        L = sum(1 for k in arrays if k.startswith("W"))
        return cls(tuple(np.asarray(arrays[f"W{k}"], float) for k in range(L)),
                   tuple(np.asarray(arrays[f"b{k}"], float) for k in range(L)), float(arrays["eps"]))

    # -- numpy evaluation (float64) ------------------------------------------------------------
    def phi_jac(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`phi(X)` `(m, p)` and its Jacobian `(m, p, n)`."""
        a = np.asarray(X, float)
        J = None
        for k, (W, b) in enumerate(zip(self.Ws, self.bs, strict=True)):
            z = a @ W.T + b
            J = np.broadcast_to(W, (a.shape[0], *W.shape)) if J is None else np.matmul(W, J)
            if k < len(self.Ws) - 1:
                a = np.tanh(z)
                J = (1.0 - a * a)[:, :, None] * J
            else:
                a = z
        return a, J

    def value(self, X: np.ndarray) -> np.ndarray:
        """`(m,)` values of V on `(m, n)` states."""
        X = np.asarray(X, float)
        r = self.phi(X) - self.phi(np.zeros((1, self.n)))
        return np.sum(r * r, axis=1) + self.eps * np.sum(X * X, axis=1)

    def phi(self, X: np.ndarray) -> np.ndarray:
        """`phi(X)` `(m, p)`: the forward pass of `phi_jac` without the Jacobian (the same float operations, so the
        same values bit for bit)."""
        a = np.asarray(X, float)
        for W, b in zip(self.Ws[:-1], self.bs[:-1], strict=True):
            a = np.tanh(a @ W.T + b)
        return a @ self.Ws[-1].T + self.bs[-1]

    def grad(self, X: np.ndarray) -> np.ndarray:
        """`(m, n)` gradients `grad V = 2 J^T (phi(x) - phi(0)) + 2 eps x` (reverse mode, plain matmuls)."""
        X = np.asarray(X, float)
        acts, a = [], X
        for W, b in zip(self.Ws[:-1], self.bs[:-1], strict=True):
            a = np.tanh(a @ W.T + b)
            acts.append(a)
        r = a @ self.Ws[-1].T + self.bs[-1] - self.phi_jac(np.zeros((1, self.n)))[0]
        d = r @ self.Ws[-1]
        for W, a in zip(self.Ws[-2::-1], acts[::-1], strict=True):
            d = (d * (1.0 - a * a)) @ W
        return 2.0 * d + 2.0 * self.eps * X


class LyapunovNet(torch.nn.Module):
    """Torch module of `V(x) = ||phi(x) - phi(0)||^2 + eps ||x||^2`, float64.

    Args:
        n: state dimension.
        widths: neurons per hidden layer (paper Case I: `(16, 16)`).
        out: output dimension p of phi (default `max(n, widths[-1])`).
        eps: weight of the `||x||^2` term (>0 keeps V radially unbounded and sublevel sets bounded).
        seed: torch seed of the initial weights.
    """

    def __init__(self, n: int, widths=(16, 16), out: int | None = None, eps: float = 1e-3, seed: int = 0):
        super().__init__()
        if n < 1 or not widths or min(widths) < 1:
            raise ConfigError(f"network needs n >= 1 and positive hidden widths, got n={n}, widths={widths}")
        if not eps > 0:
            raise ConfigError(f"eps must be > 0 (it makes V positive definite), got {eps}")
        gen = torch.Generator().manual_seed(int(seed))
        sizes = [n, *widths, out or max(n, widths[-1])]
        self.layers = torch.nn.ModuleList()
        for i, o in zip(sizes[:-1], sizes[1:], strict=True):
            lin = torch.nn.Linear(i, o, dtype=torch.float64)
            with torch.no_grad():
                lin.weight.copy_(torch.randn(o, i, generator=gen, dtype=torch.float64) / np.sqrt(i))
                lin.bias.copy_(0.1 * torch.randn(o, generator=gen, dtype=torch.float64))
            self.layers.append(lin)
        self.n, self.eps = int(n), float(eps)

    def phi(self, x: torch.Tensor) -> torch.Tensor:
        for lin in self.layers[:-1]:
            x = torch.tanh(lin(x))
        return self.layers[-1](x)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """`(m,)` values of V on an `(m, n)` tensor."""
        r = self.phi(x) - self.phi(torch.zeros(1, self.n, dtype=x.dtype))
        return (r * r).sum(1) + self.eps * (x * x).sum(1)

    def value_and_grad(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """V `(m,)` and grad V `(m, n)`, differentiable w.r.t. the weights (create_graph)."""
        x = x.detach().requires_grad_(True)
        v = self(x)
        (g,) = torch.autograd.grad(v.sum(), x, create_graph=True)
        return v, g

    def arrays(self) -> NetworkArrays:
        return NetworkArrays(tuple(l.weight.detach().numpy().copy() for l in self.layers),
                             tuple(l.bias.detach().numpy().copy() for l in self.layers), self.eps)

    @classmethod
    def from_arrays(cls, net: NetworkArrays) -> "LyapunovNet":
        mod = cls(net.n, net.widths, int(net.Ws[-1].shape[0]), net.eps)
        with torch.no_grad():
            for lin, W, b in zip(mod.layers, net.Ws, net.bs, strict=True):
                lin.weight.copy_(torch.as_tensor(W))
                lin.bias.copy_(torch.as_tensor(b))
        return mod
