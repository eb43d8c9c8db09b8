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
``OUT/tuning.json`` (and ``OUT/tuning.md``) and to the ``tuned`` section of the hyperparameter
table (with the grids, seeds, epochs, criterion and git commit); stage 3 reads its values from
that section.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from benchmarks.leaderboard.config import Config
from benchmarks.leaderboard.plan import Entry, Experiment, selection
from benchmarks.leaderboard.stats import GAP_FLOOR
from ps_solvers.registry import SOLVERS, default_hyperparameters, hyperparameter_types

TUNE_SEED0 = 1000
"""The first tuning seed; the final stage's seeds start at 0."""
SEEDS, EPOCHS = 25, 100
"""The final stage's default seeds and epochs."""
STAGES = ("tune-1", "tune-2")
"""Subdirectories of ``--out`` holding the two tuning stages."""
TUNING, TUNING_MD = "tuning.json", "tuning.md"
"""The files in ``--out`` with every grid point's score and the choice (JSON, markdown)."""
CRITERION = (
    "mean over epochs of the mean over seeds of eval_return (LQR: of -log10(max(gap, "
    f"{GAP_FLOOR:g}))); a non-finite value counts as -inf; ties go to the smaller step, then to "
    "the earlier grid point"
)

RAW_ETA = (1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0)
RANK_ETA = (0.25, 0.5, 1.0, 2.0, 4.0)
ADMD_FIRST = {"v": 10.0, "gamma": 1.0, "restart": None}
"""ADMD's fixed values while its step (and covariance, rank reading) is tuned."""
ADMD_SECOND: dict[str, tuple[Any, ...]] = {"v": (3.0, 10.0, 30.0), "restart": (None, 5, 30)}
"""ADMD's second grid, at the best point of the first."""
STEP = {"DMD": "eta", "ADMD-1": "eta", "ADMD-2": "eta", "REPS": "epsilon", "PGPE": "eta"}
"""The step of each tuned solver (ties go to its smaller value)."""
ADMD = ("ADMD-1", "ADMD-2")


@dataclasses.dataclass(frozen=True)
class Reading:
    """A solver under one reading of the source: options it fixes and its first grid."""

    solver: str
    name: str
    """``full``, ``diagonal``, ``rank``, or empty (PGPE and CMA-ES: one reading)."""
    fixed: dict[str, Any]
    grid: dict[str, tuple[Any, ...]]
    """The first grid (empty: not tuned, CMA-ES's pycma defaults)."""

    @property
    def label(self) -> str:
        """The final stage's label, e.g. ``DMD[diagonal]`` (PGPE, CMA-ES: the solver)."""
        return f"{self.solver}[{self.name}]" if self.name else self.solver


def _readings(solver: str) -> tuple[Reading, ...]:
    if solver == "PGPE":
        return (Reading(solver, "", {}, {"eta": (1e-3, 1e-2, 1e-1, 1.0)}),)
    if solver == "CMA-ES":
        return (Reading(solver, "", {}, {}),)
    admd = ADMD_FIRST if solver in ADMD else {}
    raw = {"returns": "raw"} if "returns" in hyperparameter_types(solver) else {}
    step = {"epsilon": (0.1, 0.25, 0.5, 1.0, 2.0, 4.0)} if solver == "REPS" else {"eta": RAW_ETA}
    out = [
        Reading(solver, cov, {"covariance": cov, **raw, **admd}, step)
        for cov in ("full", "diagonal")
    ]
    if raw:
        grid = {"eta": RANK_ETA, "covariance": ("full", "diagonal")}
        out.append(Reading(solver, "rank", {"returns": "rank", **admd}, grid))
    return tuple(out)


READINGS = tuple(r for s in SOLVERS for r in _readings(s))
"""Every (solver, reading) of the tuned preset."""


@dataclasses.dataclass(frozen=True)
class Point:
    """One grid point of a reading on a task."""

    task: str
    reading: Reading
    values: dict[str, Any]

    @property
    def label(self) -> str:
        """E.g. ``DMD[rank,eta=0.5,covariance=diagonal]``."""
        text = [f"{k}={_text(v)}" for k, v in self.values.items()]
        name = [self.reading.name] if self.reading.name else []
        return f"{self.reading.solver}[{','.join([*name, *text])}]"


def _text(v: Any) -> str:
    return "never" if v is None else v if isinstance(v, str) else f"{v:g}"


def _cell(table: dict[str, Any], task: str, solver: str) -> dict[str, Any]:
    cell = table["tasks"].get(task, {}).get(solver)
    if cell is None:
        raise ValueError(f"no table entry for {solver} on {task}")
    return cell


def _with_source(
    grid: dict[str, tuple[Any, ...]], cell: dict[str, Any], reading: Reading
) -> dict[str, tuple[Any, ...]]:
    """The grid plus the source's value of each swept name (raw readings of thesis cells)."""
    if cell["source"] != "thesis" or reading.name == "rank":
        return grid
    out = {}
    for k, values in grid.items():
        merged = set(values) | ({cell["values"][k]} if k in cell["values"] else set())
        out[k] = tuple(sorted(merged, key=lambda v: (v is not None, v or 0)))
    return out


def _points(task: str, reading: Reading, grid: dict[str, tuple[Any, ...]]) -> list[Point]:
    """The product of the grid in grid order (the last name varies fastest)."""
    combos = [dict()]  # type: list[dict[str, Any]]
    for k, values in grid.items():
        combos = [{**c, k: v} for c in combos for v in values]
    return [Point(task, reading, c) for c in combos] if grid else []


def _selected(cfg: Config) -> list[tuple[str, Reading]]:
    tasks, solvers = selection(cfg)
    return [(t, r) for t in sorted(tasks) for r in READINGS if r.solver in solvers]


def first_points(cfg: Config, table: dict[str, Any]) -> list[Point]:
    """Every point of every first grid."""
    return [
        p
        for task, r in _selected(cfg)
        for p in _points(task, r, _with_source(r.grid, _cell(table, task, r.solver), r))
    ]


def second_points(table: dict[str, Any], best: Point) -> list[Point]:
    """ADMD's v x restart grid at ``best`` (a point of its first grid).

    Its point with the first grid's v and restart is ``best`` itself.
    """
    cell = _cell(table, best.task, best.reading.solver)
    out = []
    for p in _points(best.task, best.reading, _with_source(ADMD_SECOND, cell, best.reading)):
        same = all(p.values[k] == ADMD_FIRST[k] for k in ADMD_SECOND)
        out.append(best if same else dataclasses.replace(p, values={**best.values, **p.values}))
    return out


def score(rows: list[dict[str, Any]]) -> float:
    """The tuning score of one label's rows (see :data:`CRITERION`); -inf if any is non-finite."""
    epochs: dict[int, list[float]] = {}
    lqr = any(r.get("gap") is not None for r in rows)
    for r in rows:
        gap = math.inf if r.get("gap") is None else r["gap"]  # LQR: no gap counts as diverged
        x = -math.log10(max(gap, GAP_FLOOR)) if lqr else r["eval_return"]
        epochs.setdefault(r["epoch"], []).append(x if math.isfinite(x) else -math.inf)
    if not epochs:
        raise ValueError("no rows to score")
    return float(np.mean([np.mean(v) for _, v in sorted(epochs.items())]))


def choose(points: list[Point], scores: dict[str, float]) -> Point:
    """The highest-scoring point; ties go to the smaller step, then to the earlier point."""
    step = STEP.get(points[0].reading.solver, "")
    order = sorted(range(len(points)), key=lambda i: (points[i].values.get(step, 0.0), i))
    return points[max(order, key=lambda i: scores[points[i].label])]


def _hp(table: dict[str, Any], p: Point) -> dict[str, Any]:
    cell = _cell(table, p.task, p.reading.solver)
    return {
        **default_hyperparameters(p.reading.solver),
        **cell["values"],
        **p.reading.fixed,
        **p.values,
    }


def _experiment(
    name: str, cfg: Config, entries: list[Entry], seeds: tuple[int, ...], epochs: int
) -> Experiment:
    per = min(cfg.seeds_per_job or len(seeds), len(seeds))
    return Experiment(name, tuple(entries), seeds, epochs, per, cfg.episodes, cfg.eval_episodes)


def tuning_seeds(cfg: Config) -> tuple[int, ...]:
    """The tuning seeds; raises ValueError if a budget is below 1 or they meet the final seeds."""
    final = SEEDS if cfg.seeds is None else cfg.seeds
    budgets = [("tune_seeds", cfg.tune_seeds), ("tune_epochs", cfg.tune_epochs), ("seeds", final)]
    budgets += [("epochs", EPOCHS if cfg.epochs is None else cfg.epochs)]
    per_job = 1 if cfg.seeds_per_job is None else cfg.seeds_per_job
    budgets += [("episodes", cfg.episodes), ("seeds_per_job", per_job)]
    budgets += [("eval_episodes", cfg.eval_episodes), ("jobs", cfg.jobs)]
    for what, value in budgets:
        if value < 1:
            raise ValueError(f"{what} must be >= 1, got {value}")
    if cfg.sweep:
        raise ValueError("--sweep and --preset tuned exclude each other")
    if final > TUNE_SEED0:
        raise ValueError(f"--seeds {final} would reach the tuning seeds ({TUNE_SEED0}...)")
    return tuple(range(TUNE_SEED0, TUNE_SEED0 + cfg.tune_seeds))


def _entries(table: dict[str, Any], points: list[Point]) -> list[Entry]:
    return [Entry(p.task, p.label, p.reading.solver, _hp(table, p)) for p in points]


def stage_one(cfg: Config, table: dict[str, Any]) -> Experiment:
    """The first grids (CMA-ES: not tuned, not run here)."""
    seeds = tuning_seeds(cfg)
    return _experiment(
        "tuned-1", cfg, _entries(table, first_points(cfg, table)), seeds, cfg.tune_epochs
    )


def _scores(rows: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    by: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        by.setdefault((r["task"], r["label"]), []).append(r)
    out: dict[str, dict[str, float]] = {}
    for (task, label), rs in by.items():
        out.setdefault(task, {})[label] = score(rs)
    return out


def _firsts(cfg: Config, table: dict[str, Any]) -> dict[tuple[str, str], list[Point]]:
    by: dict[tuple[str, str], list[Point]] = {}
    for p in first_points(cfg, table):
        by.setdefault((p.task, p.reading.label), []).append(p)
    return by


def stage_two(cfg: Config, table: dict[str, Any], rows: list[dict[str, Any]]) -> Experiment:
    """ADMD's second grids, at the best points of the first (scored from stage 1's ``rows``)."""
    scores, points = _scores(rows), []
    for (task, _), pts in _firsts(cfg, table).items():
        if pts[0].reading.solver in ADMD:
            best = choose(pts, scores[task])
            points += [p for p in second_points(table, best) if p is not best]
    return _experiment("tuned-2", cfg, _entries(table, points), tuning_seeds(cfg), cfg.tune_epochs)


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _result(step: int, p: Point, scores: dict[str, float]) -> dict[str, Any]:
    return {"step": step, "label": p.label, "values": p.values, "score": _finite(scores[p.label])}


def _choice(table: dict[str, Any], pts: list[Point], scores: dict[str, float]) -> dict[str, Any]:
    """The chosen values of one (task, reading), with every grid point's score."""
    reading = pts[0].reading
    best = choose(pts, scores)
    results = [_result(1, p, scores) for p in pts]
    grids = [_with_source(reading.grid, _cell(table, best.task, reading.solver), reading)]
    if reading.solver in ADMD:
        second = second_points(table, best)
        results += [_result(2, p, scores) for p in second]
        grids.append(_with_source(ADMD_SECOND, _cell(table, best.task, reading.solver), reading))
        best = choose(second, scores)
    return {
        "solver": reading.solver,
        "reading": reading.name or None,
        "values": {**reading.fixed, **best.values},
        "source": "tuned",
        "score": _finite(scores[best.label]),
        "grids": [{k: list(v) for k, v in g.items()} for g in grids],
        "results": results,
    }


def tuned_section(
    cfg: Config, table: dict[str, Any], rows: list[dict[str, Any]], commit: str
) -> dict[str, Any]:
    """Every grid point's score and the choice per (task, label), from the tuning ``rows``.

    CMA-ES is not tuned: its entry says so and keeps the table's values (pycma defaults).
    """
    scores = _scores(rows)
    provenance = {
        "criterion": CRITERION,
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
            entry = _choice(table, firsts[(task, r.label)], scores[task])
        else:
            entry = {"solver": r.solver, "reading": None, "values": {}, "score": None}
            entry |= {"source": "pycma defaults (not tuned)", "grids": [], "results": []}
        tasks.setdefault(task, {})[r.label] = {**entry, **provenance}
    return tasks


def with_tuned(table: dict[str, Any], tasks: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The table with ``tasks`` merged into its ``tuned`` section (other tasks' entries kept)."""
    old = table.get("tuned", {"description": TUNED_DESCRIPTION, "tasks": {}})
    merged = {t: {**old["tasks"].get(t, {}), **cells} for t, cells in tasks.items()}
    return {**table, "tuned": {**old, "tasks": {**old["tasks"], **merged}}}


TUNED_DESCRIPTION = (
    "Chosen by `python -m benchmarks.leaderboard --preset tuned` per task and label "
    "(solver[reading]): values, the score of every grid point (results), grids, tuning seeds, "
    "epochs, criterion and git commit."
)


def final_stage(cfg: Config, table: dict[str, Any]) -> Experiment:
    """One entry per (task, solver, reading) with the values of the table's ``tuned`` section."""
    entries = []
    for task, r in _selected(cfg):
        tuned = table.get("tuned", {}).get("tasks", {}).get(task, {}).get(r.label)
        if tuned is None:
            raise ValueError(f"the table's tuned section has no entry for {r.label} on {task}")
        hp = {**default_hyperparameters(r.solver), **_cell(table, task, r.solver)["values"]}
        entries.append(Entry(task, r.label, r.solver, {**hp, **tuned["values"]}))
    seeds = tuple(range(SEEDS if cfg.seeds is None else cfg.seeds))
    return _experiment("tuned", cfg, entries, seeds, EPOCHS if cfg.epochs is None else cfg.epochs)


def _values_text(values: dict[str, Any]) -> str:
    return ", ".join(f"{k}={_text(v)}" for k, v in values.items()) or "-"


def markdown(tasks: dict[str, dict[str, Any]]) -> str:
    """``tuning.md``: per task, the choice per label, then every grid point's score."""
    lines = ["# Tuning stage of --preset tuned", "", f"Score: {CRITERION}.", ""]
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
