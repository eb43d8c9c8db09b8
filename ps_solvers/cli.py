"""``ps-solve``: run one solver on one Gymnasium ID and print a per-epoch table.

Example::

    ps-solve ps_envs/LQR3-v0 --solver REPS --set epsilon=0.5 --epochs 20 --out result.json
"""

from __future__ import annotations

import argparse
import sys
import types
import typing
from collections.abc import Sequence
from typing import Any

import gymnasium as gym

import ps_envs  # noqa: F401  (registers the IDs)
from ps_solvers.registry import SOLVERS, hyperparameter_types, make_solver
from ps_solvers.runner import EpochRecord, optimize

__all__ = ["main", "parse_assignments"]


def _convert(name: str, text: str, kind: Any) -> Any:
    """Parses ``text`` as a value of type ``kind`` (which may be a union such as ``int | None``)."""
    union = typing.get_origin(kind) in (typing.Union, types.UnionType)
    args = typing.get_args(kind) if union else (kind,)
    for t in args:
        if t is type(None) and text.lower() in ("none", "null", "never", "-"):
            return None
        if t is bool and text.lower() in ("true", "false", "1", "0"):
            return text.lower() in ("true", "1")
        if t in (int, float):
            try:
                return t(text)
            except ValueError:
                continue
        if t is str:
            return text
        if typing.get_origin(t) is typing.Literal and text in typing.get_args(t):
            return text
    raise ValueError(f"bad value for {name}: {text!r} is not a {kind}")


def parse_assignments(solver: str, items: Sequence[str]) -> dict[str, Any]:
    """Parses ``["eta=0.1", "restart=none"]`` into typed hyperparameters of ``solver``.

    Raises:
        ValueError: unknown solver, malformed item or unparsable value.
        TypeError: unknown hyperparameter name.
    """
    kinds = hyperparameter_types(solver)
    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ValueError(f"--set expects name=value, got {item!r}")
        if name not in kinds:
            raise TypeError(
                f"unknown hyperparameter {name!r} for {solver}; allowed: {sorted(kinds)}"
            )
        out[name] = _convert(name, text, kinds[name])
    return out


def _row(rec: EpochRecord) -> str:
    gap = "" if rec.gap is None else f"{rec.gap:10.4f}"
    return (
        f"{rec.epoch:5d} {rec.episodes:8d} {rec.eval_return:14.4f} {rec.mean_return:14.4f} "
        f"{rec.wall_time:8.2f} {gap}"
    )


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
    parser.add_argument("--out", help="write the Result as JSON here")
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
        result.to_json(args.out)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
