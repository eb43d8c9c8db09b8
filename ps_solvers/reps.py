"""Episodic REPS: relative entropy policy search with a KL bound on the sample weights.

Peters, Muelling & Altun, "Relative Entropy Policy Search", AAAI 2010,
https://doi.org/10.1609/aaai.v24i1.7727; episodic form as in Deisenroth, Neumann & Peters,
"A Survey on Policy Search for Robotics", 2013, Sec. 2.4.2, https://doi.org/10.1561/2300000021.
Maximize sum_m p_m r_m subject to KL(p || uniform) <= epsilon; the temperature eta* minimizes
the convex dual (r_max = max_m r_m subtracted for stability)::

    g(eta)  = eta eps + eta log((1/M) sum_m exp(a_m / eta)) + r_max,  a = r - r_max  # Eq. (dual)
    g'(eta) = eps + log((1/M) sum_m exp(a_m / eta)) - sum_m w_m a_m / eta           # Eq. (grad)
    log w_m = a_m / eta*                                          -> weighted fit  # Eq. (w)

with w the normalized weights. g'(eta) = eps - KL(w || uniform), so at an interior optimum the
achieved KL equals eps; if eps >= log(M / #maximizers) the bound is inactive and eta* hits its
lower limit (weights on the best samples, KL < eps).

Numerics: the dual is minimized with scipy's L-BFGS-B and its analytic gradient over
u = log(eta / s), where s = max(r) - min(r) scales returns to a unit range (g(eta) = s
g_1(eta / s) + r_max, so the minimizer is unchanged), with bounds u in [log 1e-8, log 1e8]. This
makes the solve scale-free (returns of 1e24 work) and keeps eta > 0. If all returns are equal,
eta* = inf and the weights are uniform.

Option (this project's extension, not the source's): ``covariance="diagonal"`` fits
per-coordinate variances only (the source leaves full vs diagonal open; MushroomRL offers both,
see :mod:`ps_solvers.distributions`). The KL bound already makes REPS's weights scale-free, so it
has no ``returns`` option.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize

from ps_solvers.base import Algorithm, AskTell
from ps_solvers.diagnostics import Diagnostics, step_diagnostics
from ps_solvers.distributions import COVARIANCES, Gaussian, weighted_fit
from ps_solvers.logsumexp import logsumexp
from ps_solvers.validation import require_choice, require_positive_fields
from ps_solvers.weights import log_weights_ess

_LOG_ETA_BOUNDS = (np.log(1e-8), np.log(1e8))  # on eta / (max r - min r)


@dataclass(frozen=True)
class REPSParams:
    """Hyperparameters of episodic REPS.

    Attributes:
        epsilon: KL bound between the sample weights and uniform weights, in nats; > 0.
        init_cov: Initial covariance c of N(0, c I); > 0.
        covariance: ``"full"`` or ``"diagonal"`` fitted covariance (extension; the source's
            reading is open).
    """

    epsilon: float = 0.5
    init_cov: float = 0.05
    covariance: str = "full"

    def __post_init__(self) -> None:
        require_positive_fields(self, "epsilon", "init_cov")
        require_choice("covariance", self.covariance, COVARIANCES)


def reps_dual(log_eta: float, a: np.ndarray, epsilon: float) -> tuple[float, float]:
    """Dual g(eta) - r_max and its derivative with respect to log eta, for ``a = r - r_max``."""
    eta = float(np.exp(np.ravel(log_eta)[0]))
    z = a / eta
    total = logsumexp(z)
    lse = total - np.log(a.size)
    w = np.exp(z - total)
    value = eta * epsilon + eta * lse  # Eq. (dual)
    grad = epsilon + lse - w @ z  # Eq. (grad)
    return float(value), float(eta * grad)  # chain rule d/d(log eta)


def solve_temperature(returns: np.ndarray, epsilon: float) -> float:
    """eta* minimizing the REPS dual for ``returns``, in return units (inf if all equal)."""
    scale = float(np.max(returns) - np.min(returns))
    if scale == 0.0:
        return float("inf")
    a = (returns - np.max(returns)) / scale
    guess = np.clip(np.log(np.std(a) / np.sqrt(2.0 * epsilon)), *_LOG_ETA_BOUNDS)
    res = minimize(
        reps_dual,
        x0=np.array([guess]),
        args=(a, epsilon),
        jac=True,
        method="L-BFGS-B",
        bounds=[_LOG_ETA_BOUNDS],
        options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 500},
    )
    return scale * float(np.exp(res.x[0]))


def weights_kl(log_weights: np.ndarray) -> float:
    """KL(w || uniform) = sum_m w_m log(M w_m) of the normalized ``exp(log_weights)``."""
    shifted = log_weights - np.max(log_weights)
    log_w = shifted - logsumexp(shifted)
    return float(np.exp(log_w) @ (log_w + np.log(log_w.size)))


@dataclass(frozen=True)
class REPSState:
    """Search state of REPS.

    Attributes:
        dist: Current Gaussian search distribution.
        eta: Temperature eta* of the last update, in return units (nan before the first).
        kl: Achieved KL(w || uniform) of the last update's weights, in nats (nan before).
        iteration: Number of completed updates.
        diagnostics: Search diagnostics of the last update (ess: of the weights of Eq. (w)).
    """

    dist: Gaussian
    eta: float = float("nan")
    kl: float = float("nan")
    iteration: int = 0
    diagnostics: Diagnostics = Diagnostics()


def reps_update(
    state: REPSState, samples: np.ndarray, returns: np.ndarray, params: REPSParams
) -> REPSState:
    """One episodic REPS step from samples of ``state.dist`` and their returns (maximized)."""
    eta = solve_temperature(returns, params.epsilon)
    log_w = (returns - np.max(returns)) / eta  # Eq. (w); all zeros if eta = inf
    dist = weighted_fit(samples, log_w, diagonal=params.covariance == "diagonal")
    return replace(
        state,
        dist=dist,
        eta=eta,
        kl=weights_kl(log_w),
        iteration=state.iteration + 1,
        diagnostics=step_diagnostics(dist, state.dist, ess=log_weights_ess(log_w)),
    )


class REPS(AskTell[REPSParams, REPSState]):
    """Episodic REPS behind the ask/tell interface of :class:`ps_solvers.base.Solver`."""

    name = "REPS"
    algorithm = Algorithm(REPSParams, REPSState, reps_update, search=lambda state, _: state.dist)
