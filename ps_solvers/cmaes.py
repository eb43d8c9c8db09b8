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
  uses the population it is told. A state that has not been told yet samples the start
  N(0, init_cov I) of every solver.

Diagnostics (:mod:`ps_solvers.diagnostics`): pycma's search distribution is
N(m, sigma^2 S C S), with S = diag of pycma's ``sigma_vec`` (1 unless options such as
``CMA_diagonal`` use it), taken in pycma's genotype space (the parameters themselves unless
options such as ``scaling_of_variables`` are given); pycma has no weights to report (ess None).

Frozen states over a mutable pycma object: a state's pycma object is never asked or told itself.
``ask`` and ``sample`` work on a deep copy of it; ``ask`` keeps its copy, by population, and the
first ``tell`` of those samples updates it, as the new state's object. A second ``tell`` of them
replays the ask on a fresh copy (with the Generator state that the ask started from). So any
state can be asked, sampled and told again, with the same results for the same Generator state;
the numbers of an ask, tell, ask, tell... run are those of one pycma object (copies are exact).
The copies share the caller's Generator, not a copy of it. The cost is one copy per ask and per
``sample``, about 1 ms for 27 parameters (docs/solvers.md).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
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

    def __init__(self, rng: np.random.Generator | None = None) -> None:
        self.rng = rng

    def __call__(self, *shape: int) -> np.ndarray:
        if self.rng is None:
            raise RuntimeError("pycma drew random numbers before the first ask")
        return self.rng.standard_normal(shape)

    def __deepcopy__(self, memo: dict[int, Any]) -> _GeneratorRandn:
        return _GeneratorRandn(self.rng)  # the Generator is the caller's: shared, not copied


@dataclass(frozen=True, eq=False)
class _Pycma:
    """One pycma object and the randn adapter that is its ``randn`` option."""

    es: cma.CMAEvolutionStrategy
    randn: _GeneratorRandn

    def copy(self) -> _Pycma:
        """An exact, independent copy (the adapter copied with the object that refers to it)."""
        es, randn = copy.deepcopy((self.es, self.randn))
        return _Pycma(es, randn)

    def ask(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Asks pycma for ``n`` samples drawn with ``rng`` (updates this object)."""
        self.randn.rng = rng
        return np.array(self.es.ask(n), dtype=np.float64)


@dataclass(eq=False)
class _Asked:
    """What an ``ask`` leaves for the ``tell`` of its population."""

    rng: np.random.Generator
    """The Generator of the ask (pycma's ``tell`` may draw too)."""
    rng_state: Mapping[str, Any]
    """``rng.bit_generator.state`` before the ask, to replay it."""
    pycma: _Pycma | None
    """The asked copy, until the first ``tell`` updates it (None after)."""

    def take(self, base: _Pycma, samples: np.ndarray) -> _Pycma:
        """The asked copy; after the first call, a fresh copy of ``base`` asked again."""
        pycma, self.pycma = self.pycma, None
        if pycma is not None:
            return pycma
        rng = np.random.Generator(type(self.rng.bit_generator)())
        rng.bit_generator.state = self.rng_state
        pycma = base.copy()
        if not np.array_equal(pycma.ask(rng, len(samples)), samples):
            raise RuntimeError("CMA-ES: pycma's ask did not replay (a second tell of its samples)")
        pycma.randn.rng = self.rng
        return pycma


@dataclass(eq=False)
class _Strategy:
    """A state's pycma object, never asked or told itself, and what its asks left for tell.

    Mutable only as a cache: ``pycma`` is set once, and ``asked`` only grows (one entry per ask).
    """

    pycma: _Pycma | None = None
    """None until the first ask (which fixes the population size); set once."""
    asked: dict[bytes, _Asked] = field(default_factory=dict)
    """What each ``ask`` left, by the bytes of the population it returned (for ``tell``)."""

    @property
    def es(self) -> cma.CMAEvolutionStrategy | None:
        """The state's pycma object (None before the first ask); read it, do not ask or tell it."""
        return None if self.pycma is None else self.pycma.es


@dataclass(frozen=True)
class CMAESState:
    """Search state of the CMA-ES wrapper (frozen; see the module doc for the pycma object).

    Attributes:
        dim: Dimension of the search space.
        strategy: The state's pycma object (None until the first ``ask``) and its asked copies.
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
    (each is made on a copy of the state's pycma object).
    """

    state: CMAESState
    init_cov: float

    @property
    def dim(self) -> int:
        """Dimension of the search space."""
        return self.state.dim

    @property
    def mean(self) -> np.ndarray:
        """``es.result.xfavorite`` (zeros before the first ask).

        (Not ``es.mean``: once pycma's termination criteria such as ``tolfun`` fire, ``es.mean``
        no longer matches the distribution that ``ask`` samples from.)
        """
        es = self.state.strategy.es
        return np.zeros(self.dim) if es is None else np.array(es.result.xfavorite, np.float64)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws with ``rng`` (of N(0, init_cov I) until the first tell)."""
        pycma = self.state.strategy.pycma
        if pycma is None or self.state.iteration == 0:
            return Gaussian.isotropic(self.dim, self.init_cov).sample(rng, n)
        return pycma.copy().ask(rng, n)


def cmaes_search(state: CMAESState, params: CMAESParams) -> _PycmaSearch:
    """The search distribution of pycma's state (N(0, init_cov I) before the first tell)."""
    return _PycmaSearch(state, params.init_cov)


def _create(dim: int, n: int, params: CMAESParams) -> _Pycma:
    """The pycma object for population size ``n`` (see the module docstring for the options).

    Raises:
        ValueError: If the options give pycma a population other than ``n``, or pycma could not
            evaluate an option string.
    """
    randn = _GeneratorRandn()
    opts = {
        "popsize": n,
        "seed": np.nan,
        "randn": randn,
        "verbose": -9,
        "verb_disp": 0,
        "verb_log": 0,
        "signals_filename": "",
        **params.options,
    }
    sigma0 = float(np.sqrt(params.init_cov)) if params.sigma0 is None else params.sigma0
    es = cma.CMAEvolutionStrategy(np.zeros(dim), sigma0, opts)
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
    return _Pycma(es, randn)


def cmaes_init(x0: Gaussian) -> CMAESState:
    """N(0, init_cov I) in ``x0.dim`` dimensions; pycma's object is created by the first ask."""
    return CMAESState(x0.dim, _Strategy())


def cmaes_ask(
    state: CMAESState, rng: np.random.Generator, n: int, params: CMAESParams
) -> np.ndarray:
    """The population of ``n`` samples of pycma's ``ask``, drawn with ``rng`` on a copy.

    Raises:
        ValueError: If ``n`` is not the population size fixed by the first ask.
    """
    strategy = state.strategy
    pycma = strategy.pycma
    if pycma is None:  # the initial state's pycma object, created once
        pycma = strategy.pycma = _create(state.dim, n, params)
    elif n != pycma.es.popsize:
        raise ValueError(f"CMA-ES population size is {pycma.es.popsize} (first ask), got {n}")
    rng_state = rng.bit_generator.state
    asked = pycma.copy()
    samples = asked.ask(rng, n)
    strategy.asked[samples.tobytes()] = _Asked(rng, rng_state, asked)
    return samples


def pycma_gaussian(es: cma.CMAEvolutionStrategy) -> Gaussian:
    """The current search distribution of pycma, N(m, sigma^2 S C S) (see the module doc)."""
    cov = es.sm.covariance_matrix
    cov = np.diag(es.sm.variances) if cov is None else np.asarray(cov, dtype=np.float64)
    s = es.sigma * np.broadcast_to(es.sigma_vec.scaling, es.mean.shape)
    return Gaussian.from_cov(np.array(es.mean, dtype=np.float64), cov * np.outer(s, s))


def cmaes_update(
    state: CMAESState, samples: np.ndarray, returns: np.ndarray, params: CMAESParams
) -> CMAESState:
    """Tells the pycma object that asked ``samples`` ``-returns``: the next state's object."""
    asked, base = state.strategy.asked.get(samples.tobytes()), state.strategy.pycma
    if asked is None or base is None:
        raise ValueError("CMA-ES tell needs the samples of an ask on the same state, unchanged")
    told = asked.take(base, samples)
    old = pycma_gaussian(told.es)
    told.es.tell(list(samples), list(-returns))
    diagnostics = step_diagnostics(pycma_gaussian(told.es), old)
    return replace(
        state,
        strategy=_Strategy(told),
        iteration=state.iteration + 1,
        diagnostics=diagnostics,
    )


class CMAES(AskTell[CMAESParams, CMAESState]):
    """pycma's CMA-ES behind the ask/tell interface of :class:`ps_solvers.base.Solver`."""

    name = "CMA-ES"
    algorithm = Algorithm(CMAESParams, cmaes_init, cmaes_update, cmaes_search, ask=cmaes_ask)
