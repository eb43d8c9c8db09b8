"""The files of a leaderboard directory: the results store and the run record.

* ``results.jsonl``: append-only, one JSON row per (task, label, seed, epoch); each job's rows are
  written in one write, then flushed and fsynced. A torn last line (a kill during that write) is
  the only thing ever removed from it.
* ``run.json``: the experiment (what determines the numbers, :meth:`.plan.Experiment.record`) and
  the package versions; written atomically.
"""

from __future__ import annotations

import json
import os
import sys
from importlib import metadata
from typing import TYPE_CHECKING, Any

from ps_solvers.io import write_json_atomic

if TYPE_CHECKING:
    from benchmarks.leaderboard.plan import Experiment

RESULTS, RUN = "results.jsonl", "run.json"
PACKAGES = ("numpy", "gymnasium", "scipy", "cma", "policy-search-gym")


write_json = write_json_atomic
"""Writes JSON atomically (the library's writer, :func:`ps_solvers.io.write_json_atomic`)."""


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


def _check_same(out: str, old: dict[str, Any], record: dict[str, Any]) -> None:
    if old.get("experiment") != record["experiment"]:
        mine, theirs = record["experiment"], old.get("experiment", {})
        diff = sorted(k for k in set(theirs) | set(mine) if theirs.get(k) != mine.get(k))
        raise ValueError(
            f"{out} holds results of a different configuration (differs in {diff}); "
            "use another --out or the same options as that run"
        )
    if old.get("versions") != record["versions"]:
        print(f"warning: package versions differ from {os.path.join(out, RUN)}", file=sys.stderr)


def prepare_dir(out: str, experiment: Experiment, resume: bool) -> list[dict[str, Any]]:
    """Creates or reopens ``out``; returns the rows already there.

    Raises:
        ValueError: ``out`` holds a run and ``resume`` is False, or a different experiment.
    """
    os.makedirs(out, exist_ok=True)
    run_path, results = os.path.join(out, RUN), os.path.join(out, RESULTS)
    record = {"experiment": experiment.record(), "versions": versions()}
    if os.path.exists(run_path):
        if not resume:
            raise ValueError(
                f"{out} already holds a run ({RUN}); pass --resume to continue it, "
                "or choose another --out (existing results are never overwritten)"
            )
        with open(run_path) as f:
            _check_same(out, json.load(f), record)
        return read_rows(results, repair=True)
    if os.path.exists(results) and os.path.getsize(results) > 0:
        raise ValueError(f"{out} holds {RESULTS} but no {RUN}; refusing to touch it")
    write_json(run_path, record)
    return []
