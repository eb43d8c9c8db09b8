"""``--preset crn``: each solver with its tuned values, trained under common random numbers.

Per task and solver, one entry: the reading (``full``, ``diagonal``, ``rank``; PGPE and CMA-ES
have one) whose tuning score in the table's ``tuned`` section is highest, with that reading's
tuned values (ties go to the earlier reading in :data:`.tune.READINGS`). The choice reads only
the tuning seeds' scores, never the final seeds'. The labels are the tuned preset's plus
``+CRN`` (e.g. ``DMD[rank]+CRN``), so the report can set each beside the same label trained
without CRN (``--compare`` with the tuned preset's directory).
"""

from __future__ import annotations

import math
from typing import Any

from benchmarks.leaderboard.config import CRN_SUFFIX, Config
from benchmarks.leaderboard.plan import Entry, selection
from benchmarks.leaderboard.tune import EPOCHS, READINGS, SEEDS, Reading
from ps_solvers.registry import default_hyperparameters

__all__ = ["EPOCHS", "SEEDS", "best_reading", "entries"]


def _score(cell: dict[str, Any]) -> float:
    return -math.inf if cell.get("score") is None else float(cell["score"])


def best_reading(tuned: dict[str, dict[str, Any]], solver: str) -> Reading:
    """The reading of ``solver`` with the highest tuning score among ``tuned`` (label -> cell).

    Raises:
        ValueError: ``tuned`` has no entry for any reading of ``solver``.
    """
    found = [r for r in READINGS if r.solver == solver and r.label in tuned]
    if not found:
        raise ValueError(f"the table's tuned section has no entry for {solver}")
    return max(found, key=lambda r: _score(tuned[r.label]))  # max: the first of equals


def entries(cfg: Config, table: dict[str, Any]) -> tuple[Entry, ...]:
    """One CRN entry per selected (task, solver), with its best reading's tuned values.

    Raises:
        ValueError: ``--sweep`` is set, or the tuned section lacks a task or solver (run
            ``--preset tuned`` first).
    """
    if cfg.sweep:
        raise ValueError("--sweep and --preset crn exclude each other")
    tasks, solvers = selection(cfg)
    section = table.get("tuned", {}).get("tasks", {})
    out = []
    for task in sorted(tasks):
        if task not in section:
            raise ValueError(
                f"the table's tuned section has no entry for {task}: run --preset tuned first"
            )
        for solver in sorted(solvers, key=[r.solver for r in READINGS].index):
            r = best_reading(section[task], solver)
            cell = table["tasks"][task][solver]["values"]
            hp = {**default_hyperparameters(solver), **cell, **section[task][r.label]["values"]}
            out.append(Entry(task, r.label + CRN_SUFFIX, solver, hp))
    return tuple(out)
