"""What a preset is: its stages, what it writes back, its report sections, what it refuses.

A :class:`Preset` is a strategy object; :mod:`benchmarks.leaderboard.run.cli` loops over its
:meth:`Preset.stages`. A stage plans an :class:`.model.Experiment` from the :class:`Context`
(the options, the hyperparameter table and every earlier stage's rows), the caller runs it, and
the stage's optional ``after`` returns what to write (files in ``--out``, a new table): the
preset itself writes nothing.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import ps_envs
from benchmarks.leaderboard.analysis.readings import Reading
from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.data.model import Entry, Experiment, Row, check_budgets, task_id
from benchmarks.leaderboard.data.table import Table
from ps_solvers.protocol import EPISODES_PER_ITERATION
from ps_solvers.registry import SOLVERS
from ps_solvers.runner import crn_starts


@dataclasses.dataclass
class Context:
    """What a stage plans from: the options, the current table and the earlier stages' rows."""

    cfg: Config
    table: Table
    rows: list[Row] = dataclasses.field(default_factory=list)


@dataclasses.dataclass(frozen=True)
class Output:
    """What a stage asks the caller to write after its runs."""

    files: dict[str, Any] = dataclasses.field(default_factory=dict)
    """Path relative to ``--out`` -> its text (a str) or a JSON document (anything else)."""
    table: Table | None = None
    """The hyperparameter table to write (None: unchanged)."""
    note: str = ""
    """A line to print (e.g. how to apply a choice written to ``--out``)."""


@dataclasses.dataclass(frozen=True)
class Stage:
    """One leaderboard directory of a preset (``subdir`` of ``--out``; "" is ``--out``)."""

    name: str
    subdir: str
    plan: Callable[[Context], Experiment]
    after: Callable[[Context, list[Row]], Output] | None = None


@dataclasses.dataclass(frozen=True)
class ReportSpec:
    """The sections of a preset's report after the task tables."""

    readings: tuple[Reading, ...] | None = None
    """The claims under these readings (None: on the plain labels)."""
    crn_comparison: bool = False
    """The section with and without common random numbers (``--compare``: the tuned run)."""
    note: str = ""
    """A paragraph before the claims."""


class Preset(abc.ABC):
    """A named way to run the leaderboard."""

    name: str
    summary: str
    """One line for ``--help`` and for the list of presets."""

    refuses: tuple[tuple[str, str], ...] = (
        ("keep_tuning", "--keep-tuning applies to --preset tuned only"),
    )
    """(boolean option of :class:`.config.Config`, the error when it is set): what this preset
    refuses."""

    def check(self, cfg: Config) -> None:
        """Raises ValueError for an option this preset refuses (:attr:`refuses`)."""
        for option, error in self.refuses:
            if getattr(cfg, option):
                raise ValueError(error)

    @abc.abstractmethod
    def stages(self, cfg: Config) -> tuple[Stage, ...]:
        """The stages in order; the last one's directory is ``--out`` and holds the report."""

    def report(self, cfg: Config) -> ReportSpec:
        """The report's sections (claims on plain labels by default)."""
        return ReportSpec()

    def title(self, cfg: Config) -> str:
        """How the report names the run: the preset, or "custom, from preset ..." and how."""
        changed = [
            option
            for option, on in (
                ("--tasks", bool(cfg.tasks)),
                ("--solvers", bool(cfg.solvers)),
                ("--seeds", cfg.seeds is not None),
                ("--first-seed", cfg.first_seed != 0),
                ("--policy", cfg.policy != "fourier"),
                ("--epochs", cfg.epochs is not None),
                ("--episodes", cfg.episodes != EPISODES_PER_ITERATION),
                ("--eval-episodes", cfg.eval_episodes != EPISODES_PER_ITERATION),
            )
            if on
        ]
        if not changed:
            return f"preset `{self.name}`"
        return f"custom, from preset `{self.name}` ({', '.join(changed)})"


def selection(cfg: Config) -> tuple[set[str], set[str]]:
    """The tasks (full IDs) and solvers that ``--tasks`` and ``--solvers`` keep.

    Raises:
        ValueError: an unknown task or solver.
    """
    tasks = {task_id(t) for t in cfg.tasks} or set(ps_envs.TASKS)
    for s in cfg.solvers:
        if s not in SOLVERS:
            raise ValueError(f"unknown solver {s!r}; allowed: {list(SOLVERS)}")
    return tasks, set(cfg.solvers or SOLVERS)


def experiment(
    name: str,
    cfg: Config,
    entries: Sequence[Entry],
    seeds: tuple[int, ...],
    epochs: int,
    crn: bool | int = False,
) -> Experiment:
    """The experiment of a stage; every budget checked here (the one home of the checks).

    Raises:
        ValueError: a budget below 1, no entries, or a ``crn`` of shared starts that does
            not divide the episodes per iteration.
    """
    per_job = len(seeds) if cfg.seeds_per_job is None else cfg.seeds_per_job
    check_budgets(seeds=len(seeds), epochs=epochs, seeds_per_job=per_job)
    check_budgets(episodes=cfg.episodes, eval_episodes=cfg.eval_episodes, jobs=cfg.jobs)
    if not entries:
        raise ValueError("no runs selected (check --tasks / --solvers against the preset)")
    try:
        crn = crn_starts(crn, cfg.episodes)
        for e in entries:
            crn_starts(e.label.crn, cfg.episodes)
    except ValueError as err:
        raise ValueError(f"--crn: {err}") from None
    return Experiment(
        preset=name,
        entries=tuple(entries),
        seeds=seeds,
        epochs=epochs,
        seeds_per_job=min(per_job, len(seeds)),
        episodes=cfg.episodes,
        eval_episodes=cfg.eval_episodes,
        crn=crn,
        policy=cfg.policy,
    )


def final_budget(cfg: Config, seeds: int, epochs: int) -> tuple[tuple[int, ...], int]:
    """Seeds F..F+N-1 and epochs (the preset's unless ``--seeds``, ``--first-seed``, ``--epochs``).

    Raises:
        ValueError: either budget below 1, or a negative first seed.
    """
    n = seeds if cfg.seeds is None else cfg.seeds
    epochs = epochs if cfg.epochs is None else cfg.epochs
    check_budgets(seeds=n, epochs=epochs)
    if cfg.first_seed < 0:
        raise ValueError(f"--first-seed must be >= 0, got {cfg.first_seed}")
    return tuple(range(cfg.first_seed, cfg.first_seed + n)), epochs
