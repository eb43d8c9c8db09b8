"""The leaderboard's one entry point, ``main(argv)``: choose the preset, run its stages, report.

Reads top to bottom: parse the options (:mod:`.config`), resolve them once into a
:class:`Plan` (the table, the ``--compare`` / ``--confirm`` rows, the plug-ins, the preset
(:mod:`.presets`) and its stages, ``--out`` checked: every input error before any run), then
for each stage plan the experiment, open its directory (:mod:`.store`), run the jobs whose runs
are not all finished (:mod:`.execute`) while appending each job's rows, and write what the
stage asks for; finally write the report and plots from the last stage's rows
(:mod:`.report`). See the package docstring for the layout and the commands.
"""

from __future__ import annotations

import dataclasses
import os
import shlex
import sys
import time
import traceback
from collections.abc import Sequence

from tqdm.auto import tqdm

from benchmarks.leaderboard.data import store
from benchmarks.leaderboard.data.config import PROG, Config, parse
from benchmarks.leaderboard.data.model import Experiment, Failure, Row
from benchmarks.leaderboard.data.table import load_table, rewrite
from benchmarks.leaderboard.presets import registry
from benchmarks.leaderboard.presets.base import Context, Output, Preset, Stage
from benchmarks.leaderboard.report.page import write_report
from benchmarks.leaderboard.run import plugins
from benchmarks.leaderboard.run.execute import WorkerDied, execute
from benchmarks.leaderboard.run.signals import Interrupted, StopOnSignals


@dataclasses.dataclass
class Plan:
    """An invocation resolved once from its options, before any run (:func:`resolve`).

    Every check of the options that needs no run is made here; what a later stage plans from
    earlier rows (:class:`.presets.base.Context`) is the only thing left for the run.
    """

    cfg: Config
    """The options as given."""
    preset: Preset
    stages: tuple[Stage, ...]
    ctx: Context
    """The options the preset plans with (plug-in names left out), the table, earlier rows."""
    added: tuple[plugins.Plugin, ...]
    """The ``--solver`` plug-ins, which join the last stage."""
    only_plugins: bool
    """``--solvers`` names only plug-ins: they replace the last stage's entries."""
    reference: list[Row] | None
    """The rows of ``--compare DIR`` (None without it)."""
    confirm: list[Row] | None
    """The rows of ``--confirm DIR`` (None without it)."""


def resolve(cfg: Config) -> Plan:
    """The plan of ``cfg`` (every check that needs no run).

    Raises:
        ValueError, TypeError: bad input (an unreadable table or ``--compare``, a plug-in
            that does not load, options the preset refuses, an ``--out`` it cannot use).
    """
    table = load_table(cfg.config)
    reference = store.reference_rows(cfg.compare, "--compare")
    confirm = store.reference_rows(cfg.confirm, "--confirm")
    planning, added, only_plugins = plugins.resolve(cfg)
    preset = registry.choose(planning)
    stages = preset.stages(cfg)
    if only_plugins and len(stages) > 1:
        raise ValueError(
            f"--solvers names only plug-ins, but --preset {cfg.preset} has "
            f"{len(stages)} stages (its earlier ones run the built-in solvers); "
            "name a built-in solver too, or use a one-stage preset"
        )
    store.check_out(cfg.out, cfg.resume, len(stages))
    ctx = Context(planning, table)
    return Plan(cfg, preset, stages, ctx, added, only_plugins, reference, confirm)


class _Driver:
    """Runs the stages of a plan in order, keeping the current stage's results."""

    def __init__(self, plan: Plan):
        self.plan = plan
        self.experiment, self.results = self._open(plan.stages[0])  # bad input: before any run

    def _open(self, stage: Stage) -> tuple[Experiment, store.Results]:
        plan = self.plan
        exp = stage.plan(plan.ctx)
        if stage is plan.stages[-1]:  # plug-in solvers join the compared (last) stage
            exp = plugins.extend(exp, plan.added, plan.only_plugins)
        out = os.path.join(plan.cfg.out, stage.subdir) if stage.subdir else plan.cfg.out
        return exp, store.open_stage(out, exp, plan.cfg.resume)

    def run(self, stop: StopOnSignals) -> str:
        """Every stage, then the report; returns the path of leaderboard.md."""
        plan, cfg = self.plan, self.plan.cfg
        start = time.perf_counter()
        rows: list[Row] = []
        for i, stage in enumerate(plan.stages):
            if i:
                self.experiment, self.results = self._open(stage)
            if len(plan.stages) > 1:
                print(f"{stage.name}: ", end="")
            try:
                rows = _execute(cfg, self.experiment, self.results, stop)
            except Interrupted:
                if stage is plan.stages[-1]:  # --out's own runs: keep this invocation's time
                    self.results.record(time.perf_counter() - start)
                raise
            failed = self.results.failed_runs()
            if failed and stage is not plan.stages[-1]:  # the next stage plans from its rows
                raise RunsFailed(
                    f"{stage.name}: {failed} runs failed (listed in "
                    f"{os.path.join(self.results.out, store.FAILED)}); the later stages need them"
                )
            plan.ctx.rows += rows
            if stage.after is not None:
                self._write(stage.after(plan.ctx, rows))
        times = self.results.record(time.perf_counter() - start)
        if not rows:
            raise RunsFailed(f"every run failed (listed in {cfg.out}/{store.FAILED})")
        store.publish(cfg.out)
        path = write_report(
            cfg.out,
            self.experiment,
            rows,
            times,
            plan.preset.report(cfg),
            plan.reference,
            plan.preset.title(cfg),
            plan.confirm,
            self.results.failures,
        )
        self.results.amend(time.perf_counter() - start)  # run.json: the report's time included
        return path

    def _write(self, output: Output) -> None:
        store.write_files(self.plan.cfg.out, output.files)
        if output.table is not None:
            self.plan.ctx.table = rewrite(output.table)
        if output.note:
            print(output.note)


def _execute(
    cfg: Config, experiment: Experiment, results: store.Results, stop: StopOnSignals
) -> list[Row]:
    """Runs the unfinished jobs (storing their rows or failures); returns every stored row.

    A failed job is recorded and named on stderr (with ``--traceback`` its traceback too); the
    other jobs go on. Failed runs are unfinished, so ``--resume`` retries them.
    """
    todo = [j for j in experiment.jobs() if not set(j.runs()) <= results.finished]
    print(results.status(), flush=True)
    bar = tqdm(
        total=len(results.runs), initial=len(results.finished), unit="run", disable=cfg.quiet
    )

    def done(outcome: list[Row] | Failure) -> None:
        with stop.deferred():  # a signal waits until the rows are stored
            if isinstance(outcome, Failure):
                results.fail(outcome)
                tqdm.write(f"failed: {_named(outcome)}", file=sys.stderr)
                if cfg.traceback:
                    tqdm.write(outcome.traceback.rstrip(), file=sys.stderr)
            else:
                bar.update(results.add(outcome))

    try:
        execute(todo, done, cfg.jobs, cfg.scheduler)
    finally:
        bar.close()
    return store.read_rows(results.path)


def _named(failure: Failure) -> str:
    """A failed job in one line: task, label, seeds, epoch and the error."""
    seeds = ", ".join(map(str, failure.seeds))
    at = "" if failure.epoch is None else f" in epoch {failure.epoch}"
    return f"{failure.task} {failure.label} (seeds {seeds}){at}: {failure.error}"


class RunsFailed(Exception):
    """Runs of a stage failed (recorded in its failed.jsonl); the message says which stage."""


def resume_command(argv: Sequence[str]) -> str:
    """The shell command that continues the run of ``argv``."""
    args = list(argv) if "--resume" in argv else [*argv, "--resume"]
    return f"{PROG} {shlex.join(args)}"


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the leaderboard; returns the exit status.

    0: done (also when every run was finished before); 1: runs failed (the others finished and
    the report lists the failed ones; the printed command retries them) or a worker died;
    2: bad input (nothing run); 143 / 130: stopped by SIGTERM / SIGINT (the finished runs are
    stored; the printed command resumes).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = parse(argv)
    except SystemExit as exit_:  # --help (0) or bad syntax (2, message printed)
        return exit_.code if isinstance(exit_.code, int) else 2
    try:
        plan = resolve(cfg)
        driver = _Driver(plan)
    except (ValueError, TypeError) as err:
        if cfg.traceback:
            traceback.print_exception(err)
        print(f"error: {err}", file=sys.stderr)
        return 2
    with StopOnSignals() as stop:
        try:
            path = driver.run(stop)
        except Interrupted as signal:
            now = driver.results
            print(
                f"{signal.name}: stopped with {len(now.finished)} of {len(now.runs)} runs "
                f"finished ({now.kept()}); resume with: {resume_command(argv)}",
                file=sys.stderr,
            )
            return signal.exit_status
        except WorkerDied as err:
            print(f"error: {err}: {resume_command(argv)}", file=sys.stderr)
            return 1
        except RunsFailed as err:
            print(f"error: {err}; retry them with: {resume_command(argv)}", file=sys.stderr)
            return 1
        except (ValueError, TypeError) as err:  # a later stage's plan (e.g. of --preset tuned)
            print(f"error: {err}", file=sys.stderr)
            return 2
    print(f"wrote {path}")
    failed = driver.results.failed_runs()
    if failed:
        where = os.path.join(driver.results.out, store.FAILED)
        print(
            f"{failed} of {len(driver.results.runs)} runs failed (the report's Failed runs; "
            f"{where}); retry them with: {resume_command(argv)}",
            file=sys.stderr,
        )
        return 1
    return 0
