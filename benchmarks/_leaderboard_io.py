"""Files of the leaderboard: the hyperparameter table, the results store and the run record.

* ``hyperparameters.json`` (the one hyperparameter table): ``{"description": str, "tasks": {task
  ID: {solver: {"values": {name: value}, "source": str, "note": str, "sweep": {...}}}}}``.
  ``values`` are checked against the solver's typed hyperparameters (ints are accepted for floats;
  ``null`` only where the type allows None, e.g. ADMD's ``restart``).
* ``results.jsonl``: append-only, one JSON row per (task, label, seed, epoch); each job's rows are
  written in one write, then flushed and fsynced. A torn last line (a kill during that write) is
  the only thing ever removed from it.
* ``run.json``: the experiment (what determines the numbers) and the package versions.
"""

from __future__ import annotations

import json
import os
import sys
import types
import typing
from importlib import metadata
from typing import Any

import ps_envs
from ps_solvers.registry import SOLVERS, hyperparameter_types

RESULTS, RUN = "results.jsonl", "run.json"
_TOP_KEYS = {"description", "tasks"}
_CELL_KEYS = {"values", "source", "note", "sweep"}
PACKAGES = ("numpy", "gymnasium", "scipy", "cma", "policy-search-gym")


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
    return False


def _check_cell(where: str, solver: str, cell: Any) -> dict[str, Any]:
    if not isinstance(cell, dict):
        raise TypeError(f"{where}: expected an object, got {type(cell).__name__}")
    unknown = sorted(set(cell) - _CELL_KEYS)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(_CELL_KEYS)}")
    if not isinstance(cell.get("values"), dict) or not isinstance(cell.get("source"), str):
        raise TypeError(f"{where}: needs 'values' (an object) and 'source' (a string)")
    kinds = hyperparameter_types(solver)
    values = {}
    for name, value in cell["values"].items():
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
    return {**cell, "values": values}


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
    tasks = {}
    for task, cells in doc["tasks"].items():
        if task not in ps_envs.TASKS:
            raise ValueError(f"{path}: unknown task {task!r}; allowed: {list(ps_envs.TASKS)}")
        if not isinstance(cells, dict):
            raise TypeError(f"{path}: tasks.{task}: expected an object")
        for solver in cells:
            if solver not in SOLVERS:
                raise ValueError(
                    f"{path}: tasks.{task}: unknown solver {solver!r}; allowed: {list(SOLVERS)}"
                )
        tasks[task] = {s: _check_cell(f"{path}: tasks.{task}.{s}", s, c) for s, c in cells.items()}
    return {**doc, "tasks": tasks}


def write_table(path: str, doc: dict[str, Any]) -> None:
    """Writes the hyperparameter table (atomically: temporary file, then rename)."""
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        f.write(json.dumps(doc, indent=2) + "\n")
    os.replace(tmp, path)


def versions() -> dict[str, str]:
    """Installed versions of :data:`PACKAGES` ("missing" if not installed)."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "missing"
    return out


def read_rows(path: str, repair: bool = False) -> list[dict[str, Any]]:
    """Rows of a results file; with ``repair``, a torn last line is cut off the file.

    Raises:
        ValueError: a broken line that is not the last one, or a torn last line without repair.
    """
    if not os.path.exists(path):
        return []
    with open(path, "rb") as f:
        data = f.read()
    rows, offset = [], 0
    for line in data.splitlines(keepends=True):
        try:
            if not line.endswith(b"\n"):
                raise ValueError("no line end")
            rows.append(json.loads(line))
        except ValueError:
            if offset + len(line) < len(data) or not repair:
                raise ValueError(f"{path}: broken line at byte {offset}") from None
            print(f"dropping a torn last line of {path} ({len(line)} bytes)", file=sys.stderr)
            with open(path, "r+b") as f:
                f.truncate(offset)
            break
        offset += len(line)
    return rows


def append_rows(path: str, rows: list[dict[str, Any]]) -> None:
    """Appends rows in one write, then flushes and fsyncs."""
    with open(path, "a") as f:
        f.write("".join(json.dumps(r) + "\n" for r in rows))
        f.flush()
        os.fsync(f.fileno())


def prepare_dir(out: str, experiment: dict[str, Any], resume: bool) -> list[dict[str, Any]]:
    """Creates or reopens ``out``; returns the rows already there.

    Raises:
        ValueError: ``out`` holds a run and ``resume`` is False, or a different experiment.
    """
    os.makedirs(out, exist_ok=True)
    run_path, results = os.path.join(out, RUN), os.path.join(out, RESULTS)
    record = {"experiment": json.loads(json.dumps(experiment)), "versions": versions()}
    if os.path.exists(run_path):
        if not resume:
            raise ValueError(
                f"{out} already holds a run ({RUN}); pass --resume to continue it, "
                "or choose another --out (existing results are never overwritten)"
            )
        with open(run_path) as f:
            old = json.load(f)
        if old.get("experiment") != record["experiment"]:
            diff = sorted(
                k
                for k in set(old.get("experiment", {})) | set(record["experiment"])
                if old.get("experiment", {}).get(k) != record["experiment"].get(k)
            )
            raise ValueError(
                f"{out} holds results of a different configuration (differs in {diff}); "
                "use another --out or the same options as that run"
            )
        if old.get("versions") != record["versions"]:
            print(f"warning: package versions differ from {run_path}", file=sys.stderr)
        return read_rows(results, repair=True)
    if os.path.exists(results) and os.path.getsize(results) > 0:
        raise ValueError(f"{out} holds {RESULTS} but no {RUN}; refusing to touch it")
    with open(run_path, "w") as f:
        json.dump(record, f, indent=1)
    return []
