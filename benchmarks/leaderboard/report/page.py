"""``leaderboard.md`` (rankings, claims, run facts, captions) and the plots, from the rows."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from benchmarks.leaderboard.analysis.across import LEVELS, curves, episodes_to, summarize
from benchmarks.leaderboard.analysis.scoring import Metric
from benchmarks.leaderboard.analysis.stats import (
    BAND_RESAMPLES,
    BOOTSTRAP_SEED,
    RESAMPLES,
    TaskRow,
    final_stats,
    task_table,
)
from benchmarks.leaderboard.data.model import Entry, Experiment, Failure, Label, Row, task_title
from benchmarks.leaderboard.data.provenance import git_commit, origin_text, versions
from benchmarks.leaderboard.data.store import recorded_plugins
from benchmarks.leaderboard.presets.base import ReportSpec
from benchmarks.leaderboard.report import across_section as report_across
from benchmarks.leaderboard.report.claims_section import plain_section, readings_section
from benchmarks.leaderboard.report.crn_section import crn_section
from benchmarks.leaderboard.report.plots import (
    diagnostics_name,
    plot_all,
    plot_diagnostics,
    png_name,
)
from benchmarks.leaderboard.report.text import num
from ps_solvers.registry import default_hyperparameters

REPORT = "leaderboard.md"
Reach = dict[tuple[str, Label], tuple[int | None, ...]]
"""(task, label) -> training episodes to each of :data:`.across.LEVELS` (None: not reached)."""
Scores = dict[tuple[str, Label], float]
"""(task, label) -> mean over seeds of the final normalized score."""


@dataclasses.dataclass(frozen=True)
class Meta:
    """What the report's header says about the run beside its experiment."""

    title: str
    """How the header names the run (``preset `full```, or "custom, from ...")."""
    invocations: tuple[list[float], bool]
    """Every recorded invocation's wall time (this one last, up to the report) and whether
    earlier ones are missing from the record (:func:`.store.record_invocation`)."""
    compute: float
    """Seconds summed over the jobs of the rows."""
    versions: dict[str, str]
    commit: str
    plugins: dict[str, dict[str, Any]]
    """Each plug-in source's recorded origin (:func:`.store.recorded_plugins`)."""


def _seeds(table: list[TaskRow]) -> str:
    """Seeds per label over the rows of task tables: "25 seeds" or "3-25 seeds"."""
    n = sorted({r.seeds for r in table})
    return f"{n[0]} seed{'s' * (n[0] != 1)}" if len(n) == 1 else f"{n[0]}-{n[-1]} seeds"


def _band(of: str = "that mean") -> str:
    return (
        f"band: 95% bootstrap percentile interval of {of} (the seeds resampled, "
        f"{BAND_RESAMPLES} resamples)"
    )


def _curve_caption(task: str, table: list[TaskRow], shown: str) -> str:
    seeds = _seeds(table)
    if Metric.of(task).exact:
        what = (
            f"exact optimality gap (J* - J) / |J*| of the mean policy per epoch (log axis), "
            f"geometric mean over {seeds} per label; {_band('the mean of log10 gap')}"
        )
    else:
        axis = " as the cost -return on a log axis" * shown.startswith("cost")
        what = (
            f"mean over {seeds} per label of the mean policy's discounted return "
            f"(`mean_discounted`) per epoch{axis}"
        )
        what += f"; {_band()}"
    return f"*Figure: {task_title(task)}, {what}.*"


def _diagnostics_md(task: str, table: list[TaskRow], drawn: bool, episodes: int) -> list[str]:
    if not drawn:
        return [
            "*No diagnostics figure: the rows carry no search diagnostics (`log_std`, `ess`), "
            "e.g. results written before they were recorded.*",
            "",
        ]
    caption = (
        f"*Figure: {task_title(task)}, search diagnostics after each epoch's last "
        f"update, mean over {_seeds(table)} per label; {_band()}. Left: `log_std`, the mean over "
        "dimensions of the log standard deviation of the search distribution, logdet(Sigma) / "
        "(2 d) (ADMD-2: its moment-matched Gaussian; CMA-ES: sigma^2 C). Right: `ess`, the Kish "
        f"effective sample size (sum w)^2 / sum w^2 of the update's weights, out of {episodes} "
        "episodes (ADMD: the y step's weights; solvers without weights have no line), log axis.*"
    )
    name = diagnostics_name(task)
    return [f"![{task} search diagnostics]({name})", "", caption, ""]


def _episodes(n: int | None) -> str:
    return "-" if n is None else f"{n:,}"


def _hyper(entry: Entry) -> str:
    if entry.source is None:
        default = default_hyperparameters(entry.solver)
        shown = {k: v for k, v in entry.hp.items() if k not in default or v != default[k]}
        return ", ".join(f"{k}={v}" for k, v in shown.items()) or "defaults"
    values = (f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in entry.hp.items())
    hyper = ", ".join(values) or "its own"  # a plug-in: its values to 3 digits
    return hyper + f" (`--solver {entry.source}`)"


def _task_md(
    task: str, table: list[TaskRow], entries: dict[Label, Entry], reach: Reach, scores: Scores
) -> list[str]:
    lqr = Metric.of(task).exact
    levels = " / ".join(f"{x:g}" for x in LEVELS)
    if lqr:
        head = (
            "| rank | solver | final gap, geometric mean (95% CI) | final gap, mean | score | "
            f"AUC log10 gap | episodes to {levels} | sampled-policy return, median | "
            "hyperparameters |"
        )
    else:
        head = (
            "| rank | solver | mean-policy return, discounted (95% CI) | score | mean-policy "
            f"return | sampled-policy return (95% CI) | AUC | episodes to {levels} | "
            "hyperparameters |"
        )
    lines = [f"## {task}", "", head, "|---" * (head.count("|") - 1) + "|"]
    for i, r in enumerate(table, 1):
        found = reach.get((task, r.label))
        to = "n/a" if found is None else " / ".join(_episodes(n) for n in found)
        score = scores.get((task, r.label))
        shown = "n/a" if score is None else f"{score:.3g}"
        if lqr:
            geo = [
                None if x is None else 10.0**x for x in (r.log_gap.mean, r.log_gap.lo, r.log_gap.hi)
            ]
            cells = [num(*geo), num(r.gap.mean), shown, num(r.auc), to]
            cells.append(num(r.final_median))
        else:
            cells = [num(r.policy.mean, r.policy.lo, r.policy.hi), shown]
            cells += [num(r.mean_return), num(r.final.mean, r.final.lo, r.final.hi)]
            cells += [num(r.auc), to]
        row = " | ".join([str(i), str(r.label), *cells, _hyper(entries[r.label])])
        lines.append(f"| {row} |")
    return [*lines, "", f"![{task} learning curves]({png_name(task)})", ""]


def _wall(times: tuple[list[float], bool]) -> str:
    """This invocation's wall time up to the report, and the run's total over the invocations.

    ``run.json`` then records this invocation's whole time, the report's writing included.
    """
    recorded, missing = times
    this = f"this invocation {recorded[-1]:.1f} s up to this report"
    if len(recorded) == 1 and not missing:
        return f"{this} (the only one)"
    n = len(recorded)
    total = f"the run's total {sum(recorded):.1f} s over {n} invocation{'s' * (n != 1)}"
    return f"{this}; {total}" + " (earlier ones were not recorded)" * missing


def _header(exp: Experiment, meta: Meta) -> list[str]:
    seeds = exp.seeds
    packages = ", ".join(f"{k} {v}" for k, v in meta.versions.items())
    return [
        f"# Policy-search leaderboard: {meta.title}",
        "",
        f"- seeds: {len(seeds)} ({seeds[0]}..{seeds[-1]}), {exp.seeds_per_job} per batched job; "
        f"epochs: {exp.epochs} of {exp.iterations_per_epoch} iterations x {exp.episodes} "
        f"episodes; evaluation: {exp.eval_episodes} episodes (sampled) + {exp.eval_episodes} "
        "(mean policy) after every epoch"
        + (
            ""
            if exp.policy == "fourier"
            else f"; policy class: {exp.policy} (ours, not the source's)"
        ),
        f"- wall time: {_wall(meta.invocations)}; compute time (sum over jobs, all "
        f"invocations): {meta.compute:.1f} s",
        f"- packages: {packages}; git commit: {meta.commit}",
        *[f"- plug-in {origin_text(k, v)}" for k, v in meta.plugins.items()],
        "",
        "Ranked by the final mean policy, the policy a user would deploy: the mean over seeds of",
        "its discounted return (`mean_discounted`, the protocol's discount: what the solvers",
        "train on) at the last epoch. LQR tasks are ranked by its exact optimality gap",
        "(J* - J) / |J*| instead, as the geometric mean over seeds (the mean of log10 gap: one",
        "diverged run cannot decide the rank; lower is better); the arithmetic mean gap is a",
        "column. Score = the mean final normalized score (see Across tasks). Mean-policy return",
        "= its undiscounted return (`mean_return`). Sampled-policy return = `eval_return`,",
        "policies sampled from the search distribution (on LQR its median: one unstable sample",
        "can dominate a sampled LQR return). Intervals: 95% bootstrap percentile intervals of",
        f"the mean over seeds (scipy.stats.bootstrap, {RESAMPLES} resamples, seed",
        f"{BOOTSTRAP_SEED}); unlike Student-t intervals they stay within the data's range.",
        "AUC = mean eval_return over epochs; LQR: mean log10 gap over epochs and seeds (lower",
        "is better). Episodes to 0.5 / 0.9 = the training episodes at the first epoch from",
        "which the seed-mean normalized score stays at or above 0.5 / 0.9 to the last epoch;",
        "'-' if it does not; n/a where the task has no reference return.",
        "",
    ]


def sections(
    spec: ReportSpec,
    rows: Sequence[Row],
    reference: Sequence[Row] | None,
    tasks: list[str],
    confirm: Sequence[Row] | None = None,
) -> list[str]:
    """The sections after the task tables, as ``spec`` says.

    The CRN comparison (``reference``: the rows trained without CRN), then the claims under its
    readings (``reference``: the thesis table's rows, unless the CRN comparison took it) or on
    the plain labels; ``confirm``: the same runs on the confirmation seeds.
    """
    lines = crn_section(rows, reference, tasks) if spec.crn_comparison else []
    if spec.readings is None:
        return [*lines, *plain_section(rows, confirm)]
    thesis = None if spec.crn_comparison else reference
    return [*lines, *readings_section(spec.readings, rows, thesis, spec.note, confirm)]


def markdown(
    exp: Experiment,
    tables: dict[str, list[TaskRow]],
    later: list[str],
    meta: Meta,
    figures: dict[str, tuple[str, bool]],
    reach: Reach | None = None,
    scores: Scores | None = None,
) -> str:
    """The text of ``leaderboard.md``.

    ``later``: the lines of :func:`sections`; ``figures``: task -> (y axis shown, diagnostics
    drawn); ``reach``: (task, label) -> training episodes to each of :data:`.across.LEVELS`.
    """
    reach = {} if reach is None else reach
    scores = {} if scores is None else scores
    lines = _header(exp, meta)
    for task, table in tables.items():
        entries = {e.label: e for e in exp.entries if e.task == task}
        shown, diagnostics = figures[task]
        lines += _task_md(task, table, entries, reach, scores)
        lines += [_curve_caption(task, table, shown), ""]
        lines += _diagnostics_md(task, table, diagnostics, exp.episodes)
    lines += later
    every = [r for table in tables.values() for r in table]
    lines += [
        "![overview](overview.png)",
        "",
        f"*Figure: every task's learning curves as above ({_seeds(every)} per label; LQR: the "
        f"gap, others: the mean policy's discounted return); {_band()}.*",
    ]
    return "\n".join(lines) + "\n"


FAILED_INTRO = (
    "These runs raised an error and have no rows. A label with a failed run on a task is left "
    "out of that task's table, of the across-tasks section and of the claims (its finished "
    "runs there too), so it ranks after every label shown; `--resume` retries these runs, and "
    "`failed.jsonl` holds each error's traceback (`--traceback` prints it as the run fails)."
)


def _cell(text: str, limit: int = 300) -> str:
    """Text for a Markdown table cell: one line, no ``|``, at most ``limit`` characters."""
    flat = " ".join(text.split()).replace("|", "\\|")
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def failed_section(failures: Sequence[Failure]) -> list[str]:
    """The "Failed runs" section: one line per failed job (none: no section)."""
    if not failures:
        return []
    n = len({run for f in failures for run in f.runs()})
    lines = ["## Failed runs", "", f"{n} run{'s' * (n != 1)} failed. {FAILED_INTRO}", ""]
    lines += ["| task | label | seeds | epoch | error |", "|---|---|---|---|---|"]
    for f in sorted(failures, key=lambda f: (f.task, str(f.label), f.seeds)):
        epoch = "?" if f.epoch is None else str(f.epoch)
        seeds = ", ".join(map(str, f.seeds))
        lines.append(
            f"| {task_title(f.task)} | {_cell(str(f.label))} | {seeds} | {epoch} | "
            f"{_cell(f.error)} |"
        )
    return [*lines, ""]


def write_report(
    out: str,
    exp: Experiment,
    rows: Sequence[Row],
    elapsed: tuple[list[float], bool],
    spec: ReportSpec | None = None,
    reference: Sequence[Row] | None = None,
    title: str | None = None,
    confirm: Sequence[Row] | None = None,
    failures: Sequence[Failure] = (),
) -> str:
    """Writes ``leaderboard.md``, the PNGs per task and ``overview.png``; returns the md path.

    Per task: the learning curves and, when its rows carry them, the search diagnostics.

    Args:
        out: The leaderboard directory.
        exp: Its experiment.
        rows: Its result rows.
        elapsed: Every recorded invocation's wall time in seconds (this one last) and whether
            earlier ones are missing (:func:`.store.record_invocation`).
        spec: The sections after the task tables (default: the claims on the plain labels).
        reference: The rows of another leaderboard directory (``--compare``), read where
            ``spec`` says: the thesis-table reading of the claims (tuned preset: the full
            preset's rows), or the comparison with and without CRN (the tuned preset's rows).
        title: What the header names (default: ``preset `NAME```).
        confirm: The rows of the same runs on the confirmation seeds (``--confirm``): the
            claims are tested on both.
        failures: The failed jobs: their (task, label) pairs are left out of the rows and
            listed in the "Failed runs" section (:func:`failed_section`).
    """
    left_out = {(f.task, f.label) for f in failures}
    rows = [r for r in rows if (r.task, r.label) not in left_out]
    st = final_stats(rows)
    tasks = list(dict.fromkeys(e.task for e in exp.entries))
    jobs = {(r.task, r.label, r.job_wall_time) for r in rows}
    meta = Meta(
        title=f"preset `{exp.preset}`" if title is None else title,
        invocations=elapsed,
        compute=sum(j[2] for j in jobs),
        versions=versions(),
        commit=git_commit(),
        plugins=recorded_plugins(out, exp),
    )
    tables = {t: task_table(st, t) for t in tasks if any(k[0] == t for k in st)}
    shown = plot_all(out, st, list(tables))
    figures = {t: (shown[t], plot_diagnostics(out, st, t)) for t in tables}
    found = curves(rows)
    summary = summarize(rows, found)
    report_across.plot(out, summary)
    reach = {k: tuple(episodes_to(c, x) for x in LEVELS) for k, c in found.items()}
    scores = {k: float(np.mean(c.scores[:, -1])) for k, c in found.items()}
    path = os.path.join(out, REPORT)
    with open(path, "w") as f:
        later = failed_section(failures) + report_across.section(summary, list(tables))
        later += sections(spec or ReportSpec(), rows, reference, tasks, confirm)
        f.write(markdown(exp, tables, later, meta, figures, reach, scores))
    return path
