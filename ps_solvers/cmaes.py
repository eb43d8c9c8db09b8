"""CMA-ES reference: pycma's ``cma.CMAEvolutionStrategy`` behind the ask/tell interface.

Hansen & Ostermeier, "Completely Derandomized Self-Adaptation in Evolution Strategies",
Evolutionary Computation 9(2), 2001, https://doi.org/10.1162/106365601750190398; implementation
pycma (https://github.com/CMA-ES/pycma). Not re-implemented here.

Wrapper choices:

* x0 = 0, sigma0 = sqrt(init_cov), so the initial search distribution is N(0, init_cov I) as for
  every other solver. ``sigma0`` may be given instead of ``init_cov``, which then becomes
  sigma0**2 (pycma gets ``sigma0`` itself). Giving both is an error, except that ``init_cov`` at
  its default counts as not given (callers such as the leaderboard fill in every default) and
  ``init_cov == sigma0**2`` agrees (the Params rebuilt from ``Result.hyperparameters``).
* The population size is the ``n`` of the first ``ask``, i.e. the episodes per iteration
  (``optimize(..., episodes=N)``, ``ps-solve --episodes N``); later asks must use the same n. A
  ``popsize`` (or ``popsize_factor``) option that gives pycma another population is an error.
* Any other pycma option by its ``cma.CMAOptions`` name in ``options`` (unknown names raise
  ``TypeError`` with close matches). Values are JSON values, so ``Result.hyperparameters`` stays
  JSON; a string is left to pycma, which evaluates option strings such as ``"3 * N"`` itself
  (see :mod:`ps_solvers.cmaes_options`; nothing here evaluates strings).
* pycma minimizes, so ``tell`` passes ``-returns``.
* No global randomness: the option ``seed=np.nan`` stops pycma from calling ``np.random.seed``,
  and its ``randn`` option is an adapter that draws from the Generator passed to the current
  ``ask`` (``randn(lam, N) -> rng.standard_normal((lam, N))``). So the options ``seed`` and
  ``randn`` are refused (the run's seed is the Generator's: ``optimize(seed=...)``,
  ``ps-solve --seed``). Output is silenced (``verbose=-9``, no log files, no signals file)
  unless ``options`` say otherwise.
* Evaluation samples (``sample``) are extra pycma asks that are never told; pycma's update only
  uses the population it is told.

Diagnostics (:mod:`ps_solvers.diagnostics`): pycma's search distribution is
N(m, sigma^2 S C S), with S = diag of pycma's ``sigma_vec`` (1 unless options such as
``CMA_diagonal`` use it), taken in pycma's genotype space (the parameters themselves unless
options such as ``scaling_of_variables`` are given); pycma has no weights to report (ess None).

Not pure: pycma's strategy object is mutable, so ``CMAESState`` holds it and ``tell`` updates it
in place (the returned state shares the object with the old one). Use each state once, in order.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import cma
import numpy as np

from ps_solvers.base import Algorithm, AskTell
from ps_solvers.cmaes_options import check_options, evaluated_by_pycma
from ps_solvers.diagnostics import Diagnostics, step_diagnostics
from ps_solvers.distributions import Gaussian
from ps_solvers.validation import require_positive, require_positive_fields, shown

_INIT_COV = 0.05


@dataclass(frozen=True)
class CMAESParams:
    """Hyperparameters of the CMA-ES wrapper.

    Attributes:
        init_cov: Initial covariance c of N(0, c I); pycma's sigma0 = sqrt(c) with x0 = 0; > 0.
        sigma0: pycma's initial step size, instead of init_cov (which becomes sigma0**2); > 0,
            or None for sqrt(init_cov).
        options: Other pycma options by name, e.g. {"CMA_diagonal": True} (see cma.CMAOptions;
            JSON values; seed and randn refused; popsize must be the episodes per iteration).
    """

    init_cov: float = _INIT_COV
    sigma0: float | None = None
    options: dict[str, Any] = field(default_factory=dict, hash=False)

    def __post_init__(self) -> None:
        require_positive_fields(self, "init_cov")
        if self.sigma0 is not None:
            require_positive("sigma0", self.sigma0)
            sigma0 = float(self.sigma0)
            if self.init_cov not in (_INIT_COV, sigma0**2):
                raise ValueError(
                    f"give sigma0 or init_cov, not both: sigma0={sigma0!r} means init_cov="
                    f"{sigma0**2!r}, got init_cov={shown(self.init_cov)}"
                )
            object.__setattr__(self, "sigma0", sigma0)
            object.__setattr__(self, "init_cov", sigma0**2)
        object.__setattr__(self, "options", check_options(self.options))


class _GeneratorRandn:
    """pycma ``randn`` option drawing from the Generator of the current ``ask``."""

    def __init__(self) -> None:
        self.rng: np.random.Generator | None = None

    def __call__(self, *shape: int) -> np.ndarray:
        if self.rng is None:
            raise RuntimeError("pycma drew random numbers before the first ask")
        return self.rng.standard_normal(shape)


@dataclass
class _Strategy:
    """Mutable holder: the pycma object (created by the first ``ask``) and its randn adapter."""

    es: cma.CMAEvolutionStrategy | None = None
    randn: _GeneratorRandn = field(default_factory=_GeneratorRandn)


@dataclass(frozen=True)
class CMAESState:
    """Search state of the CMA-ES wrapper (holds the mutable pycma object; see module doc).

    Attributes:
        dim: Dimension of the search space.
        strategy: Holder of the pycma strategy (None until the first ``ask``).
        iteration: Number of completed updates.
        diagnostics: Search diagnostics of the last update (no weights: ess is None).
    """

    dim: int
    strategy: _Strategy
    iteration: int = 0
    diagnostics: Diagnostics = Diagnostics()


@dataclass(frozen=True, eq=False)
class _PycmaSearch:
    """pycma's current search distribution: its mean and draws for evaluation (never told).

    Any ``n`` is allowed in :meth:`sample`; pycma's update does not depend on these extra asks
    (a test checks that interleaving them leaves the run unchanged).
    """

    dim: int
    holder: _Strategy
    init_cov: float

    @property
    def mean(self) -> np.ndarray:
        """``es.result.xfavorite`` (zeros before the first ask).

        (Not ``es.mean``: once pycma's termination criteria such as ``tolfun`` fire, ``es.mean``
        no longer matches the distribution that ``ask`` samples from.)
        """
        es = self.holder.es
        return np.zeros(self.dim) if es is None else np.array(es.result.xfavorite, np.float64)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws with ``rng`` (of N(0, init_cov I) before the first ask)."""
        holder = self.holder
        if holder.es is None:
            return Gaussian.isotropic(self.dim, self.init_cov).sample(rng, n)
        holder.randn.rng = rng
        return np.array(holder.es.ask(n), dtype=np.float64)


def cmaes_search(state: CMAESState, params: CMAESParams) -> _PycmaSearch:
    """The search distribution of pycma's state (N(0, init_cov I) before the first ask)."""
    return _PycmaSearch(state.dim, state.strategy, params.init_cov)


def _create(state: CMAESState, n: int, params: CMAESParams) -> cma.CMAEvolutionStrategy:
    """The pycma object for population size ``n`` (see the module docstring for the options).

    Raises:
        ValueError: If the options give pycma a population other than ``n``, or pycma could not
            evaluate an option string.
    """
    opts = {
        "popsize": n,
        "seed": np.nan,
        "randn": state.strategy.randn,
        "verbose": -9,
        "verb_disp": 0,
        "verb_log": 0,
        "signals_filename": "",
        **params.options,
    }
    sigma0 = float(np.sqrt(params.init_cov)) if params.sigma0 is None else params.sigma0
    es = cma.CMAEvolutionStrategy(np.zeros(state.dim), sigma0, opts)
    if es.popsize != n:
        given = {k: v for k, v in params.options.items() if k.startswith("popsize")}
        raise ValueError(
            f"CMA-ES: pycma's population is {es.popsize} (options {given}), but {n} samples per "
            "ask were requested; the population is the episodes per iteration "
            "(optimize(..., episodes=N), ps-solve --episodes N), so drop popsize from the options"
        )
    for name, value in params.options.items():
        if isinstance(value, str) and evaluated_by_pycma(name) and isinstance(es.opts[name], str):
            raise ValueError(f"CMA-ES option {name}={shown(value)}: pycma could not evaluate it")
    return es


def cmaes_init(x0: Gaussian) -> CMAESState:
    """N(0, init_cov I) in ``x0.dim`` dimensions; pycma's object is created by the first ask."""
    return CMAESState(x0.dim, _Strategy())


def cmaes_ask(
    state: CMAESState, rng: np.random.Generator, n: int, params: CMAESParams
) -> np.ndarray:
    """The population of ``n`` samples of pycma's ``ask``, drawn with ``rng``.

    Raises:
        ValueError: If ``n`` is not the population size fixed by the first ask.
    """
    holder = state.strategy
    holder.randn.rng = rng
    if holder.es is None:
        holder.es = _create(state, n, params)
    elif n != holder.es.popsize:
        raise ValueError(f"CMA-ES population size is {holder.es.popsize} (first ask), got {n}")
    return np.array(holder.es.ask(n), dtype=np.float64)


def pycma_gaussian(es: cma.CMAEvolutionStrategy) -> Gaussian:
    """The current search distribution of pycma, N(m, sigma^2 S C S) (see the module doc)."""
    cov = es.sm.covariance_matrix
    cov = np.diag(es.sm.variances) if cov is None else np.asarray(cov, dtype=np.float64)
    s = es.sigma * np.broadcast_to(es.sigma_vec.scaling, es.mean.shape)
    return Gaussian.from_cov(np.array(es.mean, dtype=np.float64), cov * np.outer(s, s))


def cmaes_update(
    state: CMAESState, samples: np.ndarray, returns: np.ndarray, params: CMAESParams
) -> CMAESState:
    """Updates the pycma object in place with ``-returns`` and returns the next state."""
    es = state.strategy.es
    if es is None or len(samples) != es.popsize:
        raise ValueError("CMA-ES tell needs the popsize samples of the preceding ask")
    old = pycma_gaussian(es)
    es.tell(list(samples), list(-returns))
    diagnostics = step_diagnostics(pycma_gaussian(es), old)
    return replace(state, iteration=state.iteration + 1, diagnostics=diagnostics)


class CMAES(AskTell[CMAESParams, CMAESState]):
    """pycma's CMA-ES behind the ask/tell interface of :class:`ps_solvers.base.Solver`."""

    name = "CMA-ES"
    algorithm = Algorithm(CMAESParams, cmaes_init, cmaes_update, cmaes_search, ask=cmaes_ask)
