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

The caller owns evaluation, so batching and parallelism stay outside the algorithm. All solvers
**maximize** the returns they are told (pycma minimizes; the CMA-ES wrapper flips the sign).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Solver(Protocol):
    """Interface of a black-box policy-search solver."""

    name: str
    params: Any

    def init(self, dim: int) -> Any:
        """Initial state: search distribution with mean 0 and covariance ``params.init_cov * I``."""

    def ask(self, state: Any, rng: np.random.Generator, n: int) -> np.ndarray:
        """Draws ``n`` parameter vectors, shape ``(n, dim)``, from the search distribution."""

    def tell(self, state: Any, samples: np.ndarray, returns: np.ndarray) -> Any:
        """Returns the updated state given the returns (to be maximized) of ``samples``."""

    def mean(self, state: Any) -> np.ndarray:
        """Mean parameter vector of the current search distribution, shape ``(dim,)``."""
