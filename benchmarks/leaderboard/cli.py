"""The leaderboard's one entry point, ``main(argv)``: plan, run what is missing, report.

Reads top to bottom: parse the options (:mod:`.config`), plan the experiment (:mod:`.plan`),
open the output directory (:mod:`.store`), run the jobs whose runs are not all finished
(:mod:`.execute`) while appending each job's rows, then write the report and plots from every
stored row (:mod:`.report`). See the package docstring for the layout and the commands.
"""

from __future__ import annotations

import json
import os
import shlex
import sys
import time
from collections.abc import Sequence
from typing import Any

from tqdm.auto import tqdm

from benchmarks.leaderboard import store, sweep, tune
from benchmarks.leaderboard.config import PROG, Config, parse
from benchmarks.leaderboard.execute import WorkerDied, execute
from benchmarks.leaderboard.plan import Experiment, Run, finished, plan
from benchmarks.leaderboard.report import git_commit, write_report
from benchmarks.leaderboard.signals import Interrupted, StopOnSignals
from benchmarks.leaderboard.table import load_table, write_table


def _key(row: dict[str, Any]) -> tuple[str, str, int, int]:
    return row["task"], row["label"], row["seed"], row["epoch"]


class _Results:
    """The results file of a run: which runs are finished, and storing a job's new rows."""

    def __init__(self, out: str, experiment: Experiment, rows: list[dict[str, Any]]):
        self.path = os.path.join(out, store.RESULTS)
        self.runs = set(experiment.runs())
        self.finished = finished(rows, experiment.epochs) & self.runs
        self._have = {_key(r) for r in rows}

    def add(self, rows: list[dict[str, Any]]) -> int:
        """Appends the rows not stored yet (one write); returns how many runs became finished."""
        fresh = [r for r in rows if _key(r) not in self._have]
        store.append_rows(self.path, fresh)
        self._have.update(_key(r) for r in fresh)
        new = {Run.of(r) for r in rows} - self.finished
        self.finished |= new
        return len(new)

    def status(self) -> str:
        """One line: how many of the runs are finished."""
        k, n = len(self.finished), len(self.runs)
        if k == 0:
            return f"{n} runs to go"
        if k == n:
            return f"all {n} runs finished already; rewriting the report and plots from the rows"
        return f"{k} of {n} runs finished, running the rest"


def _run(
    cfg: Config, table: dict, experiment: Experiment, results: _Results, stop: StopOnSignals
) -> str:
    """Runs the unfinished jobs, then writes the report; returns the path of leaderboard.md."""
    start = time.perf_counter()
    rows = _execute(cfg, experiment, results, stop)
    if cfg.sweep:
        sweep.write_choice(cfg.config, table, experiment, rows)
    elapsed = time.perf_counter() - start
    return write_report(cfg.out, experiment, rows, elapsed, reference=_reference(cfg))


def _reference(cfg: Config) -> list[dict[str, Any]] | None:
    """The rows of ``--compare DIR`` (None without it)."""
    return None if cfg.compare is None else store.read_rows(_compare_path(cfg.compare))


def _compare_path(directory: str) -> str:
    """``DIR/results.jsonl``; raises ValueError if it does not exist (checked before any run)."""
    path = os.path.join(directory, store.RESULTS)
    if not os.path.isfile(path):
        raise ValueError(f"--compare {directory}: no {store.RESULTS} there (a leaderboard --out)")
    return path


def _execute(
    cfg: Config, experiment: Experiment, results: _Results, stop: StopOnSignals
) -> list[dict[str, Any]]:
    """Runs the unfinished jobs (storing their rows); returns every stored row."""
    todo = [j for j in experiment.jobs() if not set(j.runs()) <= results.finished]
    print(results.status(), flush=True)
    bar = tqdm(
        total=len(results.runs), initial=len(results.finished), unit="run", disable=cfg.quiet
    )

    def done(rows: list[dict[str, Any]]) -> None:
        with stop.deferred():  # a signal waits until the rows are stored
            bar.update(results.add(rows))

    try:
        execute(todo, done, cfg.jobs, cfg.scheduler)
    finally:
        bar.close()
    return store.read_rows(results.path)


def _open(out: str, experiment: Experiment, resume: bool) -> _Results:
    return _Results(out, experiment, store.prepare_dir(out, experiment, resume))


class _Tuned:
    """``--preset tuned`` in its stages (:mod:`.tune`); ``results`` is the current stage's."""

    def __init__(self, cfg: Config, table: dict):
        self.cfg, self.table = cfg, table
        if not cfg.resume and os.path.exists(os.path.join(cfg.out, store.RUN)):
            raise ValueError(f"{cfg.out} already holds a run ({store.RUN}); pass --resume")
        self.first = tune.stage_one(cfg, table)
        self.results = _open(os.path.join(cfg.out, tune.STAGES[0]), self.first, cfg.resume)

    def run(self, stop: StopOnSignals) -> str:
        """Tunes, writes the choice, runs the final stage; returns the path of leaderboard.md."""
        cfg, start = self.cfg, time.perf_counter()
        print(f"{tune.STAGES[0]}: ", end="")
        rows = _execute(cfg, self.first, self.results, stop)
        second = tune.stage_two(cfg, self.table, rows)
        self.results = _open(os.path.join(cfg.out, tune.STAGES[1]), second, cfg.resume)
        print(f"{tune.STAGES[1]}: ", end="")
        rows += _execute(cfg, second, self.results, stop)
        section = _kept(
            os.path.join(cfg.out, tune.TUNING),
            tune.tuned_section(cfg, self.table, rows, git_commit()),
        )
        store.write_json(os.path.join(cfg.out, tune.TUNING), section, indent=2)
        with open(os.path.join(cfg.out, tune.TUNING_MD), "w") as f:
            f.write(tune.markdown(section))
        self.table = tune.with_tuned(load_table(cfg.config), section)
        write_table(cfg.config, self.table)
        final = tune.final_stage(cfg, load_table(cfg.config))
        self.results = _open(cfg.out, final, cfg.resume)
        print("final: ", end="")
        rows = _execute(cfg, final, self.results, stop)
        elapsed = time.perf_counter() - start
        return write_report(cfg.out, final, rows, elapsed, reference=_reference(cfg))


def _kept(path: str, section: dict[str, Any]) -> dict[str, Any]:
    """The tuned section already in ``path`` if it equals ``section`` but for ``git_commit``.

    A rerun on finished tuning stages then keeps the commit that computed their rows.
    """
    if not os.path.exists(path):
        return section
    with open(path) as f:
        old = json.load(f)

    def strip(doc: dict[str, Any]) -> Any:
        return {t: {k: {**e, "git_commit": None} for k, e in c.items()} for t, c in doc.items()}

    return old if strip(old) == strip(json.loads(json.dumps(section))) else section


def resume_command(argv: Sequence[str]) -> str:
    """The shell command that continues the run of ``argv``."""
    args = list(argv) if "--resume" in argv else [*argv, "--resume"]
    return f"{PROG} {shlex.join(args)}"


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the leaderboard; returns the exit status.

    0: done (also when every run was finished before); 2: bad input (nothing run); 143 / 130:
    stopped by SIGTERM / SIGINT (the finished runs are stored; the printed command resumes).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = parse(argv)
    except SystemExit as stop:  # --help (0) or bad syntax (2, message printed)
        return stop.code if isinstance(stop.code, int) else 2
    try:
        table = load_table(cfg.config)
        if cfg.compare is not None:
            _compare_path(cfg.compare)
        if cfg.preset == "tuned" and cfg.crn:
            raise ValueError("--crn and --preset tuned exclude each other (see --preset crn)")
        if cfg.preset == "tuned":
            tuned = _Tuned(cfg, table)
        else:
            experiment = plan(cfg, table)
            results = _open(cfg.out, experiment, cfg.resume)
    except (ValueError, TypeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    with StopOnSignals() as stop:
        try:
            if cfg.preset == "tuned":
                path = tuned.run(stop)
            else:
                path = _run(cfg, table, experiment, results, stop)
        except Interrupted as signal:
            now = tuned.results if cfg.preset == "tuned" else results
            print(
                f"{signal.name}: stopped with {len(now.finished)} of {len(now.runs)} runs "
                f"finished (kept in {now.path}); resume with: {resume_command(argv)}",
                file=sys.stderr,
            )
            return signal.exit_status
        except WorkerDied as err:
            print(f"error: {err}: {resume_command(argv)}", file=sys.stderr)
            return 1
        except (ValueError, TypeError) as err:  # a later stage of --preset tuned
            if cfg.preset != "tuned":
                raise
            print(f"error: {err}", file=sys.stderr)
            return 2
    print(f"wrote {path}")
    return 0
