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

import json
import os
from collections.abc import Sequence
from typing import Any

from benchmarks.leaderboard.analysis.readings import TUNED
from benchmarks.leaderboard.analysis.scoring import TUNING_CRITERION
from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.data.model import Entry, Experiment, Label, Row, value_text
from benchmarks.leaderboard.data.provenance import git_commit
from benchmarks.leaderboard.data.table import Table
from benchmarks.leaderboard.presets.base import (
    Context,
    Output,
    Preset,
    ReportSpec,
    Stage,
    experiment,
    final_budget,
)
from benchmarks.leaderboard.presets.spaces import copy_note, space
from benchmarks.leaderboard.presets.tuning import (
    EPOCHS,
    SEEDS,
    STAGES,
    Point,
    choose,
    finite,
    firsts,
    scores,
    second_points,
    selected,
    stage_one,
    stage_two,
    tuning_seeds,
    with_source,
)

TUNING, TUNING_MD = "tuning.json", "tuning.md"
"""The files in ``--out`` with every grid point's score and the choice (JSON, markdown)."""


def _result(step: int, p: Point, found: dict[Label, float]) -> dict[str, Any]:
    label = str(p.label)
    return {"step": step, "label": label, "values": p.values, "score": finite(found[p.label])}


def _choice(table: Table, pts: list[Point], found: dict[Label, float]) -> dict[str, Any]:
    """The chosen values of one (task, reading), with every grid point's score."""
    reading = pts[0].reading
    top = choose(pts, found)
    cell = table.cell(top.task, reading.solver)
    results = [_result(1, p, found) for p in pts]
    grids = [with_source(reading.grid, cell, reading)]
    if space(reading.solver).second:
        second = second_points(table, top)
        results += [_result(2, p, found) for p in second]
        grids.append(with_source(space(reading.solver).second, cell, reading))
        top = choose(second, found)
    return {
        "solver": reading.solver,
        "reading": reading.name or None,
        "values": {**reading.fixed, **top.values},
        "source": "tuned",
        "score": finite(found[top.label]),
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
    grids = firsts(cfg, table)
    for task, r in selected(cfg):
        if r.grid:
            entry = _choice(table, grids[(task, r.label)], found[task])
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
    for task, r in selected(cfg):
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
