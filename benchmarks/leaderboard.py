"""Leaderboard: the source's policy-search comparison, reproducible, resumable and parallel.

Every (task, solver) of a preset is run for several seeds with the protocol of
:mod:`ps_solvers.runner` (an epoch = 2 iterations of 100 episodes, then the evaluation); the
hyperparameters come from ``benchmarks/hyperparameters.json``. Output in ``--out DIR``:
``results.jsonl`` (one row per task, label, seed and epoch), ``run.json``, ``leaderboard.md``
(rankings, claims), one learning-curve PNG per task and ``overview.png``::

    python benchmarks/leaderboard.py --preset quick --out results/quick   # < 3 min, 2 cores
    python benchmarks/leaderboard.py --preset full --out results/full --resume

A "run" is (task, label, seed); the label is the solver plus ablation overrides, e.g.
``ADMD-1[init_cov=0.5]``. A "job" batches ``seeds_per_job`` seeds of one (task, label) into one
vector env (:func:`ps_solvers.runner.optimize_many`); the chunking is part of the configuration,
so the numbers are the same with any ``--jobs``, on resume and on Dask. On a Dask cluster::

    dask scheduler                                        # prints tcp://HOST:8786
    OMP_NUM_THREADS=1 dask worker tcp://HOST:8786 --nworkers 8 --nthreads 1   # on each machine
    python benchmarks/leaderboard.py --preset full --out results/full --scheduler tcp://HOST:8786

Workers need this repository's packages installed (``pip install -e .``), not this script.

Diverged episodes (e.g. PGPE's mean drifting to an unstable LQR gain until the state overflows)
do not abort a run: their training return is replaced by the worst finite return of the batch
(``optimize_many(..., nonfinite="worst")``), and evaluation means keep ``-inf``.
"""

from __future__ import annotations

import os

# One numpy thread per worker process (read when numpy loads; spawned workers inherit it).
os.environ["OMP_NUM_THREADS"] = os.environ.get("OMP_NUM_THREADS", "1")
os.environ["OPENBLAS_NUM_THREADS"] = os.environ.get("OPENBLAS_NUM_THREADS", "1")
os.environ["MKL_NUM_THREADS"] = os.environ.get("MKL_NUM_THREADS", "1")

import argparse
import ast
import dataclasses
import inspect
import itertools
import multiprocessing
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

import _leaderboard_io as lio
import _leaderboard_output as output
import _leaderboard_report as report
import numpy as np

import ps_envs
from ps_solvers.registry import SOLVERS, default_hyperparameters, make_solver
from ps_solvers.runner import optimize_many

HERE = os.path.dirname(os.path.abspath(__file__))


@dataclasses.dataclass(frozen=True)
class Config:
    """Leaderboard settings; every field is a command-line option."""

    out: str = ""
    """Output directory (results.jsonl, run.json, leaderboard.md, PNGs); required."""
    preset: str = "quick"
    """Which runs: quick, full, ablation-cov, ablation-eta, ablation-v, ablation-restart, ablation-gamma."""  # noqa: E501
    tasks: tuple[str, ...] | None = None
    """Only these tasks (IDs or short names such as LQR3); default: the preset's."""
    solvers: tuple[str, ...] | None = None
    """Only these solvers (DMD ADMD-1 ADMD-2 REPS PGPE CMA-ES); default: the preset's."""
    seeds: int | None = None
    """Number of seeds per (task, label), seeds 0..N-1; default: the preset's."""
    epochs: int | None = None
    """Epochs per run; default: the preset's."""
    seeds_per_job: int | None = None
    """Seeds batched in one vector env per job (part of the numbers); default: all seeds."""
    episodes: int = 100
    """Episodes per iteration (protocol: 100; smaller only for tests)."""
    eval_episodes: int = 100
    """Episodes of each of the two evaluations per epoch (protocol: 100; smaller for tests)."""
    jobs: int = os.cpu_count() or 1
    """Local worker processes (1: run in this process)."""
    scheduler: str | None = None
    """Address of a Dask distributed scheduler, e.g. tcp://host:8786 (replaces --jobs)."""
    resume: bool = False
    """Continue the run in --out, skipping its finished runs."""
    sweep: bool = False
    """Sweep the table cells not from the thesis (REPS, PGPE) and write the choice back."""
    sweep_seeds: int = 3
    """Seeds per grid value of --sweep."""
    sweep_epochs: int = 20
    """Epochs per run of --sweep."""
    config: str = os.path.join(HERE, "hyperparameters.json")
    """The hyperparameter table (JSON)."""
    quiet: bool = False
    """No progress bar."""


@dataclasses.dataclass(frozen=True)
class Study:
    """Tasks x solvers x the product of a hyperparameter grid (overrides of the table)."""

    tasks: tuple[str, ...]
    solvers: tuple[str, ...]
    grid: dict[str, tuple[Any, ...]] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class Preset:
    """Default seeds and epochs, and the studies of a preset."""

    seeds: int
    epochs: int
    studies: tuple[Study, ...]


ALL, PF, CP = tuple(ps_envs.TASKS), "ps_envs/PendulumFixed-v0", "ps_envs/CartPole-v0"
COV, ETA = (0.005, 0.05, 0.5, 5.0), (0.001, 0.01, 0.1, 1.0)
PRESETS = {
    "quick": Preset(3, 10, (Study(ALL, tuple(SOLVERS)),)),
    "full": Preset(25, 100, (Study(ALL, tuple(SOLVERS)),)),
    "ablation-cov": Preset(
        25,
        100,
        (
            Study((PF,), ("DMD", "ADMD-1"), {"init_cov": COV}),
            Study(("ps_envs/LQR5-v0",), ("ADMD-1",), {"init_cov": COV}),
        ),
    ),
    "ablation-eta": Preset(25, 100, (Study((PF, CP), ("DMD", "ADMD-1"), {"eta": ETA}),)),
    "ablation-v": Preset(25, 100, (Study((PF, CP), ("ADMD-1",), {"v": (3.0, 10.0, 30.0, 100.0)}),)),
    "ablation-restart": Preset(
        25, 100, (Study((CP,), ("ADMD-1",), {"v": (3.0, 30.0), "restart": (None, 5, 10, 25)}),)
    ),
    "ablation-gamma": Preset(
        25, 100, (Study((PF,), ("ADMD-1",), {"eta": (0.001, 0.1), "gamma": (1.0, 2.0, 4.0, 8.0)}),)
    ),
}
SWEEP_GRID = {"REPS": {"epsilon": (0.1, 0.5, 1.0, 2.0)}, "PGPE": {"eta": (0.01, 0.1, 1.0)}}
"""--sweep: grids for the table cells without a published value (CMA-ES: pycma defaults)."""
ITERATIONS_PER_EPOCH = 2


def _field_docs() -> dict[str, str]:
    """The attribute docstrings of :class:`Config` (for --help)."""
    body = ast.parse(inspect.getsource(Config)).body[0].body
    return {
        a.target.id: b.value.value
        for a, b in itertools.pairwise(body)
        if isinstance(a, ast.AnnAssign) and isinstance(b, ast.Expr)
    }


def parse_config(argv: Sequence[str] | None) -> Config:
    """A :class:`Config` from command-line arguments (argparse exits 2 on bad syntax)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    docs = _field_docs()
    for f in dataclasses.fields(Config):
        flag, kind = "--" + f.name.replace("_", "-"), str(f.type)
        if kind == "bool":
            parser.add_argument(flag, action="store_true", help=docs[f.name])
        elif kind.startswith("tuple"):
            parser.add_argument(flag, nargs="+", help=docs[f.name])
        else:
            conv = int if kind.startswith("int") else str
            parser.add_argument(flag, type=conv, default=f.default, help=docs[f.name])
    args = vars(parser.parse_args(argv))
    args = {k: tuple(v) if isinstance(v, list) else v for k, v in args.items()}
    return Config(**args)


def _task_id(name: str) -> str:
    full = name if name.startswith("ps_envs/") else f"ps_envs/{name}-v0"
    if full not in ps_envs.TASKS:
        raise ValueError(f"unknown task {name!r}; allowed: {[t[8:-3] for t in ps_envs.TASKS]}")
    return full


def _label(solver: str, overrides: dict[str, Any]) -> str:
    if not overrides:
        return solver
    text = ",".join(f"{k}={'never' if v is None else f'{v:g}'}" for k, v in overrides.items())
    return f"{solver}[{text}]"


def _studies(cfg: Config, table: dict[str, Any]) -> tuple[str, int, int, tuple[Study, ...]]:
    """Preset name, seeds, epochs and studies of the configuration."""
    if cfg.sweep:
        studies = tuple(
            Study((task,), (solver,), SWEEP_GRID[solver])
            for task, cells in table["tasks"].items()
            for solver, cell in cells.items()
            if solver in SWEEP_GRID and cell["source"] != "thesis"
        )
        return "sweep", cfg.sweep_seeds, cfg.sweep_epochs, studies
    if cfg.preset not in PRESETS:
        raise ValueError(f"unknown preset {cfg.preset!r}; allowed: {list(PRESETS)}")
    p = PRESETS[cfg.preset]
    return cfg.preset, p.seeds, p.epochs, p.studies


def plan(cfg: Config, table: dict[str, Any]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The experiment record (for run.json) and the job specs, in a fixed order.

    Raises:
        ValueError: unknown task, solver or preset, a missing table cell, or no runs at all.
    """
    tasks = None if cfg.tasks is None else {_task_id(t) for t in cfg.tasks}
    for s in cfg.solvers or ():
        if s not in SOLVERS:
            raise ValueError(f"unknown solver {s!r}; allowed: {list(SOLVERS)}")
    preset, seeds, epochs, studies = _studies(cfg, table)
    seeds = seeds if cfg.seeds is None else cfg.seeds
    epochs = epochs if cfg.epochs is None else cfg.epochs
    per_job = seeds if cfg.seeds_per_job is None else cfg.seeds_per_job
    checks = [("seeds", seeds), ("epochs", epochs), ("seeds_per_job", per_job)]
    checks += [("episodes", cfg.episodes), ("eval_episodes", cfg.eval_episodes), ("jobs", cfg.jobs)]
    for name, value in checks:
        if value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}")
    runs = []
    for st in studies:
        for task, solver in itertools.product(st.tasks, st.solvers):
            if (tasks is not None and task not in tasks) or solver not in (cfg.solvers or SOLVERS):
                continue
            cell = table["tasks"].get(task, {}).get(solver)
            if cell is None:
                raise ValueError(f"{cfg.config} has no entry for {solver} on {task}")
            for combo in itertools.product(*st.grid.values()):
                over = dict(zip(st.grid, combo, strict=True))
                hyper = {**default_hyperparameters(solver), **cell["values"], **over}
                runs.append(
                    {"task": task, "label": _label(solver, over), "solver": solver, "hp": hyper}
                )
    if not runs:
        raise ValueError("no runs selected (check --tasks / --solvers against the preset)")
    experiment = {
        "preset": preset,
        "runs": runs,
        "seeds": list(range(seeds)),
        "epochs": epochs,
        "seeds_per_job": per_job,
        "episodes": cfg.episodes,
        "eval_episodes": cfg.eval_episodes,
        "iterations_per_epoch": ITERATIONS_PER_EPOCH,
    }
    budget = {k: experiment[k] for k in ("epochs", "episodes", "eval_episodes")}
    jobs = [
        {**r, **budget, "seeds": list(range(seeds))[i : i + per_job]}
        for r in runs
        for i in range(0, seeds, per_job)
    ]
    jobs.sort(key=lambda j: -ps_envs.TASKS[j["task"]].horizon)  # long episodes first (stable)
    return experiment, jobs


def run_job(job: dict[str, Any]) -> list[dict[str, Any]]:
    """Runs one job (all its seeds batched); returns its result rows. Picklable, for workers."""
    import ps_envs  # noqa: F401  (registers the IDs in a fresh worker)

    start = time.perf_counter()
    results = optimize_many(
        make_solver(job["solver"], **job["hp"]),
        job["task"],
        job["seeds"],
        epochs=job["epochs"],
        iterations_per_epoch=ITERATIONS_PER_EPOCH,
        episodes=job["episodes"],
        eval_episodes=job["eval_episodes"],
        nonfinite="worst",  # a diverged episode ranks last instead of aborting the whole job
    )
    wall = time.perf_counter() - start
    keys = {k: job[k] for k in ("task", "label", "solver")}
    return [
        {**keys, "seed": r.seed, **dataclasses.asdict(rec), "job_wall_time": wall}
        for r in results
        for rec in r.history
    ]


def _execute(cfg: Config, jobs: list[dict], done: Callable[[list[dict]], None]) -> None:
    """Runs the jobs in this process, a local process pool or on Dask; ``done`` gets each."""
    if cfg.scheduler:
        import cloudpickle
        from distributed import Client
        from distributed import as_completed as dask_completed

        module = sys.modules[run_job.__module__]
        if module.__name__ != "__main__":
            cloudpickle.register_pickle_by_value(module)  # workers need not have benchmarks/
        with Client(cfg.scheduler) as client:
            futures = [client.submit(run_job, j, pure=False) for j in jobs]
            for fut in dask_completed(futures):
                done(fut.result())
    elif cfg.jobs <= 1 or len(jobs) == 1:
        for job in jobs:
            done(run_job(job))
    else:
        ctx = multiprocessing.get_context("spawn")  # fresh numpy with 1 thread (env vars above)
        with ProcessPoolExecutor(min(cfg.jobs, len(jobs)), mp_context=ctx) as pool:
            futures = [pool.submit(run_job, j) for j in jobs]
            try:
                for fut in as_completed(futures):
                    done(fut.result())
            except BaseException:
                pool.shutdown(cancel_futures=True)
                raise


def _complete(rows: list[dict], epochs: int) -> set[tuple]:
    """(task, label, seed) keys with rows for every epoch."""
    seen: dict[tuple, set[int]] = {}
    for r in rows:
        seen.setdefault((r["task"], r["label"], r["seed"]), set()).add(r["epoch"])
    return {k for k, e in seen.items() if e >= set(range(1, epochs + 1))}


def _sweep_choice(cfg: Config, table: dict, experiment: dict, rows: list[dict]) -> None:
    """Writes the best grid value per swept cell (by mean final eval_return) into the table."""
    stats, cells = report.final_stats(rows), {}
    for run in experiment["runs"]:
        values = {k: run["hp"][k] for k in SWEEP_GRID[run["solver"]]}
        summary = stats[(run["task"], run["label"])].summary()
        cells.setdefault((run["task"], run["solver"]), []).append({"values": values, **summary})
    keys = ("seeds", "epochs", "seeds_per_job", "episodes", "eval_episodes")
    budget = {k: experiment[k] for k in keys} | {"git_commit": output.git_commit(HERE)}
    for (task, solver), results in cells.items():
        best = max(results, key=lambda r: np.nan_to_num(r["final_mean"], nan=-np.inf))
        cell = table["tasks"][task][solver]
        cell["values"] = {**cell["values"], **best["values"]}
        cell["source"] = "sweep"
        cell["sweep"] = {
            **budget,
            "criterion": "highest mean final eval_return",
            "results": results,
        }
    lio.write_table(cfg.config, table)


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the leaderboard; returns the exit status (2 for bad input)."""
    try:
        cfg = parse_config(argv)
    except SystemExit as stop:  # argparse: --help (0) or bad syntax (2, message printed)
        return int(stop.code or 0)
    try:
        if not cfg.out:
            raise ValueError("--out DIR is required")
        table = lio.load_table(cfg.config)
        experiment, jobs = plan(cfg, table)
        rows = lio.prepare_dir(cfg.out, experiment, cfg.resume)
    except (ValueError, TypeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    from tqdm.auto import tqdm

    results_path, start = os.path.join(cfg.out, lio.RESULTS), time.perf_counter()
    complete = _complete(rows, experiment["epochs"])
    have = {(r["task"], r["label"], r["seed"], r["epoch"]) for r in rows}
    todo = [j for j in jobs if any((j["task"], j["label"], s) not in complete for s in j["seeds"])]
    bar = tqdm(total=sum(len(j["seeds"]) for j in jobs), unit="run", disable=cfg.quiet)
    bar.update(sum(len(j["seeds"]) for j in jobs) - sum(len(j["seeds"]) for j in todo))

    def done(new: list[dict]) -> None:
        fresh = [r for r in new if (r["task"], r["label"], r["seed"], r["epoch"]) not in have]
        lio.append_rows(results_path, fresh)
        bar.update(len({r["seed"] for r in new}))

    _execute(cfg, todo, done)
    bar.close()
    rows = lio.read_rows(results_path)
    if cfg.sweep:
        _sweep_choice(cfg, table, experiment, rows)
    output.write_report(cfg.out, experiment, rows, time.perf_counter() - start, HERE)
    if not cfg.quiet:
        print(f"wrote {os.path.join(cfg.out, 'leaderboard.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
