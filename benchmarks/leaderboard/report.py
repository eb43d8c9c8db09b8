"""``leaderboard.md`` (rankings, claims, run facts) and the plots, from the stored rows."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import TYPE_CHECKING, Any

from benchmarks.leaderboard.claims import Claim, evaluate_claims
from benchmarks.leaderboard.plots import plot_all, png_name
from benchmarks.leaderboard.stats import final_stats, task_table
from benchmarks.leaderboard.store import versions
from ps_solvers.registry import default_hyperparameters

if TYPE_CHECKING:
    from benchmarks.leaderboard.plan import Experiment

REPORT = "leaderboard.md"
_REPO = str(Path(__file__).resolve().parents[2])


def git_commit(where: str = _REPO) -> str:
    """``git rev-parse HEAD`` in ``where`` (default: this repository), or "unknown"."""
    try:
        res = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, check=True
        )
        return res.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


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
    return [*lines, "", f"![{task} learning curves]({png_name(task)})", ""]


def _header(exp: Experiment, meta: dict[str, Any]) -> list[str]:
    seeds = exp.seeds
    packages = ", ".join(f"{k} {v}" for k, v in meta["versions"].items())
    return [
        f"# Policy-search leaderboard: preset `{exp.preset}`",
        "",
        f"- seeds: {len(seeds)} ({seeds[0]}..{seeds[-1]}), {exp.seeds_per_job} per batched job; "
        f"epochs: {exp.epochs} of {exp.iterations_per_epoch} iterations x {exp.episodes} "
        f"episodes; evaluation: {exp.eval_episodes} episodes (sampled) + {exp.eval_episodes} "
        "(mean policy) after every epoch",
        f"- wall time of this invocation: {meta['elapsed']:.1f} s; compute time (sum over "
        f"jobs, all invocations): {meta['compute']:.1f} s",
        f"- packages: {packages}; git commit: {meta['commit']}",
        "",
        "Ranked by the final return: mean undiscounted `eval_return` (policies sampled from the",
        "search distribution) at the last epoch, with the 95% Student-t interval over seeds.",
        "AUC = mean eval_return over epochs. Epochs to 95% = first epoch where the seed-mean",
        "curve reaches start + 0.95 (best - start), start = mean first-epoch eval_return over",
        "all solvers of the task, best = best final mean; '-' if never. Mean-policy return =",
        "final mean_return; final gap = exact LQR optimality gap (J* - J) / |J*| of the mean.",
        "",
    ]


def markdown(exp: Experiment, tables: dict, claims: list[Claim], meta: dict[str, Any]) -> str:
    """The text of ``leaderboard.md``."""
    lines = _header(exp, meta)
    for task, table in tables.items():
        task_hp = {e.label: e.hp for e in exp.entries if e.task == task}
        lines += _task_md(task, table, task_hp)
    lines += ["## Claims", "", "Final returns, Welch t-tests over seeds (alpha 0.05).", ""]
    for c in claims:
        lines += [f"{c.number}. {c.statement} **{c.verdict}**", f"   - rule: {c.rule}"]
        lines += [f"   - statistics: {c.evidence}", ""]
    return "\n".join(lines) + "\n![overview](overview.png)\n"


def write_report(out: str, exp: Experiment, rows: list[dict], elapsed: float) -> str:
    """Writes ``leaderboard.md``, one PNG per task and ``overview.png``; returns the md path."""
    st = final_stats(rows)
    tasks = list(dict.fromkeys(e.task for e in exp.entries))
    jobs = {(r["task"], r["label"], r["job_wall_time"]) for r in rows}
    meta = {
        "elapsed": elapsed,
        "compute": sum(j[2] for j in jobs),
        "versions": versions(),
        "commit": git_commit(),
    }
    tables = {t: task_table(st, t) for t in tasks if any(k[0] == t for k in st)}
    plot_all(out, st, list(tables))
    path = os.path.join(out, REPORT)
    with open(path, "w") as f:
        f.write(markdown(exp, tables, evaluate_claims(rows), meta))
    return path
