"""The report's section "With and without common random numbers" (``--preset crn``).

Each label ``L+CRN`` of the crn preset's rows is set against ``L`` on the same task in the rows of
another leaderboard directory, the tuned preset's (``reference``, from ``--compare``): the mean
final return of each side and the difference with minus without with its 95% Welch interval
(:func:`.stats.difference`); on LQR tasks also the final exact gap (lower is better). Labels
whose every seed's curves are equal on both sides are named as identical (the tasks without a
random start state or step noise, where a shared draw is the same draw).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from benchmarks.leaderboard.analysis.scoring import Metric
from benchmarks.leaderboard.analysis.stats import Stats, difference, final_stats
from benchmarks.leaderboard.data.model import CRN_SUFFIX, Label, Row
from benchmarks.leaderboard.report.text import num

TITLE = "## With and without common random numbers"
Interval = tuple[float, float, float]
"""A difference with its 95% Welch interval: (with - without, low, high)."""


@dataclasses.dataclass(frozen=True)
class Effect:
    """CRN's effect on one label of one task; every pair reads (without, with)."""

    task: str
    label: Label
    """``L``, the label trained without common random numbers."""
    seeds: tuple[int, int]
    epochs: tuple[int, int]
    final: tuple[float, float]
    """Mean over seeds of the final eval_return."""
    final_diff: Interval
    gap: tuple[float, float] | None = None
    """LQR: mean over seeds of the final exact gap (None off LQR)."""
    gap_diff: Interval | None = None
    identical: bool = False
    """Every seed's eval_return, mean-policy return and gap curves are equal with and without
    (same seeds and epochs): nothing in training was random beyond the solver's own draws."""


def _same(without: Stats, with_: Stats) -> bool:
    pairs: list[tuple[np.ndarray | None, np.ndarray | None]] = [
        (without.curve, with_.curve),
        (without.mean_return, with_.mean_return),
        (without.gaps, with_.gaps),
    ]
    return all(
        (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))
        for a, b in pairs
    )


def _effect(task: str, label: Label, without: Stats, with_: Stats) -> Effect:
    gap, gap_with = without.gap, with_.gap
    both = gap is not None and gap_with is not None
    return Effect(
        task,
        label,
        (len(without.final), len(with_.final)),
        (without.curve.shape[1], with_.curve.shape[1]),
        (float(np.mean(without.final)), float(np.mean(with_.final))),
        difference(with_.final, without.final),
        (float(np.mean(gap)), float(np.mean(gap_with))) if both else None,  # type: ignore[arg-type]
        difference(gap_with, gap) if both else None,  # type: ignore[arg-type]
        _same(without, with_),
    )


def effects(rows: Sequence[Row], reference: Sequence[Row]) -> list[Effect]:
    """Per task and label ``L+CRN`` of ``rows`` whose ``L`` is in ``reference``: the effect.

    Sorted by task, then label.
    """
    st, ref = final_stats(rows), final_stats(reference)
    out = []
    for (task, label), s in sorted(st.items()):
        base = label.without_crn()
        if label.crn and (task, base) in ref:
            out.append(_effect(task, base, ref[(task, base)], s))
    return out


INTRO = (
    "Each label `L+CRN` of this run against `L` on the same task in the directory given by "
    "`--compare` (the tuned preset's, trained without common random numbers). Under common "
    "random numbers a seed's population shares its start states and noise per iteration; the "
    "evaluations stay independent. Final return: the mean over seeds of the last epoch's "
    "eval_return, without and with CRN, and the difference with minus without (positive: CRN "
    "helped) with its two-sided 95% Welch interval. LQR tasks, ranked by the gap: also the final "
    "exact gap (J* - J) / |J*| of the mean policy, lower is better (a negative difference: CRN "
    "helped). Seeds: the number of seeds without / with CRN."
)


_COLUMNS = " final {} without | with | with - without (95% Welch CI) |"


def _table(found: list[Effect]) -> list[str]:
    lqr = Metric.of(found[0].task).exact
    head = "| label | seeds |" + _COLUMNS.format("gap") * lqr + _COLUMNS.format("return")
    lines = [head, "|---" * (head.count("|") - 1) + "|"]
    for e in found:
        cells = [f"{e.seeds[0]} / {e.seeds[1]}"]
        pairs = [(e.gap, e.gap_diff)] if e.gap is not None and e.gap_diff is not None else []
        for (a, b), d in [*pairs, (e.final, e.final_diff)]:
            cells += [num(a), num(b), num(*d)]
        lines.append(f"| {e.label} | {' | '.join(cells)} |")
    same = [str(e.label) for e in found if e.identical]
    if same:
        which = "every label" if len(same) == len(found) else ", ".join(same)
        lines += [
            "",
            f"Identical with and without CRN, every seed's curve bit for bit: {which} (as on "
            "any task whose start state and steps draw no random numbers: a shared draw is "
            "the same draw).",
        ]
    other = [f"{e.label} ({e.epochs[0]} without, {e.epochs[1]} with)" for e in found]
    other = [o for o, e in zip(other, found, strict=True) if e.epochs[0] != e.epochs[1]]
    if other:
        lines += ["", f"Epochs differ (each side at its last epoch): {', '.join(other)}."]
    return [*lines, ""]


def crn_section(
    rows: Sequence[Row], reference: Sequence[Row] | None, tasks: list[str]
) -> list[str]:
    """The section's markdown; ``tasks``: the order of the task tables."""
    if reference is None:
        return [
            TITLE,
            "",
            "Not compared: the comparison needs `--compare DIR` with the tuned preset's directory.",
            "",
        ]
    found = effects(rows, reference)
    if not found:
        return [
            TITLE,
            "",
            f"No label `L{CRN_SUFFIX}` of this run has `L` on its task in the rows given by "
            "`--compare` (it should name the tuned preset's directory).",
            "",
        ]
    lines = [TITLE, "", INTRO, ""]
    for task in [*tasks, *sorted({e.task for e in found} - set(tasks))]:
        of_task = [e for e in found if e.task == task]
        if of_task:
            lines += [f"### {task}", "", *_table(of_task)]
    return lines
