"""``--sweep``: grid searches for the table cells without a published value, and their choice."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from benchmarks.leaderboard.config import Study
from benchmarks.leaderboard.report import git_commit
from benchmarks.leaderboard.stats import final_stats
from benchmarks.leaderboard.table import write_table

if TYPE_CHECKING:
    from benchmarks.leaderboard.plan import Experiment

GRID = {"REPS": {"epsilon": (0.1, 0.5, 1.0, 2.0)}, "PGPE": {"eta": (0.01, 0.1, 1.0)}}
"""The grids per solver (CMA-ES: pycma defaults, not swept)."""


def studies(table: dict[str, Any]) -> tuple[Study, ...]:
    """One study per table cell of a solver in :data:`GRID` whose source is not the thesis."""
    return tuple(
        Study((task,), (solver,), GRID[solver])
        for task, cells in table["tasks"].items()
        for solver, cell in cells.items()
        if solver in GRID and cell["source"] != "thesis"
    )


def write_choice(path: str, table: dict, experiment: Experiment, rows: list[dict]) -> None:
    """Writes the best grid value per swept cell into the table.

    The best: the highest mean final eval_return; on LQR tasks the lowest mean final exact gap
    of the mean policy (as the report ranks them: one unstable sample dominates a sampled LQR
    return).
    """
    stats, cells = final_stats(rows), {}
    for e in experiment.entries:
        values = {k: e.hp[k] for k in GRID[e.solver]}
        st = stats[(e.task, e.label)]
        summary = st.summary()
        if st.gap is not None:
            summary["final_gap"] = float(np.mean(st.gap))
        cells.setdefault((e.task, e.solver), []).append({"values": values, **summary})
    budget = {
        "seeds": list(experiment.seeds),
        "epochs": experiment.epochs,
        "seeds_per_job": experiment.seeds_per_job,
        "episodes": experiment.episodes,
        "eval_episodes": experiment.eval_episodes,
        "git_commit": git_commit(),
    }
    for (task, solver), results in cells.items():
        if "final_gap" in results[0]:
            best = min(results, key=lambda r: np.nan_to_num(r["final_gap"], nan=np.inf))
            criterion = "lowest mean final exact gap of the mean policy"
        else:
            best = max(results, key=lambda r: np.nan_to_num(r["final_mean"], nan=-np.inf))
            criterion = "highest mean final eval_return"
        cell = table["tasks"][task][solver]
        cell["values"] = {**cell["values"], **best["values"]}
        cell["source"] = "sweep"
        cell["sweep"] = {**budget, "criterion": criterion, "results": results}
    write_table(path, table)
