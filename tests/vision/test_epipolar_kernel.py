"""The planar estimator's compiled loops (visnav_cli/vision/epipolar_kernel.py) against the general
numpy forms they specialise: the null vector, the symmetric residual of ``epipolar._residuals``,
the MSAC winner of scoring every hypothesis (or scanned azimuth) in full, and Gauss-Newton's normal equations against
finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visnav_cli.vision import epipolar, epipolar_kernel

pytestmark = pytest.mark.numeric  # compiled float64 loops: their last bits need not be numpy's

seeds = st.integers(0, 2**32 - 1)


def _matches(rng: np.random.Generator, n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Noisy bearings (xc, xt) of points ahead, the current camera 0.3-1 m behind the key, turned."""
    p_target = rng.uniform([-4.0, -1.0, 1.0], [4.0, 1.0, 8.0], (n, 3))
    phi, t = rng.uniform(-0.4, 0.4), np.array([rng.uniform(-0.5, 0.5), 0.0, -rng.uniform(0.3, 1.0)])
    c, s = np.cos(phi), np.sin(phi)
    p_current = (p_target - t) @ np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    xc, xt = (p / np.linalg.norm(p, axis=1, keepdims=True) for p in (p_current, p_target))
    xc = xc + rng.normal(0.0, 1e-3, xc.shape)
    return xc / np.linalg.norm(xc, axis=1, keepdims=True), xt


def _terms(xc: np.ndarray, xt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    model = epipolar._PlanarModel(xc, xt)
    return model.design, model._quad_t, model._quad_c


def _numpy_residuals(xc: np.ndarray, xt: np.ndarray, entries: np.ndarray) -> np.ndarray:
    """(N,) symmetric residuals of the planar E of entries (a, b, c, d), by the general numpy code."""
    E = np.zeros(9)
    E[[1, 3, 5, 7]] = entries
    return epipolar._residuals(epipolar._terms(xc, xt), E.reshape(1, 3, 3))[:, 0]


@settings(max_examples=50, deadline=None)
@given(seeds)
def test_the_null_vector_is_the_rows_null_space(seed):
    rows = np.random.default_rng(seed).normal(size=(3, 4))
    v = np.empty(4)
    assert epipolar_kernel._null_vector(rows, v) > 0.0
    np.testing.assert_allclose(rows @ v, 0.0, atol=1e-12)
    assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-12)
    assert epipolar_kernel._null_vector(np.vstack([rows[:2], rows[:1]]), v) == 0.0  # rank 2: none


@settings(max_examples=30, deadline=None)
@given(seeds)
def test_the_residuals_are_the_general_residuals_of_the_planar_E(seed):
    rng = np.random.default_rng(seed)
    xc, xt = _matches(rng)
    entries = rng.normal(size=4)
    np.testing.assert_allclose(
        epipolar_kernel.residuals(*_terms(xc, xt), entries), _numpy_residuals(xc, xt, entries), rtol=1e-9, atol=1e-15
    )


@settings(max_examples=30, deadline=None)
@given(seeds)
def test_the_best_hypothesis_is_the_full_msac_winner(seed):
    rng = np.random.default_rng(seed)
    xc, xt = _matches(rng)
    xt[:15] = xt[rng.permutation(15)]  # outliers
    terms, samples, limit = _terms(xc, xt), epipolar._sample_subsets(len(xc), 3, 40, rng), 0.01
    entries = np.empty(4)
    best_cost = epipolar_kernel.best_hypothesis(*terms, samples, limit, np.inf, entries)
    costs = []
    for sample in samples:
        v = np.linalg.svd(terms[0][sample])[2][-1]  # the rows' null vector by SVD
        costs.append(np.sum(np.minimum(_numpy_residuals(xc, xt, v), limit) ** 2))
    assert best_cost == pytest.approx(min(costs), rel=1e-9)
    np.testing.assert_allclose(np.abs(entries), np.abs(np.linalg.svd(terms[0][samples[np.argmin(costs)]])[2][-1]))
    untouched = np.full(4, 7.0)
    assert epipolar_kernel.best_hypothesis(*terms, samples, limit, 0.5 * min(costs), untouched) == 0.5 * min(costs)
    assert (untouched == 7.0).all()  # nothing beat the cost given


@settings(max_examples=30, deadline=None)
@given(seeds, st.floats(-0.5, 0.5))
def test_the_best_azimuth_is_the_full_msac_winner_of_the_scan(seed, phi):
    rng = np.random.default_rng(seed)
    xc, xt = _matches(rng)
    terms, limit, n = _terms(xc, xt), 0.01, 36
    entries = np.empty(4)
    best_cost = epipolar_kernel.best_azimuth(*terms, phi, n, limit, np.inf, entries)
    candidates = [epipolar_kernel.planar_entries(np.pi * k / n, phi)[0] for k in range(n)]
    candidates = [v / np.linalg.norm(v) for v in candidates]
    costs = [np.sum(np.minimum(_numpy_residuals(xc, xt, v), limit) ** 2) for v in candidates]
    assert best_cost == pytest.approx(min(costs), rel=1e-9)
    np.testing.assert_allclose(entries, candidates[int(np.argmin(costs))], rtol=1e-12)
    untouched = np.full(4, 7.0)
    assert epipolar_kernel.best_azimuth(*terms, phi, n, limit, 0.5 * min(costs), untouched) == 0.5 * min(costs)
    assert (untouched == 7.0).all()


@settings(max_examples=30, deadline=None)
@given(seeds, st.floats(-1.5, 1.5), st.floats(-0.5, 0.5))
def test_the_normal_equations_are_gauss_newtons_of_the_signed_residual(seed, theta, phi):
    xc, xt = _matches(np.random.default_rng(seed))
    terms = _terms(xc, xt)

    def signed(angles: np.ndarray) -> np.ndarray:  # alg (1 / |E xt| + 1 / |E^T xc|) / 2
        entries = epipolar_kernel.planar_entries(*angles)[0]
        alg = terms[0] @ entries
        return np.sign(alg) * _numpy_residuals(xc, xt, entries)

    step = 1e-6
    jac = np.stack(
        [
            (signed(np.array([theta, phi]) + d) - signed(np.array([theta, phi]) - d)) / (2 * step)
            for d in step * np.eye(2)
        ],
        axis=1,
    )
    r = signed(np.array([theta, phi]))
    jtj00, jtj01, jtj11, jtr0, jtr1, rr = epipolar_kernel._normal_equations(*terms, theta, phi)
    scale = np.abs(jac).max() ** 2 * len(r)
    np.testing.assert_allclose([jtj00, jtj01, jtj11], (jac.T @ jac)[[0, 0, 1], [0, 1, 1]], atol=1e-6 * scale)
    np.testing.assert_allclose([jtr0, jtr1], jac.T @ r, atol=1e-6 * scale)
    assert rr == pytest.approx(r @ r, rel=1e-12)


@settings(max_examples=20, deadline=None)
@given(seeds)
def test_gauss_newton_lowers_the_linear_refits_cost_to_the_noise(seed):
    xc, xt = _matches(np.random.default_rng(seed))
    model = epipolar._PlanarModel(xc, xt)
    linear = epipolar._refit(model.design, "planar")
    refined = model.refine(np.ones(len(xc), bool), linear)
    r_linear, r_refined = model.residuals(linear), model.residuals(refined)
    assert r_refined @ r_refined <= r_linear @ r_linear
    assert np.sqrt(np.mean(r_refined**2)) < 1.5e-3  # 1 mrad of noise on one view's bearings
