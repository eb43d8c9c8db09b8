"""Search diagnostics: what every update reports besides the new search distribution.

Each solver's update stores a :class:`Diagnostics` record in its state, and
``solver.diagnostics(state)`` returns it as a dict (:meth:`ps_solvers.base.AskTell.diagnostics`):

* ``log_std``: the mean over dimensions of the log standard deviation of the search distribution
  after the update, ``log det(Sigma) / (2 d)`` (``log(c) / 2`` for ``N(mu, c I)``); a mixture's
  is its moment-matched Gaussian's, CMA-ES's that of ``sigma^2 C``;
* ``ess``: Kish's effective sample size ``(sum w)^2 / sum w^2`` of the update's normalized
  weights (n for equal weights, 1 for one nonzero weight); ADMD's is its y weights';
  ``None`` for solvers without weights (PGPE, CMA-ES);
* ``kl_step``: ``KL(x_{k+1} || x_k)`` in nats between the moment-matched Gaussians of the search
  distribution after and before the update;
* ``ess_z``, ``ess_y``: ADMD only, the effective sample sizes of its z and its y weights.

They make weight degeneracy visible: with raw returns ``exp(eta r)`` can leave an ESS of 1-8 of
100 samples, after which log_std falls by several units and kl_step to about 0 (a stalled search).
"""

from __future__ import annotations

from dataclasses import dataclass

from ps_solvers.distributions import Gaussian, kl_divergence

KEYS = ("log_std", "ess", "kl_step")
"""The diagnostics every solver reports."""
ADMD_KEYS = (*KEYS, "ess_z", "ess_y")
"""The diagnostics ADMD reports."""


@dataclass(frozen=True)
class Diagnostics:
    """Search diagnostics of the last update (all None before the first; see the module doc).

    Attributes:
        log_std: Mean log standard deviation ``log det(Sigma) / (2 d)`` after the update.
        ess: Kish's effective sample size of the update's weights (None without weights).
        kl_step: ``KL(x_{k+1} || x_k)`` of the moment-matched Gaussians, in nats.
        ess_z: ADMD: effective sample size of the z weights.
        ess_y: ADMD: effective sample size of the y weights.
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
