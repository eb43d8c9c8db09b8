"""``ps-solve``: run one solver on one Gymnasium ID and print a per-epoch table.

Example::

    ps-solve ps_envs/LQR3-v0 --solver REPS --set epsilon=0.5 --epochs 20 --out result.json

The table shows, per epoch, the mean returns of sampled and of mean policies, the search
diagnostics of the epoch's last update (``log_std``, ``ess``: "-" for solvers without weights,
``kl_step``; see :mod:`ps_solvers.diagnostics`), the time and, on LQR, the optimality gap.

``--help`` lists every solver's hyperparameters with their defaults and meanings, read from the
Params docstrings (:func:`ps_solvers.registry.hyperparameter_docs`); ``--list`` the task IDs.

``--out``'s missing parent folders are created before the run starts; the JSON is written to a
temporary file in the same folder and renamed over ``--out``, so an interrupted write never
leaves a truncated file.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import sys
import textwrap
from collections.abc import Sequence

import gymnasium as gym

import ps_envs
from ps_solvers.protocol import EPISODES_PER_ITERATION, ITERATIONS_PER_EPOCH, default_discount
from ps_solvers.registry import (
    SOLVERS,
    default_hyperparameters,
    hyperparameter_docs,
    make_solver,
    parse_assignments,
)
from ps_solvers.runner import EpochRecord, optimize

__all__ = ["main"]


_HEADER = (
    f"{'epoch':>5} {'episodes':>8} {'sampled_ret':>14} {'mean_ret':>14} {'log_std':>7} "
    f"{'ess':>6} {'kl_step':>8} {'time_s':>8} {'lqr_gap':>10}"
)


def _row(rec: EpochRecord) -> str:
    gap = "" if rec.gap is None else f"{rec.gap:10.4f}"
    d = rec.diagnostics
    ess = "-" if d.ess is None else f"{d.ess:.1f}"
    log_std = "-" if d.log_std is None else f"{d.log_std:.3f}"
    kl_step = "-" if d.kl_step is None else f"{d.kl_step:.2e}"
    return (
        f"{rec.epoch:5d} {rec.episodes:8d} {rec.eval_return:14.6g} {rec.mean_return:14.6g} "
        f"{log_std:>7} {ess:>6} {kl_step:>8} {rec.wall_time:8.2f} {gap}"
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


def _plain(text: str) -> str:
    """``text`` without reST markup: ``x`` and :role:`x` become x."""
    return re.sub(r"(?::[\w:]+:)?`+~?([^`]+)`+", r"\1", text)


def _first_sentence(text: str) -> str:
    """The first sentence of ``text`` (up to a period before a capital letter)."""
    return re.split(r"(?<=\.)\s+(?=[A-Z])", text.strip(), maxsplit=1)[0]


def _wrap(text: str, width: int, indent: str, hang: int) -> list[str]:
    """``text`` wrapped after ``indent``; never breaks around ``=``, ``>``, ``/``, ``*``."""
    glued = re.sub(r" ([<>=/*]=?) ", "\xa0\\1\xa0", text)
    glued = re.sub(r"\((\S+), (\S+)\)", "(\\1,\xa0\\2)", glued)
    lines = textwrap.wrap(glued, width, initial_indent=indent, subsequent_indent=" " * hang)
    return [line.replace("\xa0", " ") for line in lines] or [indent.rstrip()]


def _solvers_help(width: int) -> str:
    """Every solver's hyperparameters: ``name = default`` and the first sentence of its doc."""
    lines = ["solvers and their hyperparameters (--set NAME=VALUE; shown with the default):"]
    for name in SOLVERS:
        docs = hyperparameter_docs(name)
        lines.append(f"  {name}")
        for field, default in default_hyperparameters(name).items():
            meaning = _plain(_first_sentence(docs.get(field, "")))
            lines += _wrap(meaning, width, f"    {f'{field} = {default!r}':<26} ", 31)
    lines += [
        "  CMA-ES also takes any pycma option (cma.CMAOptions) as --set cma.NAME=VALUE, e.g.",
        "    --set cma.CMA_diagonal=True (Python literals; other text is pycma's to evaluate)",
    ]
    return "\n".join(lines)


def _task_list() -> str:
    """The registered ``ps_envs`` IDs with horizon (the registry's time limit) and discount."""
    ids = [k for k in gym.registry if k.startswith("ps_envs/")]
    rows = [f"{'ID':<26} {'horizon':>7} {'discount':>8}  summary"]
    for env_id in ids:
        info = ps_envs.TASKS.get(env_id)
        summary = info.summary if info else "LQR of any size: gym.make(ID, dim=...)"
        horizon = gym.registry[env_id].max_episode_steps
        rows.append(f"{env_id:<26} {horizon!s:>7} {default_discount(env_id)!s:>8}  {summary}")
    return "\n".join(rows)


def _example() -> str:
    """The example command of the module docstring."""
    return next(line.strip() for line in __doc__.splitlines() if line.startswith("    ps-solve"))


def _parser() -> argparse.ArgumentParser:
    width = min(max(shutil.get_terminal_size().columns, 60), 100) - 2
    parser = argparse.ArgumentParser(
        prog="ps-solve",
        description=_plain(__doc__.splitlines()[0]),
        epilog=f"{_solvers_help(width)}\n\nexample:\n  {_example()}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "env_id", nargs="?", help="a registered Gymnasium ID, e.g. ps_envs/LQR3-v0 (see --list)"
    )
    parser.add_argument("--list", action="store_true", help="list the task IDs and exit")
    parser.add_argument(
        "--solver", choices=list(SOLVERS), help="the solver (hyperparameters listed below)"
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a solver hyperparameter, or cma.NAME=VALUE for a pycma option (repeatable)",
    )
    parser.add_argument(
        "--epochs",
        type=int,
        default=100,
        help=f"epochs of {ITERATIONS_PER_EPOCH} iterations of --episodes episodes "
        "(default: %(default)s)",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=EPISODES_PER_ITERATION,
        help="episodes per iteration, the population size of every solver (default: %(default)s)",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of the run (default: %(default)s)"
    )
    parser.add_argument(
        "--crn",
        action="store_true",
        help="train under common random numbers: each iteration's population shares one start "
        "state and noise (an extension; evaluations stay independent)",
    )
    parser.add_argument("--out", help="write the Result as JSON here (missing folders are created)")
    parser.add_argument("--progress", action="store_true", help="show a progress bar")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ps-solve``; returns the exit status (2 for bad input)."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.list:
        print(_task_list())
        return 0
    if args.env_id is None or args.solver is None:
        parser.error("the following arguments are required: env_id, --solver (or use --list)")
    try:
        if args.env_id not in gym.registry:
            raise ValueError(
                f"unknown env ID {args.env_id!r}; ps_envs IDs: "
                f"{sorted(k for k in gym.registry if k.startswith('ps_envs/'))}"
            )
        if args.epochs < 1:
            raise ValueError(f"--epochs must be >= 1, got {args.epochs}")
        if args.episodes < 2:
            raise ValueError(f"--episodes must be >= 2, got {args.episodes}")
        if args.out:
            _prepare_out(args.out)
        solver = make_solver(args.solver, **parse_assignments(args.solver, args.set))
        print(_HEADER)
        result = optimize(
            solver,
            args.env_id,
            seed=args.seed,
            epochs=args.epochs,
            episodes=args.episodes,
            progress=args.progress,
            callback=lambda _, r: print(_row(r)),
            crn=args.crn,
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
