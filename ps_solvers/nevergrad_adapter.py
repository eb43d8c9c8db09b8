"""Any optimizer of Nevergrad's registry as a solver: ``--solver nevergrad:NAME``.

``load_solver("nevergrad:TBPSA")`` (and so ``ps-solve --solver nevergrad:TBPSA`` and the
leaderboard's ``--solver nevergrad:TBPSA``) builds :class:`Nevergrad` for the optimizer
``nevergrad.optimizers.registry["TBPSA"]``; ``optimize(Nevergrad("CMA"), "Pendulum-v0")`` is the
same from Python. Nevergrad is an optional dependency:
``pip install "policy-search-gym[nevergrad]"``.

How the contract maps onto Nevergrad's ask/tell (an extension of ours, not the source's):

* **Search space.** ``ng.p.Array(init=zeros(dim))`` with ``set_mutation(sigma=sigma0)``; ``sigma0``
  defaults to ``sqrt(0.05)``, the protocol's start N(0, 0.05 I) of every built-in solver.
* **Budgets.** The optimizer is built with ``budget`` = the run's training episodes and
  ``num_workers`` = the population (the ``n`` of every ``ask``), both from ``init``'s keywords
  (:data:`ps_solvers.contracts.INIT_BUDGETS`), so budget-aware optimizers (``NGOpt``, ``MetaCMA``
  behind ``"CMA"``) choose as they would for that budget run ``n`` at a time.
* **Randomness.** The optimizer is built at the first ``ask``; its parametrization's
  ``RandomState`` is seeded from that ask's ``Generator`` (one 32-bit draw), so a run's seed fixes
  every number. Nevergrad draws from nothing else.
* **ask / tell.** ``ask(n)`` asks ``n`` candidates; ``tell`` tells each its loss ``-return``
  (Nevergrad minimizes). Only the candidates of the last ask can be told.
* **mean** is Nevergrad's recommendation (``optimizer.recommend()``): for TBPSA its current
  mean, for the CMA family the best candidate evaluated so far (``es.result.xbest``), for
  OnePlusOne the pessimistic best. It is the "mean policy" the leaderboard scores.
* **sample** (the evaluation policies, never told) is the last training population (the
  candidates of the last ask, as told), repeated cyclically to ``n`` rows, or the start
  N(0, sigma0^2 I) drawn from ``rng`` before the first ask. Nevergrad has no way to draw from
  its search distribution without changing the optimizer, and a deep copy of it costs seconds
  per epoch (1.5 s for TBPSA, 2.2 s for CMA at dimension 81 after 10,000 evaluations), so the
  sampled return of an ``NG-`` label measures the population it last evaluated, on fresh
  evaluation episodes.

The state is the optimizer object and is **mutable** (Nevergrad's optimizers are): ``tell``
returns the same object, updated. Unlike the built-in solvers' states it must not be reused after
a later ``tell``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import warnings
from typing import Any

import numpy as np

from ps_solvers.validation import check_dim, check_n

__all__ = ["PREFIX", "Nevergrad", "NevergradParams", "NevergradState", "optimizer_names"]

PREFIX = "nevergrad"
"""The module part of ``--solver nevergrad:NAME``."""

_INIT_SIGMA = math.sqrt(0.05)


def _ng() -> Any:
    try:
        import nevergrad
    except ImportError as err:
        raise ImportError(
            'nevergrad:NAME needs Nevergrad: pip install "policy-search-gym[nevergrad]"'
        ) from err
    return nevergrad


def optimizer_names() -> list[str]:
    """The names of Nevergrad's optimizer registry (sorted)."""
    return sorted(_ng().optimizers.registry)


@dataclasses.dataclass(frozen=True)
class NevergradParams:
    """Hyperparameters of the Nevergrad adapter.

    Attributes:
        optimizer: A name of ``nevergrad.optimizers.registry`` (e.g. ``"TBPSA"``, ``"CMA"``).
        sigma0: The initial mutation scale of the search space's ``Array``; > 0. The default
            sqrt(0.05) matches the built-in solvers' start N(0, 0.05 I).
    """

    optimizer: str
    sigma0: float = _INIT_SIGMA

    def __post_init__(self) -> None:
        if not isinstance(self.optimizer, str) or not self.optimizer:
            raise ValueError(
                f"optimizer must be a Nevergrad optimizer's name, got {self.optimizer!r}"
            )
        if not (isinstance(self.sigma0, (int, float)) and math.isfinite(self.sigma0)) or (
            self.sigma0 <= 0
        ):
            raise ValueError(f"sigma0 must be a finite number > 0, got {self.sigma0!r}")


@dataclasses.dataclass
class NevergradState:
    """A run's Nevergrad optimizer (built at the first ask) and the candidates of the last ask."""

    dim: int
    population: int | None
    budget: int | None
    optimizer: Any = None
    asked: list[Any] = dataclasses.field(default_factory=list)
    last: np.ndarray | None = None
    """The values of the last population told (what :meth:`Nevergrad.sample` returns)."""


class Nevergrad:
    """A Nevergrad optimizer behind the solver contract (module docstring)."""

    def __init__(self, optimizer: str | NevergradParams) -> None:
        params = optimizer if isinstance(optimizer, NevergradParams) else NevergradParams(optimizer)
        _check_name(params.optimizer)
        self.params = params

    @property
    def name(self) -> str:
        """``NG-`` and the optimizer's name (``NG-TBPSA``): the label on the leaderboard."""
        return f"NG-{self.params.optimizer}"

    def init(self, dim: int, population: int | None = None, budget: int | None = None) -> Any:
        """A state for ``dim`` parameters; the optimizer is built at the first :meth:`ask`."""
        _check_name(self.params.optimizer)  # a --set optimizer=... is checked here too
        return NevergradState(check_dim(dim), population, budget)

    def ask(self, state: NevergradState, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` candidates of the optimizer, shape ``(n, dim)``."""
        n = check_n(n)
        if state.optimizer is None:
            state.optimizer = self._build(state, rng, n)
        state.asked = [state.optimizer.ask() for _ in range(n)]
        return np.array([c.value for c in state.asked], dtype=np.float64).reshape(n, state.dim)

    def tell(self, state: NevergradState, samples: np.ndarray, returns: np.ndarray) -> Any:
        """Tells the last ask's candidates their losses ``-returns``; returns ``state``.

        Raises:
            ValueError: ``samples`` are not the candidates of the last ask, or ``returns`` is
                not one finite number per sample.
        """
        samples = np.asarray(samples, dtype=np.float64)
        returns = np.asarray(returns, dtype=np.float64)
        asked = state.asked
        if not asked or samples.shape != (len(asked), state.dim):
            raise ValueError(
                f"{self.name}: tell takes the {len(asked)} candidates of the last ask, "
                f"got samples of shape {samples.shape}"
            )
        if returns.shape != (len(asked),) or not np.all(np.isfinite(returns)):
            raise ValueError(
                f"{self.name}: tell needs {len(asked)} finite returns, got shape {returns.shape}"
            )
        if not all(np.array_equal(c.value, x) for c, x in zip(asked, samples, strict=True)):
            raise ValueError(f"{self.name}: tell takes the candidates of the last ask, unchanged")
        ng = _ng()
        with warnings.catch_warnings():  # huge losses of diverged episodes are clipped: say once
            warnings.simplefilter("ignore", ng.errors.LossTooLargeWarning)
            for candidate, ret in zip(asked, returns, strict=True):
                state.optimizer.tell(candidate, -float(ret))
        state.asked, state.last = [], samples.copy()
        return state

    def mean(self, state: NevergradState) -> np.ndarray:
        """Nevergrad's recommendation (zeros before the first ask)."""
        if state.optimizer is None:
            return np.zeros(state.dim)
        return np.array(state.optimizer.recommend().value, dtype=np.float64).reshape(state.dim)

    def sample(self, state: NevergradState, rng: np.random.Generator, n: int) -> np.ndarray:
        """The last population told, cyclically to ``n`` rows (before any: N(0, sigma0^2 I))."""
        n = check_n(n)
        if state.last is None:
            return self.params.sigma0 * rng.standard_normal((n, state.dim))
        return np.resize(state.last, (n, state.dim))

    def _build(self, state: NevergradState, rng: np.random.Generator, n: int) -> Any:
        ng = _ng()
        space = ng.p.Array(init=np.zeros(state.dim)).set_mutation(sigma=self.params.sigma0)
        space.random_state = _random_state(rng)
        workers = state.population if state.population is not None else n
        return ng.optimizers.registry[self.params.optimizer](
            parametrization=space, budget=state.budget, num_workers=workers
        )


def _random_state(rng: np.random.Generator) -> np.random.RandomState:
    """A legacy ``RandomState`` (what Nevergrad draws from) seeded by one draw of ``rng``."""
    return np.random.RandomState(int(rng.integers(2**32, dtype=np.uint64)))


def _check_name(name: str) -> None:
    """Raises ValueError unless ``name`` is in Nevergrad's registry (close names suggested)."""
    registry = _ng().optimizers.registry
    if name not in registry:
        close = difflib.get_close_matches(name, list(registry), n=5)
        hint = f"; close names: {', '.join(close)}" if close else ""
        raise ValueError(
            f"nevergrad:{name}: not an optimizer of nevergrad.optimizers.registry "
            f"({len(registry)} names, e.g. TBPSA, CMA, DiagonalCMA, OnePlusOne, NGOpt){hint}"
        )
