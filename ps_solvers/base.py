"""The ask/tell contract every solver follows (pycma's ``OOOptimizer``, evosax's state shape).

A solver object holds only its frozen hyperparameters. All mutable search state lives in a frozen
dataclass returned by ``init`` and ``tell``; randomness comes in as an explicit generator::

    solver = DMD(DMDParams(eta=0.1))
    state = solver.init(dim)
    for _ in range(iterations):
        thetas = solver.ask(state, rng, 100)          # (100, dim)
        returns = evaluate(thetas)                    # (100,), to be MAXIMIZED
        state = solver.tell(state, thetas, returns)
    solver.mean(state)                                # the current mean parameters
    solver.sample(state, rng, 100)                    # evaluation samples, never told
    solver.diagnostics(state)                         # Diagnostics(log_std=..., ess=..., ...)

The caller owns evaluation. All solvers **maximize** the returns they are told. The runner
(:func:`ps_solvers.optimize`) calls ``init`` once per run, then per iteration one ``ask`` with
the same ``n`` (its ``episodes``) and one ``tell`` of exactly those samples: never two asks
before a tell. ``init`` may take ``population`` (that ``n``), ``budget`` (the run's training
episodes) and ``iterations_per_epoch`` as keywords (:func:`ps_solvers.contracts.init_state`;
docs/extending.md).

An algorithm file holds its Params and State dataclasses and pure functions, bundled in an
:class:`Algorithm`; its solver class only names them (``class DMD(AskTell[DMDParams,
DMDState])`` sets ``name`` and ``algorithm``). :class:`AskTell` does the rest for every solver:
the start N(0, init_cov I), input validation, sampling, the mean and the diagnostics.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, Protocol, TypeVar, runtime_checkable

import numpy as np

from ps_solvers.diagnostics import Diagnostics
from ps_solvers.distributions import Gaussian
from ps_solvers.validation import check_dim, check_n, check_told


class Params(Protocol):
    """What :class:`AskTell` needs of a Params dataclass (beyond being frozen and typed)."""

    @property
    def init_cov(self) -> float:
        """Initial covariance c of the start N(0, c I)."""


class State(Protocol):
    """What :class:`AskTell` needs of a State dataclass (beyond being frozen)."""

    @property
    def diagnostics(self) -> Diagnostics:
        """Search diagnostics of the last update (all None before the first)."""


P = TypeVar("P", bound=Params)
S = TypeVar("S", bound=State)


@runtime_checkable
class Solver(Protocol):
    """Interface of a black-box policy-search solver."""

    name: str
    params: Any

    def init(self, dim: int) -> Any:
        """Initial state: search distribution with mean 0 and covariance ``params.init_cov * I``.

        A solver's ``init`` may also take the keywords ``population``, ``budget`` and
        ``iterations_per_epoch`` (:data:`ps_solvers.contracts.INIT_BUDGETS`); the runner passes
        those it names.
        """

    def ask(self, state: Any, rng: np.random.Generator, n: int) -> np.ndarray:
        """Draws ``n`` parameter vectors, shape ``(n, dim)``, to be told with their returns."""

    def tell(self, state: Any, samples: np.ndarray, returns: np.ndarray) -> Any:
        """Returns the updated state given the returns (to be maximized) of ``samples``."""

    def sample(self, state: Any, rng: np.random.Generator, n: int) -> np.ndarray:
        """Draws ``n`` parameter vectors of the search distribution for evaluation (not told)."""

    def mean(self, state: Any) -> np.ndarray:
        """Mean parameter vector of the current search distribution, shape ``(dim,)``."""

    def diagnostics(self, state: Any) -> Diagnostics:
        """Search diagnostics of the last update (fields None where not applicable or before it)."""


class SearchDistribution(Protocol):
    """What :class:`AskTell` needs of a state's search distribution (e.g. a ``Gaussian``)."""

    @property
    def dim(self) -> int:
        """Dimension of the search space."""

    @property
    def mean(self) -> np.ndarray:
        """Mean, shape ``(dim,)``."""

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws from ``rng``, shape ``(n, dim)``."""


@dataclass(frozen=True)
class Algorithm(Generic[P, S]):
    """The maths of one algorithm: its hyperparameter type and pure functions of its state.

    Attributes:
        params: The frozen Params dataclass; ``params()`` holds the defaults.
        init: ``init(x0) -> state``, the state whose search distribution is the protocol's start
            ``x0 = N(0, params.init_cov I)`` (the State class itself if ``x0`` is its first field).
        update: ``update(state, samples, returns, params) -> state``, one step from validated
            samples of ``search(state, params)`` and their returns (maximized).
        search: ``search(state, params)``, the state's search distribution: ``sample`` draws
            from it, ``mean`` returns its mean, told samples must have its ``dim``, and ``ask``
            draws from it too unless ``ask`` is given.
        ask: ``ask(state, rng, n, params) -> samples``, for an algorithm whose ``ask`` is not
            a plain draw from the search distribution (pycma's fixes the population to tell).
    """

    params: type[P]
    init: Callable[[Gaussian], S]
    update: Callable[[S, np.ndarray, np.ndarray, P], S]
    search: Callable[[S, P], SearchDistribution]
    ask: Callable[[S, np.random.Generator, int, P], np.ndarray] | None = None


class AskTell(Generic[P, S]):
    """An :class:`Algorithm` behind the :class:`Solver` interface (the plumbing of every solver).

    A subclass sets the class attributes ``name`` and ``algorithm`` and nothing else (ADMD
    sets ``name`` per instance instead, from its variant).

    Args:
        params: Hyperparameters, an instance of ``algorithm.params`` (default: its defaults).

    Raises:
        TypeError: If ``params`` is not an instance of ``algorithm.params``.
    """

    name: str
    algorithm: ClassVar[Algorithm[Any, Any]]

    def __init__(self, params: P | None = None) -> None:
        if params is None:
            params = self.algorithm.params()
        elif not isinstance(params, self.algorithm.params):
            raise TypeError(
                f"{type(self).__name__} needs {self.algorithm.params.__name__}, got {params!r}"
            )
        self.params: P = params

    def init(self, dim: int) -> S:
        """Initial state: search distribution N(0, ``params.init_cov`` I) in ``dim`` dimensions."""
        return self.algorithm.init(Gaussian.isotropic(check_dim(dim), self.params.init_cov))

    def ask(self, state: S, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n >= 2`` parameter vectors to be told, shape ``(n, dim)``, drawn with ``rng``."""
        n = check_n(n, 2)
        if self.algorithm.ask is not None:
            return self.algorithm.ask(state, rng, n, self.params)
        return self._search(state).sample(rng, n)

    def tell(self, state: S, samples: np.ndarray, returns: np.ndarray) -> S:
        """The next state from ``samples`` and their ``returns`` (maximized), both validated.

        Raises:
            ValueError: On shapes that do not match, fewer than 2 samples or non-finite
                entries (see :func:`ps_solvers.validation.check_told`), or samples the
                algorithm cannot use (e.g. not the ones its last ``ask`` returned).
        """
        samples, returns = check_told(samples, returns, self._search(state).dim)
        return self.algorithm.update(state, samples, returns, self.params)

    def sample(self, state: S, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n >= 1`` draws of the search distribution for evaluation; they are never told."""
        return self._search(state).sample(rng, check_n(n, 1))

    def _search(self, state: S) -> SearchDistribution:
        return self.algorithm.search(state, self.params)

    def mean(self, state: S) -> np.ndarray:
        """Mean of the search distribution, a fresh float64 array of shape ``(dim,)``."""
        return np.array(self._search(state).mean, dtype=np.float64, copy=True)

    def diagnostics(self, state: S) -> Diagnostics:
        """The diagnostics that the last update stored in ``state`` (all None before it)."""
        return state.diagnostics
