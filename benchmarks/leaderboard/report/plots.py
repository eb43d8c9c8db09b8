"""Figures: learning curves per task, ``overview.png``, search diagnostics per task (Agg backend).

Every line is a mean over seeds and its band the 95% bootstrap percentile interval of that mean
(:func:`.stats.bootstrap_interval`, :data:`.stats.BAND_RESAMPLES` resamples), so a band stays
within the range of the data. Colours are the Okabe-Ito palette (distinguishable with the
common colour-vision deficiencies), and each label also has its own line style and marker; a
label keeps its style in every figure. Legends sit outside the axes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from collections.abc import Iterable
from typing import Any

import matplotlib
import numpy as np

from benchmarks.leaderboard.analysis.scoring import Metric
from benchmarks.leaderboard.analysis.stats import BAND_RESAMPLES, Key, Stats, bootstrap_interval
from benchmarks.leaderboard.data.model import Label, task_title

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

OKABE_ITO = ("#000000", "#E69F00", "#56B4E9", "#009E73", "#0072B2", "#D55E00", "#CC79A7", "#F0E442")
"""Okabe & Ito (2008), "Color Universal Design"; yellow last (weakest on white)."""
LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (8, 2)), (0, (1, 1)), (0, (3, 2)))
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def png_name(task: str) -> str:
    """File name of the learning-curve plot of ``task``."""
    return task_title(task) + ".png"


def diagnostics_name(task: str) -> str:
    """File name of the search-diagnostics plot of ``task``."""
    return task_title(task) + "-diagnostics.png"


BUILT_IN = ("DMD", "ADMD-1", "ADMD-2", "REPS", "PGPE", "CMA-ES")
"""The built-in solvers in the order of their colours (the first six of :data:`OKABE_ITO`)."""
VARIANTS = (None, "full", "diagonal", "rank", "per-task")
"""The readings of a built-in solver in the order of their line styles (+CRN: the next four)."""


def _stable(text: str) -> int:
    """A hash of ``text`` that is the same in every process (unlike ``hash``)."""
    return int.from_bytes(hashlib.blake2s(text.encode(), digest_size=4).digest(), "big")


def _preferred(label: Label) -> tuple[int, int, int]:
    """A label's own (colour, line style, marker) indices, before collisions are resolved.

    A built-in solver has its fixed colour, its reading and CRN choose the line style and its
    overrides the marker; any other label (a plug-in) takes one of the two colours no built-in
    uses, its style and marker from a stable hash of its text: a label keeps its style whatever
    other labels a figure shows.
    """
    n = len(OKABE_ITO)
    if label.solver in BUILT_IN and label.reading in VARIANTS:
        style = VARIANTS.index(label.reading) + 4 * bool(label.crn)
        marker = 0 if not label.overrides else 1 + _stable(str(label)) % (n - 1)
        marker = marker if label.crn < 2 else 1 + (marker + label.crn) % (n - 1)  # +CRN4 vs +CRN
        return BUILT_IN.index(label.solver), style % n, marker
    h = _stable(str(label))
    return len(BUILT_IN) + h % (n - len(BUILT_IN)), (h // 2) % n, (h // 16) % n


def line_styles(labels: Iterable[Label]) -> dict[Label, dict[str, Any]]:
    """Colour, line style and marker per distinct label, each label's own where it is free.

    Labels take their preferred style (:func:`_preferred`) in the order of their text; a label whose
    (colour, line style, marker) another label holds takes the next free line style and marker
    of its colour, so no two labels of one figure look alike (up to 8 x 8 labels per colour).
    """
    n = len(OKABE_ITO)
    taken: set[tuple[int, int, int]] = set()
    out = {}
    for label in sorted(set(labels), key=str):
        c, ls, mk = _preferred(label)
        k = 0
        while (c, (ls + k) % n, (mk + k // n) % n) in taken:
            k += 1
        key = (c, (ls + k) % n, (mk + k // n) % n)
        taken.add(key)
        out[label] = {"color": OKABE_ITO[key[0]], "linestyle": LINESTYLES[key[1]],
                      "marker": MARKERS[key[2]]}  # fmt: skip
    return out


@dataclasses.dataclass(frozen=True)
class Series:
    """One line and its band: mean over seeds per epoch, band edges (NaN: no band there)."""

    label: Label
    mean: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


def band(label: Label, x: np.ndarray, exp10: bool = False) -> Series:
    """Mean of ``x`` (seeds, epochs) over seeds and its bootstrap band; ``exp10``: as 10**."""
    lo, hi = bootstrap_interval(x, BAND_RESAMPLES)
    mean = x.mean(axis=0)
    return Series(label, *((10**v for v in (mean, lo, hi)) if exp10 else (mean, lo, hi)))


def curves(st: dict[Key, Stats], task: str) -> list[Series]:
    """The learning curves of ``task``, as :meth:`.scoring.Metric.curve` reads them."""
    metric = Metric.of(task)
    out = []
    for (t, lab), s in sorted(st.items()):
        drawn = metric.curve(s.policy_curve, s.gaps) if t == task else None
        if drawn is not None:
            out.append(band(lab, *drawn))
    return out


def _draw(ax: Any, series: list[Series], styles: dict[Label, dict], log: bool = False) -> None:
    """Lines and bands of ``series``; ``log``: log y axis."""
    for s in series:
        x = np.arange(1, len(s.mean) + 1)
        style = styles[s.label]
        ax.plot(x, s.mean, label=str(s.label), markevery=max(1, len(x) // 8), markersize=4, **style)
        where = np.isfinite(s.lo) & np.isfinite(s.hi)
        ax.fill_between(x, s.lo, s.hi, where=where, color=style["color"], alpha=0.15, lw=0)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.grid(alpha=0.3)


def _cost_scale(series: list[Series]) -> bool:
    """Every mean negative, spanning more than 3 decades: draw the cost -return on a log axis."""
    means = np.concatenate([s.mean for s in series]) if series else np.zeros(1)
    return bool(np.all(means < 0)) and means.min() < 1000 * means.max()


def _draw_task(ax: Any, task: str, series: list[Series], lqr: bool, styles: dict) -> str:
    """The curves of one task; returns what the y axis shows."""
    if lqr:
        _draw(ax, series, styles, log=True)
        ylabel = "optimality gap of the mean policy (log)"
    elif _cost_scale(series):
        _draw(ax, [Series(s.label, -s.mean, -s.hi, -s.lo) for s in series], styles, log=True)
        ylabel = "cost = -return of the mean policy, discounted (log)"
    else:
        _draw(ax, series, styles)
        ylabel = "return of the mean policy, discounted"
    ax.set_ylabel(ylabel)
    ax.set_title(task_title(task))
    return ylabel


def _legend_entries(axes: Any) -> dict[str, Any]:
    """Label -> handle over several axes: every label once, even if not on the first axes."""
    out: dict[str, Any] = {}
    for ax in axes:
        handles, labels = ax.get_legend_handles_labels()
        out.update(zip(labels, handles, strict=True))
    return out


def _outside_legend(fig: Any, ax: Any, out: str, name: str) -> None:
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1), fontsize=8, borderaxespad=0)
    fig.savefig(os.path.join(out, name), dpi=100, bbox_inches="tight")
    plt.close(fig)


def plot_all(out: str, st: dict[Key, Stats], tasks: list[str]) -> dict[str, str]:
    """One PNG per task and a grid of all tasks (``overview.png``); task -> its y axis."""
    styles = line_styles(lab for _, lab in st)
    drawn = {task: (curves(st, task), Metric.of(task).exact) for task in tasks}
    shown = {}
    for task, (series, lqr) in drawn.items():
        fig, ax = plt.subplots(figsize=(6, 4))
        shown[task] = _draw_task(ax, task, series, lqr, styles)
        _outside_legend(fig, ax, out, png_name(task))
    cols = min(4, len(tasks))
    rows = math.ceil(len(tasks) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
    for ax, (task, (series, lqr)) in zip(axes.flat, drawn.items(), strict=False):
        _draw_task(ax, task, series, lqr, styles)
    for ax in list(axes.flat)[len(tasks) :]:
        ax.axis("off")
    legend = _legend_entries(axes.flat)
    fig.tight_layout()
    fig.legend(
        legend.values(), legend.keys(), loc="upper center", bbox_to_anchor=(0.5, 0.0),
        ncol=min(6, len(legend)),
    )  # fmt: skip
    fig.savefig(os.path.join(out, "overview.png"), dpi=90, bbox_inches="tight")
    plt.close(fig)
    return shown


def has_diagnostics(st: dict[Key, Stats], task: str) -> bool:
    """Whether any row of ``task`` carries a finite search diagnostic."""
    return any(
        np.isfinite(x).any()
        for (t, _), s in st.items()
        if t == task
        for x in s.diagnostics.values()
    )


def plot_diagnostics(out: str, st: dict[Key, Stats], task: str) -> bool:
    """``<task>-diagnostics.png``: log_std and ESS vs epoch, one line per label.

    A label enters a panel when its rows have the value (ESS: solvers with weights). Returns
    False, writing nothing, when the task's rows carry no diagnostics (e.g. older results).
    """
    if not has_diagnostics(st, task):
        return False
    styles = line_styles(lab for _, lab in st)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    panels = (("log_std", "log_std (mean log std. dev.)", False), ("ess", "ESS (log)", True))
    for ax, (name, ylabel, log) in zip(axes, panels, strict=True):
        series = [
            band(lab, s.diagnostics[name])
            for (t, lab), s in sorted(st.items())
            if t == task and np.isfinite(s.diagnostics[name]).any()
        ]
        _draw(ax, series, styles, log=log)
        ax.set_ylabel(ylabel)
    fig.suptitle(f"{task_title(task)}: search diagnostics")
    legend = _legend_entries(axes)
    fig.legend(legend.values(), legend.keys(), loc="upper left", bbox_to_anchor=(1.0, 0.9))
    fig.tight_layout()
    fig.savefig(os.path.join(out, diagnostics_name(task)), dpi=100, bbox_inches="tight")
    plt.close(fig)
    return True
