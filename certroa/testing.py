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
4. kind `verified` and a Lyapunov sublevel set (`QuadraticSublevel`, `NeuralSublevel`): `Vdot = grad V . f < 0` at
   every sample of the proven set `{V <= c}` outside the verifier's exclusion set; for a `Union` of kind verified
   (e.g. the neural certificate `S ∪ E`), the same for every member that is one, at the samples inside it.
   One sampled `Vdot >= 0` refutes the verifier's decrease claim itself, which no oracle label can (a set may lie
   in the ROA while its decrease claim is false).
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

from certroa.certificates import PRODUCTION, QuadraticCandidate, sep_neighbourhood
from certroa.certificates.neural import NeuralCandidate, NeuralSublevel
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
    """

    X: np.ndarray
    X_boundary: np.ndarray
    labels: np.ndarray | None = None
    reasons: np.ndarray | None = None
    lie: np.ndarray | None = None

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
    while got < n:
        if drawn > max_draws:
            raise RuntimeError("rejection sampling accepts too rarely: the region is much smaller than its box")
        X = rng.uniform(lo, hi, (200_000, lo.size))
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


def lyapunov_function(region: Region):
    """The candidate V whose sublevel set the region is (`QuadraticCandidate`, `NeuralCandidate`), or None."""
    if isinstance(region, QuadraticSublevel):
        return QuadraticCandidate(region.P)
    if isinstance(region, NeuralSublevel):
        return NeuralCandidate(region.net)
    return None


def recorded_exclusion(region: Region) -> Region | None:
    """The exclusion set the region's verifier calls used: from its proof record's claim (with the exclusion's
    own record, so it can serve as `exclude` again), else as recorded in its evidence (None if none is)."""
    rec = region.proof
    if rec is not None and isinstance(rec.claim.get("exclusion"), Mapping) and rec.children:
        E = region_from_state(rec.claim["exclusion"]["state"])
        E.proof, E.kind, E.status = rec.children[0], "verified", "verified"
        return E
    info = region.evidence.get("exclusion") or region.evidence.get("exclude") or {}
    if "P" in info and "c" in info:
        return QuadraticSublevel(np.asarray(info["P"], float), float(info["c"]))
    if "radius" in info:
        return Ball(float(info["radius"]), region.n, center=info.get("center"))
    return None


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
                    exclude: Region | None = None, oracle=None) -> ContractReport:
    """Run the contract (module docstring) on `region`, a certifier's answer for `system`.

    Args:
        n, n_boundary: uniform and near-boundary samples of the region.
        seed: seed of every sample.
        exclude: the verifier's exclusion set for the decrease check (default: the one the evidence records).
        oracle: labels the samples (default `SimulationOracle(system)`).
    Raises:
        AssertionError: naming the rule that failed and the states that show it.
    """
    check_kind_and_status(region, system)
    X, Xb = region_samples(region, n, seed), boundary_samples(region, n_boundary, seed)
    assert X.shape == (n, system.n) and bool(np.all(region.contains(Xb))), "samples outside the region"
    check_round_trip(region, np.vstack([X, Xb]))
    report = ContractReport(X, Xb)
    if region.kind != "verified":
        return report
    both = np.vstack([X, Xb])
    res = oracle_labels(system, both, oracle=oracle)
    report.labels, report.reasons = np.asarray(res.labels), np.asarray(res.reasons)
    bad = both[report.labels != 1]
    assert report.n_unstable == 0, f"{report.n_unstable} sampled states of {region.name} are unstable, e.g. {bad[:3]}"
    parts = [(region, exclude)] if not isinstance(region, Union) else [(m, None) for m in region.members]
    lies = []
    for part, ex in parts:
        V = lyapunov_function(part)
        if V is None:
            continue
        Y = both if part is region else both[part.contains(both)]
        Z, lie = sampled_lie(system, V, Y, recorded_exclusion(part) if ex is None else ex)
        lies.append(lie)
        assert np.sum(lie >= 0) == 0, (f"Vdot >= 0 at {int(np.sum(lie >= 0))} sampled states of {part.name}, e.g. "
                                       f"{Z[lie >= 0][:3]}: the verifier's decrease claim is false")
    report.lie = np.concatenate(lies) if lies else None
    return report
