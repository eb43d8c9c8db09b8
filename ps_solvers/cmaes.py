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

Not pure: pycma's strategy object is mutable, so ``CMAESState`` holds it and ``tell`` updates it
in place (the returned state shares the object with the old one). Use each state once, in order.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cma
import numpy as np

from ps_solvers.distributions import Gaussian
from ps_solvers.validation import check_dim, check_n, check_told, require_positive


@dataclass(frozen=True)
class CMAESParams:
    """Hyperparameters of the CMA-ES wrapper.

    Attributes:
        init_cov: Initial covariance c; pycma's sigma0 = sqrt(c) with x0 = 0; > 0.
    """

    init_cov: float = 0.05

    def __post_init__(self):
        require_positive("init_cov", self.init_cov)


class _GeneratorRandn:
    """pycma ``randn`` option drawing from the Generator of the current ``ask``."""

    def __init__(self):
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


class CMAES:
    """pycma's CMA-ES behind the ask/tell interface of :class:`ps_solvers.base.Solver`."""

    name = "CMA-ES"

    def __init__(self, params: CMAESParams = CMAESParams()):
        self.params = params

    def init(self, dim: int) -> CMAESState:
        """N(0, init_cov I); the pycma object is created lazily by the first ``ask``."""
        return CMAESState(check_dim(dim), _Strategy())

    def _create(self, state: CMAESState, n: int) -> cma.CMAEvolutionStrategy:
        opts = {
            "popsize": n,
            "seed": np.nan,
            "randn": state.strategy.randn,
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
            "signals_filename": "",
        }
        sigma0 = float(np.sqrt(self.params.init_cov))
        return cma.CMAEvolutionStrategy(np.zeros(state.dim), sigma0, opts)

    def ask(self, state: CMAESState, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` samples from pycma's current distribution, drawn with ``rng``."""
        n = check_n(n, 2)
        holder = state.strategy
        holder.randn.rng = rng
        if holder.es is None:
            holder.es = self._create(state, n)
        elif n != holder.es.popsize:
            raise ValueError(f"CMA-ES population size is {holder.es.popsize} (first ask), got {n}")
        return np.array(holder.es.ask(n), dtype=np.float64)

    def tell(self, state: CMAESState, samples: np.ndarray, returns: np.ndarray) -> CMAESState:
        """Updates the pycma object in place with ``-returns`` and returns the next state."""
        samples, returns = check_told(samples, returns, state.dim)
        es = state.strategy.es
        if es is None or len(samples) != es.popsize:
            raise ValueError("CMA-ES tell needs the popsize samples of the preceding ask")
        es.tell(list(samples), list(-returns))
        return CMAESState(state.dim, state.strategy, state.iteration + 1)

    def sample(self, state: CMAESState, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` samples of pycma's current distribution for evaluation, not to be told.

        Any ``n`` is allowed; pycma's update does not depend on these extra asks (a test checks
        that interleaving them leaves the run unchanged).
        """
        holder = state.strategy
        if holder.es is None:
            return Gaussian.isotropic(state.dim, self.params.init_cov).sample(rng, check_n(n, 1))
        holder.randn.rng = rng
        return np.array(holder.es.ask(check_n(n, 1)), dtype=np.float64)

    def mean(self, state: CMAESState) -> np.ndarray:
        """Mean of pycma's distribution, ``es.result.xfavorite`` (zeros before the first ask).

        (Not ``es.mean``: once pycma's termination criteria such as ``tolfun`` fire, ``es.mean``
        no longer matches the distribution that ``ask`` samples from.)
        """
        es = state.strategy.es
        return (
            np.zeros(state.dim) if es is None else np.array(es.result.xfavorite, dtype=np.float64)
        )
