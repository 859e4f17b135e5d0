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
    lcb_readout          the GP readout: core, or a certified raster cell on a stored slice plane, or the radial
                         rule off the planes (mu - beta sigma >= gamma certified along the segment to the core)

Every rule repeats certroa's `contains` operation for operation, so the answer is the same bit for bit for every
type except `lcb_readout` off the slice planes, where the GP's Cholesky factor is recomputed here (round-off
differences of ~1e-15 could flip only a state whose bound is that close to gamma).  A region read back by this
file proves nothing by itself: `certroa recheck` proves it again for a given system.
"""

from __future__ import annotations

import base64
import json
import sys

import numpy as np

SCHEMA = "certroa.export/1"
PLANE_TOL = 1e-12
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
class _GP:
    """Closed-form posterior of the SE-kernel GP (certroa.active.posterior), recomputed from its data."""

    def __init__(self, gp: dict):
        self.X, y = _arr(gp["X"]), _arr(gp["y"])
        self.s2, self.l, self.alpha = float(gp["outputscale"]), float(gp["lengthscale"]), float(gp["alpha"])
        K = self._k(_dist(self.X, self.X))
        L = np.linalg.cholesky(K + self.alpha * np.eye(len(y)))
        self.Li = _forward_inverse(L)
        self.a = self.Li.T @ (self.Li @ y)
        self.abs_a = np.abs(self.a)
        self.rkhs = float(np.sqrt(max(self.a @ K @ self.a, 0.0))) * (1 + 1e-9)

    def _k(self, D):
        return self.s2 * np.exp(-0.5 * D**2 / self.l**2)

    def mean_std(self, C, batch: int = 4096):
        mus, sds = [], []
        for i in range(0, C.shape[0], batch):
            Ks = self._k(_dist(C[i:i + batch], self.X))
            V = Ks @ self.Li.T
            mus.append(Ks @ self.a)
            sds.append(np.sqrt(np.clip(self.s2 - np.sum(V * V, axis=1), 0.0, None)))
        return (np.concatenate(mus), np.concatenate(sds)) if mus else (np.zeros(0), np.zeros(0))

    def cell_bounds(self, C, r, beta, basis, batch: int = 1024):
        """Lower and upper bounds of mu - beta sigma over cells (certroa.active.cell_bounds, its formulas)."""
        m, n = C.shape
        r = np.broadcast_to(np.asarray(r, np.float64), (m,)).copy()
        B = np.asarray(basis, np.float64)
        per_cell, k = B.ndim == 3, B.shape[-1]
        l, s2, X, a, Li = self.l, self.s2, self.X, self.a, self.Li
        first = float(self.abs_a.sum()) * s2 * np.exp(-0.5) / l
        M = X.shape[0]
        kappa = 1 + M * s2 / self.alpha
        slack = (beta * np.sqrt(64 * _EPS * M * s2 * np.sqrt(kappa)) + 64 * _EPS * M * s2 * float(self.abs_a.sum())
                 + ROUNDOFF)
        lows, highs = [], []
        for i in range(0, m, batch):
            Ci, ri = C[i:i + batch], r[i:i + batch]
            Bi = B[i:i + batch] if per_cell else B
            D = _dist(Ci, X)
            Ks = self._k(D)
            mu = Ks @ a
            V = Ks @ Li.T
            sd = np.sqrt(np.clip(s2 - np.sum(V * V, axis=1), 0.0, None))
            Z = Ci[:, None, :] - X[None]
            P = np.einsum("bmn,bnk->bmk", Z, Bi) if per_cell else Z @ Bi
            w = Ks * a
            g = -np.einsum("bm,bmk->bk", w, P) / l**2
            H = np.einsum("bm,bmi,bmj->bij", w, P, P) / l**4 - mu[:, None, None] * np.eye(k) / l**2
            u_lo = np.clip(D - ri[:, None], 0.0, None) / l
            u_hi = (D + ri[:, None]) / l
            T = (s2 / l**3) * ((np.exp(-0.5 * u_lo**2) * _m(u_hi)) @ self.abs_a)
            Hn = np.abs(np.linalg.eigvalsh(H)).max(-1)
            taylor = ri * np.linalg.norm(g, axis=1) + 0.5 * ri**2 * Hn + ri**3 / 6 * T
            dk = np.sqrt(2 * s2 * (1 - np.exp(-0.5 * ri**2 / l**2)))
            dmu = np.minimum(np.minimum(ri * first, taylor), self.rkhs * dk)
            G = -(Ks[:, :, None] * P) / l**2
            b_, M_ = G.shape[0], G.shape[1]
            W = (Li @ G.transpose(1, 0, 2).reshape(M_, b_ * k)).reshape(M_, b_, k)  # L^-1 G in one product
            S = s2 / l**2 * np.eye(k) - np.einsum("mbi,mbj->bij", W, W)
            lam = np.clip(np.linalg.eigvalsh(S).max(-1), 0.0, None)
            dsig = np.minimum(dk, ri * np.sqrt(lam) + 0.5 * np.sqrt(3 * s2) * ri**2 / l**2)
            lows.append(mu - dmu - beta * (sd + dsig) - slack)
            highs.append(mu + dmu - beta * np.clip(sd - dsig, 0.0, None) + slack)
        return (np.concatenate(lows), np.concatenate(highs)) if lows else (np.zeros(0), np.zeros(0))


def _dist(A, B) -> np.ndarray:
    return np.sqrt(np.clip(np.sum(A * A, 1)[:, None] + np.sum(B * B, 1)[None, :] - 2 * A @ B.T, 0.0, None))


def _forward_inverse(L) -> np.ndarray:
    """Inverse of a lower-triangular L by forward substitution (numpy has no triangular solver)."""
    n = L.shape[0]
    Li = np.zeros_like(L)
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        Li[i] = (e - L[i, :i] @ Li[:i]) / L[i, i]
    return Li


def _m(u):
    return np.where(u <= 1, 3 * u - u**3, np.where(u <= 2, 2.0, u**3 - 3 * u))


def rasters(enc) -> np.ndarray:
    """The readout's `(S, G, G)` bool rasters from their base64 packbits encoding."""
    packed = np.frombuffer(base64.b64decode(enc["data"]), dtype=np.uint8).reshape(enc["packed_shape"])
    return np.unpackbits(packed, axis=-1, count=enc["shape"][-1]).astype(bool).reshape(enc["shape"])


def _radial(node, gp, X):
    """certroa.active.readout.certify_points_radial: the segment from the core to x certified piece by piece."""
    s, beta, gamma, depth = float(node["half_width"]), float(node["beta"]), float(node["gamma"]), node["max_depth"]
    m = X.shape[0]
    ok = np.all(np.abs(X) <= s, axis=1)
    if m:
        mu, sd = gp.mean_std(X)
        ok &= mu - beta * sd >= gamma
    t_star = np.zeros(m)
    for t in (np.arange(65) / 64.0)[1:]:
        t_star = np.where(contains(node["core"], X * t), t, t_star)
    live = np.flatnonzero(ok)
    pts, a, b = live, t_star[live], np.ones(live.size)
    norms = np.linalg.norm(X, axis=1)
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
    """The node's GP, built once per node (the Cholesky factor is the costly part)."""
    hit = _GP_CACHE.get(id(node))
    if hit is None or hit[0] is not node:
        hit = _GP_CACHE[id(node)] = (node, _GP(node["gp"]))
    return hit[1]


def _readout(node, X):
    out = contains(node["core"], X)
    on_any = np.zeros(X.shape[0], dtype=bool)
    s, n = float(node["half_width"]), node["n"]
    rasters_, tol = rasters(node["rasters"]), float(node.get("plane_tol", PLANE_TOL))
    for k, (i0, i1) in enumerate(node["pairs"]):
        others = np.ones(n, dtype=bool)
        others[[i0, i1]] = False
        on = np.all(np.abs(X[:, others]) <= tol, axis=1)
        on_any |= on
        G = rasters_[k].shape[0]
        inside = on & (np.abs(X[:, i0]) <= s) & (np.abs(X[:, i1]) <= s)
        ia = np.clip(((X[inside, i0] + s) / (2 * s) * G).astype(int), 0, G - 1)
        ib = np.clip(((X[inside, i1] + s) / (2 * s) * G).astype(int), 0, G - 1)
        hit = np.zeros(X.shape[0], dtype=bool)
        hit[np.flatnonzero(inside)] = rasters_[k][ia, ib]
        out |= hit
    rest = np.flatnonzero(~on_any & ~out)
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
