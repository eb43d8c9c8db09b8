"""Search diagnostics: what every update reports besides the new search distribution.

Each solver's update stores a :class:`Diagnostics` record in its state, and
``solver.diagnostics(state)`` returns it (:meth:`ps_solvers.base.AskTell.diagnostics`). What
the fields measure, per solver, and what they show is in docs/solvers.md ("Search diagnostics").
"""

from __future__ import annotations

from dataclasses import dataclass

from ps_solvers.distributions import Gaussian, kl_divergence


@dataclass(frozen=True)
class Diagnostics:
    """Search diagnostics of the last update (all None before the first).

    Attributes:
        log_std: Mean log standard deviation ``log det(Sigma) / (2 d)`` of the search
            distribution after the update (of its moment-matched Gaussian for a mixture).
        ess: Kish's effective sample size ``(sum w)^2 / sum w^2`` of the update's weights
            (ADMD: of its y weights; None for solvers without weights).
        kl_step: ``KL(x_{k+1} || x_k)`` in nats between the moment-matched Gaussians of the
            search distribution after and before the update.
        ess_z: Effective sample size of ADMD's z weights (None for other solvers).
        ess_y: Effective sample size of ADMD's y weights (None for other solvers).
    """

    log_std: float | None = None
    ess: float | None = None
    kl_step: float | None = None
    ess_z: float | None = None
    ess_y: float | None = None


def step_diagnostics(
    new: Gaussian,
    old: Gaussian,
    ess: float | None = None,
    ess_z: float | None = None,
    ess_y: float | None = None,
) -> Diagnostics:
    """The diagnostics of a step from ``old`` to ``new`` (moment-matched Gaussians)."""
    return Diagnostics(new.log_std, ess, kl_divergence(new, old), ess_z, ess_y)
