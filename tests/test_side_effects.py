"""Library calls leave the caller's process as they found it: torch's thread count (the oracle and the neural
certificate hold one thread inside their work and restore it) and matplotlib (no backend switch, no rcParams
change, no pyplot figure: inline plots in notebooks keep working)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import torch


@pytest.fixture
def two_threads():
    old = torch.get_num_threads()
    torch.set_num_threads(2)
    yield 2
    torch.set_num_threads(old)


def test_the_oracle_restores_the_thread_count(cases, two_threads, monkeypatch):
    import certroa.oracle.simulation as simulation
    from certroa.oracle import SimulationOracle

    inside, integrate = [], simulation.integrate

    def spy(*args, **kwargs):
        inside.append(torch.get_num_threads())
        return integrate(*args, **kwargs)

    monkeypatch.setattr(simulation, "integrate", spy)
    res = SimulationOracle(cases["case1"]).label(np.full((4, 2), 0.1))
    assert res.labels.shape == (4,) and inside == [1]  # one thread inside the chunk
    assert torch.get_num_threads() == two_threads


def test_certify_neural_restores_the_thread_count(cases, two_threads, monkeypatch):
    import certroa.certificates.neural.certify as certify

    inside, real = [], certify._certify

    def spy(*args, **kwargs):
        inside.append(torch.get_num_threads())
        return real(*args, **kwargs)

    monkeypatch.setattr(certify, "_certify", spy)
    region = certify.certify_neural(cases["case1"], R=0.3, training="lyapunov", widths=(4,), steps=10, warm_steps=10,
                                    samples=128,
                                    sphere_samples=32, cegis_rounds=0, levels=1, verify_max_cells=2_000,
                                    exclusion="sep", falsify_samples=500, sphere_cells=2_000, progress=False)
    assert region.n == 2 and inside == [1]
    assert torch.get_num_threads() == two_threads


@pytest.mark.slow
def test_plots_touch_no_global_matplotlib_state(tmp_path):
    code = textwrap.dedent(f"""
        import matplotlib
        matplotlib.use("svg")
        before = {{k: repr(v) for k, v in matplotlib.rcParams.items()}}
        import certroa.evaluation.plots as plots
        import certroa.pipeline.figures  # noqa: F401
        from pathlib import Path
        path = Path({str(tmp_path / "bars.png")!r})
        fig = plots.plot_case_bars({{"case1": {{"lqr": 1.0, "proposed": 2.0}}}}, path)
        assert fig.axes and path.exists() and path.stat().st_size > 1000
        import matplotlib.pyplot as plt
        assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
        after = {{k: repr(v) for k, v in matplotlib.rcParams.items()}}
        assert after == before, {{k: (before[k], after[k]) for k in before if before[k] != after[k]}}
        assert plt.get_fignums() == []
        print("ok")
    """)
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
