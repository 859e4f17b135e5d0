"""Evaluate a region exported by certroa (`certroa export REGION --format json`) with numpy alone.

This file imports nothing but numpy and the standard library, so it runs without certroa: `certroa export` copies
it next to every JSON export as `certroa_evaluator.py`, and `--format python` embeds it with the data in one file.

    import numpy as np, certroa_evaluator as ev
    region = ev.load("proposed.json")         # the export document (a dict), checked for its schema
    inside = ev.contains(region, X)           # (m,) bool for (m, n) SEP-shifted states, as Region.contains
    V = ev.value(region, X)                   # (m,) V of a sublevel region (quadratic, neural, expression)

    python certroa_evaluator.py proposed.json states.csv      # prints one 0/1 per state (.csv, .txt or .npy)

Format (schema `certroa.export/1`, docs/export.schema.json): `{"schema", "region": NODE, "claim", "system",
"proof", ...}`; a NODE has a `type` and the numbers that define the set:

    ball                 {x : ||x - center||^2 <= radius^2}
    box                  {x : lo <= x <= hi}
    quadratic_sublevel   {x : x^T P x <= c}
    neural_sublevel      {x : lo <= x <= hi, V(x) <= c},  V(x) = ||phi(x) - phi(0)||^2 + eps ||x||^2,
                         phi a tanh MLP (weights W_k, biases b_k, linear last layer)
    expression_sublevel  {x = M y : lo <= y <= hi, V(y) <= c}, V a CasADi instruction list (`tape`), M `coords`
    union                any member contains x
    lcb_readout          the GP readout: the core, or a state of [-s, s]^n whose segment from the core's last point
                         on its ray is certified in {mu - beta sigma >= gamma} (one rule for every state)

Every rule repeats certroa's `contains` operation for operation, so the answer is the same bit for bit for every
type except `lcb_readout`, whose GP posterior (Cholesky factor, or the projected one's eigendecomposition) is
recomputed here (round-off differences of ~1e-15 could flip only a state whose bound is that close to gamma).
A region read back by this file proves nothing by itself: `certroa recheck` proves it again for a given system.
"""

from __future__ import annotations

import json
import sys

import numpy as np

SCHEMA = "certroa.export/1"
ROUNDOFF = 1e-6
_EPS = np.finfo(np.float64).eps


def load(path_or_text) -> dict:
    """The export document from a file path (or JSON text, or an already parsed dict); checks the schema tag."""
    if isinstance(path_or_text, dict):
        doc = path_or_text
    else:
        text = str(path_or_text)
        if not text.lstrip().startswith("{"):
            with open(text, encoding="utf-8") as fh:
                text = fh.read()
        doc = json.loads(text)
    if doc.get("schema") != SCHEMA:
        raise ValueError(f"not a certroa export ({SCHEMA}): schema is {doc.get('schema')!r}")
    return doc


def _node(region) -> dict:
    return region["region"] if "schema" in region else region


def _states(node, X) -> np.ndarray:
    X = np.asarray(X, dtype=np.float64)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != node["n"]:
        raise ValueError(f"the region lives in R^{node['n']}; got states of shape {X.shape}")
    return X


def contains(region, X) -> np.ndarray:
    """`(m,)` bool: which rows of the `(m, n)` states `X` lie in the region (a document or one of its nodes)."""
    node = _node(region)
    return np.asarray(CONTAINS[node["type"]](node, _states(node, X)), dtype=bool)


def value(region, X) -> np.ndarray:
    """`(m,)` V at the states of a sublevel region (its set is `V <= c`, in the domain box when it has one)."""
    node = _node(region)
    if node["type"] not in VALUES:
        raise ValueError(f"a {node['type']} region has no single V")
    return VALUES[node["type"]](node, _states(node, X))


# -- elementary sets ----------------------------------------------------------------------------------------
def _arr(v) -> np.ndarray:
    return np.asarray(v, dtype=np.float64)


def _ball(node, X):
    return np.sum((X - _arr(node["center"])) ** 2, axis=1) <= float(node["radius"]) ** 2


def _in_box(X, box) -> np.ndarray:
    return np.all((X >= _arr(box["lo"])) & (X <= _arr(box["hi"])), axis=1)


def _box(node, X):
    return _in_box(X, node)


def _quadratic_value(node, X):
    return np.einsum("mi,ij,mj->m", X, _arr(node["P"]), X)


def _quadratic(node, X):
    return _quadratic_value(node, X) <= float(node["c"])


# -- neural V ------------------------------------------------------------------------------------------------
def _phi(V, X):
    a = X
    Ws, bs = V["weights"], V["biases"]
    for k in range(len(Ws)):  # indices, not zip(strict=): the file also runs on Python < 3.10
        z = a @ _arr(Ws[k]).T + _arr(bs[k])
        a = np.tanh(z) if k < len(Ws) - 1 else z
    return a


def _neural_value(node, X):
    V = node["V"]
    r = _phi(V, X) - _phi(V, np.zeros((1, X.shape[1])))
    return np.sum(r * r, axis=1) + float(V["eps"]) * np.sum(X * X, axis=1)


def _neural(node, X):
    inside = _in_box(X, node["domain"])
    out = np.zeros(X.shape[0], bool)
    if inside.any():
        out[inside] = _neural_value(node, X[inside]) <= float(node["c"])
    return out


# -- expression V: CasADi's instruction list, replayed with numpy ------------------------------------------
_BINARY = {"add": np.add, "sub": np.subtract, "mul": np.multiply, "div": np.divide, "pow": np.power,
           "constpow": np.power}
_UNARY = {"neg": np.negative, "twice": lambda a: a + a, "assign": lambda a: a, "sq": np.square, "sin": np.sin,
          "cos": np.cos, "tan": np.tan, "exp": np.exp, "log": np.log, "sqrt": np.sqrt, "tanh": np.tanh,
          "atan": np.arctan, "fabs": np.abs, "sign": np.sign, "inv": np.reciprocal}


def _tape(tape, X) -> np.ndarray:
    """Replay `tape` (instructions `[op, inputs, outputs, constant]`) on the columns of `X`; `(m,)` output 0."""
    cols = [X[:, i] for i in range(X.shape[1])]
    w = [None] * int(tape["n_work"])
    out = [0.0] * int(tape["n_out"])
    for op, inp, outp, c in tape["code"]:
        if op == "input":
            w[outp[0]] = cols[inp[1]]
        elif op == "output":
            out[outp[1]] = w[inp[0]]
        elif op == "const":
            w[outp[0]] = float(c)
        elif op in _BINARY:
            w[outp[0]] = _BINARY[op](w[inp[0]], w[inp[1]])
        else:
            w[outp[0]] = _UNARY[op](w[inp[0]])
    res = np.empty(X.shape[0])
    res[:] = out[0]
    return res


def _own(node, X):
    M = node.get("coords")
    return X if M is None else np.linalg.solve(_arr(M), X.T).T


def _expression_value(node, X):
    return _tape(node["V"], _own(node, X))


def _expression(node, X):
    Y = _own(node, X)
    inside = _in_box(Y, node["domain"])
    out = np.zeros(X.shape[0], bool)
    if inside.any():
        out[inside] = _tape(node["V"], Y[inside]) <= float(node["c"])
    return out


def _union(node, X):
    out = np.zeros(X.shape[0], dtype=bool)
    for m in node["members"]:
        out |= contains(m, X)
    return out


# -- the GP readout ------------------------------------------------------------------------------------------
_JITTER = 1e-6  # certroa.active.posterior.JITTER: part of the projected posterior's model
_EXIT_GRID, _EXIT_REFINE = 32, 12  # certroa.active.readout: the core-exit search along a ray


def _kern(A, B, s2):
    """SE kernel of already scaled states (unit length scale)."""
    return s2 * np.exp(-0.5 * _dist(A, B) ** 2)


class _GP:
    """The posterior of certroa.active.posterior recomputed from its data: `mu = sum a_i k(., z_i)`,
    `sigma^2 = s2 - ||W k_Z||^2`, ARD SE kernel; exact (`Z = X`, `W = L^-1`) or projected onto inducing states `Z`
    (`W = diag(sqrt(1 - 1/lam)) U^T Lz^-1`, `U diag(lam) U^T = I + A A^T`, `A = Lz^-1 K_ZX / sqrt(alpha)`)."""

    def __init__(self, gp: dict):
        X, y = _arr(gp["X"]), _arr(gp["y"])
        self.ls = np.broadcast_to(np.asarray(gp["lengthscales"], np.float64), (X.shape[1],)).copy()
        self.s2, alpha = float(gp["outputscale"]), float(gp["alpha"])
        s2 = self.s2
        Xs = X / self.ls
        if gp.get("kind", "exact") == "sparse":
            Zs = _arr(gp["Z"]) / self.ls
            m = Zs.shape[0]
            Lz = np.linalg.cholesky(_kern(Zs, Zs, s2) + _JITTER * s2 * np.eye(m))
            Lz_inv = np.linalg.solve(Lz, np.eye(m))
            AAt, Ay = np.zeros((m, m)), np.zeros(m)
            for i in range(0, Xs.shape[0], 4096):
                A = Lz_inv @ _kern(Zs, Xs[i:i + 4096], s2) / np.sqrt(alpha)
                AAt += A @ A.T
                Ay += A @ y[i:i + 4096]
            lam, U = np.linalg.eigh(np.eye(m) + AAt)
            lam = np.clip(lam, 1.0, None)
            self.a = Lz_inv.T @ (U @ ((U.T @ Ay) / lam)) / np.sqrt(alpha)
            self.W = np.sqrt(1.0 - 1.0 / lam)[:, None] * (U.T @ Lz_inv)
            self.var_err = 64 * _EPS * s2 * (m * np.sqrt(1 + m / _JITTER) + float(lam.max()))
        else:
            Zs, M = Xs, Xs.shape[0]
            L = np.linalg.cholesky(_kern(Xs, Xs, s2) + alpha * np.eye(M))
            self.W = np.linalg.solve(L, np.eye(M))
            self.a = self.W.T @ (self.W @ y)
            self.var_err = 64 * _EPS * M * s2 * np.sqrt(1 + M * s2 / alpha)
        self.Zs = Zs
        self.abs_a = np.abs(self.a)
        self.rkhs = float(np.sqrt(max(self.a @ _kern(Zs, Zs, s2) @ self.a, 0.0))) * (1 + 1e-9)

    def mean(self, X, batch: int = 8192):
        Xs = X / self.ls
        out = [_kern(Xs[i:i + batch], self.Zs, self.s2) @ self.a for i in range(0, Xs.shape[0], batch)]
        return np.concatenate(out) if out else np.zeros(0)

    def lcb(self, X, beta, batch: int = 4096):
        Xs, out = X / self.ls, []
        for i in range(0, Xs.shape[0], batch):
            Ks = _kern(Xs[i:i + batch], self.Zs, self.s2)
            V = Ks @ self.W.T
            out.append(Ks @ self.a - beta * np.sqrt(np.clip(self.s2 - np.sum(V * V, axis=1), 0.0, None)))
        return np.concatenate(out) if out else np.zeros(0)

    def cell_bounds(self, C, r, beta, basis, batch: int = 1024):
        """Lower and upper bounds of mu - beta sigma over the cells `{c + B h : ||h|| <= r}`
        (certroa.active.cell_bounds, its formulas, in the scaled coordinates x / l)."""
        m = C.shape[0]
        r = np.broadcast_to(np.asarray(r, np.float64), (m,)).copy()
        B = np.asarray(basis, np.float64)
        D_ = 1.0 / self.ls
        if B.ndim == 2:
            B, sv, _ = np.linalg.svd(D_[:, None] * B, full_matrices=False)
            stretch = np.full(m, sv[0])
        else:
            B, sv, _ = np.linalg.svd(D_[None, :, None] * B, full_matrices=False)
            stretch = sv[:, 0]
        C, r = C / self.ls, r * stretch
        per_cell, k = B.ndim == 3, B.shape[-1]
        s2, X, a, Li = self.s2, self.Zs, self.a, self.W
        first = float(self.abs_a.sum()) * s2 * np.exp(-0.5)
        M = X.shape[0]
        slack = beta * np.sqrt(self.var_err) + 64 * _EPS * M * s2 * float(self.abs_a.sum()) + ROUNDOFF
        lows, highs = [], []
        for i in range(0, m, batch):
            Ci, ri = C[i:i + batch], r[i:i + batch]
            Bi = B[i:i + batch] if per_cell else B
            D = _dist(Ci, X)
            Ks = s2 * np.exp(-0.5 * D**2)
            mu = Ks @ a
            V = Ks @ Li.T
            sd = np.sqrt(np.clip(s2 - np.sum(V * V, axis=1), 0.0, None))
            Z = Ci[:, None, :] - X[None]
            P = np.einsum("bmn,bnk->bmk", Z, Bi) if per_cell else Z @ Bi
            w = Ks * a
            g = -np.einsum("bm,bmk->bk", w, P)
            H = np.einsum("bm,bmi,bmj->bij", w, P, P) - mu[:, None, None] * np.eye(k)
            u_lo = np.clip(D - ri[:, None], 0.0, None)
            u_hi = D + ri[:, None]
            T = s2 * ((np.exp(-0.5 * u_lo**2) * _m(u_hi)) @ self.abs_a)
            Hn = np.abs(np.linalg.eigvalsh(H)).max(-1)
            taylor = ri * np.linalg.norm(g, axis=1) + 0.5 * ri**2 * Hn + ri**3 / 6 * T
            dk = np.sqrt(2 * s2 * (1 - np.exp(-0.5 * ri**2)))
            dmu = np.minimum(np.minimum(ri * first, taylor), self.rkhs * dk)
            G = -(Ks[:, :, None] * P)
            b_, M_ = G.shape[0], G.shape[1]
            W = (Li @ G.transpose(1, 0, 2).reshape(M_, b_ * k)).reshape(Li.shape[0], b_, k)  # W G in one product
            S = s2 * np.eye(k) - np.einsum("mbi,mbj->bij", W, W)
            lam = np.clip(np.linalg.eigvalsh(S).max(-1), 0.0, None)
            dsig = np.minimum(dk, ri * np.sqrt(lam) + 0.5 * np.sqrt(3 * s2) * ri**2)
            lows.append(mu - dmu - beta * (sd + dsig) - slack)
            highs.append(mu + dmu - beta * np.clip(sd - dsig, 0.0, None) + slack)
        return (np.concatenate(lows), np.concatenate(highs)) if lows else (np.zeros(0), np.zeros(0))


def _dist(A, B) -> np.ndarray:
    return np.sqrt(np.clip(np.sum(A * A, 1)[:, None] + np.sum(B * B, 1)[None, :] - 2 * A @ B.T, 0.0, None))


def _m(u):
    return np.where(u <= 1, 3 * u - u**3, np.where(u <= 2, 2.0, u**3 - 3 * u))


def _core_exit(core, X):
    """certroa.active.readout.core_exit: `(t, found)`, `t x` in the core as far out along the ray as found."""
    m = X.shape[0]
    t, found = np.zeros(m), np.zeros(m, dtype=bool)
    for k in range(_EXIT_GRID):
        tk = k / _EXIT_GRID
        inside = contains(core, X * tk)
        t = np.where(inside, tk, t)
        found |= inside
    lo, hi = t.copy(), np.minimum(t + 1.0 / _EXIT_GRID, 1.0)
    for _ in range(_EXIT_REFINE):
        mid = 0.5 * (lo + hi)
        inside = contains(core, X * mid[:, None])
        lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
    return lo, found


def _radial(node, gp, X):
    """certroa.active.readout.certify_points_radial: the segment from the core to x certified piece by piece."""
    s, beta, gamma, depth = float(node["half_width"]), float(node["beta"]), float(node["gamma"]), node["max_depth"]
    ok = np.zeros(X.shape[0], dtype=bool)
    live = np.flatnonzero(np.all(np.abs(X) <= s, axis=1))
    if live.size:
        live = live[gp.mean(X[live]) >= gamma]
    if live.size:
        live = live[gp.lcb(X[live], beta) >= gamma]
    if live.size == 0:
        return ok
    t_c, found = _core_exit(node["core"], X[live])
    live, t_c = live[found], t_c[found]
    ok[live] = True
    norms = np.linalg.norm(X, axis=1)
    pts, a, b = live, t_c, np.ones(live.size)
    for _ in range(depth + 1):
        if pts.size == 0:
            break
        mid = 0.5 * (a + b)
        ray = (X[pts] / norms[pts, None])[:, :, None]
        lo, hi = gp.cell_bounds(X[pts] * mid[:, None], 0.5 * (b - a) * norms[pts], beta, ray)
        ok[np.unique(pts[hi < gamma])] = False
        split = (lo < gamma) & (hi >= gamma) & ok[pts]
        pts, a, b, mid = pts[split], a[split], b[split], mid[split]
        pts, a, b = np.concatenate([pts, pts]), np.concatenate([a, mid]), np.concatenate([mid, b])
    ok[np.unique(pts)] = False
    return ok


_GP_CACHE: dict = {}


def _gp_of(node) -> _GP:
    """The node's GP, built once per node (the factorisation is the costly part)."""
    hit = _GP_CACHE.get(id(node))
    if hit is None or hit[0] is not node:
        hit = _GP_CACHE[id(node)] = (node, _GP(node["gp"]))
    return hit[1]


def _readout(node, X):
    """The core, or a state of [-s, s]^n whose segment from the core is certified in the LCB set (one rule for
    every state, on and off any slice plane)."""
    out = contains(node["core"], X)
    rest = np.flatnonzero(~out)
    if rest.size:
        out[rest] = _radial(node, _gp_of(node), X[rest])
    return out


#: membership rule per region type; a new exported type adds one function here (and one exporter in certroa)
CONTAINS = {"ball": _ball, "box": _box, "quadratic_sublevel": _quadratic, "neural_sublevel": _neural,
            "expression_sublevel": _expression, "union": _union, "lcb_readout": _readout}
VALUES = {"quadratic_sublevel": _quadratic_value, "neural_sublevel": _neural_value,
          "expression_sublevel": _expression_value}


def _read_points(path: str) -> np.ndarray:
    if path.endswith(".npy"):
        return np.load(path)
    return np.loadtxt(path, delimiter="," if path.endswith(".csv") else None, ndmin=2,
                      skiprows=1 if path.endswith(".csv") and not _numeric_first_line(path) else 0)


def _numeric_first_line(path: str) -> bool:
    with open(path, encoding="utf-8") as fh:
        first = fh.readline().split(",")
    try:
        [float(v) for v in first]
    except ValueError:
        return False
    return True


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python certroa_evaluator.py EXPORT.json POINTS.(csv|txt|npy)", file=sys.stderr)
        return 2
    doc = load(argv[0])
    for flag in contains(doc, _read_points(argv[1])):
        print(int(flag))
    return 0


if __name__ == "__main__":
    sys.exit(main())
