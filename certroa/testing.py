"""The certifier contract: the checks every certifier's tests run on the region it returns.

    from certroa.testing import check_certifier
    report = check_certifier(system, region)        # raises AssertionError saying what failed

A region is judged against simulation, never against the certifier's own claim:

1. kind and status rules: kind `verified` iff status `verified`, and then a proof record that holds for the
   system (`certroa.regions.trust.check`) and a verdict of the production cell test if the evidence records one;
   kind `probabilistic` has status `estimated`.
2. save / load round trip (`certroa.load_region`): same type, name, kind, status, evidence and `contains`.
3. kind `verified`: no state the oracle labels unstable among `n` uniform samples of the whole region and
   `n_boundary` samples of it next to its boundary (where a wrong margin shows first).  The oracle's early
   "stable" exit uses only an independently verified set (`sep_neighbourhood(system)`), never the region.
4. kind `verified` and a Lyapunov sublevel set (`QuadraticSublevel`, `NeuralSublevel`, `ExpressionSublevel`):
   `Vdot = grad V . f < 0` at every sample of the proven set `{V <= c}` outside the verifier's exclusion set; for a
   `Union` of kind verified (e.g. the neural certificate `S ∪ E`), the same for every member that is one, at the
   samples inside it.  One
   sampled `Vdot >= 0` refutes the verifier's decrease claim itself, which no oracle label can (a set may lie in the
   ROA while its decrease claim is false, and certified sets sit deep inside the ROA: Case I's LQR level times 32
   still has no unstable sample, issue #20).
5. the same sets (not the members of a union): the sampled decrease limit `c_lim`, the smallest V at a sample of
   the larger set `{V <= V(0) + grow (c - V(0))}` (same V and domain; uniform, and next to the boundaries of
   levels between c and that) outside the exclusion with `Vdot >= 0` (inf when none), is above the proven level c.
   `c_lim` is the largest level whose set holds no sampled `Vdot >= 0`; `report.margin = c_lim - c` says how close
   the proof came to it (a verifier change that lets a level pass above it, e.g. the level times 1.1, is refuted).
   This is rule 4 with more samples, next to the level set.
6. `LCBReadout` (kind probabilistic): its claim for states outside its core (the one radial rule) is checked:
   `t_c x` is in the core and the LCB `mu - beta sigma` is `>= gamma` at `dense` points of each segment
   `[t_c x, x]` the rule accepted.
A region type without a Lyapunov function (a flow certificate, a `Ball`, a `Union`) gets rules 1-3.  The oracle's
early stable exit never uses the region under test (the SEP neighbourhood itself is checked by running to T_max).
Samples are drawn by rejection from `region.bounding_box()`, seeded; boundary samples by bisection between a
sample inside and a sample of the (enlarged) box outside the region, so they lie inside it.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from certroa.active import LCBReadout
from certroa.active.readout import core_exit
from certroa.certificates import PRODUCTION, QuadraticCandidate, sep_neighbourhood
from certroa.certificates.expression import ExpressionCandidate, ExpressionSublevel
from certroa.certificates.neural import NeuralCandidate, NeuralSublevel
from certroa.errors import ModelError, VerificationError
from certroa.oracle import SimulationOracle
from certroa.regions import Ball, QuadraticSublevel, Region, Union, load_region
from certroa.regions.proof import ProofRecord, register_kind, subject_digest
from certroa.regions.proof_kinds import region_from_state
from certroa.regions.trust import check

#: a proof kind for tests only: a set the test knows to lie in the ROA by an argument of its own (`assume_verified`)
register_kind("test_assumption", {"reason"})


def assume_verified(region: Region, system, reason: str) -> Region:
    """Label `region` verified for `system` with a "test_assumption" record stating `reason` (why the test knows the
    set lies in the ROA, e.g. "f = -x on |x|_1 < 1.2"); for tests of the stages that consume a proven set (the
    kind is registered only where this module is imported, and `certroa recheck` never proves it)."""
    region.proof = ProofRecord("test_assumption", system.fingerprint, subject_digest(region),
                               {"statement": f"assumed by a test: {reason}", "reason": reason})
    region.kind = region.status = "verified"
    return region


@dataclass
class ContractReport:
    """What `check_certifier` saw.

    Attributes:
        X: `(m, n)` uniform samples of the region.  X_boundary: `(k, n)` samples of it next to its boundary.
        labels: `(m + k,)` oracle labels of both (1 stable), or None when the region is not of kind verified.
        lie: `Vdot` at the samples of `{V <= c}` outside the exclusion (None when no decrease claim applies).
        level: the proven level c; decrease_limit: the sampled decrease limit `c_lim` (rule 5; inf when no sample
            of the larger set has `Vdot >= 0`); margin: `c_lim - c` (None when no decrease claim applies).
        radial_checked: states whose radial segment was sampled densely (rule 6).
    """

    X: np.ndarray
    X_boundary: np.ndarray
    labels: np.ndarray | None = None
    reasons: np.ndarray | None = None
    lie: np.ndarray | None = None
    level: float | None = None
    decrease_limit: float | None = None
    radial_checked: int = 0

    @property
    def margin(self) -> float | None:
        """`decrease_limit - level`: how far above the proven level the first sampled `Vdot >= 0` lies."""
        return None if self.level is None else self.decrease_limit - self.level

    @property
    def n_unstable(self) -> int:
        return 0 if self.labels is None else int(np.sum(self.labels != 1))

    @property
    def n_violating(self) -> int:
        return 0 if self.lie is None else int(np.sum(self.lie >= 0))


def region_samples(region: Region, n: int = 10_000, seed: int = 0, max_draws: int = 10**8) -> np.ndarray:
    """`(n, dim)` uniform samples of the region by rejection from its bounding box (seeded)."""
    box = region.bounding_box()
    if box is None:
        raise TypeError(f"{type(region).__name__} has no bounding_box(); the contract samples the whole region")
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(box[0], float), np.asarray(box[1], float)
    out, got, drawn = [], 0, 0
    batch = min(200_000, max(500, 20 * n))  # a readout's contains is costly per state: no huge batches
    while got < n:
        if drawn > max_draws:
            raise RuntimeError("rejection sampling accepts too rarely: the region is much smaller than its box")
        X = rng.uniform(lo, hi, (batch, lo.size))
        drawn += X.shape[0]
        X = X[region.contains(X)]
        out.append(X)
        got += X.shape[0]
    return np.concatenate(out)[:n]


def boundary_samples(region: Region, n: int = 2_000, seed: int = 0, steps: int = 20) -> np.ndarray:
    """`(n, dim)` states of the region next to its boundary: each bisects `steps` times the segment from a
    uniform sample inside to a uniform sample of the box (enlarged by 10 %) outside, keeping the inside end."""
    lo, hi = (np.asarray(b, float) for b in region.bounding_box())
    pad = 0.1 * (hi - lo) + 1e-12
    rng = np.random.default_rng(seed + 7919)  # a stream of its own: the uniform samples stay as they are
    a = region_samples(region, n, seed + 1)
    b = np.zeros_like(a)
    need = np.arange(n)
    while need.size:
        Y = rng.uniform(lo - pad, hi + pad, (max(4 * need.size, 1024), lo.size))
        Y = Y[~region.contains(Y)][: need.size]
        b[need[: len(Y)]] = Y
        need = need[len(Y):]
    for _ in range(steps):
        mid = 0.5 * (a + b)
        inside = region.contains(mid)
        a = np.where(inside[:, None], mid, a)
        b = np.where(inside[:, None], b, mid)
    return a


def oracle_labels(system, X: np.ndarray, safe_region="sep", oracle=None):
    """The oracle's `OracleResult` for the `(m, n)` states X; its early stable exit uses `safe_region` ("sep":
    the independently verified `sep_neighbourhood(system)`, never a region under test)."""
    safe = sep_neighbourhood(system) if isinstance(safe_region, str) and safe_region == "sep" else safe_region
    return (oracle or SimulationOracle(system)).label(X, safe_region=safe)


def sampled_lie(system, candidate, X: np.ndarray, exclude: Region | None = None) -> tuple[np.ndarray, np.ndarray]:
    """`(Z, Vdot)`: the rows Z of X outside `exclude` and `Vdot = grad V . f` there (float64, `(k,)`)."""
    Z = X if exclude is None else X[~exclude.contains(X)]
    return Z, np.asarray(candidate.lie(system, Z), np.float64)


def lyapunov_function(region: Region, system=None):
    """The candidate V whose sublevel set the region is (`QuadraticCandidate`, `NeuralCandidate`,
    `ExpressionCandidate` in the system's own coordinates: a region stored in `x = M y` gives `V(M^-1 x)`), or None.
    `system` is needed for an `ExpressionSublevel` (its V is a CasADi expression of the system's state)."""
    if isinstance(region, QuadraticSublevel):
        return QuadraticCandidate(region.P)
    if isinstance(region, NeuralSublevel):
        return NeuralCandidate(region.net)
    if isinstance(region, ExpressionSublevel):
        if system is None:
            raise TypeError("lyapunov_function of an ExpressionSublevel needs the system")
        return ExpressionCandidate(system, region.expression_in(system.x_sym))
    return None


def at_level(region: Region, c: float) -> Region:
    """The same set at level c (same V, domain box and coordinates), as a region of kind reference."""
    kw = dict(name=f"{region.name}_at_{c:.6g}", kind="reference", status="inconclusive")
    if isinstance(region, QuadraticSublevel):
        return QuadraticSublevel(region.P, c, **kw)
    if isinstance(region, NeuralSublevel):
        return NeuralSublevel(region.net, c, region.lo, region.hi, **kw)
    if isinstance(region, ExpressionSublevel):
        return ExpressionSublevel(region.expr, region.x, c, region.lo, region.hi, region.formula, coords=region.coords,
                                  **kw)
    raise TypeError(f"{type(region).__name__} is not a sublevel set of a Lyapunov function")


def decrease_limit(system, region: Region, V, exclude: Region | None, n: int = 10_000, seed: int = 0,
                   grow: float = 2.0, levels: int = 16) -> float:
    """Rule 5: the smallest V at a sample with `Vdot >= 0` outside `exclude` (inf when there is none), among `n`
    uniform samples of `{V <= c_big}`, `c_big = V(0) + grow (c - V(0))` (the region's V and domain), and `n // 4`
    boundary samples of each of `levels` sets `{V <= c_k}`, `c_k - V(0)` geometric from `c - V(0)` to `c_big - V(0)`
    (where a violation first shows as the level grows).  No level at or above the result can be proven."""
    c = float(region.c)
    v0 = float(V.value(np.zeros((1, system.n)))[0])
    t = max(c - v0, 0.0)
    samples = [region_samples(at_level(region, v0 + grow * t), n, seed + 104729)]
    for k, ck in enumerate(v0 + t * grow ** (np.arange(1, levels + 1) / levels)):
        samples.append(boundary_samples(at_level(region, float(ck)), max(n // 4, 1), seed + 7 * k + 1))
    Z, lie = sampled_lie(system, V, np.vstack(samples), exclude)
    bad = lie >= 0
    return float(V.value(Z[bad]).min()) if bad.any() else float("inf")


def recorded_exclusion(region: Region, system=None) -> Region | None:
    """The exclusion set the region's verifier calls used: from its proof record's claim (with the exclusion's
    own record, so it can serve as `exclude` again), else as recorded in its evidence (None if none is).

    From the evidence: a quadratic set is rebuilt from its recorded P and c; a ball from its radius (and centre)
    when the record says `type = "ball"`; a record of the SEP neighbourhood without P and c (its evidence: the
    linearisation method and its Q) by `sep_neighbourhood(system, Q)` in the system's own coordinates (a region
    verified in `x = M y` excluded the image of that set, which lies inside it)."""
    rec = region.proof
    if rec is not None and isinstance(rec.claim.get("exclusion"), Mapping) and rec.children:
        E = region_from_state(rec.claim["exclusion"]["state"])
        E.proof, E.kind, E.status = rec.children[0], "verified", "verified"
        return E
    info = region.evidence.get("exclusion") or region.evidence.get("exclude") or {}
    if "P" in info and "c" in info:
        return QuadraticSublevel(np.asarray(info["P"], float), float(info["c"]))
    if info.get("type") == "ball" and "radius" in info:
        return Ball(float(info["radius"]), region.n, center=info.get("center"))
    if "linearisation" in str(info.get("method", "")) and system is not None:
        Q = info.get("Q")
        return sep_neighbourhood(system, None if Q is None else np.asarray(Q, float))
    if "radius" in info and "B2" not in info:  # an older record of a ball
        return Ball(float(info["radius"]), region.n, center=info.get("center"))
    return None


def _same_set(a: Region, b: Region) -> bool:
    """True when two regions are the same set by their defining arrays (e.g. the SEP neighbourhood itself)."""
    if type(a) is not type(b):
        return False
    (ma, xa), (mb, xb) = a.state(), b.state()
    same = json.dumps(ma.get("params"), sort_keys=True, default=str) == json.dumps(mb.get("params"), sort_keys=True,
                                                                                     default=str)
    return same and xa.keys() == xb.keys() and all(np.array_equal(xa[k], xb[k]) for k in xa)


def _safe_region(system, region: Region):
    """The oracle's early-exit set: the SEP neighbourhood, unless it is the region under test (which never decides
    its own labels) or the system has none (e.g. a field with fabs); None runs every trajectory to T_max."""
    try:
        sep = sep_neighbourhood(system)
    except (ModelError, VerificationError):
        return None
    return None if _same_set(region, sep) else sep


def radial_segments_hold(region: LCBReadout, X: np.ndarray, dense: int = 256, limit: int = 300) -> int:
    """Rule 6: for the states of X the readout holds by its radial rule (inside, outside the core; at most
    `limit`), `t_c x` is in the core and the LCB is `>= gamma` at `dense` points of `[t_c x, x]`, `t_c` the core
    exit the rule starts from (`certroa.active.readout.core_exit`); returns how many states were checked."""
    X = np.asarray(X, float)
    R = X[region.contains(X) & ~region.core.contains(X)][:limit]
    post, beta, gamma = region.posterior, region.beta, region.gamma
    t_c, found = core_exit(region.core, R) if len(R) else (np.zeros(0), np.zeros(0, bool))
    for x, t_star, f in zip(R, t_c, found, strict=True):
        assert f and region.core.contains((t_star * x)[None])[0], f"{region.name}: the segment to {x} leaves no core"
        T = np.linspace(t_star, 1.0, dense)
        lcb = post.lcb(T[:, None] * x[None], beta)
        assert np.all(np.abs(x) <= region.half_width), f"{region.name}: {x} outside [-s, s]^n is held"
        assert np.all(lcb >= gamma), (f"{region.name}: LCB {lcb.min():.6g} < gamma = {gamma} on the segment to {x} "
                                      "that the radial rule accepted")
    return int(R.shape[0])


def check_kind_and_status(region: Region, system=None) -> None:
    """Rule 1 of the module docstring (the proof record's system binding only when `system` is given)."""
    assert (region.kind == "verified") == (region.status == "verified"), \
        f"{region.name}: kind {region.kind!r} with status {region.status!r}"
    if region.kind == "verified":
        res = check(region, system)
        assert res.ok, f"{region.name} is labelled verified but its proof record does not hold: {res.reason}"
        strategy = (region.evidence.get("verdict") or {}).get("strategy", PRODUCTION)
        assert strategy == PRODUCTION, f"{region.name} is verified by the cell test {strategy!r}"
    if region.kind == "probabilistic":
        assert region.status == "estimated", f"{region.name}: probabilistic with status {region.status!r}"


def check_round_trip(region: Region, X: np.ndarray, directory: str | Path | None = None) -> Region:
    """Rule 2: save, load back with `load_region`, compare; returns the loaded region."""
    with tempfile.TemporaryDirectory() as tmp:
        back = load_region(region.save(Path(directory or tmp) / "region.npz"))
        assert type(back) is type(region), f"loaded a {type(back).__name__}, saved a {type(region).__name__}"
        for attr in ("n", "name", "kind", "status", "proof"):
            assert getattr(back, attr) == getattr(region, attr), f"{attr} changed by the round trip"
        assert json.dumps(back.evidence, sort_keys=True) == json.dumps(region.state()[0]["evidence"], sort_keys=True)
        assert np.array_equal(back.contains(X), region.contains(X)), "contains changed by the round trip"
    return back


def check_certifier(system, region: Region, *, n: int = 10_000, n_boundary: int = 2_000, seed: int = 0,
                    exclude: Region | None = None, oracle=None, n_limit: int | None = None,
                    grow: float = 2.0) -> ContractReport:
    """Run the contract (module docstring) on `region`, a certifier's answer for `system`.

    Args:
        n, n_boundary: uniform and near-boundary samples of the region.
        seed: seed of every sample.
        exclude: the verifier's exclusion set for the decrease checks (default: the one the evidence records).
        oracle: labels the samples (default `SimulationOracle(system)`).
        n_limit: samples of the larger set for the sampled decrease limit (rule 5; default n).
        grow: that set is `{V <= V(0) + grow (c - V(0))}`.
    Raises:
        AssertionError: naming the rule that failed and the states that show it.
    """
    check_kind_and_status(region, system)
    X, Xb = region_samples(region, n, seed), boundary_samples(region, n_boundary, seed)
    assert X.shape == (n, system.n) and bool(np.all(region.contains(Xb))), "samples outside the region"
    check_round_trip(region, np.vstack([X, Xb]))
    report = ContractReport(X, Xb)
    both = np.vstack([X, Xb])
    if isinstance(region, LCBReadout):
        report.radial_checked = radial_segments_hold(region, both)
    if region.kind != "verified":
        return report
    res = oracle_labels(system, both, safe_region=_safe_region(system, region), oracle=oracle)
    report.labels, report.reasons = np.asarray(res.labels), np.asarray(res.reasons)
    bad = both[report.labels != 1]
    assert report.n_unstable == 0, f"{report.n_unstable} sampled states of {region.name} are unstable, e.g. {bad[:3]}"
    parts = [(region, exclude)] if not isinstance(region, Union) else [(m, None) for m in region.members]
    lies = []
    for part, ex in parts:
        V = lyapunov_function(part, system)
        if V is None:
            continue
        Y = both if part is region else both[part.contains(both)]
        E = recorded_exclusion(part, system) if ex is None else ex
        Z, lie = sampled_lie(system, V, Y, E)
        lies.append(lie)
        assert np.sum(lie >= 0) == 0, (f"Vdot >= 0 at {int(np.sum(lie >= 0))} sampled states of {part.name}, e.g. "
                                       f"{Z[lie >= 0][:3]}: the verifier's decrease claim is false")
        if part is region:  # rule 5
            report.level = float(region.c)
            report.decrease_limit = decrease_limit(system, region, V, E, n if n_limit is None else n_limit, seed,
                                                   grow)
            assert report.margin > 0, (f"{region.name}: proven level {report.level:.6g} is not below the sampled "
                                       f"decrease limit {report.decrease_limit:.6g} (a state of {{V <= c}} outside "
                                       "the exclusion has Vdot >= 0): the verifier's decrease claim is false")
    report.lie = np.concatenate(lies) if lies else None
    return report
