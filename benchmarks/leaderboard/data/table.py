"""The hyperparameter table, ``benchmarks/hyperparameters.json``: read, validate, write.

Layout: ``{"description": str, "tasks": {task ID: {solver: {"values": {name: value}, "source":
str, "note": str, "sweep": {...}}}}, "tuned": {"description": str, "tasks": {task ID: {label:
{"solver": str, "values": {...}, ...}}}}}``; ``tuned`` (optional) is written by
``--preset tuned`` (:mod:`.presets.tuned`), its labels are ``solver[reading]``. ``values`` are
checked against the solver's typed hyperparameters (ints are accepted for floats; ``null`` only
where the type allows None, e.g. ADMD's ``restart``).
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from collections.abc import Mapping
from typing import Any

import ps_envs
from benchmarks.leaderboard.data.model import Label
from ps_solvers.io import write_json_atomic
from ps_solvers.registry import SOLVERS, default_hyperparameters, hyperparameter_types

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
    tasks: dict[str, dict[str, Any]] = {}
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
            if label != str(Label(solver, reading)):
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


@dataclasses.dataclass(frozen=True)
class Table:
    """A validated hyperparameter table: the document and the file it came from."""

    path: str
    doc: dict[str, Any]

    def cell(self, task: str, solver: str) -> dict[str, Any]:
        """The cell of ``solver`` on ``task`` (``values``, ``source``, ...).

        Raises:
            ValueError: the table has no such cell.
        """
        cell = self.doc["tasks"].get(task, {}).get(solver)
        if cell is None:
            raise ValueError(f"{self.path} has no entry for {solver} on {task}")
        return cell

    def hyperparameters(self, task: str, solver: str, *overrides: Mapping[str, Any]) -> dict:
        """Every hyperparameter: defaults, then the cell's values, then each of ``overrides``."""
        merged = {**default_hyperparameters(solver), **self.cell(task, solver)["values"]}
        for over in overrides:
            merged.update(over)
        return merged

    def tuned(self, task: str) -> dict[str, dict[str, Any]]:
        """The ``tuned`` section's entries of ``task``, label -> entry (empty if none)."""
        return self.doc.get("tuned", {}).get("tasks", {}).get(task, {})

    def with_doc(self, doc: dict[str, Any]) -> Table:
        """The same file with another (already validated) document."""
        return Table(self.path, doc)


def load_table(path: str) -> Table:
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
        return Table(path, {**doc, "tasks": tasks, "tuned": _check_tuned(path, doc["tuned"])})
    return Table(path, {**doc, "tasks": tasks})


def write_table(table: Table, path: str | None = None) -> None:
    """Writes the table's document to ``path`` (default: its own file), atomically."""
    write_json_atomic(table.path if path is None else path, table.doc, indent=2)


def rewrite(table: Table) -> Table:
    """Writes ``table`` to its file (:func:`write_table`) and returns it as read back from it."""
    write_table(table)
    return load_table(table.path)
