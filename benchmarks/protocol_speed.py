"""The solver protocol's time per task, its kernel's (dynamics + features) and another commit's.

Per task, in a fresh process each (numpy single-threaded):

* protocol: seconds of ``optimize_many(make_solver(solver), task, range(seeds), epochs=epochs)``
  (after a small warm-up run);
* kernel: the seconds the same run spends in the task's ``transition`` (the dynamics) and the
  policy's features, timed call by call in a second, instrumented run; protocol / kernel is the
  protocol's overhead.

With ``--baseline REV ...`` the protocol is also timed at each commit ``REV`` (checked out in a
temporary ``git worktree``, removed at the end; its kernel too with ``--baseline-kernel``),
interleaved with this checkout's runs task by task, and the table gives the medians over
``repeats`` rounds and the median ratio per round (this checkout / REV).

    python benchmarks/protocol_speed.py --baseline 3f14654 30e6e10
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
    baselines: tuple[str, ...] = ()
    """Git revisions to compare against (none: this checkout only)."""
    kernel: bool = True
    """Also time the dynamics and features (a second, instrumented run per measurement)."""
    baseline_kernel: bool = False
    """Time the baselines' dynamics and features too."""


# ---------------------------------------------------------------------------------------------
# The worker: one task at one checkout (the ps_envs / ps_solvers found on PYTHONPATH)


@contextlib.contextmanager
def _timed_kernel(totals: dict[str, float]) -> Iterator[None]:
    """Adds the seconds of every task ``transition`` and features call to ``totals``."""
    import ps_solvers.policies

    try:
        from ps_envs.task import Task
    except ImportError:  # a checkout from before ps_envs/task.py (a --baseline)
        from ps_envs.core import Task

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

    pending = list(Task.__subclasses__())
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


def measure(root: Path, task: str, cfg: Config, kernel: bool) -> dict[str, float]:
    """One worker run in a fresh process with ``root`` first on the import path."""
    env = {**os.environ, "PYTHONPATH": str(root), "OMP_NUM_THREADS": "1"}
    args = [sys.executable, str(Path(__file__).resolve()), "--worker", task]
    args += ["--solver", cfg.solver, "--seeds", str(cfg.seeds), "--epochs", str(cfg.epochs)]
    args += [] if kernel else ["--no-kernel"]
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


def _ratio(mine: list[dict[str, float]], base: list[dict[str, float]]) -> float:
    """The median over the rounds of this checkout's protocol time over the baseline's."""
    return float(
        np.median([m["protocol"] / b["protocol"] for m, b in zip(mine, base, strict=True)])
    )


def _overhead(rows: list[dict[str, float]]) -> float:
    """The median over the rounds of the instrumented protocol time over its kernel's."""
    return float(np.median([r["instrumented"] / (r["dynamics"] + r["features"]) for r in rows]))


def summarize(task: str, mine: list[dict[str, float]], bases: dict[str, list[dict]]) -> dict:
    """The medians of one task's rounds, and the ratios of the table."""
    row: dict[str, Any] = {"task": task, "protocol": _median(mine, "protocol")}
    if "dynamics" in mine[0]:
        row |= {"dynamics": _median(mine, "dynamics"), "features": _median(mine, "features")}
        row["overhead"] = _overhead(mine)
    for rev, base in bases.items():
        row[f"{rev}"] = _median(base, "protocol")
        row[f"ratio {rev}"] = _ratio(mine, base)
        if "dynamics" in base[0]:
            row[f"overhead {rev}"] = _overhead(base)
    return row


def table(rows: list[dict], cfg: Config) -> str:
    """The rows as a markdown table."""
    cols = [("task", "task", "{}"), ("protocol", "protocol (s)", "{:.2f}")]
    cols += [("dynamics", "dynamics (s)", "{:.2f}"), ("features", "features (s)", "{:.2f}")]
    cols += [("overhead", "protocol / kernel", "{:.2f}")]
    for rev in cfg.baselines:
        cols += [(rev, f"{rev} (s)", "{:.2f}"), (f"ratio {rev}", f"ratio to {rev}", "{:.2f}")]
        cols += [(f"overhead {rev}", f"{rev} protocol / kernel", "{:.2f}")]
    cols = [c for c in cols if c[0] in rows[0]]
    lines = ["| " + " | ".join(c[1] for c in cols) + " |", "|" + "---|" * len(cols)]
    for row in rows:
        shown = {**row, "task": row["task"].removeprefix("ps_envs/")}
        lines.append("| " + " | ".join(fmt.format(shown[key]) for key, _, fmt in cols) + " |")
    return "\n".join(lines)


def run(cfg: Config) -> list[dict]:
    """Measures every task ``repeats`` times, the baselines interleaved; the table rows.

    Each round runs the checkouts of a task one after another, in an order rotated by one per
    round.
    """
    with contextlib.ExitStack() as stack:
        roots = {rev: stack.enter_context(worktree(rev)) for rev in cfg.baselines}
        labels = ["", *cfg.baselines]  # "": this checkout
        times: dict[str, dict[str, list]] = {rev: {t: [] for t in cfg.tasks} for rev in labels}
        for k in range(cfg.repeats):
            for task in cfg.tasks:
                for rev in labels[k % len(labels) :] + labels[: k % len(labels)]:
                    kernel = cfg.kernel and (not rev or cfg.baseline_kernel)
                    root = roots[rev] if rev else ROOT
                    times[rev][task].append(measure(root, task, cfg, kernel))
                print(f"round {k + 1}/{cfg.repeats}: {task}", file=sys.stderr, flush=True)
    return [
        summarize(t, times[""][t], {rev: times[rev][t] for rev in cfg.baselines}) for t in cfg.tasks
    ]


def main(argv: Sequence[str] | None = None) -> list[dict]:
    """Runs the benchmark and prints a markdown table; returns the rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(Config.tasks))
    parser.add_argument("--solver", default=Config.solver)
    parser.add_argument("--seeds", type=int, default=Config.seeds)
    parser.add_argument("--epochs", type=int, default=Config.epochs)
    parser.add_argument("--repeats", type=int, default=Config.repeats)
    parser.add_argument("--baseline", nargs="*", default=list(Config.baselines), help="revisions")
    parser.add_argument("--no-kernel", dest="kernel", action="store_false")
    parser.add_argument("--baseline-kernel", action="store_true")
    parser.add_argument("--worker", help=argparse.SUPPRESS)  # one measurement, JSON on stdout
    a = parser.parse_args(argv)
    if a.worker:
        print(json.dumps(worker(a.worker, a.solver, a.seeds, a.epochs, a.kernel)))
        return []
    cfg = Config(tuple(a.tasks), a.solver, a.seeds, a.epochs, a.repeats, tuple(a.baseline))
    cfg.kernel, cfg.baseline_kernel = a.kernel, a.baseline_kernel
    rows = run(cfg)
    print(f"{cfg.solver}, {cfg.seeds} seeds x {cfg.epochs} epochs, medians of {cfg.repeats}:")
    print(table(rows, cfg))
    return rows


if __name__ == "__main__":
    main()
