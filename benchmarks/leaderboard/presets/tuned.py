"""``--preset tuned``: every solver and reading tuned on these tasks, then compared.

Three stages, each an ordinary leaderboard directory (its ``run.json`` and ``results.jsonl``, so
each is resumable and runs on the local pool or Dask like any preset):

1. ``OUT/tune-1``: the first grid of every (task, solver, reading) on the tuning seeds
   (1000..1000+``--tune-seeds``-1, disjoint from the final seeds 0..``--seeds``-1) for
   ``--tune-epochs`` epochs. ADMD's first grid fixes v = 10, gamma = 1 and no restart.
2. ``OUT/tune-2``: ADMD's second grid, v x restart at the best point of its first grid (the
   point equal to that best one is not run again: its rows are those of stage 1).
3. ``OUT``: the chosen values, one label per (solver, reading), e.g. ``DMD[diagonal]``, for
   ``--seeds`` seeds and ``--epochs`` epochs, with the usual report.

Between 2 and 3, every grid point's score and the choice per (task, label) go to
``OUT/tuning.json`` (and ``OUT/tuning.md``) and to the ``tuned`` section of a copy of the
hyperparameter table, ``OUT/hyperparameters.json`` (with the grids, seeds, epochs, criterion and
git commit); stage 3 reads its values from that copy. The ``--config`` table is not changed
(the printed ``cp`` applies the choices to it); ``--keep-tuning`` runs stage 3 alone on the
``--config`` table's ``tuned`` section.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Sequence
from typing import Any

from benchmarks.leaderboard.config import Config
from benchmarks.leaderboard.model import Entry, Experiment, Label, Row, check_budgets, value_text
from benchmarks.leaderboard.presets.base import (
    Context,
    Output,
    Preset,
    ReportSpec,
    Stage,
    experiment,
    final_budget,
    selection,
)
from benchmarks.leaderboard.presets.spaces import copy_note, space
from benchmarks.leaderboard.provenance import git_commit
from benchmarks.leaderboard.readings import TUNED
from benchmarks.leaderboard.scoring import TUNING_CRITERION, best, tuning_score
from benchmarks.leaderboard.table import Table
from ps_solvers.registry import SOLVERS

TUNE_SEED0 = 1000
"""The first tuning seed; the final stage's seeds start at 0."""
SEEDS, EPOCHS = 25, 100
"""The final stage's default seeds and epochs."""
STAGES = ("tune-1", "tune-2")
"""Subdirectories of ``--out`` holding the two tuning stages."""
TUNING, TUNING_MD = "tuning.json", "tuning.md"
"""The files in ``--out`` with every grid point's score and the choice (JSON, markdown)."""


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


def _with_source(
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


def _selected(cfg: Config) -> list[tuple[str, TunedReading]]:
    tasks, solvers = selection(cfg)
    return [(t, r) for t in sorted(tasks) for r in READINGS if r.solver in solvers]


def first_points(cfg: Config, table: Table) -> list[Point]:
    """Every point of every first grid."""
    return [
        p
        for task, r in _selected(cfg)
        for p in _points(task, r, _with_source(r.grid, table.cell(task, r.solver), r))
    ]


def second_points(table: Table, best: Point) -> list[Point]:
    """ADMD's v x restart grid at ``best`` (a point of its first grid).

    Its point with the first grid's v and restart is ``best`` itself.
    """
    cell = table.cell(best.task, best.reading.solver)
    sp = space(best.reading.solver)
    out = []
    for p in _points(best.task, best.reading, _with_source(sp.second, cell, best.reading)):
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


def _firsts(cfg: Config, table: Table) -> dict[tuple[str, Label], list[Point]]:
    by: dict[tuple[str, Label], list[Point]] = {}
    for p in first_points(cfg, table):
        by.setdefault((p.task, p.reading.label), []).append(p)
    return by


def stage_two(cfg: Config, table: Table, rows: Sequence[Row]) -> Experiment:
    """ADMD's second grids, at the best points of the first (scored from stage 1's ``rows``)."""
    found, points = scores(rows), []
    for (task, _), pts in _firsts(cfg, table).items():
        if space(pts[0].reading.solver).second:
            top = choose(pts, found[task])
            points += [p for p in second_points(table, top) if p is not top]
    entries = _entries(table, points)
    return experiment("tuned-2", cfg, entries, tuning_seeds(cfg), cfg.tune_epochs)


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _result(step: int, p: Point, found: dict[Label, float]) -> dict[str, Any]:
    label = str(p.label)
    return {"step": step, "label": label, "values": p.values, "score": _finite(found[p.label])}


def _choice(table: Table, pts: list[Point], found: dict[Label, float]) -> dict[str, Any]:
    """The chosen values of one (task, reading), with every grid point's score."""
    reading = pts[0].reading
    top = choose(pts, found)
    cell = table.cell(top.task, reading.solver)
    results = [_result(1, p, found) for p in pts]
    grids = [_with_source(reading.grid, cell, reading)]
    if space(reading.solver).second:
        second = second_points(table, top)
        results += [_result(2, p, found) for p in second]
        grids.append(_with_source(space(reading.solver).second, cell, reading))
        top = choose(second, found)
    return {
        "solver": reading.solver,
        "reading": reading.name or None,
        "values": {**reading.fixed, **top.values},
        "source": "tuned",
        "score": _finite(found[top.label]),
        "grids": [{k: list(v) for k, v in g.items()} for g in grids],
        "results": results,
    }


def tuned_section(cfg: Config, table: Table, rows: Sequence[Row], commit: str) -> dict[str, Any]:
    """Every grid point's score and the choice per (task, label), from the tuning ``rows``.

    CMA-ES is not tuned: its entry says so and keeps the table's values (pycma defaults).
    """
    found = scores(rows)
    provenance = {
        "criterion": TUNING_CRITERION,
        "seeds": list(tuning_seeds(cfg)),
        "epochs": cfg.tune_epochs,
        "episodes": cfg.episodes,
        "eval_episodes": cfg.eval_episodes,
        "git_commit": commit,
    }
    tasks: dict[str, dict[str, Any]] = {}
    firsts = _firsts(cfg, table)
    for task, r in _selected(cfg):
        if r.grid:
            entry = _choice(table, firsts[(task, r.label)], found[task])
        else:
            entry = {"solver": r.solver, "reading": None, "values": {}, "score": None}
            entry |= {"source": "pycma defaults (not tuned)", "grids": [], "results": []}
        tasks.setdefault(task, {})[str(r.label)] = {**entry, **provenance}
    return tasks


def with_tuned(table: Table, tasks: dict[str, dict[str, Any]]) -> Table:
    """The table with ``tasks`` merged into its ``tuned`` section (other tasks' entries kept)."""
    doc = table.doc
    old = doc.get("tuned", {"description": TUNED_DESCRIPTION, "tasks": {}})
    merged = {t: {**old["tasks"].get(t, {}), **cells} for t, cells in tasks.items()}
    return table.with_doc({**doc, "tuned": {**old, "tasks": {**old["tasks"], **merged}}})


TUNED_DESCRIPTION = (
    "Chosen by `python -m benchmarks.leaderboard --preset tuned` per task and label "
    "(solver[reading]): values, the score of every grid point (results), grids, tuning seeds, "
    "epochs, criterion and git commit."
)


TABLE_COPY = "hyperparameters.json"
"""The table with the tuning's choices, in ``--out`` (the final stage's table)."""


def final_stage(cfg: Config, table: Table) -> Experiment:
    """One entry per (task, solver, reading) with the values of the table's ``tuned`` section."""
    entries = []
    for task, r in _selected(cfg):
        tuned = table.tuned(task).get(str(r.label))
        if tuned is None:
            raise ValueError(f"the table's tuned section has no entry for {r.label} on {task}")
        entries.append(Entry(task, r.label, table.hyperparameters(task, r.solver, tuned["values"])))
    seeds, epochs = final_budget(cfg, SEEDS, EPOCHS)
    return experiment("tuned", cfg, entries, seeds, epochs)


def _values_text(values: dict[str, Any]) -> str:
    return ", ".join(f"{k}={value_text(v)}" for k, v in values.items()) or "-"


def kept(path: str, section: dict[str, Any]) -> dict[str, Any]:
    """The tuned section already in ``path`` if it equals ``section`` but for ``git_commit``.

    A rerun on finished tuning stages then keeps the commit that computed their rows.
    """
    if not os.path.exists(path):
        return section
    with open(path) as f:
        old = json.load(f)

    def strip(doc: dict[str, Any]) -> Any:
        return {t: {k: {**e, "git_commit": None} for k, e in c.items()} for t, c in doc.items()}

    return old if strip(old) == strip(json.loads(json.dumps(section))) else section


class Tuned(Preset):
    """``--preset tuned``: two tuning stages, the write-back, then the final stage."""

    name = "tuned"
    summary = "tune every solver and reading on tuning seeds, then compare"

    refuses = (
        ("crn", "--crn and --preset tuned exclude each other (see --preset crn)"),
        ("sweep", "--sweep and --preset tuned exclude each other"),
    )

    def stages(self, cfg: Config) -> tuple[Stage, ...]:
        """``tune-1``, ``tune-2`` (writes tuning.json, tuning.md and the table), final.

        With ``--keep-tuning`` only the final stage, on the table's tuned section as it is.
        """
        final = Stage("final", "", lambda ctx: final_stage(ctx.cfg, ctx.table))
        if cfg.keep_tuning:
            return (final,)
        return (
            Stage(STAGES[0], STAGES[0], lambda ctx: stage_one(ctx.cfg, ctx.table)),
            Stage(
                STAGES[1],
                STAGES[1],
                lambda ctx: stage_two(ctx.cfg, ctx.table, ctx.rows),
                self._write_back,
            ),
            final,
        )

    @staticmethod
    def _write_back(ctx: Context, rows: list[Row]) -> Output:
        """tuning.json, tuning.md and the table with the choices, all in ``--out``.

        The final stage runs on that table; the ``--config`` table is not changed (the note
        prints the ``cp`` that applies the choices to it, e.g. for ``--keep-tuning``).
        """
        section = tuned_section(ctx.cfg, ctx.table, ctx.rows, git_commit())
        section = kept(os.path.join(ctx.cfg.out, TUNING), section)
        files = {TUNING: section, TUNING_MD: markdown(section)}
        path = os.path.join(ctx.cfg.out, TABLE_COPY)
        table = Table(path, with_tuned(ctx.table, section).doc)
        return Output(files, table, copy_note("the tuning's choices", path, ctx.table.path))

    def report(self, cfg: Config) -> ReportSpec:
        """The claims under the tuned readings (thesis table: ``--compare``'s rows)."""
        return ReportSpec(readings=TUNED)


def markdown(tasks: dict[str, dict[str, Any]]) -> str:
    """``tuning.md``: per task, the choice per label, then every grid point's score."""
    lines = ["# Tuning stage of --preset tuned", "", f"Score: {TUNING_CRITERION}.", ""]
    for task, labels in tasks.items():
        lines += [f"## {task}", "", "| label | chosen | score | grid points |", "|---|---|---|---|"]
        for label, e in labels.items():
            chosen = _values_text(e["values"]) if e["results"] else e["source"]
            score = "-" if e["score"] is None else f"{e['score']:.4g}"
            lines.append(f"| {label} | {chosen} | {score} | {len(e['results'])} |")
        lines += ["", "| label | step | grid point | score |", "|---|---|---|---|"]
        for label, e in labels.items():
            for r in e["results"]:
                score = "-inf" if r["score"] is None else f"{r['score']:.4g}"
                lines.append(f"| {label} | {r['step']} | {_values_text(r['values'])} | {score} |")
        lines.append("")
    return "\n".join(lines)
