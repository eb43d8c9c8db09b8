"""``--preset crn-starts``: common random numbers over several shared starts, m chosen per task.

An extension of ours (issue: multi-start CRN), in two stages:

1. ``OUT/tune-m``: per selected (task, solver), the crn preset's entry (the best tuned reading
   with its tuned values, :func:`.crn.entries`) at every number of shared starts in
   :data:`STARTS` and, for the solvers whose step depends on the population
   (:attr:`.spaces.Space.population_step`: DMD, ADMD-1, ADMD-2's eta, REPS's epsilon), at
   every factor of :data:`FACTORS` times the tuned step; on the tuning seeds (1000..) for
   ``--tune-epochs`` epochs. Labels such as ``DMD[rank,eta=0.25]+CRN4``.
2. ``OUT``: per (task, solver) the best point by the tuned preset's criterion (ties: fewer
   starts, then the smaller step, then the earlier point), labelled by its reading and starts
   (``DMD[rank]+CRN4``, ``CMA-ES+CRN5``) with the chosen values, for ``--seeds`` x ``--epochs``.

Every point's score and the choice go to ``OUT/crn-starts.json`` and ``OUT/crn-starts.md``.
The choice reads the tuning seeds' scores only. The report compares each label with the same
label trained without CRN (``--compare`` with the tuned preset's directory).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from benchmarks.leaderboard.analysis.scoring import TUNING_CRITERION, best
from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.data.model import Entry, Experiment, Label, Row, value_text
from benchmarks.leaderboard.data.table import Table
from benchmarks.leaderboard.presets import crn
from benchmarks.leaderboard.presets.base import (
    Context,
    Output,
    Preset,
    ReportSpec,
    Stage,
    experiment,
    final_budget,
)
from benchmarks.leaderboard.presets.spaces import SPACES
from benchmarks.leaderboard.presets.standard import CRN_REPORT
from benchmarks.leaderboard.presets.tuning import EPOCHS, SEEDS, finite, scores, tuning_seeds

STARTS = (1, 2, 4, 5, 10)
"""The numbers of shared starts tried (divisors of the protocol's 100 episodes)."""
FACTORS = (0.25, 0.5, 1.0, 2.0)
"""The factors of the tuned step tried with each number of starts."""
STAGE = "tune-m"
"""The tuning stage's subdirectory of ``--out``."""
CHOICE, CHOICE_MD = "crn-starts.json", "crn-starts.md"


@dataclasses.dataclass(frozen=True)
class Point:
    """One (task, solver) entry at a number of shared starts and a step."""

    base: Entry
    """The crn preset's entry (one start, the tuned values)."""
    starts: int
    step: tuple[str, float] | None
    """The step's name and value (None: not re-tuned)."""

    @property
    def label(self) -> Label:
        """E.g. ``DMD[rank,eta=0.25]+CRN4`` (CMA-ES: ``CMA-ES+CRN4``)."""
        over = self.base.label.overrides + ((self.step,) if self.step else ())
        return dataclasses.replace(self.base.label, overrides=over, crn=self.starts)

    @property
    def step_value(self) -> float:
        """The step's value (0 when the step is not re-tuned): the second tie-breaker."""
        return 0.0 if self.step is None else self.step[1]

    @property
    def entry(self) -> Entry:
        """The tuning stage's entry: the base with this point's starts and step."""
        hp = self.base.hp if self.step is None else {**self.base.hp, self.step[0]: self.step[1]}
        return dataclasses.replace(self.base, label=self.label, hp=hp)

    @property
    def final(self) -> Entry:
        """The final stage's entry: the chosen values under the reading's label and starts."""
        label = dataclasses.replace(self.base.label, crn=self.starts)
        return dataclasses.replace(self.entry, label=label)


def points(cfg: Config, table: Table) -> list[list[Point]]:
    """Every point, grouped per (task, solver) in the crn preset's order."""
    out = []
    for base in crn.entries(cfg, table):
        sp = SPACES.get(base.solver)
        name = sp.step if sp is not None and sp.population_step else None
        steps: list[tuple[str, float] | None] = (
            [None] if name is None else [(name, f * float(base.hp[name])) for f in FACTORS]
        )
        out.append([Point(base, m, s) for m in STARTS for s in steps])
    return out


def choose(group: Sequence[Point], found: dict[Label, float]) -> Point:
    """The highest-scoring point; ties: fewer starts, then the smaller step, then earlier."""
    ties = [(p.starts, p.step_value) for p in group]
    return group[best([found[p.label] for p in group], ties)]


def choices(cfg: Config, table: Table, rows: Sequence[Row]) -> dict[str, dict[str, Any]]:
    """Per task and final label: the chosen starts and values, and every point's score."""
    found = scores(rows)
    out: dict[str, dict[str, Any]] = {}
    for group in points(cfg, table):
        task = group[0].base.task
        top = choose(group, found[task])
        out.setdefault(task, {})[str(top.final.label)] = {
            "starts": top.starts,
            "values": {} if top.step is None else dict([top.step]),
            "score": finite(found[task][top.label]),
            "results": [
                {"label": str(p.label), "score": finite(found[task][p.label])} for p in group
            ],
            "criterion": TUNING_CRITERION,
            "seeds": list(tuning_seeds(cfg)),
            "epochs": cfg.tune_epochs,
        }
    return out


def markdown(section: dict[str, dict[str, Any]]) -> str:
    """``crn-starts.md``: the choice per task and label, then every point's score."""
    lines = ["# Tuning stage of --preset crn-starts", "", f"Score: {TUNING_CRITERION}.", ""]
    for task, labels in section.items():
        lines += [f"## {task}", "", "| label | starts | step | score |", "|---|---|---|---|"]
        for label, e in labels.items():
            step = ", ".join(f"{k}={value_text(v)}" for k, v in e["values"].items()) or "-"
            score = "-inf" if e["score"] is None else f"{e['score']:.4g}"
            lines.append(f"| {label} | {e['starts']} | {step} | {score} |")
        lines += ["", "| grid point | score |", "|---|---|"]
        for e in labels.values():
            for r in e["results"]:
                score = "-inf" if r["score"] is None else f"{r['score']:.4g}"
                lines.append(f"| {r['label']} | {score} |")
        lines.append("")
    return "\n".join(lines)


def final_entries(cfg: Config, table: Table, rows: Sequence[Row]) -> list[Entry]:
    """The chosen point of every (task, solver), from the tuning stage's ``rows``."""
    found = scores(rows)
    return [choose(g, found[g[0].base.task]).final for g in points(cfg, table)]


class CRNStarts(Preset):
    """Two stages: the starts (and steps) on tuning seeds, then the chosen ones."""

    name = "crn-starts"
    summary = "common random numbers over m shared starts, m (and the step) tuned per task"

    refuses = (
        *Preset.refuses,
        ("sweep", "--sweep and --preset crn-starts exclude each other"),
        ("crn", "--preset crn-starts chooses the shared starts itself; drop --crn"),
    )

    def stages(self, cfg: Config) -> tuple[Stage, ...]:
        """``tune-m`` (writes crn-starts.json and .md), then the final stage in ``--out``."""

        def tune(ctx: Context) -> Experiment:
            entries = [p.entry for g in points(ctx.cfg, ctx.table) for p in g]
            seeds = tuning_seeds(ctx.cfg)
            return experiment(self.name + "-tune", ctx.cfg, entries, seeds, ctx.cfg.tune_epochs, 1)

        def write(ctx: Context, rows: list[Row]) -> Output:
            section = choices(ctx.cfg, ctx.table, rows)
            return Output({CHOICE: section, CHOICE_MD: markdown(section)})

        def final(ctx: Context) -> Experiment:
            seeds, epochs = final_budget(ctx.cfg, SEEDS, EPOCHS)
            entries = final_entries(ctx.cfg, ctx.table, ctx.rows)
            return experiment(self.name, ctx.cfg, entries, seeds, epochs, 1)

        return (Stage(STAGE, STAGE, tune, write), Stage("final", "", final))

    def report(self, cfg: Config) -> ReportSpec:
        """The CRN comparison (``--compare``: the tuned run) and the claims under CRN."""
        return CRN_REPORT
