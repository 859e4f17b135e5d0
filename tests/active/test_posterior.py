"""GPPosterior: ARD kernel, exact and projected (SGPR) posteriors against closed forms, cell bounds vs sampling."""

import numpy as np
import pytest

from certroa.active import GPPosterior

LS = np.array([0.25, 0.6, 0.4])


def _k(A, B, s2, ls):
    return s2 * np.exp(-0.5 * np.sum(((A[:, None] - B[None]) / ls) ** 2, -1))


def _data(rng, m=150):
    X = rng.uniform(-1, 1, (m, 3))
    return X, (np.linalg.norm(X * [1, 0.5, 0.8], axis=1) < 0.7).astype(float)


def test_sparse_posterior_matches_projected_process_formula(rng):
    X, y = _data(rng)
    Z = X[::3]
    s2, alpha = 0.4, 1e-3
    post = GPPosterior.from_sparse(X, y, Z, s2, LS, alpha)
    Kzz = _k(Z, Z, s2, LS) + 1e-6 * s2 * np.eye(len(Z))
    Kzx = _k(Z, X, s2, LS)
    Sigma = np.linalg.inv(Kzz + Kzx @ Kzx.T / alpha)
    Q = rng.uniform(-1, 1, (9, 3))
    kq = _k(Q, Z, s2, LS)
    mu = kq @ Sigma @ Kzx @ y / alpha
    var = s2 - np.einsum("ij,jk,ik->i", kq, np.linalg.inv(Kzz) - Sigma, kq)
    m, sd = post.mean_std(Q)
    np.testing.assert_allclose(m, mu, atol=1e-6)
    np.testing.assert_allclose(sd, np.sqrt(np.clip(var, 0, None)), atol=1e-5)
    np.testing.assert_allclose(post.mean(Q), m, atol=1e-12)


def test_sparse_with_every_point_inducing_is_the_exact_posterior(rng):
    X, y = _data(rng, 60)
    ex = GPPosterior.from_data(X, y, 0.4, LS, 1e-2)
    sp = GPPosterior.from_sparse(X, y, X, 0.4, LS, 1e-2)
    Q = rng.uniform(-1, 1, (20, 3))
    for a, b in zip(ex.mean_std(Q), sp.mean_std(Q), strict=True):
        np.testing.assert_allclose(a, b, atol=2e-4)


@pytest.mark.parametrize("kind", ["exact", "sparse"])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_ard_cell_bounds_enclose_sampled_values(rng, kind, k):
    X, y = _data(rng)
    post = (GPPosterior.from_data(X, y, 0.4, LS, 1e-4) if kind == "exact"
            else GPPosterior.from_sparse(X, y, X[::2], 0.4, LS, 1e-4))
    m, r = 30, 0.02
    C = rng.uniform(-0.8, 0.8, (m, 3))
    B = np.linalg.qr(rng.standard_normal((m, 3, 3)))[0][:, :, :k]  # one random orthonormal basis per cell
    lo, hi = post.cell_bounds(C, r, 3.0, basis=B)
    H = rng.standard_normal((m, 300, k))
    H *= r * rng.uniform(0, 1, (m, 300, 1)) ** (1 / k) / np.linalg.norm(H, axis=-1, keepdims=True)
    pts = C[:, None] + np.einsum("mnk,msk->msn", B, H)
    vals = post.lcb(pts.reshape(-1, 3), 3.0).reshape(m, 300)
    assert np.all(vals >= lo[:, None]) and np.all(vals <= hi[:, None])
    assert np.mean(hi - lo) < 1.0  # and they are not vacuous (the LCB ranges over 2 beta sqrt(s2) = 3.8 a priori)


def test_saved_arrays_rebuild_the_same_posterior(rng):
    X, y = _data(rng, 80)
    for post in (GPPosterior.from_data(X, y, 0.3, LS, 1e-3), GPPosterior.from_sparse(X, y, X[:30], 0.3, LS, 1e-3)):
        back = GPPosterior.from_saved(post.params(), post.arrays())
        Q = rng.uniform(-1, 1, (10, 3))
        np.testing.assert_array_equal(back.mean_std(Q)[1], post.mean_std(Q)[1])


def test_prediction_kernel_matches_the_direct_formula_at_far_and_coincident_states(rng):
    """`mean` / `mean_std` use the GEMM form of the kernel (`_cross_kernel`): it must equal the direct
    `s2 exp(-|x - z|^2 / 2l^2)` to round-off, never exceed s2 at a data point (the clamped exponent: without the
    clamp the cancellation can give exp(+1e-14)), and give the same predictions at states far from every centre
    (large norms, where the cancellation is largest)."""
    import torch

    from certroa.active.posterior import _cross_kernel, _kernel

    X, y = _data(rng)
    s2 = 0.4
    post = GPPosterior.from_data(X, y, s2, LS, 1e-3)
    Q = np.vstack([X[:20], rng.uniform(-1, 1, (30, 3)), 40.0 + rng.uniform(-1, 1, (5, 3))])
    Qs, Zs = torch.as_tensor(Q / LS), torch.as_tensor(X / LS)
    K = _cross_kernel(Qs, Zs, Zs.square().sum(1).mul(-0.5), s2).numpy()
    np.testing.assert_allclose(K, _k(Q, X, s2, LS), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(K, _kernel(Qs, Zs, s2).numpy(), rtol=1e-12, atol=1e-14)
    assert K.max() <= s2  # coincident states: exactly s2 at most
    mu_direct = _k(Q, X, s2, LS) @ post.a
    np.testing.assert_allclose(post.mean(Q), mu_direct, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(post.mean_std(Q)[0], mu_direct, rtol=1e-10, atol=1e-12)
