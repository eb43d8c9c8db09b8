"""Search distributions: a full-covariance Gaussian and a Gaussian mixture, in plain numpy.

All exponentiated weights are handled in log space (SciPy's ``logsumexp``, bit for bit:
:mod:`ps_solvers.logsumexp`), so returns of any finite magnitude (1e24 from unstable LQR gains)
never overflow.

Weighted fit (:func:`weighted_fit`): from log-weights ``l_m`` the self-normalized weights are
``w_m = exp(l_m - logsumexp(l))`` and the fit is the weighted mean and the *unbiased*
(reliability-weights, ``ddof=1``-like) weighted covariance::

    mu = sum_m w_m theta_m,    Sigma = sum_m w_m (theta_m - mu)(theta_m - mu)^T / (1 - sum_m w_m^2)

With equal weights this is the sample mean and ``np.cov(samples.T)`` (ddof=1). The factor
1 / (1 - sum w^2) = n_eff / (n_eff - 1), with Kish's effective sample size
n_eff = 1 / sum w^2, removes the shrinkage of the plain (ddof=0) moment match, which would
otherwise shrink the search covariance by about (1 - 1/n_eff) every iteration even when all
returns are equal.

Covariance floor: a fit is degenerate when n_eff < d + 1. Then the factor is capped at its value
(d + 1) / d at n_eff = d + 1, and ``FLOOR_REL * diag(var(samples))`` (the unweighted
per-coordinate spread of the samples, i.e. of the sampling distribution) plus
``FLOOR_ABS * I`` is added, so a fit on a single sample keeps 1% of the search variance instead of
collapsing. Any covariance is symmetrized, and if its Cholesky factorization still fails
(round-off) a jitter ``1e-12 * mean(diag) * 10^i * I`` (i = 0..8) is added.

Diagonal fit (``diagonal=True``, the solvers' ``covariance="diagonal"``, this project's
extension): only the per-coordinate variances ``factor * sum_m w_m (theta_mj - mu_j)^2``, with
the same factor, the same degeneracy test n_eff < d + 1 and the same floor.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ps_solvers.logsumexp import logsumexp
from ps_solvers.weights import effective_sample_size, normalized_weights

FLOOR_REL = 1e-2  # fraction of the samples' per-coordinate variance added to degenerate fits
FLOOR_ABS = 1e-12  # absolute variance added to degenerate fits (all samples identical)
_LOG_2PI = np.log(2.0 * np.pi)
COVARIANCES = ("full", "diagonal")
"""Allowed values of the solvers' ``covariance`` hyperparameter (``diagonal=`` of the fits)."""


def cholesky_psd(cov: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor of the symmetrized ``cov``, adding a jitter if round-off needs it."""
    cov = 0.5 * (cov + cov.T)
    scale = max(float(np.mean(np.diag(cov))), FLOOR_ABS)
    for i in range(-1, 9):
        jitter = 0.0 if i < 0 else 1e-12 * scale * 10.0**i
        try:
            return np.linalg.cholesky(cov + jitter * np.eye(len(cov)))
        except np.linalg.LinAlgError:
            continue
    raise ValueError("covariance is not positive definite, even after adding a jitter")


@dataclass(frozen=True, eq=False)
class Gaussian:
    """Multivariate normal N(mean, chol chol^T).

    Attributes:
        mean: Mean, shape ``(d,)``.
        chol: Lower-triangular Cholesky factor of the covariance, shape ``(d, d)``, positive
            diagonal.
    """

    mean: np.ndarray
    chol: np.ndarray

    @classmethod
    def from_cov(cls, mean: np.ndarray, cov: np.ndarray) -> Gaussian:
        """Gaussian from a mean and a (symmetric positive definite) covariance matrix."""
        mean = np.asarray(mean, dtype=np.float64)
        cov = np.asarray(cov, dtype=np.float64)
        if mean.ndim != 1 or cov.shape != (mean.size, mean.size):
            raise ValueError(f"need mean (d,) and cov (d, d), got {mean.shape}, {cov.shape}")
        return cls(mean, cholesky_psd(cov))

    @classmethod
    def isotropic(cls, dim: int, variance: float) -> Gaussian:
        """N(0, variance * I) in ``dim`` dimensions."""
        return cls(np.zeros(dim), np.sqrt(variance) * np.eye(dim))

    @property
    def dim(self) -> int:
        """Dimension d."""
        return self.mean.size

    @property
    def cov(self) -> np.ndarray:
        """Covariance matrix, shape ``(d, d)``."""
        return self.chol @ self.chol.T

    @functools.cached_property
    def chol_inv(self) -> np.ndarray:
        """Inverse of the Cholesky factor (lower triangular), computed once per Gaussian.

        numpy's LAPACK rather than ``scipy.linalg.solve_triangular`` on every call: on a loaded
        machine with multithreaded BLAS the small scipy calls cost milliseconds each.
        """
        return np.tril(np.linalg.inv(self.chol))

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws ``mean + chol z`` with ``z ~ N(0, I)`` from ``rng``, shape ``(n, d)``."""
        return self.mean + rng.standard_normal((n, self.dim)) @ self.chol.T

    def log_pdf(self, x: np.ndarray) -> np.ndarray:
        """Log-density at the rows of ``x`` (shape ``(n, d)``), shape ``(n,)``."""
        u = (np.atleast_2d(x) - self.mean) @ self.chol_inv.T  # rows L^-1 (x - mean)
        half_logdet = np.sum(np.log(np.diag(self.chol)))
        return -0.5 * np.sum(u**2, axis=1) - half_logdet - 0.5 * self.dim * _LOG_2PI

    def entropy(self) -> float:
        """Differential entropy ``0.5 log det(2 pi e Sigma)`` in nats."""
        return float(0.5 * self.dim * (1.0 + _LOG_2PI) + np.sum(np.log(np.diag(self.chol))))

    @property
    def log_std(self) -> float:
        """Mean log standard deviation ``log det(Sigma) / (2 d)`` (``log(c) / 2`` for c I)."""
        return float(np.mean(np.log(np.diag(self.chol))))

    def moment_match(self, diagonal: bool = False) -> Gaussian:
        """The Gaussian itself, or with ``diagonal`` its per-coordinate variances only."""
        return diagonal_part(self) if diagonal else self


def diagonal_part(g: Gaussian) -> Gaussian:
    """N(mean, diag(Sigma)): the diagonal Gaussian closest to ``g`` in KL(g || .)."""
    return Gaussian(g.mean, cholesky_psd(np.diag(np.diag(g.cov))))


def kl_divergence(p: Gaussian, q: Gaussian) -> float:
    """KL(p || q) of two Gaussians in nats (closed form, via Cholesky factors).

    ``0.5 [tr(Sq^-1 Sp) + (mq - mp)^T Sq^-1 (mq - mp) - d + log det Sq - log det Sp]``.
    """
    a = q.chol_inv @ p.chol  # Lq^-1 Lp: tr(Sq^-1 Sp) = |a|_F^2
    b = q.chol_inv @ (q.mean - p.mean)
    logdet = 2.0 * np.sum(np.log(np.diag(q.chol)) - np.log(np.diag(p.chol)))
    return float(max(0.5 * (np.sum(a**2) + b @ b - p.dim + logdet), 0.0))


def weighted_fit(samples: np.ndarray, log_weights: np.ndarray, diagonal: bool = False) -> Gaussian:
    """Gaussian fit of ``samples`` (n, d) under the self-normalized weights ``exp(log_weights)``.

    See the module docstring for the unbiased-covariance convention, the covariance floor and
    the ``diagonal`` fit (per-coordinate variances only, same factor and floor).
    """
    w = normalized_weights(log_weights)
    mean = w @ samples
    dev = samples - mean
    d = samples.shape[1]
    n_eff = effective_sample_size(w)
    factor = n_eff / (n_eff - 1.0) if n_eff >= d + 1 else (d + 1.0) / d
    if diagonal:
        cov = np.diag(factor * (w @ dev**2))
    else:
        cov = factor * ((dev * w[:, None]).T @ dev)
    if n_eff < d + 1:
        cov = cov + np.diag(FLOOR_REL * np.var(samples, axis=0) + FLOOR_ABS)
    return Gaussian(mean, cholesky_psd(cov))


@dataclass(frozen=True, eq=False)
class GaussianMixture:
    """Finite mixture ``sum_k weights[k] N_k``.

    Attributes:
        weights: Mixture weights, shape ``(K,)``, non-negative, summing to 1.
        components: The K Gaussian components (same dimension).
    """

    weights: np.ndarray
    components: tuple[Gaussian, ...]

    def __post_init__(self) -> None:
        w = np.asarray(self.weights, dtype=np.float64)
        if w.shape != (len(self.components),) or np.any(w < 0) or abs(w.sum() - 1) > 1e-12:
            raise ValueError(f"mixture weights must be K={len(self.components)} probabilities")
        object.__setattr__(self, "weights", w)

    @property
    def dim(self) -> int:
        """Dimension d."""
        return self.components[0].dim

    @property
    def mean(self) -> np.ndarray:
        """Exact mixture mean ``sum_k w_k mu_k``."""
        return self.weights @ np.stack([c.mean for c in self.components])

    @property
    def cov(self) -> np.ndarray:
        """Exact mixture covariance ``sum_k w_k (Sigma_k + (mu_k - mu)(mu_k - mu)^T)``."""
        mu = self.mean
        cov = np.zeros((self.dim, self.dim))
        for w, c in zip(self.weights, self.components, strict=True):
            dev = c.mean - mu
            cov += w * (c.cov + np.outer(dev, dev))
        return cov

    def moment_match(self, diagonal: bool = False) -> Gaussian:
        """The Gaussian with the mixture's exact mean and covariance (its diagonal if asked)."""
        matched = Gaussian(self.mean, cholesky_psd(self.cov))
        return diagonal_part(matched) if diagonal else matched

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws: a component label per draw, then ``mu_k + L_k z``, shape ``(n, d)``."""
        labels = rng.choice(len(self.components), size=n, p=self.weights)
        z = rng.standard_normal((n, self.dim))
        out = np.empty((n, self.dim))
        for k, c in enumerate(self.components):
            mask = labels == k
            out[mask] = c.mean + z[mask] @ c.chol.T
        return out

    def log_pdf(self, x: np.ndarray) -> np.ndarray:
        """Log-density ``logsumexp_k (log w_k + log N_k(x))`` at the rows of ``x``."""
        with np.errstate(divide="ignore"):  # a zero weight contributes log 0 = -inf, fine
            log_w = np.log(self.weights)
        terms = np.stack([lw + c.log_pdf(x) for lw, c in zip(log_w, self.components, strict=True)])
        return logsumexp(terms, axis=0)
