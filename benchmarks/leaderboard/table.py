"""The hyperparameter table, ``benchmarks/hyperparameters.json``: read, validate, write.

Layout: ``{"description": str, "tasks": {task ID: {solver: {"values": {name: value}, "source":
str, "note": str, "sweep": {...}}}}, "tuned": {"description": str, "tasks": {task ID: {label:
{"solver": str, "values": {...}, ...}}}}}``; ``tuned`` (optional) is written by
``--preset tuned`` (:mod:`.tune`), its labels are ``solver[reading]``. ``values`` are checked
against the solver's typed hyperparameters (ints are accepted for floats; ``null`` only where
the type allows None, e.g. ADMD's ``restart``).
"""

from __future__ import annotations

import json
import types
import typing
from typing import Any

import ps_envs
from benchmarks.leaderboard.store import write_json
from ps_solvers.registry import SOLVERS, hyperparameter_types

_TOP_KEYS = {"description", "tasks", "tuned"}
_CELL_KEYS = {"values", "source", "note", "sweep"}
_TUNED_KEYS = {"solver", "reading", "values", "source", "score", "grids", "results", "criterion"}
_TUNED_KEYS |= {"seeds", "epochs", "episodes", "eval_episodes", "git_commit"}


def _type_ok(value: Any, kind: Any) -> bool:
    union = isinstance(kind, types.UnionType) or typing.get_origin(kind) is typing.Union
    for t in typing.get_args(kind) if union else (kind,):
        if value is None and t is type(None):
            return True
        if isinstance(value, bool):
            if t is bool:
                return True
            continue
        if (t is int and isinstance(value, int)) or (t is str and isinstance(value, str)):
            return True
        if t is float and isinstance(value, (int, float)):
            return True
        if (t is dict or typing.get_origin(t) is dict) and isinstance(value, dict):
            return True  # e.g. CMA-ES options; the Params class checks the entries
    return False


def _check_cell(where: str, solver: str, cell: Any) -> dict[str, Any]:
    if not isinstance(cell, dict):
        raise TypeError(f"{where}: expected an object, got {type(cell).__name__}")
    unknown = sorted(set(cell) - _CELL_KEYS)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(_CELL_KEYS)}")
    if not isinstance(cell.get("values"), dict) or not isinstance(cell.get("source"), str):
        raise TypeError(f"{where}: needs 'values' (an object) and 'source' (a string)")
    return {**cell, "values": _check_values(where, solver, cell["values"])}


def _check_values(where: str, solver: str, given: dict[str, Any]) -> dict[str, Any]:
    kinds = hyperparameter_types(solver)
    values = {}
    for name, value in given.items():
        if name not in kinds:
            raise ValueError(
                f"{where}.values: unknown hyperparameter {name!r} for {solver}; "
                f"allowed: {sorted(kinds)}"
            )
        if not _type_ok(value, kinds[name]):
            raise TypeError(
                f"{where}.values.{name}: {value!r} is not of type {kinds[name]} "
                f"(a {type(value).__name__})"
            )
        values[name] = float(value) if kinds[name] is float else value
    return values


def _check_tuned(path: str, tuned: Any) -> dict[str, Any]:
    """The ``tuned`` section: each entry's solver, label and values (also every grid point's)."""
    if not isinstance(tuned, dict) or not isinstance(tuned.get("tasks"), dict):
        raise TypeError(f"{path}: tuned: expected an object with a 'tasks' object")
    tasks = {}
    for task, labels in tuned["tasks"].items():
        if task not in ps_envs.TASKS or not isinstance(labels, dict):
            raise ValueError(f"{path}: tuned.tasks: unknown task {task!r} or not an object")
        for label, entry in labels.items():
            where = f"{path}: tuned.tasks.{task}.{label}"
            if not isinstance(entry, dict) or entry.get("solver") not in SOLVERS:
                raise ValueError(f"{where}: needs 'solver', one of {list(SOLVERS)}")
            unknown = sorted(set(entry) - _TUNED_KEYS)
            if unknown:
                raise ValueError(
                    f"{where}: unknown key(s) {unknown}; allowed: {sorted(_TUNED_KEYS)}"
                )
            solver, reading = entry["solver"], entry.get("reading")
            if label != (f"{solver}[{reading}]" if reading else solver):
                raise ValueError(
                    f"{where}: label does not match solver {solver!r}, reading {reading!r}"
                )
            entry = {**entry, "values": _check_values(where, solver, entry.get("values", {}))}
            for i, r in enumerate(entry.get("results", [])):
                _check_values(f"{where}.results[{i}]", solver, r.get("values", {}))
            tasks.setdefault(task, {})[label] = entry
    return {**tuned, "tasks": tasks}


def _check_task(path: str, task: str, cells: Any) -> dict[str, Any]:
    if task not in ps_envs.TASKS:
        raise ValueError(f"{path}: unknown task {task!r}; allowed: {list(ps_envs.TASKS)}")
    if not isinstance(cells, dict):
        raise TypeError(f"{path}: tasks.{task}: expected an object")
    for solver in cells:
        if solver not in SOLVERS:
            raise ValueError(
                f"{path}: tasks.{task}: unknown solver {solver!r}; allowed: {list(SOLVERS)}"
            )
    return {s: _check_cell(f"{path}: tasks.{task}.{s}", s, c) for s, c in cells.items()}


def load_table(path: str) -> dict[str, Any]:
    """Reads and validates the hyperparameter table; returns the whole document.

    Raises:
        ValueError: unreadable JSON, unknown key, task or solver.
        TypeError: a value of the wrong type.
    """
    try:
        with open(path) as f:
            doc = json.load(f)
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"cannot read hyperparameter table {path}: {err}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("tasks"), dict):
        raise TypeError(f"{path}: expected an object with a 'tasks' object")
    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {unknown}; allowed: {sorted(_TOP_KEYS)}")
    tasks = {task: _check_task(path, task, cells) for task, cells in doc["tasks"].items()}
    if "tuned" in doc:
        return {**doc, "tasks": tasks, "tuned": _check_tuned(path, doc["tuned"])}
    return {**doc, "tasks": tasks}


def write_table(path: str, doc: dict[str, Any]) -> None:
    """Writes the hyperparameter table (atomically, see :func:`.store.write_json`)."""
    write_json(path, doc, indent=2)
