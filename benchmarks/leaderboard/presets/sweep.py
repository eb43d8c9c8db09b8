"""``--sweep``: grid searches for the table cells without a published value, and their choice.

One stage over :func:`grid` (the tuning spaces' ``sweep`` grids) for every cell of REPS and PGPE
whose source is not the thesis;
afterwards each cell takes the grid value that :func:`.scoring.tuning_score` ranks best (ties to
the smaller step, then the earlier value: :func:`.scoring.best`, the tuned preset's rule). The
table with the choice goes to ``--out`` (:data:`CHOICE`); the table in use is not changed.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from benchmarks.leaderboard.analysis.scoring import TUNING_CRITERION, best, tuning_score
from benchmarks.leaderboard.analysis.stats import final_stats
from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.data.model import Experiment, Label, Row
from benchmarks.leaderboard.data.provenance import git_commit
from benchmarks.leaderboard.data.table import Table
from benchmarks.leaderboard.presets.base import (
    Context,
    Output,
    Preset,
    Stage,
    experiment,
    final_budget,
)
from benchmarks.leaderboard.presets.spaces import SPACES, copy_note
from benchmarks.leaderboard.presets.standard import Study, study_entries

CHOICE = "hyperparameters.json"
"""The file in ``--out`` with the table and the sweep's choice (the ``--config`` is not changed)."""


def grid(solver: str) -> dict[str, tuple[Any, ...]]:
    """``--sweep``'s grid of ``solver``: its step over :attr:`.spaces.Space.sweep` (empty: none)."""
    sp = SPACES.get(solver)
    return {} if sp is None or sp.step is None or not sp.sweep else {sp.step: sp.sweep}


def studies(table: Table) -> tuple[Study, ...]:
    """One study per table cell of a swept solver (:func:`grid`) whose source is not the thesis."""
    return tuple(
        Study((task,), (solver,), grid(solver))
        for task, cells in table.doc["tasks"].items()
        for solver, cell in cells.items()
        if grid(solver) and cell["source"] != "thesis"
    )


def choice(table: Table, exp: Experiment, rows: list[Row]) -> Table:
    """The table with the best grid value of every swept cell (see the module docstring)."""
    stats = final_stats(rows)
    by_label: dict[tuple[str, Label], list[Row]] = {}
    for r in rows:
        by_label.setdefault((r.task, r.label), []).append(r)
    cells: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for e in exp.entries:
        values = {k: e.hp[k] for k in grid(e.solver)}
        st = stats[(e.task, e.label)]
        summary: dict[str, Any] = {"values": values, **st.summary()}
        if st.gap is not None:
            summary["final_gap"] = float(np.mean(st.gap))
        summary["score"] = tuning_score(by_label[(e.task, e.label)])
        cells.setdefault((e.task, e.solver), []).append(summary)
    budget = {
        "seeds": list(exp.seeds),
        "epochs": exp.epochs,
        "seeds_per_job": exp.seeds_per_job,
        "episodes": exp.episodes,
        "eval_episodes": exp.eval_episodes,
        "git_commit": git_commit(),
    }
    doc = {**table.doc, "tasks": {t: dict(c) for t, c in table.doc["tasks"].items()}}
    for (task, solver), results in cells.items():
        (step,) = grid(solver)
        top = results[best([r["score"] for r in results], [r["values"][step] for r in results])]
        cell = doc["tasks"][task][solver]
        doc["tasks"][task][solver] = {
            **cell,
            "values": {**cell["values"], **top["values"]},
            "source": "sweep",
            "sweep": {**budget, "criterion": TUNING_CRITERION, "results": results},
        }
    return table.with_doc(doc)


class Sweep(Preset):
    """``--sweep`` (a preset in all but name): the grids, then the choice written back."""

    name = "sweep"
    summary = "sweep the table cells not from the thesis (REPS, PGPE); the choice goes to --out"

    def stages(self, cfg: Config) -> tuple[Stage, ...]:
        """One stage in ``--out``; afterwards the table with the choice."""

        def plan(ctx: Context) -> Experiment:
            seeds, epochs = final_budget(ctx.cfg, ctx.cfg.sweep_seeds, ctx.cfg.sweep_epochs)
            entries = study_entries(ctx.cfg, ctx.table, studies(ctx.table))
            return experiment(self.name, ctx.cfg, entries, seeds, epochs, ctx.cfg.crn)

        def after(ctx: Context, rows: list[Row]) -> Output:
            chosen = choice(ctx.table, plan(ctx), rows)
            path = os.path.join(ctx.cfg.out, CHOICE)
            note = copy_note("the sweep's choice", path, ctx.table.path)
            return Output(files={CHOICE: chosen.doc}, note=note)

        return (Stage("final", "", plan, after),)
