"""Gaussian / mixture maths against scipy, closed forms and Monte Carlo with standard errors."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from ps_solvers.distributions import (
    FLOOR_ABS,
    FLOOR_REL,
    Gaussian,
    GaussianMixture,
    kl_divergence,
    weighted_fit,
)
from ps_solvers.validation import check_told
from ps_solvers.weights import effective_sample_size, normalized_weights

COV3 = np.array([[0.5, 0.1, -0.2], [0.1, 0.3, 0.05], [-0.2, 0.05, 0.8]])
MEAN3 = np.array([0.3, -1.0, 2.0])


def _mixture():
    a = Gaussian.from_cov(np.array([1.0, -0.5]), np.array([[0.4, 0.1], [0.1, 0.2]]))
    b = Gaussian.from_cov(np.array([-2.0, 1.0]), np.array([[0.1, -0.05], [-0.05, 0.3]]))
    return GaussianMixture(np.array([0.3, 0.7]), (a, b)), a, b


def test_log_pdf_matches_scipy():
    g = Gaussian.from_cov(MEAN3, COV3)
    x = np.random.default_rng(1).normal(size=(7, 3))
    np.testing.assert_allclose(g.log_pdf(x), multivariate_normal(MEAN3, COV3).logpdf(x), rtol=1e-12)
    np.testing.assert_allclose(g.cov, COV3, atol=1e-15)


def test_sampling_moments_and_rng_determinism():
    g = Gaussian.from_cov(MEAN3, COV3)
    n = 200_000
    x = g.sample(np.random.default_rng(2), n)
    se = np.sqrt(np.diag(COV3) / n)
    assert np.all(np.abs(x.mean(axis=0) - MEAN3) < 5 * se)
    np.testing.assert_allclose(np.cov(x.T), COV3, atol=0.01)
    np.testing.assert_array_equal(
        g.sample(np.random.default_rng(3), 4), g.sample(np.random.default_rng(3), 4)
    )


def test_entropy_matches_scipy_and_monte_carlo():
    g = Gaussian.from_cov(MEAN3, COV3)
    assert g.entropy() == pytest.approx(multivariate_normal(MEAN3, COV3).entropy(), rel=1e-12)
    lp = g.log_pdf(g.sample(np.random.default_rng(4), 200_000))
    assert abs(-lp.mean() - g.entropy()) < 5 * lp.std() / np.sqrt(lp.size)


def test_kl_closed_form_1d_and_monte_carlo_3d():
    p = Gaussian(np.array([0.5]), np.array([[0.4]]))
    q = Gaussian(np.array([-1.0]), np.array([[1.3]]))
    s1, s2, m1, m2 = 0.4, 1.3, 0.5, -1.0
    exact = np.log(s2 / s1) + (s1**2 + (m1 - m2) ** 2) / (2 * s2**2) - 0.5
    assert kl_divergence(p, q) == pytest.approx(exact, rel=1e-12)
    assert kl_divergence(p, p) == 0.0
    p3 = Gaussian.from_cov(MEAN3, COV3)
    q3 = Gaussian.from_cov(np.zeros(3), np.diag([1.0, 0.5, 2.0]))
    x = p3.sample(np.random.default_rng(5), 200_000)
    diff = p3.log_pdf(x) - q3.log_pdf(x)
    assert abs(diff.mean() - kl_divergence(p3, q3)) < 5 * diff.std() / np.sqrt(diff.size)


def test_mixture_moments_against_monte_carlo():
    mix, a, b = _mixture()
    mean = 0.3 * a.mean + 0.7 * b.mean
    cov = sum(w * (c.cov + np.outer(c.mean - mean, c.mean - mean)) for w, c in ((0.3, a), (0.7, b)))
    np.testing.assert_allclose(mix.mean, mean, rtol=1e-14)
    np.testing.assert_allclose(mix.cov, cov, rtol=1e-14)
    mm = mix.moment_match()
    np.testing.assert_allclose(mm.cov, cov, rtol=1e-12)
    n = 200_000
    x = mix.sample(np.random.default_rng(6), n)
    assert np.all(np.abs(x.mean(axis=0) - mean) < 5 * np.sqrt(np.diag(cov) / n))
    dev = x - mean
    prods = dev[:, :, None] * dev[:, None, :]
    se = prods.std(axis=0) / np.sqrt(n)
    assert np.all(np.abs(prods.mean(axis=0) - cov) < 5 * se)


def test_mixture_log_pdf_matches_scipy_sum():
    mix, a, b = _mixture()
    x = np.random.default_rng(7).normal(size=(6, 2))
    ref = np.log(
        0.3 * multivariate_normal(a.mean, a.cov).pdf(x)
        + 0.7 * multivariate_normal(b.mean, b.cov).pdf(x)
    )
    np.testing.assert_allclose(mix.log_pdf(x), ref, rtol=1e-12)
    far = np.array([[60.0, -60.0]])  # both densities underflow to 0 in linear space
    assert np.isfinite(mix.log_pdf(far)).all()


@pytest.mark.parametrize("weights", [[0.5, 0.6], [-0.1, 1.1], [1.0]])
def test_mixture_rejects_bad_weights(weights):
    _, a, b = _mixture()
    with pytest.raises(ValueError, match="weights"):
        GaussianMixture(np.array(weights), (a, b))


def test_weighted_fit_equal_weights_is_sample_mean_and_unbiased_cov():
    x = np.random.default_rng(8).normal(size=(20, 3))
    for shift in (0.0, 1e23, -7.5):
        g = weighted_fit(x, np.full(20, shift))
        np.testing.assert_allclose(g.mean, x.mean(axis=0), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(g.cov, np.cov(x.T), rtol=1e-12)  # ddof = 1


def test_weighted_fit_hand_computed():
    x = np.array([[0.0, 1.0], [2.0, 0.0], [1.0, 1.0], [0.0, -1.0]])
    log_w = np.log(np.array([1.0, 2.0, 3.0, 4.0]))  # w = [0.1, 0.2, 0.3, 0.4]
    mean = np.array([0.2 * 2 + 0.3 * 1, 0.1 + 0.3 - 0.4])  # [0.7, 0.0]
    cov = np.zeros((2, 2))
    for w, row in zip([0.1, 0.2, 0.3, 0.4], x, strict=True):
        cov += w * np.outer(row - mean, row - mean)
    cov /= 1 - (0.1**2 + 0.2**2 + 0.3**2 + 0.4**2)  # unbiased: n_eff = 1 / 0.3 >= d + 1
    g = weighted_fit(x, log_w + 1000.0)  # exp(1000) overflows; the log-space fit does not
    np.testing.assert_allclose(g.mean, mean, atol=1e-12)
    np.testing.assert_allclose(g.cov, cov, rtol=1e-12)


def test_degenerate_fit_gets_documented_floor():
    x = np.array([[0.0, 1.0], [2.0, 0.0], [1.0, 1.0], [0.0, -1.0]])
    log_w = np.array([0.0, -1e24, -1e24, -1e24])  # all weight on sample 0, n_eff = 1 < d + 1
    w = normalized_weights(log_w)
    assert effective_sample_size(w) == 1.0
    g = weighted_fit(x, log_w)
    np.testing.assert_array_equal(g.mean, x[0])
    np.testing.assert_allclose(g.cov, np.diag(FLOOR_REL * x.var(axis=0) + FLOOR_ABS), rtol=1e-12)
    log_w = np.log([0.7, 0.1, 0.1, 0.1])  # n_eff = 1 / 0.52 < 3: capped factor (d+1)/d + floor
    w = normalized_weights(log_w)
    mean = w @ x
    cov = sum(wm * np.outer(row - mean, row - mean) for wm, row in zip(w, x, strict=True))
    floor = np.diag(FLOOR_REL * x.var(axis=0) + FLOOR_ABS)
    np.testing.assert_allclose(weighted_fit(x, log_w).cov, 1.5 * cov + floor, rtol=1e-12)
    same = weighted_fit(np.ones((5, 2)), np.zeros(5))  # zero spread: Cholesky jitter, still SPD
    assert np.all(np.linalg.eigvalsh(same.cov) > 0) and np.all(same.cov < 1e-10)


def test_non_finite_log_weights_raise():
    with pytest.raises(ValueError, match=r"indices \[1\]"):
        weighted_fit(np.zeros((3, 1)), np.array([0.0, np.inf, 1.0]))


def test_check_told_errors_name_problems():
    x = np.zeros((4, 2))
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        check_told(x, np.zeros(4), 3)
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        check_told(x, np.zeros(5), 2)
    with pytest.raises(ValueError, match=r"indices \[1, 3\]"):
        check_told(x, np.array([0.0, np.nan, 1.0, -np.inf]), 2)
    bad = x.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"non-finite samples at indices \[2\]"):
        check_told(bad, np.zeros(4), 2)
