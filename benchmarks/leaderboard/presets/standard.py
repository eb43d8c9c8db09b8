"""The presets that run tasks x solvers x a grid of overrides: quick, full and the ablations."""

from __future__ import annotations

import dataclasses
import itertools
from typing import Any

import ps_envs
from benchmarks.leaderboard.analysis.readings import TUNED_CRN
from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.data.model import Entry, Label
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
from ps_solvers.registry import SOLVERS


@dataclasses.dataclass(frozen=True)
class Study:
    """Tasks x solvers x the product of a hyperparameter grid (overrides of the table)."""

    tasks: tuple[str, ...]
    solvers: tuple[str, ...]
    grid: dict[str, tuple[Any, ...]] = dataclasses.field(default_factory=dict)


CRN_NOTE = (
    "The source's claims are evaluated in its own reading (plain labels) in the full preset's "
    "report and under the tuned readings in the tuned preset's; here under common random numbers."
)
CRN_REPORT = ReportSpec(readings=(TUNED_CRN,), crn_comparison=True, note=CRN_NOTE)
"""The report of any run trained under common random numbers."""


def study_entries(cfg: Config, table: Table, studies: tuple[Study, ...]) -> list[Entry]:
    """The entries of the studies, restricted to ``--tasks`` and ``--solvers``.

    Raises:
        ValueError: an unknown task or solver, or a missing table cell.
    """
    tasks, solvers = selection(cfg)
    entries = []
    for st in studies:
        for task, solver in itertools.product(st.tasks, st.solvers):
            if task not in tasks or solver not in solvers:
                continue
            table.cell(task, solver)
            for combo in itertools.product(*st.grid.values()):
                over = dict(zip(st.grid, combo, strict=True))
                label = Label.of(solver, overrides=over, crn=cfg.crn)
                entries.append(Entry(task, label, table.hyperparameters(task, solver, over)))
    return entries


@dataclasses.dataclass(frozen=True)
class Standard(Preset):
    """One stage: the studies for the default seeds and epochs; ``--crn`` trains under CRN."""

    name: str
    summary: str
    seeds: int
    epochs: int
    studies: tuple[Study, ...]

    def stages(self, cfg: Config) -> tuple[Stage, ...]:
        """One stage in ``--out``."""

        def plan(ctx: Context) -> Any:
            seeds, epochs = final_budget(ctx.cfg, self.seeds, self.epochs)
            entries = study_entries(ctx.cfg, ctx.table, self.studies)
            return experiment(self.name, ctx.cfg, entries, seeds, epochs, ctx.cfg.crn)

        return (Stage("final", "", plan),)

    def report(self, cfg: Config) -> ReportSpec:
        """Claims on the plain labels; under ``--crn``, the CRN comparison and reading."""
        return CRN_REPORT if cfg.crn else ReportSpec()


ALL, PF, CP = tuple(ps_envs.TASKS), "ps_envs/PendulumFixed-v0", "ps_envs/CartPole-v0"
COV, ETA = (0.005, 0.05, 0.5, 5.0), (0.001, 0.01, 0.1, 1.0)
EVERY = (Study(ALL, tuple(SOLVERS)),)
QUICK = Standard("quick", "every solver on every task, 3 seeds x 10 epochs", 3, 10, EVERY)
FULL = Standard("full", "every solver on every task, 25 seeds x 100 epochs", 25, 100, EVERY)
ABLATIONS = (
    Standard(
        "ablation-cov",
        "DMD and ADMD-1 over the initial covariance",
        25,
        100,
        (
            Study((PF,), ("DMD", "ADMD-1"), {"init_cov": COV}),
            Study(("ps_envs/LQR5-v0",), ("ADMD-1",), {"init_cov": COV}),
        ),
    ),
    Standard(
        "ablation-eta",
        "DMD and ADMD-1 over the step eta",
        25,
        100,
        (Study((PF, CP), ("DMD", "ADMD-1"), {"eta": ETA}),),
    ),
    Standard(
        "ablation-v",
        "ADMD-1 over v",
        25,
        100,
        (Study((PF, CP), ("ADMD-1",), {"v": (3.0, 10.0, 30.0, 100.0)}),),
    ),
    Standard(
        "ablation-restart",
        "ADMD-1 over v and the restart period",
        25,
        100,
        (Study((CP,), ("ADMD-1",), {"v": (3.0, 30.0), "restart": (None, 5, 10, 25)}),),
    ),
    Standard(
        "ablation-gamma",
        "ADMD-1 over eta and gamma",
        25,
        100,
        (Study((PF,), ("ADMD-1",), {"eta": (0.001, 0.1), "gamma": (1.0, 2.0, 4.0, 8.0)}),),
    ),
)
