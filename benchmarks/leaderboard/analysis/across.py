"""One verdict across tasks: normalized scores, their aggregates and the sample efficiency.

A row's normalized score is ``(J - zero) / (one - zero)`` with the task's fixed
:class:`ps_envs.ScoreScale` (0: the W = 0 policy, 1: the task's external reference) and ``J``
the discounted mean-policy return of the row, the return the solvers train on: on the LQR tasks
its exact expected discounted return (``expected_return``; where that is None, e.g. a bound
acts, the sampled ``mean_discounted``), elsewhere ``mean_discounted``. Non-finite returns score
``-inf``. The aggregates (:mod:`.aggregate`) take per label the ``(seeds, tasks)`` matrix of
final scores over the tasks that have a full scale, for the labels with the same seeds on every
one of them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

import ps_envs
from benchmarks.leaderboard.analysis import aggregate
from benchmarks.leaderboard.analysis.scoring import Metric
from benchmarks.leaderboard.data.model import Label, Row

REFERENCE = "CMA-ES"
"""The solver every other label is compared with (probability of improvement): the label
``CMA-ES``, else ``CMA-ES+CRN`` (a run that trains every label under CRN)."""
PER_TASK = "per-task"
"""The reading of a label that joins one solver's labels chosen task by task: its readings (the
CRN preset's one reading per task and solver) and its number of shared starts (the crn-starts
preset's, ``+CRN`` for any): ``DMD[per-task]+CRN``."""
DMD, ACCELERATED = "DMD", ("ADMD-1", "ADMD-2")
"""The source's question, "does acceleration help?": P(ADMD-v > DMD) across tasks."""
LEVELS = (0.5, 0.9)
"""The normalized scores whose first lasting reach the tables give in training episodes."""
TAUS = np.linspace(-0.5, 1.5, 81)
"""Thresholds of the performance profiles."""
SEED = 0
"""Seed of the bootstrap generator of the intervals."""


def scale_of(task: str) -> ps_envs.ScoreScale | None:
    """The task's score scale if both its ends are set, else None."""
    info = ps_envs.task_info(task)
    scale = None if info is None else info.scale
    return scale if scale is not None and scale.one is not None else None


def normalized(row: Row) -> float | None:
    """The row's normalized score (None: its task has no full scale)."""
    scale = scale_of(row.task)
    if scale is None:
        return None
    j = Metric.of(row.task).value(row.record)
    assert scale.one is not None
    x = (j - scale.zero) / (scale.one - scale.zero)
    return x if math.isfinite(x) else -math.inf


@dataclasses.dataclass(frozen=True)
class Curves:
    """Normalized scores of one (task, label) and the training episodes of each epoch.

    ``scores``: ``(seeds, epochs)``; ``episodes``: used by the end of each epoch.
    """

    seeds: tuple[int, ...]
    scores: np.ndarray
    episodes: np.ndarray


def curves(rows: Sequence[Row]) -> dict[tuple[str, Label], Curves]:
    """The normalized score curves of every (task, label) whose task has a full scale.

    Only the epochs that every seed of a (task, label) reached are kept.
    """
    cells: dict[tuple[str, Label], dict[int, dict[int, tuple[float, int]]]] = {}
    for r in rows:
        x = normalized(r)
        if x is not None:
            cells.setdefault((r.task, r.label), {}).setdefault(r.seed, {})[r.epoch] = (
                x,
                r.record.episodes,
            )
    out = {}
    for key, by_seed in cells.items():
        seeds = tuple(sorted(by_seed))
        epochs = sorted(set.intersection(*(set(by_seed[s]) for s in seeds)))
        scores = np.array([[by_seed[s][e][0] for e in epochs] for s in seeds])
        episodes = np.array([by_seed[seeds[0]][e][1] for e in epochs])
        out[key] = Curves(seeds, scores, episodes)
    return out


def episodes_to(c: Curves, level: float) -> int | None:
    """Training episodes at the first epoch from which the seed-mean score stays >= ``level``.

    It must stay there to the last epoch; None: never.
    """
    below = np.flatnonzero(~(c.scores.mean(axis=0) >= level))
    first = 0 if len(below) == 0 else int(below[-1]) + 1
    return None if first >= len(c.episodes) else int(c.episodes[first])


@dataclasses.dataclass(frozen=True)
class Estimate:
    """A point estimate and its 95% interval."""

    value: float
    lo: float
    hi: float


@dataclasses.dataclass(frozen=True)
class LabelSummary:
    """The aggregates of one label over the tasks."""

    label: Label
    iqm: Estimate
    median: Estimate
    mean: Estimate
    improvement: Estimate | None
    """P(label > :data:`REFERENCE`) (None: no reference label, or the label is it)."""
    profile: np.ndarray
    profile_lo: np.ndarray
    profile_hi: np.ndarray


@dataclasses.dataclass(frozen=True)
class Summary:
    """The across-tasks verdict of a report."""

    tasks: tuple[str, ...]
    """Tasks aggregated over."""
    no_scale: tuple[str, ...]
    """Tasks of the rows without a full score scale (left out)."""
    left_out: tuple[tuple[Label, str], ...]
    """Labels left out and why (a missing task, other seeds)."""
    labels: tuple[LabelSummary, ...]
    """Best IQM first."""
    seeds: int
    reference: Label | None = None
    """The label of :data:`REFERENCE` that P(X > reference) compares with (None: not run)."""
    joined: tuple[tuple[Label, tuple[tuple[str, Label], ...]], ...] = ()
    """The ``[per-task]`` labels and their (task, label) parts."""
    best_seen: tuple[tuple[str, float, Label], ...] = ()
    """Per task: the best seed-mean final score of a label in the rows, and the label (a
    reported number, never a scale's end)."""
    acceleration: tuple[tuple[Label, Label, Estimate], ...] = ()
    """P(ADMD-v > DMD) across tasks: (the ADMD label, its DMD twin, the estimate), for every
    ADMD label whose twin (the same label with the solver DMD) is aggregated too."""

    @property
    def reference_name(self) -> str:
        """The reference label as the report names it (:data:`REFERENCE` when not run)."""
        return REFERENCE if self.reference is None else str(self.reference)


def _estimate(
    x: np.ndarray, statistic: Callable[[np.ndarray], np.ndarray], rng: np.random.Generator
) -> Estimate:
    lo, hi = aggregate.interval(x, statistic, rng)
    return Estimate(float(statistic(x)), lo, hi)


def summarize(
    rows: Sequence[Row], found: dict[tuple[str, Label], Curves] | None = None
) -> Summary | None:
    """The across-tasks verdict of the rows' final scores (None: no task has a full scale).

    ``found``: the rows' :func:`curves`, if the caller has them already.
    """
    found = curves(rows) if found is None else found
    all_tasks = list(dict.fromkeys(r.task for r in rows))
    tasks = tuple(t for t in all_tasks if scale_of(t) is not None)
    if not tasks:
        return None
    labels = list(dict.fromkeys(r.label for r in rows))
    cells = {label: [found.get((t, label)) for t in tasks] for label in labels}
    joined = _join_per_task(tasks, labels, cells)
    for label, parts in joined:
        cells[label] = [found[part] for part in parts]
    joined_parts = {part[1] for _, parts in joined for part in parts}
    matrices, left_out = {}, []
    for label in [*(lab for lab in labels if lab not in joined_parts), *(j for j, _ in joined)]:
        found_cells = cells[label]
        if any(c is None for c in found_cells):
            missing = [t for t, c in zip(tasks, found_cells, strict=True) if c is None]
            left_out.append((label, f"no rows on {', '.join(map(ps_envs.short_name, missing))}"))
            continue
        seeds = {c.seeds for c in found_cells if c is not None}
        if len(seeds) != 1:
            left_out.append((label, "other seeds on some tasks"))
            continue
        matrices[label] = np.column_stack([c.scores[:, -1] for c in found_cells if c is not None])
    rng = np.random.default_rng(SEED)
    wanted = (Label(REFERENCE), Label(REFERENCE, crn=1))  # CMA-ES, then CMA-ES+CRN
    ref_label = next((lab for want in wanted for lab in matrices if lab == want), None)
    reference = None if ref_label is None else matrices[ref_label]
    out = []
    for label, m in matrices.items():
        lo, hi = aggregate.score_distribution_band(m, TAUS, rng)
        improvement = None
        if reference is not None and label != ref_label:
            p_lo, p_hi = aggregate.probability_of_improvement_interval(m, reference, rng)
            improvement = Estimate(aggregate.probability_of_improvement(m, reference), p_lo, p_hi)
        out.append(
            LabelSummary(
                label,
                _estimate(m, aggregate.iqm, rng),
                _estimate(m, aggregate.median, rng),
                _estimate(m, aggregate.mean, rng),
                improvement,
                aggregate.score_distribution(m, TAUS),
                lo,
                hi,
            )
        )
    out.sort(key=lambda s: -s.iqm.value)
    no_scale = tuple(t for t in all_tasks if t not in tasks)
    n = len(next(iter(matrices.values()))) if matrices else 0
    acceleration = []
    for label, m in matrices.items():
        twin = dataclasses.replace(label, solver=DMD)
        if label.solver in ACCELERATED and twin in matrices:
            p = aggregate.probability_of_improvement(m, matrices[twin])
            p_lo, p_hi = aggregate.probability_of_improvement_interval(m, matrices[twin], rng)
            acceleration.append((label, twin, Estimate(p, p_lo, p_hi)))
    acceleration.sort(key=lambda a: str(a[0]))
    best_seen = []
    for t in tasks:
        means = {lab: float(np.mean(c.scores[:, -1])) for (u, lab), c in found.items() if u == t}
        if means:
            top = max(means, key=lambda lab: (means[lab], str(lab)))
            best_seen.append((t, means[top], top))
    return Summary(
        tasks, no_scale, tuple(left_out), tuple(out), n, ref_label, tuple(joined),
        tuple(best_seen), tuple(acceleration),
    )  # fmt: skip


def _join_per_task(
    tasks: tuple[str, ...], labels: list[Label], cells: dict[Label, list[Curves | None]]
) -> list[tuple[Label, tuple[tuple[str, Label], ...]]]:
    """The ``[per-task]`` labels: a solver run in one reading and number of starts per task.

    Joined: the labels that differ only in their reading and, under common random numbers, in
    their number of shared starts (``+CRN``, ``+CRN4``), each missing some task, together
    holding exactly one label on every task (so the run chose them per task, as the CRN and
    crn-starts presets do). The joined label's ``+CRN`` stands for any number of starts.
    """
    groups: dict[Label, list[Label]] = {}
    for label in labels:
        if any(c is None for c in cells[label]):
            key = dataclasses.replace(label, reading=None, crn=min(label.crn, 1))
            groups.setdefault(key, []).append(label)
    out = []
    for key, members in groups.items():
        per_task = [[m for m in members if cells[m][i] is not None] for i in range(len(tasks))]
        if len(members) > 1 and all(len(found) == 1 for found in per_task):
            joined = dataclasses.replace(key, reading=PER_TASK)
            out.append((joined, tuple((t, f[0]) for t, f in zip(tasks, per_task, strict=True))))
    return out
