"""``leaderboard.md`` (rankings, claims, run facts, captions) and the plots, from the rows."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import TYPE_CHECKING, Any

from benchmarks.leaderboard.crn_report import crn_section, is_crn
from benchmarks.leaderboard.plots import diagnostics_name, plot_all, plot_diagnostics, png_name
from benchmarks.leaderboard.readings import TUNED, TUNED_CRN, num, plain_section, readings_section
from benchmarks.leaderboard.stats import (
    BAND_RESAMPLES,
    BOOTSTRAP_SEED,
    RESAMPLES,
    final_stats,
    task_table,
)
from benchmarks.leaderboard.store import versions
from ps_solvers.registry import default_hyperparameters

if TYPE_CHECKING:
    from benchmarks.leaderboard.plan import Entry, Experiment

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


def _seeds(table: list[dict]) -> str:
    """Seeds per label over the rows of task tables: "25 seeds" or "3-25 seeds"."""
    n = sorted({r["seeds"] for r in table})
    return f"{n[0]} seed{'s' * (n[0] != 1)}" if len(n) == 1 else f"{n[0]}-{n[-1]} seeds"


def _band(of: str = "that mean") -> str:
    return (
        f"band: 95% bootstrap percentile interval of {of} (the seeds resampled, "
        f"{BAND_RESAMPLES} resamples)"
    )


def _curve_caption(task: str, table: list[dict], shown: str) -> str:
    seeds = _seeds(table)
    if table[0]["lqr"]:
        what = (
            f"exact optimality gap (J* - J) / |J*| of the mean policy per epoch (log axis), "
            f"geometric mean over {seeds} per label; {_band('the mean of log10 gap')}"
        )
    else:
        axis = " as the cost -return on a log axis" * shown.startswith("cost")
        what = f"mean over {seeds} per label of the sampled-policy eval_return per epoch{axis}"
        what += f"; {_band()}"
    return f"*Figure: {task.removeprefix('ps_envs/')}, {what}.*"


def _diagnostics_md(task: str, table: list[dict], drawn: bool, episodes: int) -> list[str]:
    if not drawn:
        return [
            "*No diagnostics figure: the rows carry no search diagnostics (`log_std`, `ess`), "
            "e.g. results written before they were recorded.*",
            "",
        ]
    caption = (
        f"*Figure: {task.removeprefix('ps_envs/')}, search diagnostics after each epoch's last "
        f"update, mean over {_seeds(table)} per label; {_band()}. Left: `log_std`, the mean over "
        "dimensions of the log standard deviation of the search distribution, logdet(Sigma) / "
        "(2 d) (ADMD-2: its moment-matched Gaussian; CMA-ES: sigma^2 C). Right: `ess`, the Kish "
        f"effective sample size (sum w)^2 / sum w^2 of the update's weights, out of {episodes} "
        "episodes (ADMD: the y step's weights; solvers without weights have no line), log axis.*"
    )
    name = diagnostics_name(task)
    return [f"![{task} search diagnostics]({name})", "", caption, ""]


def _task_md(task: str, table: list[dict], entries: dict[str, Entry]) -> list[str]:
    lqr = table[0]["lqr"]
    head = "| rank | solver |" + " final gap (95% CI) |" * lqr + " final return (95% CI) |"
    head += " AUC log10 gap |" if lqr else " AUC |"
    head += " epochs to 95% | mean-policy return | hyperparameters |"
    lines = [f"## {task}", "", head, "|---" * (head.count("|") - 1) + "|"]
    for i, r in enumerate(table, 1):
        entry = entries[r["label"]]
        default = default_hyperparameters(entry.solver)
        shown = {k: v for k, v in entry.hp.items() if k not in default or v != default[k]}
        hyper = ", ".join(f"{k}={v}" for k, v in shown.items()) or "defaults"
        gap = f" {num(r['gap_mean'], r['gap_lo'], r['gap_hi'])} |" if lqr else ""
        e95 = "-" if r["epochs_to_95"] is None else str(r["epochs_to_95"])
        lines.append(
            f"| {i} | {r['label']} |{gap} {num(r['final_mean'], r['final_lo'], r['final_hi'])} | "
            f"{num(r['auc'])} | {e95} | {num(r['mean_return'])} | {hyper} |"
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
        "Ranked by the final return: the mean over seeds of the undiscounted `eval_return`",
        "(policies sampled from the search distribution) at the last epoch. LQR tasks are ranked",
        "by the final gap instead: the mean over seeds of the exact optimality gap",
        "(J* - J) / |J*| of the mean policy at the last epoch (lower is better; one unstable",
        "sample can dominate a sampled LQR return). Intervals: 95% bootstrap percentile",
        f"intervals of the mean over seeds (scipy.stats.bootstrap, {RESAMPLES} resamples,",
        f"seed {BOOTSTRAP_SEED}); unlike Student-t intervals they stay within the data's range.",
        "AUC = mean eval_return over epochs; LQR: mean log10 gap over epochs and seeds (lower",
        "is better). Epochs to 95% = first epoch where the seed-mean score curve reaches",
        "start + 0.95 (best - start), start = mean first-epoch score over all solvers of the",
        "task, best = best final mean score; the score is eval_return, on LQR -log10 gap; '-'",
        "if never. Mean-policy return = final mean_return.",
        "",
    ]


CRN_NOTE = (
    "The source's claims are evaluated in its own reading (plain labels) in the full preset's "
    "report and under the tuned readings in the tuned preset's; here under common random numbers."
)


def sections(
    exp: Experiment, rows: list[dict], reference: list[dict] | None, tasks: list[str]
) -> list[str]:
    """The sections after the task tables: the CRN comparison (crn preset) and the claims.

    Claims: tuned preset, under :data:`.readings.TUNED` (``reference``: the full preset's rows);
    crn, under :data:`.readings.TUNED_CRN`; any other preset, on the plain labels.
    """
    if is_crn(exp):
        crn = crn_section(rows, reference, tasks)
        return [*crn, *readings_section((TUNED_CRN,), rows, None, CRN_NOTE)]
    if exp.preset == "tuned":
        return readings_section(TUNED, rows, reference)
    return plain_section(rows)


def markdown(
    exp: Experiment,
    tables: dict,
    later: list[str],
    meta: dict[str, Any],
    figures: dict[str, tuple[str, bool]],
) -> str:
    """The text of ``leaderboard.md``.

    ``later``: the lines of :func:`sections`; ``figures``: task -> (y axis shown, diagnostics
    drawn).
    """
    lines = _header(exp, meta)
    for task, table in tables.items():
        entries = {e.label: e for e in exp.entries if e.task == task}
        shown, diagnostics = figures[task]
        lines += _task_md(task, table, entries)
        lines += [_curve_caption(task, table, shown), ""]
        lines += _diagnostics_md(task, table, diagnostics, exp.episodes)
    lines += later
    every = [r for table in tables.values() for r in table]
    lines += [
        "![overview](overview.png)",
        "",
        f"*Figure: every task's learning curves as above ({_seeds(every)} per label; LQR: the "
        f"gap, others: eval_return); {_band()}.*",
    ]
    return "\n".join(lines) + "\n"


def write_report(
    out: str,
    exp: Experiment,
    rows: list[dict],
    elapsed: float,
    reference: list[dict] | None = None,
) -> str:
    """Writes ``leaderboard.md``, the PNGs per task and ``overview.png``; returns the md path.

    Per task: the learning curves and, when its rows carry them, the search diagnostics.

    Args:
        out: The leaderboard directory.
        exp: Its experiment.
        rows: Its result rows.
        elapsed: Wall time of this invocation in seconds.
        reference: The rows of another leaderboard directory (``--compare``), only read by the
            tuned preset (the full preset's rows: the claims' thesis-table reading) and the crn
            preset (the tuned preset's rows: each label with and without CRN).
    """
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
    shown = plot_all(out, st, list(tables))
    figures = {t: (shown[t], plot_diagnostics(out, st, t)) for t in tables}
    path = os.path.join(out, REPORT)
    with open(path, "w") as f:
        f.write(markdown(exp, tables, sections(exp, rows, reference, tasks), meta, figures))
    return path
