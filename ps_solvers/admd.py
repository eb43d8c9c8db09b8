"""ADMD: accelerated distribution mirror descent (ADMD-1 Gaussian, ADMD-2 two-component mixture).

Accelerated mirror descent (Krichene, Bayen & Bartlett, "Accelerated Mirror Descent in Continuous
and Discrete Time", NeurIPS 2015, https://papers.nips.cc/paper/5843) on search distributions
with the entropic (KL) mirror map, as in Miyashita, Yano & Kondo's accelerated mirror descent
search (2018, https://arxiv.org/abs/1709.02535). Keeps a Gaussian z and the sampling
distribution x (z_0 = x_0); each iteration samples theta_m ~ x_k and::

    log w^z_m = log z_k(theta_m) - log x_k(theta_m) + ((k+1) eta / v) r_m  -> z_{k+1}  # Eq. (z)
    log w^y_m = gamma eta r_m                                               -> y_{k+1}  # Eq. (y)
    lambda_k  = v / (v + k + 1)                                                       # Eq. (lam)
    x_{k+1}   = lambda_k z_{k+1} + (1 - lambda_k) y_{k+1}                             # Eq. (x)

ADMD-2 (``variant="mixture"``) keeps x_{k+1} as that two-component mixture and samples from it;
ADMD-1 (``variant="gaussian"``) replaces it by its moment-matched Gaussian.

Deviation from the source's pseudo-code: it writes the z importance ratio as x_k / z_k and the y
step as eta * lambda. The derivation gives what is implemented: the samples come from x_k while
the target is z_{k+1} proportional to z_k exp((k+1) eta r / v), so the self-normalized importance
weight is z_k / x_k times the exponential; and the y step is the plain mirror-descent step of
size gamma * eta taken from x_k (the samples' distribution), as in Krichene et al.'s
``y = argmin gamma s <g, y> + D(y, x)``.

Restarts (k <- 0 and z_{k+1} <- moment-matched x_{k+1}, applied after the update):

* periodic: ``restart=R`` restarts after every ``R * iterations_per_epoch`` iterations, i.e.
  every R epochs of the run (the runner tells ``init`` its ``iterations_per_epoch``; without it,
  the protocol's :data:`ps_solvers.protocol.ITERATIONS_PER_EPOCH`); ``restart=None`` never.
* ``adaptive_restart="function"`` (Krichene et al.'s function restart): restart when the
  self-normalized importance-sampling estimate of J(x_{k+1}) - J(x_k) from this iteration's
  samples is negative: ``sum_m w_m r_m - mean(r)``, ``log w_m = log x_{k+1}(theta_m) -
  log x_k(theta_m)`` (normalized with log-sum-exp).
* ``adaptive_restart="speed"``: restart when KL(x_{k+1} || x_k) < KL(x_k || x_{k-1}); mixtures are
  compared through their moment-matched Gaussians (closed-form KL). The first step after a
  restart (or the first step overall) is never compared.

Options (this project's extension, not the source's; defaults are the source's formulas):
``covariance="diagonal"`` makes z and y diagonal fits, so ADMD-2's mixture components are
diagonal, and ADMD-1's x and every restart's z the diagonal moment match;
``returns="standardized"`` or ``"rank"`` replaces r_m in Eq. (z) and Eq. (y) by its
batch-standardized value or the normal score of its rank (:mod:`ps_solvers.weights`), making
eta dimensionless and keeping the y weights from degenerating on raw returns. The function
restart's estimate of J(x_{k+1}) - J(x_k) always uses the raw returns.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ps_solvers.base import Algorithm, AskTell
from ps_solvers.diagnostics import Diagnostics
from ps_solvers.distributions import (
    COVARIANCES,
    Gaussian,
    GaussianMixture,
    kl_divergence,
    weighted_fit,
)
from ps_solvers.protocol import ITERATIONS_PER_EPOCH
from ps_solvers.validation import require_choice, require_int, require_positive_fields
from ps_solvers.weights import RETURNS, log_weights_ess, normalized_weights, scores

NAMES = {"gaussian": "ADMD-1", "mixture": "ADMD-2"}
"""Solver name by ``variant``."""
VARIANTS = tuple(NAMES)
ADAPTIVE_RESTARTS = (None, "function", "speed")


@dataclass(frozen=True)
class ADMDParams:
    """Hyperparameters of ADMD.

    Attributes:
        eta: Mirror-descent step size, in 1 / return; > 0.
        v: Averaging constant of lambda_k = v / (v + k + 1) (Krichene et al.'s r); > 0.
        gamma: Scale of the y step (gamma * eta); > 0.
        restart: Periodic restart every ``restart`` epochs (of the run's
            ``iterations_per_epoch`` iterations; integer >= 1), or None for never. The default
            30 is ADMD-1's; the registry's ADMD-2 sets None.
        variant: ``"gaussian"`` (ADMD-1, moment-matched x) or ``"mixture"`` (ADMD-2).
        adaptive_restart: None, ``"function"`` or ``"speed"`` (see the module docstring).
        init_cov: Initial covariance c of N(0, c I); > 0.
        covariance: ``"full"`` or ``"diagonal"`` fits of z and y (extension; the source's
            reading is open).
        returns: What the exponents of the z and y weights see: ``"raw"`` returns (the source),
            ``"standardized"`` returns or ``"rank"`` normal scores (extension; eta dimensionless).
    """

    eta: float = 0.1
    v: float = 3.0
    gamma: float = 1.0
    restart: int | None = 30
    variant: str = "gaussian"
    adaptive_restart: str | None = None
    init_cov: float = 0.05
    covariance: str = "full"
    returns: str = "raw"

    def __post_init__(self) -> None:
        require_positive_fields(self, "eta", "v", "gamma", "init_cov")
        require_int("restart", self.restart, 1, allow_none=True)
        require_choice("variant", self.variant, VARIANTS)
        require_choice("adaptive_restart", self.adaptive_restart, ADAPTIVE_RESTARTS)
        require_choice("covariance", self.covariance, COVARIANCES)
        require_choice("returns", self.returns, RETURNS)


@dataclass(frozen=True)
class ADMDState:
    """Search state of ADMD.

    Attributes:
        x: Sampling distribution x_k (a Gaussian, or a two-component mixture for ADMD-2).
        z: Auxiliary Gaussian z_k.
        k: Iterations since the last restart (the k of lambda_k).
        iteration: Number of completed updates.
        restarts: Number of restarts so far.
        iterations_per_epoch: The run's updates per epoch (a periodic restart counts epochs).
        last_kl: KL(x_k || x_{k-1}) of the last step (nan before the first / after a restart).
        diagnostics: Search diagnostics of the last update (ess: of the y weights; ess_z and
            ess_y of both; kl_step also across a restart).
    """

    x: Gaussian | GaussianMixture
    z: Gaussian
    k: int = 0
    iteration: int = 0
    restarts: int = 0
    iterations_per_epoch: int = ITERATIONS_PER_EPOCH
    last_kl: float = float("nan")
    diagnostics: Diagnostics = Diagnostics()


def _restart_due(
    state: ADMDState,
    x_new: Gaussian | GaussianMixture,
    samples: np.ndarray,
    returns: np.ndarray,
    log_x: np.ndarray,
    step_kl: float,
    params: ADMDParams,
) -> bool:
    """Whether any of the enabled restart rules fires after this update."""
    if params.restart is not None:
        period = params.restart * state.iterations_per_epoch
        if (state.iteration + 1) % period == 0:
            return True
    if params.adaptive_restart == "function":
        w = normalized_weights(x_new.log_pdf(samples) - log_x)
        return bool(w @ returns - np.mean(returns) < 0.0)
    if params.adaptive_restart == "speed":
        return bool(step_kl < state.last_kl)  # False while last_kl is nan
    return False


def admd_init(x0: Gaussian) -> ADMDState:
    """z_0 = x_0."""
    return ADMDState(x0, x0)


def admd_update(
    state: ADMDState, samples: np.ndarray, returns: np.ndarray, params: ADMDParams
) -> ADMDState:
    """One ADMD step from samples of ``state.x`` and their returns (maximized)."""
    k, q, diagonal = state.k, scores(returns, params.returns), params.covariance == "diagonal"
    log_x = state.x.log_pdf(samples)
    log_wz = state.z.log_pdf(samples) - log_x + (k + 1) * params.eta / params.v * q  # Eq. (z)
    log_wy = params.gamma * params.eta * q  # Eq. (y)
    z, y = weighted_fit(samples, log_wz, diagonal), weighted_fit(samples, log_wy, diagonal)
    lam = params.v / (params.v + k + 1)  # Eq. (lam)
    x: Gaussian | GaussianMixture = GaussianMixture(np.array([lam, 1.0 - lam]), (z, y))  # Eq. (x)
    if params.variant == "gaussian":
        x = x.moment_match(diagonal)
    new, old = x.moment_match(), state.x.moment_match()
    step_kl = kl_divergence(new, old)
    ess_z, ess_y = log_weights_ess(log_wz), log_weights_ess(log_wy)
    restart = _restart_due(state, x, samples, returns, log_x, step_kl, params)  # k <- 0, z <- x
    return replace(
        state,
        x=x,
        z=x.moment_match(diagonal) if restart else z,
        k=0 if restart else k + 1,
        iteration=state.iteration + 1,
        restarts=state.restarts + int(restart),
        last_kl=float("nan") if restart else step_kl,  # the step after a restart is not compared
        diagnostics=Diagnostics(new.log_std, ess_y, step_kl, ess_z, ess_y),
    )


class ADMD(AskTell[ADMDParams, ADMDState]):
    """ADMD behind the ask/tell interface (samples x_k); ``name`` is "ADMD-1" or "ADMD-2".

    The name follows ``params.variant`` ("gaussian" or "mixture"). ``ADMD()`` is
    ``make_solver("ADMD-1")``.
    """

    algorithm = Algorithm(ADMDParams, admd_init, admd_update, lambda state, _: state.x)

    def __init__(self, params: ADMDParams | None = None) -> None:
        super().__init__(params)
        self.name = NAMES[self.params.variant]

    def init(self, dim: int, iterations_per_epoch: int = ITERATIONS_PER_EPOCH) -> ADMDState:
        """Initial state, N(0, ``params.init_cov`` I) in ``dim`` dimensions.

        Args:
            dim: number of parameters.
            iterations_per_epoch: updates per epoch of the run (the runner passes its own): a
                periodic restart comes every ``restart`` epochs of them.

        Raises:
            ValueError: ``iterations_per_epoch`` is not an integer >= 1.
        """
        require_int("iterations_per_epoch", iterations_per_epoch, 1)
        return replace(super().init(dim), iterations_per_epoch=int(iterations_per_epoch))
