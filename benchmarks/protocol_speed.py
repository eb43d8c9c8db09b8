"""The solver protocol's time per task, its kernel's (dynamics + features) and another commit's.

Per task, in a fresh process each (numpy single-threaded):

* protocol: seconds of ``optimize_many(make_solver(solver), task, range(seeds), epochs=epochs)``
  (after a small warm-up run);
* kernel: the seconds the same run spends in the task's ``transition`` (the dynamics) and the
  policy's features, timed call by call in a second, instrumented run; protocol / kernel is the
  protocol's overhead.

With ``--baseline REV`` the same is measured at commit ``REV`` (checked out in a temporary
``git worktree``, removed at the end), interleaved with this checkout's runs task by task, and
the table gives the medians over ``repeats`` rounds and their ratio (this checkout / REV).

    OMP_NUM_THREADS=1 python benchmarks/protocol_speed.py --baseline 30e6e10
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TASKS = (
    "ps_envs/LQR3-v0",
    "ps_envs/LQR5-v0",
    "ps_envs/LQR7-v0",
    "ps_envs/Pendulum-v0",
    "ps_envs/PendulumFixed-v0",
    "ps_envs/ShipSteering-v0",
    "ps_envs/CartPole-v0",
    "ps_envs/Segway-v0",
)


@dataclasses.dataclass
class Config:
    """Protocol-speed benchmark settings."""

    tasks: tuple[str, ...] = TASKS
    """Gymnasium IDs to measure."""
    solver: str = "DMD"
    """Solver name (``ps_solvers.registry.SOLVERS``)."""
    seeds: int = 25
    """Runs batched in one ``optimize_many`` call (seeds 0..seeds-1)."""
    epochs: int = 4
    """Epochs per run."""
    repeats: int = 3
    """Rounds over the tasks; the table gives medians."""
    baseline: str | None = None
    """A git revision to compare against (None: this checkout only)."""
    kernel: bool = True
    """Also time the dynamics and features (a second, instrumented run per measurement)."""


# ---------------------------------------------------------------------------------------------
# The worker: one task at one checkout (the ps_envs / ps_solvers found on PYTHONPATH)


@contextlib.contextmanager
def _timed_kernel(totals: dict[str, float]) -> Iterator[None]:
    """Adds the seconds of every task ``transition`` and features call to ``totals``."""
    import ps_envs.core
    import ps_solvers.policies

    for module in ("cartpole", "lqr", "pendulum", "segway", "ship_steering"):
        __import__(f"ps_envs.{module}")
    patched: list[tuple[type, str, Any]] = []

    def wrap(cls: type, name: str, key: str) -> None:
        original = cls.__dict__[name]

        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                totals[key] += time.perf_counter() - start

        patched.append((cls, name, original))
        setattr(cls, name, timed)

    pending = list(ps_envs.core.Task.__subclasses__())
    while pending:
        cls = pending.pop()
        pending += cls.__subclasses__()
        if "transition" in cls.__dict__:
            wrap(cls, "transition", "dynamics")
    for name in ("FourierFeatures", "IdentityFeatures"):
        wrap(getattr(ps_solvers.policies, name), "__call__", "features")
    try:
        yield
    finally:
        for cls, name, original in reversed(patched):
            setattr(cls, name, original)


def worker(task: str, solver: str, seeds: int, epochs: int, kernel: bool) -> dict[str, float]:
    """Seconds of the protocol on ``task`` and (``kernel``) of its dynamics and features."""
    import ps_envs  # noqa: F401  (registers the IDs)
    from ps_solvers.registry import make_solver
    from ps_solvers.runner import optimize_many

    def run() -> float:
        start = time.perf_counter()
        optimize_many(make_solver(solver), task, range(seeds), epochs=epochs)
        return time.perf_counter() - start

    optimize_many(make_solver(solver), task, range(2), epochs=1)  # imports, caches
    out = {"protocol": run()}
    if kernel:
        totals = {"dynamics": 0.0, "features": 0.0}
        with _timed_kernel(totals):
            out["instrumented"] = run()
        out |= totals
    return out


# ---------------------------------------------------------------------------------------------
# The driver: subprocesses per (round, task, checkout), interleaved


def measure(root: Path, task: str, cfg: Config) -> dict[str, float]:
    """One worker run in a fresh process with ``root`` first on the import path."""
    env = {**os.environ, "PYTHONPATH": str(root), "OMP_NUM_THREADS": "1"}
    args = [sys.executable, str(Path(__file__).resolve()), "--worker", task]
    args += ["--solver", cfg.solver, "--seeds", str(cfg.seeds), "--epochs", str(cfg.epochs)]
    args += [] if cfg.kernel else ["--no-kernel"]
    done = subprocess.run(args, env=env, capture_output=True, text=True, check=True, cwd=root)
    result: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


@contextlib.contextmanager
def worktree(rev: str) -> Iterator[Path]:
    """A temporary detached ``git worktree`` of ``rev`` (removed afterwards)."""
    with tempfile.TemporaryDirectory(prefix="protocol-speed-") as tmp:
        path = Path(tmp) / "tree"
        git = ["git", "-C", str(ROOT)]
        subprocess.run([*git, "worktree", "add", "--detach", str(path), rev], check=True)
        try:
            yield path
        finally:
            subprocess.run([*git, "worktree", "remove", "--force", str(path)], check=True)


def _median(rows: list[dict[str, float]], key: str) -> float:
    return float(np.median([r[key] for r in rows]))


def summarize(task: str, mine: list[dict[str, float]], base: list[dict[str, float]]) -> dict:
    """The medians of one task's rounds, and the ratios of the table."""
    row: dict[str, Any] = {"task": task, "protocol": _median(mine, "protocol")}
    if "dynamics" in mine[0]:
        kernel = [r["dynamics"] + r["features"] for r in mine]
        row |= {"dynamics": _median(mine, "dynamics"), "features": _median(mine, "features")}
        row["overhead"] = float(
            np.median([r["instrumented"] / k for r, k in zip(mine, kernel, strict=True)])
        )
    if base:
        row["baseline"] = _median(base, "protocol")
        row["ratio"] = float(
            np.median([m["protocol"] / b["protocol"] for m, b in zip(mine, base, strict=True)])
        )
        if "dynamics" in base[0]:
            kernel = [r["dynamics"] + r["features"] for r in base]
            ratios = [r["instrumented"] / k for r, k in zip(base, kernel, strict=True)]
            row["baseline_overhead"] = float(np.median(ratios))
    return row


def table(rows: list[dict], cfg: Config) -> str:
    """The rows as a markdown table."""
    cols = [("task", "task", "{}"), ("protocol", "protocol (s)", "{:.2f}")]
    cols += [("dynamics", "dynamics (s)", "{:.2f}"), ("features", "features (s)", "{:.2f}")]
    cols += [("overhead", "protocol / kernel", "{:.2f}")]
    if cfg.baseline:
        cols += [("baseline", f"{cfg.baseline} (s)", "{:.2f}"), ("ratio", "ratio", "{:.2f}")]
        cols += [("baseline_overhead", f"{cfg.baseline} protocol / kernel", "{:.2f}")]
    cols = [c for c in cols if c[0] in rows[0]]
    lines = ["| " + " | ".join(c[1] for c in cols) + " |", "|" + "---|" * len(cols)]
    for row in rows:
        shown = {**row, "task": row["task"].removeprefix("ps_envs/")}
        lines.append("| " + " | ".join(fmt.format(shown[key]) for key, _, fmt in cols) + " |")
    return "\n".join(lines)


def run(cfg: Config) -> list[dict]:
    """Measures every task ``repeats`` times (with the baseline interleaved); the table rows."""
    with contextlib.ExitStack() as stack:
        base_root = stack.enter_context(worktree(cfg.baseline)) if cfg.baseline else None
        mine: dict[str, list] = {t: [] for t in cfg.tasks}
        base: dict[str, list] = {t: [] for t in cfg.tasks}
        for k in range(cfg.repeats):
            for task in cfg.tasks:
                order = [ROOT, base_root] if k % 2 == 0 else [base_root, ROOT]
                for root in order:
                    if root is not None:
                        (mine if root == ROOT else base)[task].append(measure(root, task, cfg))
                print(f"round {k + 1}/{cfg.repeats}: {task}", file=sys.stderr, flush=True)
    return [summarize(t, mine[t], base[t]) for t in cfg.tasks]


def main(argv: Sequence[str] | None = None) -> list[dict]:
    """Runs the benchmark and prints a markdown table; returns the rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(Config.tasks))
    parser.add_argument("--solver", default=Config.solver)
    parser.add_argument("--seeds", type=int, default=Config.seeds)
    parser.add_argument("--epochs", type=int, default=Config.epochs)
    parser.add_argument("--repeats", type=int, default=Config.repeats)
    parser.add_argument("--baseline", default=Config.baseline, help="a git revision")
    parser.add_argument("--no-kernel", dest="kernel", action="store_false")
    parser.add_argument("--worker", help=argparse.SUPPRESS)  # one measurement, JSON on stdout
    a = parser.parse_args(argv)
    if a.worker:
        print(json.dumps(worker(a.worker, a.solver, a.seeds, a.epochs, a.kernel)))
        return []
    cfg = Config(tuple(a.tasks), a.solver, a.seeds, a.epochs, a.repeats, a.baseline, a.kernel)
    rows = run(cfg)
    print(f"{cfg.solver}, {cfg.seeds} seeds x {cfg.epochs} epochs, medians of {cfg.repeats}:")
    print(table(rows, cfg))
    return rows


if __name__ == "__main__":
    main()
