"""Wall time, CPU time and peak memory of the stages of a run (the `timings` block of results.json).

    with stage(timings, "truth"):
        ...                                   # timings["stages"]["truth"] = wall s,
                                              # timings["stages_cpu"]["truth"] = CPU s,
                                              # timings["peak_mb"]["stages"]["truth"] = peak resident MB

CPU time is this process's (`time.process_time`, all its threads: torch's included; not the oracle's worker
processes).  Peak memory is the resident set's high-water mark (`VmHWM` of /proc/self/status), reset at the start
of each stage through /proc/self/clear_refs (Linux >= 4.0), so each stage reports its own peak; where the reset is
not possible (another OS, a locked-down /proc) the peak is the process's since it started
(`resource.getrusage`), and `peak_mb["per_stage"]` is false.  Timings never change an answer.
"""

from __future__ import annotations

import contextlib
import resource
import sys
import time

_STATUS, _CLEAR = "/proc/self/status", "/proc/self/clear_refs"


def _hwm_mb() -> float:
    """The resident high-water mark in MB (VmHWM; `ru_maxrss` where /proc is missing)."""
    try:
        with open(_STATUS) as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB on Linux, bytes on macOS
    return rss / (1024.0 * 1024.0) if sys.platform == "darwin" else rss / 1024.0


def reset_peak() -> bool:
    """Reset the high-water mark to the current resident set; False where the OS does not allow it."""
    try:
        with open(_CLEAR, "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def new_timings(**extra) -> dict:
    """An empty timings block: `stages` (wall s), `stages_cpu`, `methods`, `methods_cpu`, `peak_mb`."""
    return {"stages": {}, "stages_cpu": {}, "methods": {}, "methods_cpu": {},
            "peak_mb": {"stages": {}, "methods": {}, "run": 0.0, "per_stage": True}, **extra}


@contextlib.contextmanager
def stage(timings: dict, name: str, group: str = "stages", add: bool = False):
    """Measure the block as `name` of `group` (`stages` or `methods`); `add=True` adds to an earlier value (a stage
    made of several pieces, e.g. the evaluation after each method).  The record is written also when the block
    raises (an interrupted stage shows what it cost)."""
    peak = timings.setdefault("peak_mb", {"stages": {}, "methods": {}, "run": 0.0, "per_stage": True})
    if not reset_peak():
        peak["per_stage"] = False
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        yield
    finally:
        wall, cpu, mb = time.perf_counter() - t0, time.process_time() - c0, _hwm_mb()
        walls, cpus = timings.setdefault(group, {}), timings.setdefault(f"{group}_cpu", {})
        if add:
            walls[name] = (walls.get(name) or 0.0) + wall
            cpus[name] = (cpus.get(name) or 0.0) + cpu
            mb = max(mb, peak[group].get(name) or 0.0)
        else:
            walls[name], cpus[name] = wall, cpu
        peak[group][name] = mb
        peak["run"] = max(peak["run"], mb)


def close(timings: dict, t_start: float, c_start: float) -> None:
    """The run's totals: `total_s`, `total_cpu_s`, and `peak_mb["run"]` including the time between stages."""
    timings["total_s"] = time.perf_counter() - t_start
    timings["total_cpu_s"] = time.process_time() - c_start
    peak = timings.setdefault("peak_mb", {"stages": {}, "methods": {}, "run": 0.0, "per_stage": True})
    peak["run"] = max(peak.get("run") or 0.0, _hwm_mb())
