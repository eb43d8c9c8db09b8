"""Output files of the leaderboard: ``leaderboard.md``, learning curves, ``overview.png``."""

from __future__ import annotations

import math
import os
import subprocess
from typing import Any

import _leaderboard_io as lio
import _leaderboard_report as rep
import matplotlib
import numpy as np

from ps_solvers.registry import default_hyperparameters

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def git_commit(where: str) -> str:
    """``git rev-parse HEAD`` in ``where``, or "unknown"."""
    try:
        res = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, check=True
        )
        return res.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _png(task: str) -> str:
    return task.removeprefix("ps_envs/") + ".png"


def _draw(ax: Any, st: dict, task: str) -> None:
    """Mean eval_return and 95% t band per label vs epoch.

    When every mean is negative and they span more than 3 decades (LQR), the cost -return is
    drawn on a log axis instead (the band's lower edge clipped to the smallest mean cost / 10).
    """
    series = []
    for (t, label), s in sorted(st.items()):
        if t == task:
            half = np.array([rep.ci95(c) for c in s.curve.T])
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


def plot_all(out: str, st: dict, tasks: list[str]) -> None:
    """One PNG per task and a grid of all tasks (``overview.png``)."""
    for task in tasks:
        fig, ax = plt.subplots(figsize=(6, 4))
        _draw(ax, st, task)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(out, _png(task)), dpi=100)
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


def _num(x: float | None, ci: float | None = None) -> str:
    if x is None or x != x:
        return "-"
    return f"{x:.4g}" if ci is None or ci != ci else f"{x:.4g} ± {ci:.2g}"


def _task_md(task: str, table: list[dict], hp: dict[str, dict]) -> list[str]:
    lqr = table[0]["gap_mean"] is not None
    head = "| rank | solver | final return (95% CI) | AUC | epochs to 95% | mean-policy return |"
    head += " final gap (95% CI) |" * lqr + " hyperparameters |"
    lines = [f"## {task}", "", head, "|---" * (head.count("|") - 1) + "|"]
    for i, r in enumerate(table, 1):
        solver = r["label"].split("[")[0]
        default = default_hyperparameters(solver)
        shown = {k: v for k, v in hp[r["label"]].items() if k not in default or v != default[k]}
        hyper = ", ".join(f"{k}={v}" for k, v in shown.items()) or "defaults"
        gap = f" {_num(r['gap_mean'], r['gap_ci95'])} |" if lqr else ""
        e95 = "-" if r["epochs_to_95"] is None else str(r["epochs_to_95"])
        lines.append(
            f"| {i} | {r['label']} | {_num(r['final_mean'], r['final_ci95'])} | "
            f"{_num(r['auc'])} | {e95} | {_num(r['mean_return'])} |{gap} {hyper} |"
        )
    return [*lines, "", f"![{task} learning curves]({_png(task)})", ""]


def markdown(experiment: dict, tables: dict, claims: list, meta: dict) -> str:
    """The text of ``leaderboard.md``."""
    seeds = experiment["seeds"]
    versions = ", ".join(f"{k} {v}" for k, v in meta["versions"].items())
    lines = [
        f"# Policy-search leaderboard: preset `{experiment['preset']}`",
        "",
        f"- seeds: {len(seeds)} ({seeds[0]}..{seeds[-1]}), {experiment['seeds_per_job']} per "
        f"batched job; epochs: {experiment['epochs']} of {experiment['iterations_per_epoch']} "
        f"iterations x {experiment['episodes']} episodes; evaluation: "
        f"{experiment['eval_episodes']} episodes (sampled) + {experiment['eval_episodes']} "
        "(mean policy) after every epoch",
        f"- wall time of this invocation: {meta['elapsed']:.1f} s; compute time (sum over "
        f"jobs, all invocations): {meta['compute']:.1f} s",
        f"- packages: {versions}; git commit: {meta['commit']}",
        "",
        "Ranked by the final return: mean undiscounted `eval_return` (policies sampled from the",
        "search distribution) at the last epoch, with the 95% Student-t interval over seeds.",
        "AUC = mean eval_return over epochs. Epochs to 95% = first epoch where the seed-mean",
        "curve reaches start + 0.95 (best - start), start = mean first-epoch eval_return over",
        "all solvers of the task, best = best final mean; '-' if never. Mean-policy return =",
        "final mean_return; final gap = exact LQR optimality gap (J* - J) / |J*| of the mean.",
        "",
    ]
    for task, table in tables.items():
        task_hp = {r["label"]: r["hp"] for r in experiment["runs"] if r["task"] == task}
        lines += _task_md(task, table, task_hp)
    lines += ["## Claims", "", "Final returns, Welch t-tests over seeds (alpha 0.05).", ""]
    for c in claims:
        lines += [f"{c.number}. {c.statement} **{c.verdict}**", f"   - rule: {c.rule}"]
        lines += [f"   - statistics: {c.evidence}", ""]
    return "\n".join(lines) + "\n![overview](overview.png)\n"


def write_report(out: str, experiment: dict, rows: list[dict], elapsed: float, repo: str) -> None:
    """Writes ``leaderboard.md``, one PNG per task and ``overview.png`` into ``out``."""
    st = rep.final_stats(rows)
    tasks = list(dict.fromkeys(r["task"] for r in experiment["runs"]))
    jobs = {(r["task"], r["label"], r["job_wall_time"]) for r in rows}
    meta = {
        "elapsed": elapsed,
        "compute": sum(j[2] for j in jobs),
        "versions": lio.versions(),
        "commit": git_commit(repo),
    }
    tables = {t: rep.task_table(st, t) for t in tasks if any(k[0] == t for k in st)}
    plot_all(out, st, list(tables))
    with open(os.path.join(out, "leaderboard.md"), "w") as f:
        f.write(markdown(experiment, tables, rep.evaluate_claims(rows), meta))
