"""PGPE: policy gradients with parameter-based exploration, with a normalized (fixed-length) step.

Sehnke, Osendorfer, Rueckstiess, Graves, Peters & Schmidhuber, "Parameter-exploring policy
gradients", Neural Networks 23(4), 2010, https://doi.org/10.1016/j.neunet.2009.12.004.
Diagonal Gaussian search distribution with parameters (mu, sigma). With d_m = theta_m - mu::

    g_m = [d_m / sigma^2, (d_m^2 - sigma^2) / sigma^3]    (grad log p(theta_m), 2 dim entries)
    b_j = mean_m(r_m g_mj^2) / mean_m(g_mj^2)           # Eq. (b): variance-optimal baseline
    grad = (1/M) sum_m g_m (r_m - b)                    # Eq. (grad), b per component j
    (mu, sigma) += sqrt(eta) grad / |grad|              # Eq. (step): Euclidean length sqrt(eta)

Symmetric sampling (``symmetric=True``, Sehnke et al. 2010): ``ask`` draws n/2 offsets
eps ~ N(0, diag sigma^2) and returns [mu + eps; mu - eps] (n must be even; ``tell`` expects that
order). In the plain-gradient form of Sehnke's estimator, each pair contributes
``eps / sigma^2 (r+ - r-) / 2`` to the mu gradient (no baseline needed) and
``(eps^2 - sigma^2) / sigma^3 ((r+ + r-) / 2 - b_j)`` to the sigma gradient, with the per-component
baseline of Eq. (b) computed on the pair means (Sehnke uses a moving average instead).

Before the gradient the returns are affinely rescaled to (r - mean r) / max|r - mean r|: the
baseline is affine-equivariant, so the step direction is unchanged, and 1e24 returns cannot
overflow. Sigma floor: each sigma_j is clipped from below at ``min_sigma_ratio`` times its
previous value (so it stays positive; the step is then shorter than sqrt(eta)). A zero gradient
(e.g. all returns equal) leaves the distribution unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ps_solvers.base import Algorithm, AskTell
from ps_solvers.diagnostics import Diagnostics, step_diagnostics
from ps_solvers.distributions import Gaussian
from ps_solvers.validation import require_positive_fields, shown


@dataclass(frozen=True)
class PGPEParams:
    """Hyperparameters of PGPE.

    Attributes:
        eta: Squared Euclidean length of each step in the joint (mu, sigma) space; > 0.
        symmetric: Use Sehnke's symmetric sampling (``ask`` then needs an even n).
        min_sigma_ratio: Floor on each sigma_j as a fraction of its previous value; in (0, 1).
        init_cov: Initial covariance c; sigma_0 = sqrt(c) in every coordinate; > 0.
    """

    eta: float = 0.1
    symmetric: bool = False
    min_sigma_ratio: float = 0.1
    init_cov: float = 0.05

    def __post_init__(self) -> None:
        require_positive_fields(self, "eta", "init_cov")
        if not isinstance(self.symmetric, (bool, np.bool_)):
            raise ValueError(f"symmetric must be a bool, got {shown(self.symmetric)}")
        require_positive_fields(self, "min_sigma_ratio")
        if self.min_sigma_ratio >= 1:
            raise ValueError(
                f"min_sigma_ratio must be in (0, 1), got {shown(self.min_sigma_ratio)}"
            )


@dataclass(frozen=True, eq=False)
class PGPEState:
    """Search state of PGPE.

    Attributes:
        mu: Mean, shape ``(dim,)``.
        sigma: Standard deviations, shape ``(dim,)``, positive.
        iteration: Number of completed updates.
        diagnostics: Search diagnostics of the last update (no weights: ess is None).
    """

    mu: np.ndarray
    sigma: np.ndarray
    iteration: int = 0
    diagnostics: Diagnostics = Diagnostics()

    @property
    def gaussian(self) -> Gaussian:
        """The search distribution N(mu, diag sigma^2) as a :class:`Gaussian`."""
        return Gaussian(self.mu, np.diag(self.sigma))


@dataclass(frozen=True, eq=False)
class PGPESearch:
    """The search distribution N(mu, diag sigma^2), sampled in mirrored pairs if symmetric.

    Attributes:
        mean: The mean mu, shape ``(dim,)``.
        sigma: Standard deviations, shape ``(dim,)``.
        symmetric: ``sample`` returns ``[mu + eps; mu - eps]`` (then n must be even).
    """

    mean: np.ndarray
    sigma: np.ndarray
    symmetric: bool

    @property
    def dim(self) -> int:
        """Dimension of the search space."""
        return self.mean.size

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` samples of N(mu, diag sigma^2) (``[mu + eps; mu - eps]`` if symmetric)."""
        mu = self.mean
        noise = Gaussian(np.zeros(mu.size), np.diag(self.sigma))
        if not self.symmetric:
            return mu + noise.sample(rng, n)
        if n % 2:
            raise ValueError(f"symmetric PGPE needs an even n, got {n}")
        eps = noise.sample(rng, n // 2)
        return np.vstack((mu + eps, mu - eps))


def _baselined(g: np.ndarray, r: np.ndarray) -> np.ndarray:
    """(1/M) sum_m g_m (r_m - b) with the per-component baseline of Eq. (b)."""
    g2 = g**2
    den = np.mean(g2, axis=0)
    b = np.mean(r[:, None] * g2, axis=0) / np.where(den > 0, den, 1.0)  # Eq. (b)
    return np.mean(g * (r[:, None] - b), axis=0)  # Eq. (grad)


def pgpe_gradient(
    state: PGPEState, samples: np.ndarray, returns: np.ndarray, symmetric: bool
) -> np.ndarray:
    """Estimated gradient of J with respect to (mu, sigma), shape ``(2 dim,)``."""
    mu, s = state.mu, state.sigma
    r = returns - np.mean(returns)
    spread = np.max(np.abs(r))
    r = r / spread if spread > 0 else r
    if not symmetric:
        dev = samples - mu
        g = np.hstack((dev / s**2, (dev**2 - s**2) / s**3))
        return _baselined(g, r)
    h = len(samples) // 2
    eps = samples[:h] - mu
    grad_mu = np.mean(eps / s**2 * (0.5 * (r[:h] - r[h:]))[:, None], axis=0)
    grad_sigma = _baselined((eps**2 - s**2) / s**3, 0.5 * (r[:h] + r[h:]))
    return np.concatenate((grad_mu, grad_sigma))


def _check_symmetric(state: PGPEState, samples: np.ndarray) -> None:
    """Raises ``ValueError`` unless samples are [mu + eps; mu - eps] as ``ask`` returns them."""
    h, odd = divmod(len(samples), 2)
    mirrored = 2 * state.mu - samples[h:]
    if odd or not np.allclose(samples[:h], mirrored, rtol=1e-9, atol=1e-12):
        raise ValueError("symmetric PGPE needs samples [mu + eps; mu - eps] as returned by ask")


def pgpe_search(state: PGPEState, params: PGPEParams) -> PGPESearch:
    """The search distribution N(mu, diag sigma^2) of ``state``."""
    return PGPESearch(state.mu, state.sigma, params.symmetric)


def pgpe_init(x0: Gaussian) -> PGPEState:
    """The state at x_0 = N(0, init_cov I): mu = 0, sigma = sqrt(init_cov) in every coordinate."""
    return PGPEState(x0.mean, np.diag(x0.chol).copy())


def pgpe_update(
    state: PGPEState, samples: np.ndarray, returns: np.ndarray, params: PGPEParams
) -> PGPEState:
    """One PGPE step of length sqrt(eta) (Eq. (step)) from samples and returns (maximized).

    Raises:
        ValueError: If ``params.symmetric`` and the samples are not the mirrored pairs
            ``[mu + eps; mu - eps]`` of :meth:`PGPESearch.sample`.
    """
    if params.symmetric:
        _check_symmetric(state, samples)
    grad = pgpe_gradient(state, samples, returns, params.symmetric)
    norm = np.linalg.norm(grad)
    step = np.sqrt(params.eta) * grad / norm if norm > 0 else np.zeros_like(grad)
    d = state.mu.size
    sigma = np.maximum(state.sigma + step[d:], params.min_sigma_ratio * state.sigma)
    new = replace(state, mu=state.mu + step[:d], sigma=sigma, iteration=state.iteration + 1)
    return replace(new, diagnostics=step_diagnostics(new.gaussian, state.gaussian))


class PGPE(AskTell[PGPEParams, PGPEState]):
    """PGPE behind the ask/tell interface of :class:`ps_solvers.base.Solver`."""

    name = "PGPE"
    algorithm = Algorithm(PGPEParams, pgpe_init, pgpe_update, pgpe_search)
