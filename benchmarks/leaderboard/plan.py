"""What a configuration runs: entries (task, label), runs (one seed of an entry) and jobs.

The plan is a pure function of the options and the hyperparameter table; its
:class:`Experiment` is what ``run.json`` records and ``--resume`` compares.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
from typing import Any

import ps_envs
from benchmarks.leaderboard import sweep
from benchmarks.leaderboard.config import CRN_SUFFIX, PRESETS, Config, Study
from ps_solvers.protocol import ITERATIONS_PER_EPOCH
from ps_solvers.registry import SOLVERS, default_hyperparameters


@dataclasses.dataclass(frozen=True)
class Entry:
    """One line of a task's ranking: a solver with its hyperparameters, run for every seed."""

    task: str
    """Gymnasium ID."""
    label: str
    """The solver plus its ablation overrides, e.g. ``ADMD-1[init_cov=0.5]``."""
    solver: str
    """Registry name of the solver."""
    hp: dict[str, Any]
    """All hyperparameters: registry defaults, then the table's cell, then the overrides."""


@dataclasses.dataclass(frozen=True)
class Run:
    """One seed of an entry: the unit that ``--resume`` and the progress bar count."""

    task: str
    label: str
    seed: int

    @classmethod
    def of(cls, row: dict[str, Any]) -> Run:
        """The run a result row belongs to."""
        return cls(row["task"], row["label"], row["seed"])


@dataclasses.dataclass(frozen=True)
class Job:
    """Seeds of one entry batched in one vector env: the unit of work of a worker."""

    entry: Entry
    seeds: tuple[int, ...]
    epochs: int
    episodes: int
    eval_episodes: int
    crn: bool = False
    """Train under common random numbers (:func:`ps_solvers.runner.optimize_many`)."""

    def runs(self) -> tuple[Run, ...]:
        """The runs this job computes."""
        return tuple(Run(self.entry.task, self.entry.label, s) for s in self.seeds)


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
    crn: bool = False
    """Training under common random numbers (``--crn``; its labels end in ``+CRN``)."""

    def record(self) -> dict[str, Any]:
        """The JSON form stored in ``run.json`` (the entries under the key ``runs``).

        ``crn`` is recorded only when set, so directories written before it existed resume.
        """
        doc = dataclasses.asdict(self)
        if not doc["crn"]:
            del doc["crn"]
        doc = {"preset": doc.pop("preset"), "runs": doc.pop("entries"), **doc}
        return json.loads(json.dumps(doc))

    def jobs(self) -> list[Job]:
        """The jobs, longest episodes first (stable: otherwise in entry order)."""
        per, crn = self.seeds_per_job, self.crn
        jobs = [
            Job(e, self.seeds[i : i + per], self.epochs, self.episodes, self.eval_episodes, crn)
            for e in self.entries
            for i in range(0, len(self.seeds), per)
        ]
        return sorted(jobs, key=lambda j: -ps_envs.TASKS[j.entry.task].horizon)

    def runs(self) -> list[Run]:
        """Every run, entry by entry."""
        return [Run(e.task, e.label, s) for e in self.entries for s in self.seeds]


def finished(rows: list[dict[str, Any]], epochs: int) -> set[Run]:
    """The runs that have a row for every epoch 1..``epochs``."""
    seen: dict[Run, set[int]] = {}
    for r in rows:
        seen.setdefault(Run.of(r), set()).add(r["epoch"])
    return {run for run, got in seen.items() if got >= set(range(1, epochs + 1))}


def task_id(name: str) -> str:
    """The full ID of a task given by its ID or short name (``LQR3``)."""
    full = name if name.startswith("ps_envs/") else f"ps_envs/{name}-v0"
    if full not in ps_envs.TASKS:
        raise ValueError(f"unknown task {name!r}; allowed: {[t[8:-3] for t in ps_envs.TASKS]}")
    return full


def label(solver: str, overrides: dict[str, Any], crn: bool = False) -> str:
    """The solver name, its overrides in brackets if there are any, and ``+CRN`` with ``crn``."""
    suffix = CRN_SUFFIX if crn else ""
    if not overrides:
        return solver + suffix
    text = ",".join(f"{k}={'never' if v is None else f'{v:g}'}" for k, v in overrides.items())
    return f"{solver}[{text}]{suffix}"


def _budget(cfg: Config, table: dict[str, Any]) -> tuple[str, int, int, tuple[Study, ...]]:
    """Preset name, default seeds and epochs, and the studies of the configuration."""
    if cfg.sweep:
        return "sweep", cfg.sweep_seeds, cfg.sweep_epochs, sweep.studies(table)
    if cfg.preset not in PRESETS:
        raise ValueError(f"unknown preset {cfg.preset!r}; allowed: {list(PRESETS)}")
    p = PRESETS[cfg.preset]
    return cfg.preset, p.seeds, p.epochs, p.studies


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


def _entries(cfg: Config, table: dict[str, Any], studies: tuple[Study, ...]) -> tuple[Entry, ...]:
    """The entries of the studies, restricted to ``--tasks`` and ``--solvers``."""
    tasks, solvers = selection(cfg)
    entries = []
    for st in studies:
        for task, solver in itertools.product(st.tasks, st.solvers):
            if task not in tasks or solver not in solvers:
                continue
            cell = table["tasks"].get(task, {}).get(solver)
            if cell is None:
                raise ValueError(f"{cfg.config} has no entry for {solver} on {task}")
            for combo in itertools.product(*st.grid.values()):
                over = dict(zip(st.grid, combo, strict=True))
                hp = {**default_hyperparameters(solver), **cell["values"], **over}
                entries.append(Entry(task, label(solver, over, cfg.crn), solver, hp))
    if not entries:
        raise ValueError("no runs selected (check --tasks / --solvers against the preset)")
    return tuple(entries)


def plan(cfg: Config, table: dict[str, Any]) -> Experiment:
    """The experiment of a configuration (its jobs: :meth:`Experiment.jobs`).

    Raises:
        ValueError: unknown task, solver or preset, a missing table cell, a budget below 1, or
            no runs at all.
    """
    if cfg.preset == "crn":
        from benchmarks.leaderboard import crn  # imports .tune, which imports this module

        preset, seeds, epochs = "crn", crn.SEEDS, crn.EPOCHS
        entries = crn.entries(cfg, table)
    else:
        preset, seeds, epochs, studies = _budget(cfg, table)
        entries = _entries(cfg, table, studies)
    seeds = seeds if cfg.seeds is None else cfg.seeds
    epochs = epochs if cfg.epochs is None else cfg.epochs
    per_job = seeds if cfg.seeds_per_job is None else cfg.seeds_per_job
    checks = [("seeds", seeds), ("epochs", epochs), ("seeds_per_job", per_job)]
    checks += [("episodes", cfg.episodes), ("eval_episodes", cfg.eval_episodes), ("jobs", cfg.jobs)]
    for name, value in checks:
        if value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}")
    return Experiment(
        preset=preset,
        entries=entries,
        seeds=tuple(range(seeds)),
        epochs=epochs,
        seeds_per_job=per_job,
        episodes=cfg.episodes,
        eval_episodes=cfg.eval_episodes,
        crn=cfg.crn or preset == "crn",
    )
