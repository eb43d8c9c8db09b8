"""The tuning spaces, as data: per solver its step and the grids every tuning preset searches.

One table (:data:`SPACES`) that the tuned preset (its readings and grids), ``--sweep`` (its
grids of the table cells without a published value) and the crn-starts preset (which steps it
scales with the population) all read; the step's name lives here only.
"""

from __future__ import annotations

import dataclasses
import shlex
from typing import Any

RAW_ETA = (1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0)
"""The tuned preset's eta grid of the raw-returns readings (DMD, ADMD)."""
RANK_ETA = (0.25, 0.5, 1.0, 2.0, 4.0)
"""The tuned preset's eta grid of the rank reading (rank returns are O(1))."""
COVARIANCES = ("full", "diagonal")
"""The covariance fits a reading may fix."""
ADMD_FIRST: dict[str, Any] = {"v": 10.0, "gamma": 1.0, "restart": None}
"""ADMD's fixed values while its step (and covariance, rank reading) is tuned."""
ADMD_SECOND: dict[str, tuple[Any, ...]] = {"v": (3.0, 10.0, 30.0), "restart": (None, 5, 30)}
"""ADMD's second grid, at the best point of the first."""


@dataclasses.dataclass(frozen=True)
class Space:
    """One solver's tuning space."""

    step: str | None
    """The step hyperparameter (ties go to its smaller value); None: not tuned (pycma's
    defaults for CMA-ES)."""
    grid: tuple[Any, ...] = ()
    """The tuned preset's grid of the step (raw returns)."""
    covariances: tuple[str, ...] = ()
    """One reading per covariance fit, each fixing it (empty: one reading, the solver's)."""
    rank: tuple[Any, ...] = ()
    """The step's grid of the rank reading (``returns="rank"``, covariance also swept);
    empty: no rank reading (the readings then fix ``returns="raw"`` only if this is set)."""
    first: dict[str, Any] = dataclasses.field(default_factory=dict)
    """Values fixed during the first grid (ADMD's v, gamma, restart)."""
    second: dict[str, tuple[Any, ...]] = dataclasses.field(default_factory=dict)
    """A second grid at the first grid's best point (ADMD's v x restart); empty: none."""
    sweep: tuple[Any, ...] = ()
    """``--sweep``'s grid of the step for table cells not from the thesis (empty: not swept)."""
    population_step: bool = False
    """Whether the step depends on the population (crn-starts scales it per number of starts)."""


SPACES: dict[str, Space] = {
    "DMD": Space("eta", RAW_ETA, COVARIANCES, RANK_ETA, population_step=True),
    "ADMD-1": Space(
        "eta", RAW_ETA, COVARIANCES, RANK_ETA, ADMD_FIRST, ADMD_SECOND, population_step=True
    ),
    "ADMD-2": Space(
        "eta", RAW_ETA, COVARIANCES, RANK_ETA, ADMD_FIRST, ADMD_SECOND, population_step=True
    ),
    "REPS": Space(
        "epsilon",
        (0.1, 0.25, 0.5, 1.0, 2.0, 4.0),
        COVARIANCES,
        sweep=(0.1, 0.5, 1.0, 2.0),
        population_step=True,
    ),
    "PGPE": Space("eta", (1e-3, 1e-2, 1e-1, 1.0), sweep=(0.01, 0.1, 1.0)),
    "CMA-ES": Space(None),
}
"""Every built-in solver's tuning space."""


def copy_note(what: str, path: str, table_path: str) -> str:
    """The note after a tuning: where the table with ``what`` went and the ``cp`` to apply it."""
    return f"wrote the table with {what} to {path}; to use it: cp {shlex.quote(path)} " + (
        shlex.quote(table_path)
    )


def space(solver: str) -> Space:
    """The tuning space of a built-in ``solver``.

    Raises:
        ValueError: a solver without one (a plug-in), naming those that have one.
    """
    if solver not in SPACES:
        raise ValueError(f"no tuning space for {solver!r}; the tuned solvers: {list(SPACES)}")
    return SPACES[solver]
