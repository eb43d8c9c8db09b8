"""The report's "Across tasks" section and ``aggregate.png`` (from :func:`.across.summarize`)."""

from __future__ import annotations

import os
from typing import Any

import matplotlib
import numpy as np

import ps_envs
from benchmarks.leaderboard.analysis import aggregate
from benchmarks.leaderboard.analysis.across import SEED, TAUS, Estimate, Summary
from benchmarks.leaderboard.report.plots import line_styles
from benchmarks.leaderboard.report.text import num

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FIGURE = "aggregate.png"


def _est(e: Estimate | None) -> str:
    return "-" if e is None else num(e.value, e.lo, e.hi)


def _scales(tasks: tuple[str, ...], summary: Summary) -> list[str]:
    best = {t: (x, lab) for t, x, lab in summary.best_seen}
    lines = [
        "| task | 0 (W = 0) | 1 (reference) | best seen in this run (score, label) | sources |",
        "|---|---|---|---|---|",
    ]
    for task in tasks:
        info = ps_envs.task_info(task)
        assert info is not None and info.scale is not None
        s = info.scale
        one = "not set" if s.one is None else num(s.one)
        seen = f"{best[task][0]:.4g} ({best[task][1]})" if task in best else "-"
        lines.append(
            f"| {ps_envs.short_name(task)} | {num(s.zero)} | {one} | {seen} | {s.source} |"
        )
    return lines


def acceleration(summary: Summary) -> list[str]:
    """The answer to "does acceleration help?": P(ADMD-v > DMD) across tasks, per reading."""
    if not summary.acceleration:
        return []
    lines = [
        "**Does acceleration help?** The probability that a run of the accelerated solver "
        "scores above a run of DMD on a task, averaged over the tasks (0.5: alike; above 0.5: "
        "acceleration helps), with its 95% stratified bootstrap interval:",
        "",
        "| accelerated | DMD | P(accelerated > DMD) (95% CI) |",
        "|---|---|---|",
    ]
    for label, twin, p in summary.acceleration:
        lines.append(f"| {label} | {twin} | {_est(p)} |")
    return [*lines, ""]


def section(summary: Summary | None, tasks: list[str]) -> list[str]:
    """The markdown lines of the section (a note when no task has a full scale)."""
    lines = ["## Across tasks", ""]
    if summary is None:
        return [*lines, "No task of this run has a full score scale (`ps_envs.TASKS`).", ""]
    names = ", ".join(ps_envs.short_name(t) for t in summary.tasks)
    ref = summary.reference_name
    lines += acceleration(summary)
    lines += [
        f"Normalized final scores over {summary.seeds} seeds x {len(summary.tasks)} tasks "
        f"({names}): per run, (J - zero) / (one - zero), J the final mean policy's discounted "
        "return (the protocol's discount, what the solvers train on; LQR: its exact expected "
        "discounted return), zero that of the W = 0 policy (every solver's initial mean "
        "policy), one the task's external reference (a fact about the task, computed by "
        "`benchmarks/references.py` independently of every solver; LQR: the exact optimum J*). "
        "IQM: the 25%-trimmed mean of all runs and tasks; median and mean: of the "
        f"per-task mean scores; P(X > {ref}): the probability that a run of X scores above a "
        f"run of {ref} on a task, averaged over tasks (0.5: alike). Intervals: 95% stratified "
        f"bootstrap percentile intervals (runs resampled within each task; {aggregate.REPS} "
        "resamples, 2000 for P; rliable's estimators, "
        "`benchmarks/leaderboard/analysis/aggregate.py`), "
        f"bootstrap seed {SEED}. Best IQM first.",
        "",
        f"| label | IQM (95% CI) | median (95% CI) | mean (95% CI) | P(X > {ref}) (95% CI) |",
        "|---|---|---|---|---|",
    ]
    for s in summary.labels:
        lines.append(
            f"| {s.label} | {_est(s.iqm)} | {_est(s.median)} | {_est(s.mean)} | "
            f"{_est(s.improvement)} |"
        )
    lines.append("")
    for label, parts in summary.joined:
        by_label: dict[str, list[str]] = {}
        for task, part in parts:
            by_label.setdefault(str(part), []).append(ps_envs.short_name(task))
        shown = "; ".join(f"{lab} on {', '.join(t)}" for lab, t in by_label.items())
        what = "readings" if len({part.crn for _, part in parts}) == 1 else "labels"
        lines.append(f"- {label} joins the {what} the run chose task by task: {shown}.")
    for label, why in summary.left_out:
        lines.append(f"- {label} is left out: {why}.")
    if summary.no_scale:
        shown = ", ".join(ps_envs.short_name(t) for t in summary.no_scale)
        lines.append(f"- Left out for want of a reference return: {shown}.")
    if summary.joined or summary.left_out or summary.no_scale:
        lines.append("")
    lines += ["Score scales (fixed in `ps_envs.TASKS`, the same in every run):", ""]
    lines += [*_scales(tuple(tasks), summary), ""]
    lines += [
        f"![aggregate metrics]({FIGURE})",
        "",
        f"*Figure: {summary.seeds} seeds x {len(summary.tasks)} tasks per label; left, IQM, "
        "median and mean of the normalized final scores per label with "
        f"their 95% stratified bootstrap intervals (a value below {LOW}, e.g. a mean over "
        "diverged runs, is drawn at the left edge with an arrow and written out); middle, "
        "performance profiles: the fraction of all runs and tasks with a final score above "
        "tau, band its pointwise 95% interval (2000 resamples); right, "
        f"P(X > {ref}) with its 95% interval.*",
        "",
    ]
    return lines


LOW = -0.5
"""The left edge of the aggregate panels: an estimate or interval edge below it (diverged runs
in a mean) is drawn at the edge with an arrow and its value, so it cannot squash the others."""


def _bars(ax: Any, y: np.ndarray, estimates: list[Estimate | None], colors: list[str]) -> None:
    """One row per label: its 95% interval as a bar, its estimate as a tick (None: no row).

    Values below :data:`LOW` are clipped to it, marked with an arrow and written out.
    """
    for yi, e, c in zip(y, estimates, colors, strict=True):
        if e is None:
            continue
        lo, hi, value = (max(v, LOW) for v in (e.lo, e.hi, e.value))
        ax.plot([lo, hi], [yi, yi], color=c, lw=6, alpha=0.5, solid_capstyle="butt")
        ax.plot([value], [yi], "|", color="black", markersize=12)
        if e.lo < LOW:
            ax.annotate(
                f"{e.value:.3g}" if e.value < LOW else f"lo {e.lo:.3g}",
                (LOW, yi), xytext=(4, 5), textcoords="offset points", fontsize=7,
            )  # fmt: skip
            ax.plot([LOW], [yi], "<", color=c, markersize=7)


def plot(out: str, summary: Summary | None) -> None:
    """Writes ``aggregate.png`` (nothing without a summary)."""
    if summary is None or not summary.labels:
        return
    labels = [str(s.label) for s in summary.labels]
    styles = line_styles(s.label for s in summary.labels)
    fig, axes = plt.subplots(1, 5, figsize=(18, 0.45 * len(labels) + 2), squeeze=False)
    y = np.arange(len(labels))[::-1]
    colors = [styles[s.label]["color"] for s in summary.labels]
    for ax, name in zip(axes[0][:3], ("iqm", "median", "mean"), strict=True):
        _bars(ax, y, [getattr(s, name) for s in summary.labels], colors)
        ax.set_yticks(y, labels if name == "iqm" else [])
        ax.set_title(name.upper() if name == "iqm" else name)
        ax.set_xlim(left=LOW - 0.05)
        ax.set_xlabel("normalized score")
        ax.grid(axis="x", alpha=0.3)
    ax = axes[0][3]
    for s in summary.labels:
        st = styles[s.label]
        ax.plot(TAUS, s.profile, label=str(s.label), color=st["color"], linestyle=st["linestyle"])
        ax.fill_between(TAUS, s.profile_lo, s.profile_hi, color=st["color"], alpha=0.15, lw=0)
    ax.set_xlabel("normalized score tau")
    ax.set_ylabel("fraction of runs with score > tau")
    ax.set_title("performance profiles")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    ax = axes[0][4]
    _bars(ax, y, [s.improvement for s in summary.labels], colors)
    ax.axvline(0.5, color="grey", lw=1, linestyle="--")
    ax.set_yticks(y, labels)
    ax.set_xlim(0, 1)
    ax.set_title(f"P(X > {summary.reference_name})")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out, FIGURE), dpi=100, bbox_inches="tight")
    plt.close(fig)
