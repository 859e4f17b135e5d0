"""`System`: an autonomous vector field `x' = f(x)` with its SEP at the origin.

One CasADi SX expression is the single source of truth; numpy, torch and interval evaluators of
f, its Jacobian Df and its second derivatives D2f are all replays of that one graph (`Tape`).
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from certroa.errors import ModelError
from certroa.settings import CaseSettings, EvaluationSettings
from certroa.systems.symbolic import SYMBOLIC_LOCK
from certroa.systems.tape import Tape


class System:
    """Autonomous system `x' = f(x)`, `x` in R^n, in SEP-shifted coordinates.

    The equilibrium is at the origin only up to round-off (`|f(0)| < 1e-9` is checked here, cheaply); proofs use
    the proven enclosure `equilibrium_box` of the true zero x* instead of `f(0) = 0`.

    Args:
        x: `(n, 1)` CasADi SX symbol of the state.
        f: `(n, 1)` SX expression of the vector field.
        name: case name used in results files.
        state_names: one label per coordinate (default `x1..xn`), e.g. `"Δδ1"` (figures write `x1 = Δδ1 (rad)`).
        state_units: the unit of each coordinate (default none), e.g. `"rad"`, `"rad/s"`.
        evaluation: the case's evaluation windows (default: `settings.evaluation`).
        meta: model description (kind, parameters, SEP in original angles...) for `certroa info`.
        settings: every stage's built settings (`CaseSettings`, from the case file's tables; default: the
            defaults); `settings.evaluation` is the same object as `evaluation`.
    """

    def __init__(self, x: ca.SX, f: ca.SX, name: str, state_names: list[str] | None = None,
                 evaluation: EvaluationSettings | None = None, meta: dict[str, Any] | None = None,
                 settings: CaseSettings | None = None, check_equilibrium: bool = True,
                 state_units: list[str] | None = None):
        if f.shape != (x.numel(), 1):
            raise ModelError(f"vector field has shape {f.shape}, expected ({x.numel()}, 1)")
        self.x_sym, self.f_expr = x, f
        self.name = name
        self.n = int(x.numel())
        self.state_names = list(state_names or [f"x{i + 1}" for i in range(self.n)])
        self.state_units = list(state_units or [""] * self.n)
        if len(self.state_names) != self.n or len(self.state_units) != self.n:
            raise ModelError(f"{name}: give one state name and one unit per state ({self.n})")
        settings = settings or CaseSettings()
        n_slices = tuple((i, j) for i in range(self.n) for j in range(i + 1, self.n))
        self.evaluation = evaluation or settings.evaluation
        if not self.evaluation.slices:
            self.evaluation = EvaluationSettings(self.evaluation.window, self.evaluation.samples, n_slices)
        self.meta = dict(meta or {})
        self.settings = settings.replace(evaluation=self.evaluation)
        #: the case file this system was read from: `{"path", "sha256", "text"}` (set by `load_case`), or None
        self.case_source: dict | None = None
        if check_equilibrium:
            self._check_sep()

    # -- tapes (built lazily: Hessians of big networks take a moment) ---------------------------
    @cached_property
    def _tape_f(self) -> Tape:
        with SYMBOLIC_LOCK:
            return Tape(self.x_sym, self.f_expr)

    @cached_property
    def jac_expr(self) -> ca.SX:
        with SYMBOLIC_LOCK:
            return ca.jacobian(self.f_expr, self.x_sym)

    @property
    def twice_differentiable(self) -> bool:
        """False when f uses `fabs` (f is then only Lipschitz): CasADi differentiates `fabs` to `sign` and
        `sign` to 0, so second derivatives would miss the kinks and every second-derivative bound would be
        unsound.  First derivatives stay rigorous: `sign`'s interval hull contains the Clarke Jacobian."""
        return ca.OP_FABS not in self._tape_f.ops and ca.OP_SIGN not in self._tape_f.ops

    @cached_property
    def _tape_jac(self) -> Tape:
        if ca.OP_SIGN in self._tape_f.ops:  # sign in f: f is discontinuous, CasADi's derivative 0 is wrong
            raise ModelError(f"{self.name}: the vector field uses sign(), so it is discontinuous and has no "
                             "Jacobian bounds; write it with continuous operations (fabs is fine)")
        jac = self.jac_expr  # outside the lock: cached_property (3.11) takes a lock of its own first
        with SYMBOLIC_LOCK:
            return Tape(self.x_sym, jac)

    @cached_property
    def _tape_hess(self) -> Tape:
        if not self.twice_differentiable:
            raise ModelError(f"{self.name}: the vector field uses fabs, so it is not twice differentiable and has "
                             "no second-derivative bounds (sep_neighbourhood, Taylor bounds); give the verifier "
                             "an exclusion set of your own, or write f with smooth operations")
        # Rows k*n + i, columns j: d^2 f_k / dx_i dx_j
        jac = self.jac_expr  # outside the lock, as in `_tape_jac`
        with SYMBOLIC_LOCK:
            rows = [ca.jacobian(jac[k, :].T, self.x_sym) for k in range(self.n)]
            return Tape(self.x_sym, ca.vertcat(*rows))

    # -- evaluators --------------------------------------------------------------------------
    def f(self, X: np.ndarray) -> np.ndarray:
        """Vector field on an `(m, n)` float64 array of SEP-shifted states; returns `(m, n)`."""
        return self._tape_f.numpy(self._as_states(X))

    def f_torch(self, X):
        """Vector field on an `(m, n)` torch tensor, differentiable; returns `(m, n)`."""
        return self._tape_f.torch(X)

    def jacobian(self, X: np.ndarray) -> np.ndarray:
        """Exact Jacobian `Df` at each state: `(m, n)` in, `(m, n, n)` out, `[k, i, j] = d f_i / d x_j`."""
        return self._tape_jac.numpy(self._as_states(X))

    def hessian(self, X: np.ndarray) -> np.ndarray:
        """Second derivatives: `(m, n)` in, `(m, n, n, n)` out, `[k, i, j, l] = d^2 f_i / dx_j dx_l`."""
        X = self._as_states(X)
        return self._tape_hess.numpy(X).reshape(X.shape[0], self.n, self.n, self.n)

    def f_interval(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Guaranteed enclosure of f over each box `[lo_k, hi_k]` (`(m, n)` each); returns `(lo, hi)` `(m, n)`."""
        return self._tape_f.interval(*self._as_boxes(lo, hi))

    def jacobian_interval(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Guaranteed enclosure of Df over each box; returns `(lo, hi)` of shape `(m, n, n)`."""
        return self._tape_jac.interval(*self._as_boxes(lo, hi))

    def hessian_interval(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Guaranteed enclosure of D2f over each box; returns `(lo, hi)` of shape `(m, n, n, n)`."""
        lo, hi = self._as_boxes(lo, hi)
        a, b = self._tape_hess.interval(lo, hi)
        shape = (lo.shape[0], self.n, self.n, self.n)
        return a.reshape(shape), b.reshape(shape)

    # -- linearisation -----------------------------------------------------------------------
    @cached_property
    def A(self) -> np.ndarray:
        """Float64 Jacobian at the origin, `(n, n)`: round-off included, so rigorous bounds that use it as the
        linear part enclose `Df - A` (`systems.bounds.offset_norm`) instead of assuming `A = Df(0)` exactly."""
        return self.jacobian(np.zeros((1, self.n)))[0]

    @cached_property
    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    @cached_property
    def fingerprint(self) -> str:
        """sha256 hex of the graph of f (constants exact) and the model parameters (`systems.fingerprint`)."""
        from certroa.systems.fingerprint import system_fingerprint

        return system_fingerprint(self)

    def identity(self) -> dict:
        """What results and region files record about this system: `{"fingerprint", "name", "n", "case"}`, `case`
        the case file's `{"path", "sha256", "text"}` (None for a system built in code)."""
        return {"fingerprint": self.fingerprint, "name": self.name, "n": self.n,
                "case": None if self.case_source is None else dict(self.case_source)}

    # -- the proven equilibrium ----------------------------------------------------------------
    @cached_property
    def _equilibrium(self):
        from certroa.systems.equilibrium import enclose_equilibrium

        return enclose_equilibrium(self)

    @property
    def equilibrium_box(self) -> tuple[np.ndarray, np.ndarray]:
        """`(lo, hi)` `(n,)` each: a box around the origin proven to hold exactly one zero x* of f (interval
        Krawczyk test, `systems.equilibrium`), computed on first use.  Raises ModelError when there is none
        within 1e-6 of the origin (the cheap `|f(0)| < 1e-9` check at construction does not prove one)."""
        e = self._equilibrium
        return e.lo.copy(), e.hi.copy()

    @property
    def equilibrium_radius(self) -> float:
        """Upper bound of `||x*||_2` over `equilibrium_box` (ModelError when no equilibrium is proven)."""
        return self._equilibrium.radius

    @property
    def slowest_decay_rate(self) -> float:
        """`min_k -Re(lambda_k)` of the linearisation (1/s)."""
        return float(-np.max(self.eigenvalues.real))

    # -- checks ------------------------------------------------------------------------------
    def _as_states(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 1 and X.shape[0] == self.n:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.n:
            raise ModelError(f"{self.name}: expected an (m, {self.n}) array of states, got shape {X.shape}")
        return X

    def _as_boxes(self, lo, hi):
        lo, hi = self._as_states(lo), self._as_states(hi)
        if lo.shape != hi.shape or np.any(lo > hi):
            raise ModelError("box bounds must have equal shapes and lo <= hi elementwise")
        return lo, hi

    def _check_sep(self) -> None:
        r = float(np.max(np.abs(self.f(np.zeros((1, self.n))))))
        if not r < 1e-9:
            raise ModelError(f"{self.name}: the origin is not an equilibrium (|f(0)| = {r:.3g}); "
                             "write the vector field in SEP-shifted coordinates")
        ev = self.eigenvalues
        if np.max(ev.real) >= 0:
            raise ModelError(f"{self.name}: the equilibrium is not asymptotically stable (linearisation "
                             f"eigenvalues {np.round(ev, 6).tolist()}); certroa needs a Hurwitz Jacobian at the SEP "
                             "(check damping and operating point)")

    def __repr__(self) -> str:
        return f"System(name={self.name!r}, n={self.n})"

    # -- pickling (verifier cells on Dask / process workers) -----------------------------------
    def __getstate__(self) -> dict:
        """SX objects do not pickle: f travels as a serialised CasADi Function (as the oracle's field does) and is
        rebuilt on the other side; the tapes are rebuilt there on first use.  The fingerprint, A and the proven
        equilibrium are computed here and carried, so a worker uses exactly the parent's numbers."""
        self.fingerprint, self.A, self.eigenvalues  # noqa: B018 - computed once here, carried to the worker
        state = {k: v for k, v in self.__dict__.items() if k not in _REBUILT}
        with SYMBOLIC_LOCK:
            state["_f_blob"] = ca.Function("system_f", [self.x_sym], [self.f_expr]).serialize()
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        with SYMBOLIC_LOCK:
            fun = ca.Function.deserialize(state.pop("_f_blob"))
            x = symbols(int(state["n"]))
            self.__dict__.update(state)
            self.x_sym, self.f_expr = x, fun(x)


#: attributes rebuilt from the serialised f after unpickling (SX expressions and tapes built from them)
_REBUILT = frozenset({"x_sym", "f_expr", "_tape_f", "jac_expr", "_tape_jac", "_tape_hess"})


def symbols(n: int) -> ca.SX:
    """Fresh `(n, 1)` state symbol named x1..xn."""
    return ca.vertcat(*[ca.SX.sym(f"x{i + 1}") for i in range(n)])
