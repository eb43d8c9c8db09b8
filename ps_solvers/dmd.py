"""DMD: distribution mirror descent, the entropic mirror-descent step on search distributions.

Mirror descent with the KL divergence as Bregman divergence (Nemirovski & Yudin 1983; Beck &
Teboulle 2003, https://doi.org/10.1016/S0167-6377(02)00231-6) applied to the expected return
J(x) = E_x[r(theta)] over distributions x has the closed-form step::

    x_{k+1}(theta)  proportional to  x_k(theta) exp(eta r(theta))            # Eq. (DMD)

With samples theta_m ~ x_k, the importance weights of x_{k+1} relative to x_k are
``log w_m = eta r_m`` (Eq. (DMD-w)); the new Gaussian is their weighted fit (weighted mean,
unbiased weighted covariance), see :func:`ps_solvers.distributions.weighted_fit`. eta is an
inverse temperature in units of 1 / return, so it must be chosen for the scale of the returns.

Options (this project's extension, not the source's; defaults are the source's formulas):
``covariance="diagonal"`` fits per-coordinate variances only (the source leaves full vs diagonal
open, see :mod:`ps_solvers.distributions`); ``returns="standardized"`` or ``"rank"`` replaces
r_m in Eq. (DMD-w) by its batch-standardized value or the normal score of its rank, which makes
eta dimensionless and keeps the weights from degenerating on raw returns of large scale (see
:mod:`ps_solvers.weights`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ps_solvers.base import Algorithm, AskTell
from ps_solvers.diagnostics import Diagnostics, step_diagnostics
from ps_solvers.distributions import COVARIANCES, Gaussian, weighted_fit
from ps_solvers.validation import require_choice, require_positive_fields
from ps_solvers.weights import RETURNS, log_weights_ess, scores


@dataclass(frozen=True)
class DMDParams:
    """Hyperparameters of DMD.

    Attributes:
        eta: Step size (inverse temperature) of the mirror-descent step, in 1 / return; > 0.
        init_cov: Initial covariance c of N(0, c I); > 0.
        covariance: ``"full"`` or ``"diagonal"`` fitted covariance (extension; the source's
            reading is open).
        returns: What the weights' exponent sees: ``"raw"`` returns (the source),
            ``"standardized"`` returns or ``"rank"`` normal scores (extension; eta dimensionless).
    """

    eta: float = 0.1
    init_cov: float = 0.05
    covariance: str = "full"
    returns: str = "raw"

    def __post_init__(self) -> None:
        require_positive_fields(self, "eta", "init_cov")
        require_choice("covariance", self.covariance, COVARIANCES)
        require_choice("returns", self.returns, RETURNS)


@dataclass(frozen=True)
class DMDState:
    """Search state of DMD.

    Attributes:
        dist: Current Gaussian search distribution x_k.
        iteration: Number of completed updates k.
        diagnostics: Search diagnostics of the last update (ess: of the weights w).
    """

    dist: Gaussian
    iteration: int = 0
    diagnostics: Diagnostics = Diagnostics()


def dmd_update(
    state: DMDState, samples: np.ndarray, returns: np.ndarray, params: DMDParams
) -> DMDState:
    """One DMD step from samples of ``state.dist`` and their returns (maximized)."""
    log_w = params.eta * scores(returns, params.returns)  # Eq. (DMD-w)
    dist = weighted_fit(samples, log_w, diagonal=params.covariance == "diagonal")
    diagnostics = step_diagnostics(dist, state.dist, ess=log_weights_ess(log_w))
    return replace(state, dist=dist, iteration=state.iteration + 1, diagnostics=diagnostics)


class DMD(AskTell[DMDParams, DMDState]):
    """DMD behind the ask/tell interface of :class:`ps_solvers.base.Solver` (samples x_k)."""

    name = "DMD"
    algorithm = Algorithm(DMDParams, DMDState, dmd_update, search=lambda state, _: state.dist)
