"""The tuned preset's grids and stages: readings, grid points, the tuning seeds, the choice.

:mod:`.tuned` runs them (``--preset tuned``) and records the choice; :mod:`.crn` and
:mod:`.crn_starts` plan from the same readings, seeds and scores.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from benchmarks.leaderboard.analysis.scoring import best, tuning_score
from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.data.model import Entry, Experiment, Label, Row, check_budgets
from benchmarks.leaderboard.data.table import Table
from benchmarks.leaderboard.presets.base import experiment, final_budget, selection
from benchmarks.leaderboard.presets.spaces import space
from ps_solvers.registry import SOLVERS

TUNE_SEED0 = 1000
"""The first tuning seed; the final stage's seeds start at 0."""
SEEDS, EPOCHS = 25, 100
"""The final stage's default seeds and epochs."""
STAGES = ("tune-1", "tune-2")
"""Subdirectories of ``--out`` holding the two tuning stages."""


@dataclasses.dataclass(frozen=True)
class TunedReading:
    """A solver under one reading of the source: options it fixes and its first grid."""

    solver: str
    name: str
    """``full``, ``diagonal``, ``rank``, or empty (PGPE and CMA-ES: one reading)."""
    fixed: dict[str, Any]
    grid: dict[str, tuple[Any, ...]]
    """The first grid (empty: not tuned, CMA-ES's pycma defaults)."""

    @property
    def label(self) -> Label:
        """The final stage's label, e.g. ``DMD[diagonal]`` (PGPE, CMA-ES: the solver)."""
        return Label(self.solver, self.name or None)


def _readings(solver: str) -> tuple[TunedReading, ...]:
    """The readings of ``solver`` from its tuning space (:data:`.spaces.SPACES`)."""
    sp = space(solver)
    grid = {} if sp.step is None else {sp.step: sp.grid}
    if not sp.covariances:  # one reading: the solver's own (PGPE; CMA-ES, not tuned)
        return (TunedReading(solver, "", {}, grid),)
    raw = {"returns": "raw"} if sp.rank else {}
    out = [
        TunedReading(solver, c, {"covariance": c, **raw, **sp.first}, grid) for c in sp.covariances
    ]
    if sp.rank and sp.step is not None:
        rank = {sp.step: sp.rank, "covariance": sp.covariances}
        out.append(TunedReading(solver, "rank", {"returns": "rank", **sp.first}, rank))
    return tuple(out)


READINGS = tuple(r for s in SOLVERS for r in _readings(s))
"""Every (solver, reading) of the tuned preset."""


@dataclasses.dataclass(frozen=True)
class Point:
    """One grid point of a reading on a task."""

    task: str
    reading: TunedReading
    values: dict[str, Any]

    @property
    def label(self) -> Label:
        """E.g. ``DMD[rank,eta=0.5,covariance=diagonal]``."""
        return Label.of(self.reading.solver, self.reading.name, self.values)


def with_source(
    grid: dict[str, tuple[Any, ...]], cell: dict[str, Any], reading: TunedReading
) -> dict[str, tuple[Any, ...]]:
    """The grid plus the source's value of each swept name (raw readings of thesis cells)."""
    if cell["source"] != "thesis" or reading.name == "rank":
        return grid
    out = {}
    for k, values in grid.items():
        merged = set(values) | ({cell["values"][k]} if k in cell["values"] else set())
        out[k] = tuple(sorted(merged, key=lambda v: (v is not None, v or 0)))
    return out


def _points(task: str, reading: TunedReading, grid: dict[str, tuple[Any, ...]]) -> list[Point]:
    """The product of the grid in grid order (the last name varies fastest)."""
    combos = [dict()]  # type: list[dict[str, Any]]
    for k, values in grid.items():
        combos = [{**c, k: v} for c in combos for v in values]
    return [Point(task, reading, c) for c in combos] if grid else []


def selected(cfg: Config) -> list[tuple[str, TunedReading]]:
    """The (task, reading) pairs that ``--tasks`` and ``--solvers`` keep."""
    tasks, solvers = selection(cfg)
    return [(t, r) for t in sorted(tasks) for r in READINGS if r.solver in solvers]


def first_points(cfg: Config, table: Table) -> list[Point]:
    """Every point of every first grid."""
    return [
        p
        for task, r in selected(cfg)
        for p in _points(task, r, with_source(r.grid, table.cell(task, r.solver), r))
    ]


def second_points(table: Table, best: Point) -> list[Point]:
    """ADMD's v x restart grid at ``best`` (a point of its first grid).

    Its point with the first grid's v and restart is ``best`` itself.
    """
    cell = table.cell(best.task, best.reading.solver)
    sp = space(best.reading.solver)
    out = []
    for p in _points(best.task, best.reading, with_source(sp.second, cell, best.reading)):
        same = all(p.values[k] == sp.first[k] for k in sp.second)
        out.append(best if same else dataclasses.replace(p, values={**best.values, **p.values}))
    return out


def choose(points: list[Point], scores: dict[Label, float]) -> Point:
    """The highest-scoring point; ties go to the smaller step, then to the earlier point."""
    step = space(points[0].reading.solver).step
    steps = [p.values.get(step, 0.0) if step else 0.0 for p in points]
    return points[best([scores[p.label] for p in points], steps)]


def _hp(table: Table, p: Point) -> dict[str, Any]:
    return table.hyperparameters(p.task, p.reading.solver, p.reading.fixed, p.values)


def tuning_seeds(cfg: Config) -> tuple[int, ...]:
    """The tuning seeds.

    Raises:
        ValueError: a tuning budget below 1, or final seeds that would reach the tuning seeds.
    """
    check_budgets(tune_seeds=cfg.tune_seeds, tune_epochs=cfg.tune_epochs)
    final = len(final_budget(cfg, SEEDS, EPOCHS)[0])  # the final stage's budget, checked first
    if final > TUNE_SEED0:
        raise ValueError(f"--seeds {final} would reach the tuning seeds ({TUNE_SEED0}...)")
    return tuple(range(TUNE_SEED0, TUNE_SEED0 + cfg.tune_seeds))


def _entries(table: Table, points: list[Point]) -> list[Entry]:
    return [Entry(p.task, p.label, _hp(table, p)) for p in points]


def stage_one(cfg: Config, table: Table) -> Experiment:
    """The first grids (CMA-ES: not tuned, not run here)."""
    seeds = tuning_seeds(cfg)
    entries = _entries(table, first_points(cfg, table))
    return experiment("tuned-1", cfg, entries, seeds, cfg.tune_epochs)


def scores(rows: Sequence[Row]) -> dict[str, dict[Label, float]]:
    """The tuning score of every (task, label) of ``rows``, task -> label -> score."""
    by: dict[tuple[str, Label], list[Row]] = {}
    for r in rows:
        by.setdefault((r.task, r.label), []).append(r)
    out: dict[str, dict[Label, float]] = {}
    for (task, label), rs in by.items():
        out.setdefault(task, {})[label] = tuning_score(rs)
    return out


def firsts(cfg: Config, table: Table) -> dict[tuple[str, Label], list[Point]]:
    """The first grid's points of every (task, reading), by (task, reading label)."""
    by: dict[tuple[str, Label], list[Point]] = {}
    for p in first_points(cfg, table):
        by.setdefault((p.task, p.reading.label), []).append(p)
    return by


def stage_two(cfg: Config, table: Table, rows: Sequence[Row]) -> Experiment:
    """ADMD's second grids, at the best points of the first (scored from stage 1's ``rows``)."""
    found, points = scores(rows), []
    for (task, _), pts in firsts(cfg, table).items():
        if space(pts[0].reading.solver).second:
            top = choose(pts, found[task])
            points += [p for p in second_points(table, top) if p is not top]
    entries = _entries(table, points)
    return experiment("tuned-2", cfg, entries, tuning_seeds(cfg), cfg.tune_epochs)


def finite(x: float) -> float | None:
    """``x``, or None if it is not finite (JSON has no inf or NaN)."""
    return x if math.isfinite(x) else None
