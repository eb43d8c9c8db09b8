"""The leaderboard's data: labels, entries, runs, jobs, experiments and result rows.

The bottom layer: it imports no other module of this package.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from collections.abc import Mapping
from typing import Any

import ps_envs
from ps_solvers.protocol import ITERATIONS_PER_EPOCH
from ps_solvers.runner import EpochRecord

CRN_SUFFIX = "+CRN"
"""Ends the label of every entry trained under common random numbers (``+CRN4``: on 4 shared
starts per iteration, :func:`ps_solvers.runner.optimize_many`'s ``crn=4``)."""
NEVER = "never"
"""How a label writes the value None (e.g. ADMD's ``restart=never``)."""
_LABEL = re.compile(
    r"(?P<solver>[^\[\]|]+?)(\[(?P<items>[^\[\]]*)\])?(?P<crn>\+CRN(?P<m>[2-9]|[1-9]\d+)?)?"
)
_CRN_END = re.compile(r"\+CRN\d*$")
NAME_FORBIDS = ("[", "]", "|")
"""Characters a solver's name may not hold: ``[`` and ``]`` delimit a label's items, ``|`` a
Markdown table's cells (anything else, a comma included, is fine: ``1,lambda-ES``)."""


def value_text(v: Any) -> str:
    return NEVER if v is None else v if isinstance(v, str) else f"{v:g}"


def _parse_value(text: str) -> Any:
    if text == NEVER:
        return None
    try:
        return float(text)
    except ValueError:
        return text


def _writable(value: Any) -> bool:
    """Whether a label writes ``value`` as text that reads back as the same text."""
    try:
        text = value_text(value)
    except (TypeError, ValueError):  # e.g. a tuple: no :g format
        return False
    return not any(c in text for c in ",[]=|") and value_text(_parse_value(text)) == text


@functools.total_ordering
@dataclasses.dataclass(frozen=True)
class Label:
    """What a result row's label names: a solver, a reading of it, overrides, CRN training.

    Written ``SOLVER[READING,KEY=VALUE,...]+CRN``, each part optional but the solver: ``DMD``,
    ``DMD[rank]``, ``ADMD-1[init_cov=0.5]``, ``DMD[rank,eta=0.5,covariance=diagonal]``,
    ``CMA-ES+CRN``, ``CMA-ES+CRN4`` (4 shared starts). Numbers print with ``:g`` and None as
    ``never``.
    """

    solver: str
    reading: str | None = None
    """``full``, ``diagonal``, ``rank`` (the tuned preset's readings of the source), or None."""
    overrides: tuple[tuple[str, Any], ...] = ()
    """Hyperparameters set by the label's grid point, in order."""
    crn: int = 0
    """Shared starts of common random numbers in training: 0 (False) none, 1 (True) one,
    m >= 2 each candidate on m (``ps_solvers.runner.optimize_many``'s ``crn``)."""

    @classmethod
    def of(
        cls,
        solver: str,
        reading: str | None = None,
        overrides: Mapping[str, Any] | None = None,
        crn: bool | int = False,
    ) -> Label:
        """A label from an overrides mapping (kept in its order)."""
        return cls(solver, reading or None, tuple((overrides or {}).items()), crn)

    def __str__(self) -> str:
        items = ([self.reading] if self.reading else []) + [
            f"{k}={value_text(v)}" for k, v in self.overrides
        ]
        text = f"{self.solver}[{','.join(items)}]" if items else self.solver
        return text + (CRN_SUFFIX if self.crn else "") + (f"{int(self.crn)}" * (self.crn > 1))

    @classmethod
    def parse(cls, text: str) -> Label:
        """The label that ``str`` writes as ``text``.

        Raises:
            ValueError: ``text`` is not of the form ``SOLVER[READING,KEY=VALUE,...]+CRN``.
        """
        m = _LABEL.fullmatch(text)
        if m is None:
            raise ValueError(f"not a leaderboard label: {text!r} (SOLVER[READING,KEY=VALUE]+CRN)")
        items = m["items"].split(",") if m["items"] else []
        reading = items.pop(0) if items and "=" not in items[0] else None
        pairs = [item.partition("=") for item in items]
        if any(not sep or not key for key, sep, _ in pairs):
            raise ValueError(f"not a leaderboard label: {text!r} (an item without KEY=VALUE)")
        overrides = tuple((key, _parse_value(value)) for key, _, value in pairs)
        crn = 0 if m["crn"] is None else 1 if m["m"] is None else int(m["m"])
        return cls(m["solver"], reading, overrides, crn)

    def check(self) -> None:
        """Raises ValueError unless ``str`` writes this label so that :meth:`parse` reads it back.

        Checked for every plug-in's label before any run: its name holds none of
        :data:`NAME_FORBIDS`, does not end in ``+CRN`` and has no surrounding blanks; each
        ``--set`` value writes as text without ``,``, ``[``, ``]`` or ``=`` that reads back as
        itself.
        """
        name = self.solver
        bad = [c for c in NAME_FORBIDS if c in name]
        crn_end = _CRN_END.search(name) is not None
        if bad or name != name.strip() or crn_end or not name.isprintable():
            why = f"it holds {' '.join(bad)}" if bad else "blanks or control characters"
            why = f"it ends in {CRN_SUFFIX} or {CRN_SUFFIX}M" if crn_end else why
            raise ValueError(
                f"the solver name {name!r} cannot be a leaderboard label ({why}); a name may "
                f"hold any printable character but {' '.join(NAME_FORBIDS)} and may not end in "
                f"{CRN_SUFFIX} or {CRN_SUFFIX}M: rename it"
            )
        for key, value in self.overrides:
            if not _writable(value):
                raise ValueError(
                    f"the value {value!r} of {key} cannot be written in the label "
                    f"{name}[...]: label values are numbers, None or text without , [ ] = |"
                )
        if str(Label.parse(str(self))) != str(self):  # pragma: no cover (the checks above)
            raise ValueError(f"the label {str(self)!r} does not read back")

    def __lt__(self, other: object) -> bool:
        if not isinstance(other, Label):
            return NotImplemented
        return str(self) < str(other)

    @property
    def plain(self) -> bool:
        """Only a solver name: no reading, overrides or CRN (the source's own labels)."""
        return self.reading is None and not self.overrides and not self.crn

    def without_crn(self) -> Label:
        """The same label trained without common random numbers."""
        return dataclasses.replace(self, crn=0)


def task_id(name: str) -> str:
    """The full ID of a benchmark task given by its ID or short name (``LQR3``).

    Raises:
        ValueError: not a task of :data:`ps_envs.TASKS`.
    """
    full = name if name.startswith("ps_envs/") else f"ps_envs/{name}-v0"
    if full not in ps_envs.TASKS:
        allowed = [ps_envs.short_name(t) for t in ps_envs.TASKS]
        raise ValueError(f"unknown task {name!r}; allowed: {allowed}")
    return full


def task_title(task: str) -> str:
    """How reports and file names write a task: ``ps_envs/LQR3-v0`` -> ``LQR3-v0``."""
    return task.removeprefix("ps_envs/")


def has_exact_optimum(task: str) -> bool:
    """Whether ``task``'s envs carry the exact optimum (:attr:`ps_envs.TaskInfo.exact_optimum`)."""
    info = ps_envs.task_info(task)
    return info is not None and info.exact_optimum


@dataclasses.dataclass(frozen=True)
class Entry:
    """One line of a task's ranking: a solver with its hyperparameters, run for every seed."""

    task: str
    """Gymnasium ID."""
    label: Label
    hp: dict[str, Any]
    """All hyperparameters: registry defaults, then the table's cell, then the overrides (a
    plug-in solver: its params as recorded)."""
    source: str | None = None
    """A plug-in solver's ``MODULE:ATTRIBUTE`` (:mod:`.plugins`); None: the registry's."""

    @property
    def solver(self) -> str:
        """Registry name of the solver (a plug-in: its ``name``)."""
        return self.label.solver


@dataclasses.dataclass(frozen=True)
class Run:
    """One seed of an entry: the unit that ``--resume`` and the progress bar count."""

    task: str
    label: Label
    seed: int


@dataclasses.dataclass(frozen=True)
class Job:
    """Seeds of one entry batched in one vector env: the unit of work of a worker."""

    entry: Entry
    seeds: tuple[int, ...]
    epochs: int
    episodes: int
    eval_episodes: int
    crn: int = 0
    """Shared starts of common random numbers (:func:`ps_solvers.runner.optimize_many`)."""
    policy: str = "fourier"
    """The policy class (:data:`ps_solvers.protocol.POLICIES`)."""

    def runs(self) -> tuple[Run, ...]:
        """The runs this job computes."""
        return tuple(Run(self.entry.task, self.entry.label, s) for s in self.seeds)


@dataclasses.dataclass(frozen=True)
class Failure:
    """A job that raised instead of returning rows: its runs stay unfinished (``--resume``)."""

    task: str
    label: Label
    seeds: tuple[int, ...]
    epoch: int | None
    """The 1-based epoch it raised in (1 also for an error before the first, e.g. in ``init``);
    None: not known."""
    error: str
    """``ErrorType: message``."""
    traceback: str = ""
    """The formatted traceback, as the worker saw it."""

    def runs(self) -> tuple[Run, ...]:
        """The runs of the failed job."""
        return tuple(Run(self.task, self.label, s) for s in self.seeds)


@dataclasses.dataclass(frozen=True)
class Experiment:
    """Everything that determines the numbers of a leaderboard directory."""

    preset: str
    entries: tuple[Entry, ...]
    seeds: tuple[int, ...]
    epochs: int
    seeds_per_job: int
    episodes: int
    eval_episodes: int
    iterations_per_epoch: int = ITERATIONS_PER_EPOCH
    """Recorded from :data:`ps_solvers.protocol.ITERATIONS_PER_EPOCH` (the runner's default)."""
    crn: int = 0
    """Shared starts of common random numbers in training (0 none; its labels end in ``+CRN``,
    or ``+CRN4`` for 4 starts)."""
    policy: str = "fourier"
    """The policy class of every run (:data:`ps_solvers.protocol.POLICIES`; ``"fourier"``: the
    source's, :func:`ps_solvers.protocol.default_policy`)."""

    def jobs(self) -> list[Job]:
        """The jobs, longest episodes first (stable: otherwise in entry order).

        A job trains with its label's CRN (``+CRN4``: 4 shared starts); every preset but
        ``crn-starts`` gives all its labels the experiment's.
        """
        per, budget = self.seeds_per_job, (self.episodes, self.eval_episodes)
        jobs = [
            Job(e, self.seeds[i : i + per], self.epochs, *budget, e.label.crn, self.policy)
            for e in self.entries
            for i in range(0, len(self.seeds), per)
        ]
        return sorted(jobs, key=lambda j: -ps_envs.TASKS[j.entry.task].horizon)

    def runs(self) -> list[Run]:
        """Every run, entry by entry."""
        return [Run(e.task, e.label, s) for e in self.entries for s in self.seeds]


@dataclasses.dataclass(frozen=True)
class Row:
    """One result row: a run's record of one epoch (:class:`ps_solvers.runner.EpochRecord`)."""

    task: str
    label: Label
    seed: int
    record: EpochRecord
    job_wall_time: float
    """Seconds the row's whole job took."""

    @property
    def solver(self) -> str:
        """Registry name of the solver."""
        return self.label.solver

    @property
    def epoch(self) -> int:
        """1-based epoch number of the record."""
        return self.record.epoch

    @property
    def run(self) -> Run:
        """The run this row belongs to."""
        return Run(self.task, self.label, self.seed)


def finished(rows: list[Row], epochs: int) -> set[Run]:
    """The runs that have a row for every epoch 1..``epochs``."""
    seen: dict[Run, set[int]] = {}
    for r in rows:
        seen.setdefault(r.run, set()).add(r.epoch)
    return {run for run, got in seen.items() if got >= set(range(1, epochs + 1))}


def check_budgets(**budgets: int) -> None:
    """Raises ValueError naming the first budget below 1 (``seeds=0`` -> "seeds must be >= 1")."""
    for name, value in budgets.items():
        if value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}")
