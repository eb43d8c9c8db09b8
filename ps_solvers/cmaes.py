"""CMA-ES reference: pycma's ``cma.CMAEvolutionStrategy`` behind the ask/tell interface.

Hansen & Ostermeier, "Completely Derandomized Self-Adaptation in Evolution Strategies",
Evolutionary Computation 9(2), 2001, https://doi.org/10.1162/106365601750190398; implementation
pycma (https://github.com/CMA-ES/pycma). Not re-implemented here.

Wrapper choices:

* x0 = 0, sigma0 = sqrt(init_cov), so the initial search distribution is N(0, init_cov I) as for
  every other solver; the population size is the ``n`` of the first ``ask`` (later asks must use
  the same n).
* pycma minimizes, so ``tell`` passes ``-returns``.
* No global randomness: the option ``seed=np.nan`` stops pycma from calling ``np.random.seed``,
  and its ``randn`` option is an adapter that draws from the Generator passed to the current
  ``ask`` (``randn(lam, N) -> rng.standard_normal((lam, N))``). Output is silenced
  (``verbose=-9``, no log files, no signals file).
* Evaluation samples (``sample``) are extra pycma asks that are never told; pycma's update only
  uses the population it is told.

Not pure: pycma's strategy object is mutable, so ``CMAESState`` holds it and ``tell`` updates it
in place (the returned state shares the object with the old one). Use each state once, in order.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cma
import numpy as np

from ps_solvers.base import Algorithm, AskTell
from ps_solvers.distributions import Gaussian
from ps_solvers.validation import require_positive_fields


@dataclass(frozen=True)
class CMAESParams:
    """Hyperparameters of the CMA-ES wrapper.

    Attributes:
        init_cov: Initial covariance c; pycma's sigma0 = sqrt(c) with x0 = 0; > 0.
    """

    init_cov: float = 0.05

    def __post_init__(self) -> None:
        require_positive_fields(self, "init_cov")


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
    """

    dim: int
    strategy: _Strategy
    iteration: int = 0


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
    """The pycma object for population size ``n`` (see the module docstring for the options)."""
    opts = {
        "popsize": n,
        "seed": np.nan,
        "randn": state.strategy.randn,
        "verbose": -9,
        "verb_disp": 0,
        "verb_log": 0,
        "signals_filename": "",
    }
    sigma0 = float(np.sqrt(params.init_cov))
    return cma.CMAEvolutionStrategy(np.zeros(state.dim), sigma0, opts)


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


def cmaes_update(
    state: CMAESState, samples: np.ndarray, returns: np.ndarray, params: CMAESParams
) -> CMAESState:
    """Updates the pycma object in place with ``-returns`` and returns the next state."""
    es = state.strategy.es
    if es is None or len(samples) != es.popsize:
        raise ValueError("CMA-ES tell needs the popsize samples of the preceding ask")
    es.tell(list(samples), list(-returns))
    return replace(state, iteration=state.iteration + 1)


class CMAES(AskTell[CMAESParams, CMAESState]):
    """pycma's CMA-ES behind the ask/tell interface of :class:`ps_solvers.base.Solver`."""

    name = "CMA-ES"
    algorithm = Algorithm(CMAESParams, cmaes_init, cmaes_update, cmaes_search, ask=cmaes_ask)
