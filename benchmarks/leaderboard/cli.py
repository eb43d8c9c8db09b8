"""The leaderboard's one entry point, ``main(argv)``: choose the preset, run its stages, report.

Reads top to bottom: parse the options (:mod:`.config`), choose the preset (:mod:`.presets`),
then for each of its stages plan the experiment, open its directory (:mod:`.store`), run the
jobs whose runs are not all finished (:mod:`.execute`) while appending each job's rows, and
write what the stage asks for; finally write the report and plots from the last stage's rows
(:mod:`.report`). See the package docstring for the layout and the commands.
"""

from __future__ import annotations

import os
import shlex
import sys
import time
import traceback
from collections.abc import Sequence

from tqdm.auto import tqdm

from benchmarks.leaderboard import plugins, store
from benchmarks.leaderboard.config import PROG, Config, parse
from benchmarks.leaderboard.execute import WorkerDied, execute
from benchmarks.leaderboard.model import Experiment, Failure, Row, Run, finished
from benchmarks.leaderboard.presets import registry
from benchmarks.leaderboard.presets.base import Context, Output, Preset, Stage
from benchmarks.leaderboard.report import write_report
from benchmarks.leaderboard.signals import Interrupted, StopOnSignals
from benchmarks.leaderboard.table import load_table, write_table


def _key(row: Row) -> tuple[str, str, int, int]:
    return row.task, str(row.label), row.seed, row.epoch


class _Results:
    """The results of a stage: which runs are finished or failed; storing a job's outcome."""

    def __init__(self, out: str, experiment: Experiment, rows: list[Row]):
        self.out = out
        self.path = os.path.join(out, store.RESULTS)
        self.runs = set(experiment.runs())
        self.finished = finished(rows, experiment.epochs) & self.runs
        self.finished_at_start = len(self.finished)
        self._have = {_key(r) for r in rows}
        self.failures = [  # an earlier invocation's, until their runs are retried
            f for f in store.read_failures(out) if not set(f.runs()) <= self.finished
        ]

    def add(self, rows: list[Row]) -> int:
        """Appends the rows not stored yet (one write); returns how many runs became finished."""
        fresh = [r for r in rows if _key(r) not in self._have]
        store.append_rows(self.path, fresh)
        self._have.update(_key(r) for r in fresh)
        new = {r.run for r in rows} - self.finished
        self.finished |= new
        self._forget(new)
        return len(new)

    def fail(self, failure: Failure) -> None:
        """Records a failed job (replacing an earlier failure of its runs) in failed.jsonl."""
        self._forget(set(failure.runs()), write=False)
        self.failures.append(failure)
        store.write_failures(self.out, self.failures)

    def _forget(self, runs: set[Run], write: bool = True) -> None:
        """Drops the failures of any of ``runs`` (with ``write``, rewrites failed.jsonl then)."""
        kept = [f for f in self.failures if not runs & set(f.runs())]
        if len(kept) != len(self.failures):
            self.failures = kept
            if write:
                store.write_failures(self.out, kept)

    def failed_runs(self) -> int:
        """How many runs the recorded failures hold."""
        return len({run for f in self.failures for run in f.runs()})

    def status(self) -> str:
        """One line: how many of the runs are finished."""
        k, n = len(self.finished), len(self.runs)
        if k == 0:
            return f"{n} runs to go"
        if k == n:
            return f"all {n} runs finished already; rewriting the report and plots from the rows"
        retry = f" ({self.failed_runs()} failed before: retried)" * bool(self.failures)
        return f"{k} of {n} runs finished, running the rest{retry}"

    def kept(self) -> str:
        """Where the finished runs are, for the line printed on a stop."""
        if not os.path.exists(self.path) or os.path.getsize(self.path) == 0:
            return "no run had finished; nothing stored"
        return f"kept in {self.path}"


def _compare_path(directory: str, option: str = "--compare") -> str:
    """The rows file of ``--compare DIR`` or ``--confirm DIR`` (:func:`.store.rows_path`).

    Raises:
        ValueError: there is none (checked before any run).
    """
    try:
        return store.rows_path(directory)
    except ValueError as err:
        raise ValueError(f"{option} {err}") from None


class _Driver:
    """Runs the stages of a preset in order, keeping the current stage's results."""

    def __init__(
        self,
        cfg: Config,
        preset: Preset,
        ctx: Context,
        added: tuple[plugins.Plugin, ...] = (),
        only_plugins: bool = False,
    ):
        self.cfg, self.preset, self.ctx, self.added = cfg, preset, ctx, added
        self.only_plugins = only_plugins
        if os.path.exists(cfg.out) and not os.path.isdir(cfg.out):
            raise ValueError(f"--out {cfg.out} is a file, not a directory; choose another --out")
        self.stages = preset.stages(cfg)
        if only_plugins and len(self.stages) > 1:
            raise ValueError(
                f"--solvers names only plug-ins, but --preset {cfg.preset} has "
                f"{len(self.stages)} stages (its earlier ones run the built-in solvers); "
                "name a built-in solver too, or use a one-stage preset"
            )
        multi = len(self.stages) > 1
        if multi and not cfg.resume and os.path.exists(os.path.join(cfg.out, store.RUN)):
            raise ValueError(f"{cfg.out} already holds a run ({store.RUN}); pass --resume")
        self.experiment, self.results = self._open(self.stages[0])  # bad input: before any run

    def _open(self, stage: Stage) -> tuple[Experiment, _Results]:
        exp = stage.plan(self.ctx)
        if stage is self.stages[-1]:  # plug-in solvers join the compared (last) stage
            exp = plugins.extend(exp, self.added, self.only_plugins)
        out = os.path.join(self.cfg.out, stage.subdir) if stage.subdir else self.cfg.out
        return exp, _Results(out, exp, store.prepare_dir(out, exp, self.cfg.resume))

    def _record(self, start: float) -> tuple[list[float], bool]:
        """This invocation's wall time into ``--out``'s run.json (the last stage's results)."""
        return store.record_invocation(
            self.cfg.out,
            time.perf_counter() - start,
            self.results.finished_at_start,
            len(self.results.finished),
        )

    def run(self, stop: StopOnSignals) -> str:
        """Every stage, then the report; returns the path of leaderboard.md."""
        start = time.perf_counter()
        rows: list[Row] = []
        for i, stage in enumerate(self.stages):
            if i:
                self.experiment, self.results = self._open(stage)
            if len(self.stages) > 1:
                print(f"{stage.name}: ", end="")
            try:
                rows = _execute(self.cfg, self.experiment, self.results, stop)
            except Interrupted:
                if stage is self.stages[-1]:  # --out's own runs: keep this invocation's time
                    self._record(start)
                raise
            failed = self.results.failed_runs()
            if failed and stage is not self.stages[-1]:  # the next stage plans from its rows
                raise RunsFailed(
                    f"{stage.name}: {failed} runs failed (listed in "
                    f"{os.path.join(self.results.out, store.FAILED)}); the later stages need them"
                )
            self.ctx.rows += rows
            if stage.after is not None:
                self._write(stage.after(self.ctx, rows))
        reference = None if self.cfg.compare is None else _reference(self.cfg.compare)
        confirm = None
        if self.cfg.confirm is not None:
            confirm = store.read_rows(_compare_path(self.cfg.confirm, "--confirm"))
        times = self._record(start)
        if not rows:
            raise RunsFailed(f"every run failed (listed in {self.cfg.out}/{store.FAILED})")
        store.publish(self.cfg.out)
        return write_report(
            self.cfg.out,
            self.experiment,
            rows,
            times,
            self.preset.report(self.cfg),
            reference,
            self.preset.title(self.cfg),
            confirm,
            self.results.failures,
        )

    def _write(self, output: Output) -> None:
        for name, content in output.files.items():
            path = os.path.join(self.cfg.out, name)
            if isinstance(content, str):
                with open(path, "w") as f:
                    f.write(content)
            else:
                store.write_json(path, content, indent=2)
        if output.table is not None:
            write_table(output.table)
            self.ctx.table = load_table(output.table.path)
        if output.note:
            print(output.note)


def _reference(directory: str) -> list[Row]:
    return store.read_rows(_compare_path(directory))


def _execute(
    cfg: Config, experiment: Experiment, results: _Results, stop: StopOnSignals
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
        table = load_table(cfg.config)
        if cfg.compare is not None:
            _compare_path(cfg.compare)
        if cfg.confirm is not None:
            _compare_path(cfg.confirm, "--confirm")
        added = plugins.load(cfg.solver, cfg.set_)
        planning, only_plugins = plugins.selected(cfg, added)
        preset = registry.choose(planning)
        driver = _Driver(cfg, preset, Context(planning, table), added, only_plugins)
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
