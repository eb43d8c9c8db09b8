"""``ps-solve``: run one solver on one Gymnasium ID and print a per-epoch table.

Example::

    ps-solve ps_envs/LQR3-v0 --solver REPS --set epsilon=0.5 --epochs 20 --out result.json

``--out``'s missing parent folders are created before the run starts; the JSON is written to a
temporary file in the same folder and renamed over ``--out``, so an interrupted write never
leaves a truncated file.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from typing import Any

import gymnasium as gym

import ps_envs  # noqa: F401  (registers the IDs)
from ps_solvers.registry import SOLVERS, make_solver, parse_assignments
from ps_solvers.runner import EpochRecord, optimize

__all__ = ["main"]


def _row(rec: EpochRecord) -> str:
    gap = "" if rec.gap is None else f"{rec.gap:10.4f}"
    return (
        f"{rec.epoch:5d} {rec.episodes:8d} {rec.eval_return:14.6g} {rec.mean_return:14.6g} "
        f"{rec.wall_time:8.2f} {gap}"
    )


def _prepare_out(path: str) -> None:
    """Creates the missing parent folders of ``path``; raises ValueError if it can't be written."""
    folder = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as e:
        raise ValueError(f"--out {path}: cannot create its folder: {e}") from None
    if os.path.isdir(path) or not os.access(folder, os.W_OK):
        raise ValueError(f"--out {path}: not a writable file path")


def _write_json(path: str, doc: Any) -> None:
    """Writes ``doc`` as JSON atomically: a temporary file beside ``path``, then a rename."""
    tmp = f"{path}.{os.getpid()}.tmp"
    try:
        with open(tmp, "w") as f:
            json.dump(doc, f, indent=1)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ps-solve``; returns the exit status (2 for bad input)."""
    parser = argparse.ArgumentParser(prog="ps-solve", description=__doc__.splitlines()[0])
    parser.add_argument("env_id", help="a registered Gymnasium ID, e.g. ps_envs/LQR3-v0")
    parser.add_argument("--solver", required=True, choices=sorted(SOLVERS))
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a solver hyperparameter (repeatable)",
    )
    parser.add_argument("--epochs", type=int, default=100, help="epochs of 2 x 100 episodes")
    parser.add_argument("--seed", type=int, default=0, help="seed of the run")
    parser.add_argument("--out", help="write the Result as JSON here (missing folders are created)")
    parser.add_argument("--progress", action="store_true", help="show a progress bar")
    args = parser.parse_args(argv)
    try:
        if args.env_id not in gym.registry:
            raise ValueError(
                f"unknown env ID {args.env_id!r}; ps_envs IDs: "
                f"{sorted(k for k in gym.registry if k.startswith('ps_envs/'))}"
            )
        if args.epochs < 1:
            raise ValueError(f"--epochs must be >= 1, got {args.epochs}")
        if args.out:
            _prepare_out(args.out)
        solver = make_solver(args.solver, **parse_assignments(args.solver, args.set))
        print(
            f"{'epoch':>5} {'episodes':>8} {'sampled_ret':>14} {'mean_ret':>14} "
            f"{'time_s':>8} {'lqr_gap':>10}"
        )
        result = optimize(
            solver,
            args.env_id,
            seed=args.seed,
            epochs=args.epochs,
            progress=args.progress,
            callback=lambda _, r: print(_row(r)),
        )
    except (ValueError, TypeError) as e:
        print(f"ps-solve: error: {e}", file=sys.stderr)
        return 2
    print(f"stop: {result.stop}; {result.episodes} episodes in {result.wall_time:.1f} s")
    if args.out:
        _write_json(args.out, result.to_dict())
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
