"""Learning-curve plots: one PNG per task and ``overview.png`` (matplotlib, Agg backend)."""

from __future__ import annotations

import math
import os
from typing import Any

import matplotlib
import numpy as np

from benchmarks.leaderboard.stats import Stats, ci95

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def png_name(task: str) -> str:
    """File name of the learning-curve plot of ``task``."""
    return task.removeprefix("ps_envs/") + ".png"


def _draw(ax: Any, st: dict[tuple[str, str], Stats], task: str) -> None:
    """Mean eval_return and 95% t band per label vs epoch.

    When every mean is negative and they span more than 3 decades (LQR), the cost -return is
    drawn on a log axis instead (the band's lower edge clipped to the smallest mean cost / 10).
    """
    series = []
    for (t, label), s in sorted(st.items()):
        if t == task:
            half = np.array([ci95(c) for c in s.curve.T])
            series.append((label, s.curve.mean(axis=0), half))
    means = np.concatenate([m for _, m, _ in series]) if series else np.zeros(1)
    cost = bool(np.all(means < 0)) and means.min() < 1000 * means.max()
    floor = float(-means.max()) / 10 if cost else 0.0
    for label, mean, half in series:
        x = np.arange(1, len(mean) + 1)
        y = -mean if cost else mean
        lo, hi = y - half, y + half
        ax.plot(x, y, label=label)
        if np.isfinite(half).all():
            ax.fill_between(x, np.maximum(lo, floor) if cost else lo, hi, alpha=0.2)
    if cost:
        ax.set_yscale("log")
    ax.set_title(task.removeprefix("ps_envs/"))
    ax.set_xlabel("epoch")
    ax.set_ylabel("cost = -return (log)" if cost else "return")
    ax.grid(alpha=0.3)


def plot_all(out: str, st: dict[tuple[str, str], Stats], tasks: list[str]) -> None:
    """One PNG per task and a grid of all tasks (``overview.png``)."""
    for task in tasks:
        fig, ax = plt.subplots(figsize=(6, 4))
        _draw(ax, st, task)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(out, png_name(task)), dpi=100)
        plt.close(fig)
    cols = min(4, len(tasks))
    rows = math.ceil(len(tasks) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
    for ax, task in zip(axes.flat, tasks, strict=False):
        _draw(ax, st, task)
    for ax in list(axes.flat)[len(tasks) :]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=8)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(os.path.join(out, "overview.png"), dpi=90)
    plt.close(fig)
