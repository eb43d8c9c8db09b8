"""``--preset crn``: each solver with its tuned values, trained under common random numbers.

Per task and solver, one entry: the reading (``full``, ``diagonal``, ``rank``; PGPE and CMA-ES
have one) whose tuning score in the table's ``tuned`` section is highest, with that reading's
tuned values (ties go to the earlier reading in :data:`.tuned.READINGS`). The choice reads only
the tuning seeds' scores, never the final seeds'. The labels are the tuned preset's plus
``+CRN`` (e.g. ``DMD[rank]+CRN``), so the report can set each beside the same label trained
without CRN (``--compare`` with the tuned preset's directory). ``--crn M`` shares M starts per
iteration instead of one (labels ``+CRN4``); the tuned values stay those chosen for 100
independent episodes (they are not re-tuned for the smaller population).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.data.model import Entry, Experiment
from benchmarks.leaderboard.data.table import Table
from benchmarks.leaderboard.presets.base import (
    Context,
    Preset,
    ReportSpec,
    Stage,
    experiment,
    final_budget,
    selection,
)
from benchmarks.leaderboard.presets.standard import CRN_REPORT
from benchmarks.leaderboard.presets.tuning import EPOCHS, READINGS, SEEDS, TunedReading


def _score(cell: dict[str, Any]) -> float:
    return -math.inf if cell.get("score") is None else float(cell["score"])


def best_reading(tuned: dict[str, dict[str, Any]], solver: str) -> TunedReading:
    """The reading of ``solver`` with the highest tuning score among ``tuned`` (label -> cell).

    Raises:
        ValueError: ``tuned`` has no entry for any reading of ``solver``.
    """
    found = [r for r in READINGS if r.solver == solver and str(r.label) in tuned]
    if not found:
        raise ValueError(f"the table's tuned section has no entry for {solver}")
    return max(found, key=lambda r: _score(tuned[str(r.label)]))  # max: the first of equals


def entries(cfg: Config, table: Table) -> list[Entry]:
    """One CRN entry per selected (task, solver), with its best reading's tuned values.

    Raises:
        ValueError: the tuned section lacks a task or solver (run ``--preset tuned`` first), or
            the table lacks a cell.
    """
    tasks, solvers = selection(cfg)
    out = []
    for task in sorted(tasks):
        section = table.tuned(task)
        if not section:
            raise ValueError(
                f"the table's tuned section has no entry for {task}: run --preset tuned first"
            )
        for solver in sorted(solvers, key=[r.solver for r in READINGS].index):
            r = best_reading(section, solver)
            values = section[str(r.label)]["values"]
            label = dataclasses.replace(r.label, crn=max(cfg.crn, 1))
            out.append(Entry(task, label, table.hyperparameters(task, solver, values)))
    return out


class CRN(Preset):
    """One stage: every solver's best tuned reading under common random numbers."""

    name = "crn"
    summary = "the tuned values under common random numbers"

    refuses = (
        *Preset.refuses,
        ("sweep", "--sweep and --preset crn exclude each other"),
    )

    def stages(self, cfg: Config) -> tuple[Stage, ...]:
        """One stage in ``--out``."""

        def plan(ctx: Context) -> Experiment:
            seeds, epochs = final_budget(ctx.cfg, SEEDS, EPOCHS)
            starts = max(ctx.cfg.crn, 1)  # --crn M: M shared starts; else one
            return experiment(
                self.name, ctx.cfg, entries(ctx.cfg, ctx.table), seeds, epochs, starts
            )

        return (Stage("final", "", plan),)

    def report(self, cfg: Config) -> ReportSpec:
        """The CRN comparison (``--compare``: the tuned run) and the claims under CRN."""
        return CRN_REPORT
