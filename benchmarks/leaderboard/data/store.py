"""The files of a leaderboard directory: the results store and the run record.

* ``results.jsonl``: append-only, one JSON row per (task, label, seed, epoch); each job's rows are
  written in one write, then flushed and fsynced. A torn last line (a kill during that write) is
  the only thing ever removed from it.
* ``results.jsonl.gz``: the same rows, gzip-compressed, rewritten with every report
  (:func:`publish`); a directory holding only it (and the report) resumes from it.
* ``failed.jsonl``: one JSON line per failed job (its task, label, seeds, epoch, error and
  traceback), rewritten atomically as runs fail or are retried; absent when none failed.
* ``run.json``: the experiment (what determines the numbers), the package versions, the wall
  time of every invocation (``invocations``, seconds) and the entries added to a run by a later
  ``--resume`` (``additions``); written atomically.

This module is the only one that reads or writes rows as JSON (:func:`row_json`,
:func:`row_from_json`).
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import os
import sys
from typing import Any

from benchmarks.leaderboard.data.model import Entry, Experiment, Failure, Label, Row, Run, finished
from benchmarks.leaderboard.data.provenance import plugin_origins, versions
from ps_solvers.io import atomic_open, write_json_atomic
from ps_solvers.runner import EpochRecord

RESULTS, RUN, FAILED = "results.jsonl", "run.json", "failed.jsonl"
PUBLISHED = "results.jsonl.gz"
"""The rows compressed (gzip), written with every report: what a committed directory holds."""

write_json = write_json_atomic
"""Writes JSON atomically (the library's writer, :func:`ps_solvers.io.write_json_atomic`)."""


def row_json(row: Row) -> dict[str, Any]:
    """A row as JSON: task, label, solver, seed, the record flat (:meth:`EpochRecord.to_dict`)."""
    head = {"task": row.task, "label": str(row.label), "solver": row.solver, "seed": row.seed}
    return {**head, **row.record.to_dict(), "job_wall_time": row.job_wall_time}


def row_from_json(doc: dict[str, Any]) -> Row:
    """The row of a JSON object written by :func:`row_json` (missing diagnostics read as None).

    Raises:
        ValueError: a field of the record is missing (:meth:`EpochRecord.from_dict`), or the
            label names another solver than the row.
    """
    record = EpochRecord.from_dict(doc)
    label = Label.parse(doc["label"])
    if label.solver != doc.get("solver", label.solver):
        raise ValueError(f"a result row's label {doc['label']!r} names another solver: {doc}")
    return Row(doc["task"], label, doc["seed"], record, doc["job_wall_time"])


def experiment_json(exp: Experiment) -> dict[str, Any]:
    """The JSON form of an experiment stored in ``run.json`` (the entries under ``runs``).

    ``crn``, a policy other than the source's and a plug-in entry's ``source`` are recorded only
    when set, so directories written before they existed resume.
    """

    def entry(e: Entry) -> dict[str, Any]:
        doc = {"task": e.task, "label": str(e.label), "solver": e.solver, "hp": e.hp}
        return doc if e.source is None else {**doc, "source": e.source}

    doc: dict[str, Any] = {"preset": exp.preset, "runs": [entry(e) for e in exp.entries]}
    doc |= {"seeds": list(exp.seeds), "epochs": exp.epochs, "seeds_per_job": exp.seeds_per_job}
    doc |= {"episodes": exp.episodes, "eval_episodes": exp.eval_episodes}
    doc["iterations_per_epoch"] = exp.iterations_per_epoch
    if exp.crn:
        doc["crn"] = True if exp.crn == 1 else exp.crn  # one start: as before multi-start CRN
    if exp.policy != "fourier":
        doc["policy"] = exp.policy
    return json.loads(json.dumps(doc))


def read_rows(path: str, repair: bool = False) -> list[Row]:
    """Rows of a results file (``.gz``: compressed); with ``repair``, a torn last line is cut off.

    Raises:
        ValueError: a broken line that is not the last one, or a torn last line without repair.
    """
    if not os.path.exists(path):
        return []
    with (gzip.open if path.endswith(".gz") else open)(path, "rb") as f:
        data = f.read()
    rows, offset = [], 0
    for line in data.splitlines(keepends=True):
        try:
            if not line.endswith(b"\n"):
                raise ValueError("no line end")
            docs = _unpacked(json.loads(line))
        except ValueError:
            if offset + len(line) < len(data) or not repair:
                raise ValueError(f"{path}: broken line at byte {offset}") from None
            print(f"dropping a torn last line of {path} ({len(line)} bytes)", file=sys.stderr)
            with open(path, "r+b") as f:
                f.truncate(offset)
            break
        rows += [row_from_json(doc) for doc in docs]
        offset += len(line)
    return rows


def rows_path(directory: str) -> str:
    """``DIR/results.jsonl``, else ``DIR/results.jsonl.gz`` (a published directory).

    Raises:
        ValueError: neither exists.
    """
    for name in (RESULTS, PUBLISHED):
        path = os.path.join(directory, name)
        if os.path.isfile(path):
            return path
    raise ValueError(f"{directory}: no {RESULTS} or {PUBLISHED} there (a leaderboard --out)")


def reference_rows(directory: str | None, option: str) -> list[Row] | None:
    """The rows of ``--compare DIR`` or ``--confirm DIR`` (``option``); None without one.

    Raises:
        ValueError: ``DIR`` holds no rows file (:func:`rows_path`), or a broken one.
    """
    if directory is None:
        return None
    try:
        return read_rows(rows_path(directory))
    except ValueError as err:
        raise ValueError(f"{option} {err}") from None


def check_out(out: str, resume: bool, stages: int) -> None:
    """Checks ``--out`` before any stage opens it (the one home of these checks).

    Raises:
        ValueError: ``out`` is a file, or a preset of several ``stages`` finds a run there
            without ``resume``.
    """
    _check_dir(out)
    if stages > 1 and not resume and os.path.exists(os.path.join(out, RUN)):
        raise ValueError(f"{out} already holds a run ({RUN}); pass --resume")


def _check_dir(out: str) -> None:
    if os.path.exists(out) and not os.path.isdir(out):
        raise ValueError(f"--out {out} is a file, not a directory; choose another --out")


def write_files(out: str, files: dict[str, Any]) -> None:
    """Writes a stage's files into ``out``: a str as text, anything else as indented JSON."""
    for name, content in files.items():
        path = os.path.join(out, name)
        if isinstance(content, str):
            with open(path, "w") as f:
                f.write(content)
        else:
            write_json(path, content, indent=2)


def read_failures(out: str) -> list[Failure]:
    """The failed jobs recorded in ``out/failed.jsonl`` (none if it is absent)."""
    path = os.path.join(out, FAILED)
    if not os.path.exists(path):
        return []
    with open(path) as f:
        docs = [json.loads(line) for line in f if line.strip()]
    return [
        Failure(
            d["task"], Label.parse(d["label"]), tuple(d["seeds"]), d["epoch"], d["error"],
            d.get("traceback", ""),
        )
        for d in docs
    ]  # fmt: skip


def write_failures(out: str, failures: list[Failure]) -> None:
    """Rewrites ``out/failed.jsonl`` atomically with ``failures`` (removes it when empty)."""
    path = os.path.join(out, FAILED)
    if not failures:
        if os.path.exists(path):
            os.remove(path)
        return
    docs = [
        {**dataclasses.asdict(f), "label": str(f.label), "seeds": list(f.seeds)} for f in failures
    ]
    with atomic_open(path, "wb") as f:
        f.write("".join(json.dumps(d) + "\n" for d in docs).encode())


def append_rows(path: str, rows: list[Row]) -> None:
    """Appends rows in one write, then flushes and fsyncs."""
    with open(path, "a") as f:
        f.write("".join(json.dumps(row_json(r)) + "\n" for r in rows))
        f.flush()
        os.fsync(f.fileno())


NOT_IDENTITY = ("seeds_per_job",)
"""Fields of a recorded experiment that do not change its numbers (each run is seeded on its
own): recorded, but a ``--resume`` with other values continues the run."""


def _identity(experiment: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in experiment.items() if k not in NOT_IDENTITY}


def _added(old: dict[str, Any], new: dict[str, Any]) -> list[dict[str, Any]] | None:
    """The entries (``runs``) that ``new`` adds to ``old``, all else alike; None: not so."""
    a, b = _identity(old), _identity(new)
    if {k: v for k, v in a.items() if k != "runs"} != {k: v for k, v in b.items() if k != "runs"}:
        return None
    before, after = a.get("runs", []), b["runs"]
    if any(entry not in after for entry in before):
        return None
    return [entry for entry in after if entry not in before]


def _check_same(out: str, old: dict[str, Any], record: dict[str, Any]) -> list[dict[str, Any]]:
    """The entries ``record`` adds to the run in ``out`` (none: the same run).

    Raises:
        ValueError: another configuration (an entry dropped or changed, another budget).
    """
    mine, theirs = record["experiment"], old.get("experiment", {})
    added = _added(theirs, mine)
    if added is None:
        a, b = _identity(theirs), _identity(mine)
        diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        raise ValueError(
            f"{out} holds results of a different configuration (differs in {diff}); "
            "use another --out or the same options as that run (adding solvers is fine)"
        )
    if old.get("versions") != record["versions"]:
        print(f"warning: package versions differ from {os.path.join(out, RUN)}", file=sys.stderr)
    _check_plugins(out, old.get("plugins", {}), record.get("plugins", {}))
    return added


def _check_plugins(out: str, old: dict[str, Any], new: dict[str, Any]) -> None:
    """Raises ValueError if a plug-in's file changed since ``out``'s run recorded it.

    Its rows would mix two versions of the solver. Another version of a distribution it
    imports only warns, as for the packages of the run.
    """
    for source in sorted(set(old) & set(new)):
        then, now = old[source], new[source]
        if then.get("sha256") != now.get("sha256"):
            raise ValueError(
                f"--solver {source}: its file changed since {os.path.join(out, RUN)} recorded "
                f"it (sha256 {str(then.get('sha256'))[:12]} then, {str(now.get('sha256'))[:12]} "
                "now); its rows would mix two versions: restore it or use another --out"
            )
        if then.get("packages") != now.get("packages"):
            print(
                f"warning: the packages --solver {source} imports differ from "
                f"{os.path.join(out, RUN)}: {then.get('packages')} then, {now.get('packages')} now",
                file=sys.stderr,
            )


def _addition(entries: list[dict[str, Any]], invocations: int) -> dict[str, Any]:
    """What ``run.json``'s ``additions`` records of entries added after ``invocations``."""
    return {
        "entries": [{"task": e["task"], "label": e["label"]} for e in entries],
        "after_invocations": invocations,
    }


def _add_entries(out: str, old: dict[str, Any], record: dict[str, Any], added: list) -> None:
    """``run.json`` with the new experiment and the addition recorded (``additions``)."""
    step = _addition(added, len(old.get("invocations", [])))
    doc = {**old, "experiment": record["experiment"]}
    if "plugins" in record:
        doc["plugins"] = {**record["plugins"], **old.get("plugins", {})}
    write_json(os.path.join(out, RUN), {**doc, "additions": [*old.get("additions", []), step]})
    labels = sorted({e["label"] for e in added})
    print(f"adding {len(added)} entries ({', '.join(labels)}) to the run in {out}")


def _check_rows_fit(out: str, rows: list[Row], experiment: Experiment) -> None:
    """Raises ValueError unless every row is of a run and an epoch that ``experiment`` plans."""
    planned = set(experiment.runs())
    stray = [r for r in rows if r.run not in planned or r.epoch > experiment.epochs]
    if stray:
        r = stray[0]
        raise ValueError(
            f"{out}: its rows are not of this configuration ({r.task} {r.label} seed {r.seed} "
            f"epoch {r.epoch} is not planned); pass the options of the run that wrote them"
        )


_RUN_KEYS = ("task", "label", "solver", "seed", "job_wall_time")
"""The fields a published line holds once per run; every other field is an array over epochs."""
TIMING_DIGITS = 3
"""Decimals (milliseconds) of the timings (``wall_time``, ``job_wall_time``) in the published
rows; every other field is kept exactly."""


def _timing(value: Any) -> Any:
    return round(value, TIMING_DIGITS) if isinstance(value, float) else value


def _runs_of(lines: Any) -> dict[tuple[Any, ...], list[dict[str, Any]]]:
    runs: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for line in lines:
        doc = json.loads(line)
        runs.setdefault((doc["task"], doc["label"], doc["seed"]), []).append(doc)
    return runs


def _packed(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """One run's rows as one object: its run fields once, each other field over the epochs."""
    rows = sorted(rows, key=lambda r: r["epoch"])
    head = {k: _timing(rows[0][k]) for k in _RUN_KEYS if k in rows[0]}
    keys = [k for k in dict.fromkeys(k for r in rows for k in r) if k not in _RUN_KEYS]
    return {
        **head,
        **{k: [_timing(r.get(k)) if k == "wall_time" else r.get(k) for r in rows] for k in keys},
    }


def _unpacked(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """The rows of a published line (a run), or the line itself if it is one row (older files)."""
    if not isinstance(doc.get("epoch"), list):
        return [doc]
    head = {k: doc[k] for k in _RUN_KEYS if k in doc}
    keys = [k for k in doc if k not in _RUN_KEYS]
    return [
        {**{k: head[k] for k in ("task", "label", "solver", "seed") if k in head},
         **{k: doc[k][i] for k in keys if k != "extra" or doc[k][i] is not None},
         "job_wall_time": head.get("job_wall_time")}
        for i in range(len(doc["epoch"]))
    ]  # fmt: skip


def open_stage(out: str, experiment: Experiment, resume: bool) -> Results:
    """Creates or reopens a stage's directory (:func:`prepare_dir`); returns its results."""
    return Results(out, experiment, prepare_dir(out, experiment, resume))


def _key(row: Row) -> tuple[str, str, int, int]:
    return row.task, str(row.label), row.seed, row.epoch


class Results:
    """A stage's results in its directory: finished and failed runs; storing a job's outcome."""

    def __init__(self, out: str, experiment: Experiment, rows: list[Row]):
        self.out = out
        self.path = os.path.join(out, RESULTS)
        self.runs = set(experiment.runs())
        self.finished = finished(rows, experiment.epochs) & self.runs
        self.finished_at_start = len(self.finished)
        self._have = {_key(r) for r in rows}
        self.failures = [  # an earlier invocation's, until their runs are retried
            f for f in read_failures(out) if not set(f.runs()) <= self.finished
        ]

    def add(self, rows: list[Row]) -> int:
        """Appends the rows not stored yet (one write); returns how many runs became finished."""
        fresh = [r for r in rows if _key(r) not in self._have]
        append_rows(self.path, fresh)
        self._have.update(_key(r) for r in fresh)
        new = {r.run for r in rows} - self.finished
        self.finished |= new
        self._forget(new)
        return len(new)

    def fail(self, failure: Failure) -> None:
        """Records a failed job (replacing an earlier failure of its runs) in failed.jsonl."""
        self._forget(set(failure.runs()), write=False)
        self.failures.append(failure)
        write_failures(self.out, self.failures)

    def _forget(self, runs: set[Run], write: bool = True) -> None:
        """Drops the failures of any of ``runs`` (with ``write``, rewrites failed.jsonl then)."""
        kept = [f for f in self.failures if not runs & set(f.runs())]
        if len(kept) != len(self.failures):
            self.failures = kept
            if write:
                write_failures(self.out, kept)

    def failed_runs(self) -> int:
        """How many runs the recorded failures hold."""
        return len({run for f in self.failures for run in f.runs()})

    def status(self) -> str:
        """One line: how many of the runs are finished."""
        k, n = len(self.finished), len(self.runs)
        if k == 0:
            return f"{n} runs to go"
        if k == n:
            return f"all {n} runs finished already; rewriting the report and plots from the rows"
        retry = f" ({self.failed_runs()} failed before: retried)" * bool(self.failures)
        return f"{k} of {n} runs finished, running the rest{retry}"

    def record(self, wall_time: float) -> tuple[list[float], bool]:
        """This invocation's wall time into ``run.json`` (:func:`record_invocation`)."""
        return record_invocation(self.out, wall_time, self.finished_at_start, len(self.finished))

    def amend(self, wall_time: float) -> None:
        """Replaces the last recorded invocation's time (:func:`amend_invocation`)."""
        amend_invocation(self.out, wall_time)

    def kept(self) -> str:
        """Where the finished runs are, for the line printed on a stop."""
        if not os.path.exists(self.path) or os.path.getsize(self.path) == 0:
            return "no run had finished; nothing stored"
        return f"kept in {self.path}"


def publish(out: str) -> str:
    """Writes ``out/results.jsonl.gz`` from ``out/results.jsonl``; returns its path.

    One JSON line per run (in the order the runs were stored): its task, label, solver, seed and
    job wall time, then each record field as an array over its epochs (about a quarter smaller
    compressed than one line per row). Timings to the millisecond (:data:`TIMING_DIGITS`), every
    other value exactly. Atomically, with reproducible bytes (no file name or time in the gzip
    header).
    """
    path = os.path.join(out, PUBLISHED)
    with open(os.path.join(out, RESULTS), "rb") as f:
        runs = _runs_of(f)
    lines = (json.dumps(_packed(rows), separators=(",", ":")) + "\n" for rows in runs.values())
    text = "".join(lines)
    with atomic_open(path, "wb") as raw:
        with gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as z:
            z.write(text.encode())
    return path


def _unpublish(out: str) -> None:
    """``out/results.jsonl`` from ``out/results.jsonl.gz`` when only the latter is there."""
    with gzip.open(os.path.join(out, PUBLISHED), "rb") as z:
        docs = [row for line in z for row in _unpacked(json.loads(line))]
    text = "".join(json.dumps(d) + "\n" for d in docs).encode()
    with atomic_open(os.path.join(out, RESULTS), "wb") as f:
        f.write(text)
    print(
        f"unpacked {PUBLISHED} into {os.path.join(out, RESULTS)} ({len(docs)} rows, "
        f"{len(text) / 1e6:.0f} MB), the file runs append to; the report publishes it again",
        file=sys.stderr,
    )


def record_invocation(
    out: str, wall_time: float, finished_at_start: int, finished: int
) -> tuple[list[float], bool]:
    """Appends this invocation's wall time to ``out/run.json``.

    ``finished_at_start`` and ``finished``: the runs finished in ``out`` when this invocation
    opened it and now. ``run.json`` keeps the latter (``finished_runs``); more runs at the start
    than the last recorded invocation left means an invocation in between stored runs and was
    never recorded (killed before its end, e.g. by SIGKILL).

    Returns:
        Every recorded invocation's wall time (this one last), and whether invocations are
        missing from the record (a ``run.json`` written before it was kept, or one killed).
    """
    path = os.path.join(out, RUN)
    with open(path) as f:
        doc = json.load(f)
    missing = doc.get("earlier_invocations_unrecorded", "invocations" not in doc)
    left = doc.get("finished_runs", None if doc.get("invocations") else 0)
    if left is not None and finished_at_start > left:
        missing = True
    times = [*doc.get("invocations", []), round(wall_time, 3)]
    write_json(
        path,
        {
            **doc,
            "invocations": times,
            "earlier_invocations_unrecorded": missing,
            "finished_runs": finished,
        },
    )
    return times, missing


def amend_invocation(out: str, wall_time: float) -> None:
    """Replaces the last invocation's wall time in ``out/run.json`` with ``wall_time``.

    The time recorded before the report was written is the one its header states; this keeps
    the invocation's whole time, the report's writing included.
    """
    path = os.path.join(out, RUN)
    with open(path) as f:
        doc = json.load(f)
    write_json(path, {**doc, "invocations": [*doc["invocations"][:-1], round(wall_time, 3)]})


def _from_published(out: str, experiment: Experiment, record: dict[str, Any]) -> None:
    """``run.json`` for a directory holding only published rows (copied ``results.jsonl.gz``).

    The entries without rows there are recorded as added to them (``additions``).

    Raises:
        ValueError: a row of a run or epoch the experiment does not plan.
    """
    rows = read_rows(os.path.join(out, PUBLISHED))
    _check_rows_fit(out, rows, experiment)
    have = {(r.task, str(r.label)) for r in rows}
    added = [e for e in record["experiment"]["runs"] if (e["task"], e["label"]) not in have]
    doc = {**record, "invocations": [], "earlier_invocations_unrecorded": True}
    if rows and added:
        doc["additions"] = [_addition(added, 0)]
    write_json(os.path.join(out, RUN), doc)


def recorded_plugins(out: str, experiment: Experiment) -> dict[str, dict[str, Any]]:
    """The plug-ins' origins as ``out``'s ``run.json`` recorded them.

    Computed now for a plug-in it does not record (e.g. a directory without ``run.json``).
    """
    found = plugin_origins(e.source for e in experiment.entries)
    try:
        with open(os.path.join(out, RUN)) as f:
            recorded = json.load(f).get("plugins", {})
    except (OSError, ValueError):
        recorded = {}
    return {s: recorded.get(s, origin) for s, origin in found.items()}


def prepare_dir(out: str, experiment: Experiment, resume: bool) -> list[Row]:
    """Creates or reopens ``out``; returns the rows already there.

    With ``resume``, an experiment that adds entries to the recorded one (all else alike but
    :data:`NOT_IDENTITY`) continues it: ``run.json`` takes the new experiment and records the
    addition under ``additions``; the rows stay as they are.

    Raises:
        ValueError: ``out`` is a file, holds a run and ``resume`` is False, a different
            experiment, or published rows alone that it does not plan.
    """
    _check_dir(out)
    os.makedirs(out, exist_ok=True)
    run_path, results = os.path.join(out, RUN), os.path.join(out, RESULTS)
    record = {"experiment": experiment_json(experiment), "versions": versions()}
    origins = plugin_origins(e.source for e in experiment.entries)
    if origins:
        record["plugins"] = origins
    published = os.path.join(out, PUBLISHED)
    if resume and not os.path.exists(results) and os.path.exists(published):
        if not os.path.exists(run_path):  # published rows alone: they must fit the options
            _from_published(out, experiment, record)
        _unpublish(out)  # a published directory: its rows are the store
    if os.path.exists(run_path):
        if not resume:
            raise ValueError(
                f"{out} already holds a run ({RUN}); pass --resume to continue it, "
                "or choose another --out (existing results are never overwritten)"
            )
        with open(run_path) as f:
            old = json.load(f)
        added = _check_same(out, old, record)
        if added:
            _add_entries(out, old, record, added)
        elif set(record.get("plugins", {})) - set(old.get("plugins", {})):
            merged = {**record["plugins"], **old.get("plugins", {})}
            write_json(run_path, {**old, "plugins": merged})  # a run from before provenance
        return read_rows(results, repair=True)
    if os.path.exists(results) and os.path.getsize(results) > 0:
        raise ValueError(f"{out} holds {RESULTS} but no {RUN}; refusing to touch it")
    write_json(run_path, {**record, "invocations": [], "earlier_invocations_unrecorded": False})
    return []
