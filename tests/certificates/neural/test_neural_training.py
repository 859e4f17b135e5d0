"""Training: seeded and reproducible, curve recorded, warm start fits the quadratic, loss goes down."""

import numpy as np

from certroa.certificates.neural import NetworkArrays, NeuralSettings, Trainer
from certroa.certificates.neural.train import ball_samples, falsify
from certroa.certificates.sep_neighbourhood import lyapunov_matrix


def _trainer(system, seed=0, **kw):
    kw = {"R": 0.5, "widths": (8, 8), "samples": 1024, "sphere_samples": 256, "steps": 120, "warm_steps": 150, **kw}
    s = NeuralSettings.from_system(system, seed=seed, **kw)
    return Trainer(system, s, lyapunov_matrix(system.A, np.eye(system.n)), progress=False)


def test_seeded_training_is_reproducible_and_logged(cases, tmp_path):
    system = cases["case1"]
    a, b, c = _trainer(system, 0), _trainer(system, 0), _trainer(system, 1)
    for t in (a, b, c):
        t.train()
    wa, wb, wc = (t.net.arrays().Ws[0] for t in (a, b, c))
    assert np.array_equal(wa, wb) and not np.allclose(wa, wc)
    rows = a.log.rows
    assert rows[-1]["step"] == 120 and len(rows) >= 5
    a.log.save(tmp_path / "curve.npz")
    curve = np.load(tmp_path / "curve.npz")
    assert set(curve.files) >= {"step", "loss", "violations", "outside", "level"}
    assert np.mean(curve["loss"][-3:]) < curve["loss"][0]


def test_warm_start_fits_the_quadratic(cases):
    system = cases["case2"]
    t = _trainer(system)
    P = lyapunov_matrix(system.A, np.eye(system.n))
    X = ball_samples(np.random.default_rng(0), 2000, system.n, t.s.R)
    q = np.einsum("mi,ij,mj->m", X, P, X)
    v = t.net.arrays().value(X)
    # fitted up to scale: V / q nearly constant on the ball
    ratio = v / q
    assert np.std(ratio) / np.mean(ratio) < 0.25


def test_falsify_finds_violations_of_a_bad_candidate(cases):
    system = cases["case1"]
    net = _trainer(system, warm_steps=0).net.arrays()
    # zero output layer: V = eps ||x||^2, whose Lie derivative 2 eps x.f(x) is positive where x1 x2 > 0, x2 ~ 0
    net = NetworkArrays(net.Ws[:-1] + (0 * net.Ws[-1],), net.bs, net.eps)
    rng = np.random.default_rng(0)
    bad = falsify(net, system, c=np.inf, R=0.5, rng=rng, m=20_000)
    assert bad.shape[0] > 0
    vdot = np.einsum("mi,mi->m", net.grad(bad), system.f(bad))
    assert np.all(vdot >= 0) and np.all(np.linalg.norm(bad, axis=1) <= 0.5 + 1e-12)
