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

``--env-arg KEY=VALUE`` passes keyword arguments to the env (``optimize(..., env_kwargs=...)``),
e.g. ``ps-solve ps_envs/LQR-v0 --env-arg dim=5 --solver REPS``; values are read as JSON or
Python literals (``5``, ``0.5``, ``true``, ``[1, 2]``), other text stays a string.

A diverged episode (a non-finite return) stops the run with an error (``--nonfinite error``, the
default), or is scored as the batch's lowest finite return (``--nonfinite worst``, the
leaderboard's mode). A run stopped by an error or Ctrl-C after its first epoch still writes
``--out``: its finished epochs, the reason in ``stop`` (``"error: ..."``, ``"interrupted"``),
``mean`` and ``optimal_return`` null. The JSON is :meth:`ps_solvers.runner.Result.to_dict` plus
``env_kwargs`` and ``nonfinite``. Exit status: 0 done, 2 bad input or a failed run, 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import textwrap
import time
import traceback
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

import ps_envs
from ps_solvers import assignments
from ps_solvers.base import Solver
from ps_solvers.contracts import hyperparameters_of
from ps_solvers.io import write_json_atomic
from ps_solvers.plugins import is_plugin, load_solver, parse_setting, with_settings
from ps_solvers.protocol import (
    EPISODES_PER_ITERATION,
    ITERATIONS_PER_EPOCH,
    POLICIES,
    default_discount,
)
from ps_solvers.registry import (
    SOLVERS,
    default_hyperparameters,
    did_you_mean,
    hyperparameter_docs,
    make_solver,
    parse_assignments,
)
from ps_solvers.runner import EpochRecord, Result, optimize

__all__ = ["main"]


_HEADER = (
    f"{'epoch':>5} {'episodes':>8} {'eval_return':>14} {'mean_return':>14} {'log_std':>7} "
    f"{'ess':>6} {'kl_step':>8} {'wall_time':>9} {'gap':>10}"
)
"""The table's columns, named as the ``--out`` JSON's fields (``history[i]``)."""


_NONFINITE = {"raise": "raise", "error": "raise", "worst": "worst"}
"""``--nonfinite`` choices and the ``optimize(..., nonfinite=...)`` mode of each (``raise`` is
the API's name, ``error`` its older alias here)."""


_EXIT_STATUS = (
    "exit status: 0 done; 2 bad input or a failed run; 130 interrupted (Ctrl-C). A run that\n"
    "stops after its first epoch still writes its finished epochs to --out."
)


def _row(rec: EpochRecord) -> str:
    gap = "" if rec.gap is None else f"{rec.gap:10.3g}"
    d = rec.diagnostics
    ess = "-" if d.ess is None else f"{d.ess:.1f}"
    log_std = "-" if d.log_std is None else f"{d.log_std:.3f}"
    kl_step = "-" if d.kl_step is None else f"{d.kl_step:.2e}"
    return (
        f"{rec.epoch:5d} {rec.episodes:8d} {rec.eval_return:14.6g} {rec.mean_return:14.6g} "
        f"{log_std:>7} {ess:>6} {kl_step:>8} {rec.wall_time:9.2f} {gap}"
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
        summary = info.summary if info else "LQR of any size: --env-arg dim=N"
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
        epilog=f"{_solvers_help(width)}\n\nexample:\n  {_example()}\n\n{_EXIT_STATUS}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "env_id", nargs="?", help="a registered Gymnasium ID, e.g. ps_envs/LQR3-v0 (see --list)"
    )
    parser.add_argument("--list", action="store_true", help="list the task IDs and exit")
    parser.add_argument(
        "--solver",
        metavar="NAME",
        help=f"the solver: one of {', '.join(SOLVERS)} (hyperparameters listed below), or your "
        "own as MODULE:ATTRIBUTE or FILE.py:ATTRIBUTE (docs/extending.md)",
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
        "--seed", type=int, default=0, help="seed of the run, >= 0 (default: %(default)s)"
    )
    parser.add_argument(
        "--env-arg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a keyword argument of the env, e.g. dim=5 for ps_envs/LQR-v0 (repeatable; a JSON or "
        "Python literal, other text a string)",
    )
    parser.add_argument(
        "--nonfinite",
        choices=list(_NONFINITE),
        default="raise",
        help="a diverged episode (non-finite return) stops the run (raise, as optimize's "
        "nonfinite='raise'; error is an alias) or is scored as the batch's lowest finite "
        "return (worst, the leaderboard's mode) (default: %(default)s)",
    )
    parser.add_argument(
        "--crn",
        nargs="?",
        type=int,
        const=1,
        default=0,
        metavar="M",
        help="train under common random numbers (an extension; evaluations stay independent): "
        "--crn, each iteration's population shares one start state and noise; --crn M (M >= 2 "
        "dividing --episodes), episodes // M candidates each rolled out on the same M starts, "
        "told the mean of its M returns",
    )
    parser.add_argument(
        "--policy",
        choices=list(POLICIES),
        default="fourier",
        help="the policy class: the source's (fourier: Fourier features, identity on Segway and "
        "LQR), or ours: rbf (Gaussian RBF features), mlp (a tanh network, 8 hidden units) "
        "(default: %(default)s)",
    )
    parser.add_argument(
        "--out",
        help="write the Result as JSON here (missing folders are created; a run that stops early "
        "writes its finished epochs)",
    )
    parser.add_argument("--progress", action="store_true", help="show a progress bar")
    parser.add_argument(
        "--traceback",
        action="store_true",
        help="print the traceback of an error (e.g. in a --solver plug-in) before its one line",
    )
    return parser


def _env_kwargs(items: Sequence[str]) -> dict[str, Any]:
    """The ``--env-arg KEY=VALUE`` items as keyword arguments (raises ValueError on bad ones)."""
    kwargs: dict[str, Any] = {}
    for item in items:
        key, text = assignments.split(item, "--env-arg", identifier=True)
        if key in kwargs:
            raise ValueError(f"--env-arg {key} is given twice")
        value = assignments.literal(text)
        try:
            json.dumps(value)  # recorded in the JSON
        except (TypeError, ValueError):
            raise ValueError(f"--env-arg {key}: {text!r} is not a JSON value") from None
        kwargs[key] = value
    return kwargs


def _check_arguments(args: argparse.Namespace) -> dict[str, Any]:
    """Raises ValueError for a bad ID, budget or seed; returns the env kwargs."""
    if args.env_id not in gym.registry:
        raise ValueError(
            f"unknown env ID {args.env_id!r}; ps_envs IDs: "
            f"{sorted(k for k in gym.registry if k.startswith('ps_envs/'))}"
        )
    if args.epochs < 1:
        raise ValueError(f"--epochs must be >= 1, got {args.epochs}")
    if args.episodes < 2:
        raise ValueError(f"--episodes must be >= 2, got {args.episodes}")
    if args.seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {args.seed}")
    return _env_kwargs(args.env_arg)


def _document(args: argparse.Namespace, env_kwargs: dict[str, Any], result: Result) -> Any:
    """The ``--out`` JSON: ``result.to_dict()`` with the env kwargs, nonfinite mode and policy."""
    doc = {**result.to_dict(), "env_kwargs": env_kwargs, "nonfinite": args.nonfinite}
    return {**doc, "policy": args.policy}


def _partial(
    args: argparse.Namespace,
    env_kwargs: dict[str, Any],
    solver: Solver,
    history: Sequence[EpochRecord],
    stop: str,
    wall_time: float,
) -> Any:
    """The ``--out`` JSON of a run stopped early: its finished epochs (``mean`` null)."""
    result = Result(
        solver=solver.name,
        env_id=args.env_id,
        seed=args.seed,
        hyperparameters=hyperparameters_of(solver),
        history=tuple(history),
        mean=np.zeros(0),
        episodes=history[-1].episodes,
        wall_time=wall_time,
        stop=stop,
        optimal_return=None,
        crn=args.crn,
    )
    return {**_document(args, env_kwargs, result), "mean": None}


def _explain(error: Exception, args: argparse.Namespace) -> str:
    """The message of a run's error; a diverged episode names ``--nonfinite``."""
    if _NONFINITE[args.nonfinite] == "raise" and "non-finite returns" in str(error):
        return (
            f"the policy diverged ({error}); to go on, use --nonfinite worst (a diverged episode "
            "scores the batch's lowest finite return)"
        )
    return str(error)


def _run(args: argparse.Namespace, env_kwargs: dict[str, Any], solver: Solver) -> int:
    """Runs ``optimize``, prints the table, writes ``--out`` (also when stopped early)."""
    finished: list[EpochRecord] = []

    def on_epoch(_: int, record: EpochRecord) -> None:
        finished.append(record)
        print(_row(record), flush=True)

    def stopped(stop: str) -> str:
        """Writes the finished epochs to ``--out``; says where (or '')."""
        if not (args.out and finished):
            return ""
        wall = time.perf_counter() - start
        write_json_atomic(args.out, _partial(args, env_kwargs, solver, finished, stop, wall))
        return f"; wrote the {len(finished)} finished epochs to {args.out}"

    print(_HEADER, flush=True)
    start = time.perf_counter()
    try:
        result = optimize(
            solver,
            args.env_id,
            seed=args.seed,
            epochs=args.epochs,
            episodes=args.episodes,
            env_kwargs=env_kwargs,
            nonfinite=_NONFINITE[args.nonfinite],
            progress=args.progress,
            callback=on_epoch,
            crn=args.crn,
            policy=args.policy,
        )
    except KeyboardInterrupt:
        where = stopped("interrupted")
        print(f"ps-solve: interrupted after {len(finished)} epochs{where}", file=sys.stderr)
        return 130
    except Exception as e:
        message = _explain(e, args)
        where = stopped(f"error: {message}")
        if not isinstance(e, (ValueError, TypeError)):
            raise  # a bug: its traceback (the finished epochs are written)
        if args.traceback:
            traceback.print_exception(e)
        print(f"ps-solve: error: {message}{where}", file=sys.stderr)
        return 2
    print(f"stop: {result.stop}; {result.episodes} episodes in {result.wall_time:.1f} s")
    if args.out:
        write_json_atomic(args.out, _document(args, env_kwargs, result))
        print(f"wrote {args.out}")
    return 0


def _solver(name: str, settings: list[str]) -> Any:
    """The solver of ``--solver`` with ``--set`` applied: a registry name or a plug-in.

    Raises:
        ValueError: an unknown name, a plug-in that does not load, or bad settings.
    """
    if is_plugin(name):
        return with_settings(load_solver(name), dict(parse_setting(s) for s in settings))
    if name not in SOLVERS:
        raise ValueError(
            f"argument --solver: invalid choice: {name!r}{did_you_mean(name, tuple(SOLVERS))} "
            f"(choose from {', '.join(map(repr, SOLVERS))}, or MODULE:ATTRIBUTE, "
            "FILE.py:ATTRIBUTE, nevergrad:NAME)"
        )
    return make_solver(name, **parse_assignments(name, settings))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ps-solve``; returns the exit status (2 for bad input, 130 on Ctrl-C)."""
    try:
        parser = _parser()
        args = parser.parse_args(argv)
        if args.list:
            print(_task_list())
            return 0
        if args.env_id is None or args.solver is None:
            parser.error("the following arguments are required: env_id, --solver (or use --list)")
        try:
            env_kwargs = _check_arguments(args)
            if args.out:
                _prepare_out(args.out)
            solver = _solver(args.solver, args.set)
        except (ValueError, TypeError) as e:
            if args.traceback:
                traceback.print_exception(e)  # with the plug-in's own error it was raised from
            print(f"ps-solve: error: {e}", file=sys.stderr)
            return 2
        return _run(args, env_kwargs, solver)
    except KeyboardInterrupt:
        print("ps-solve: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
