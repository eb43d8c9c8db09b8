"""The options of the leaderboard: one frozen dataclass, parsed by tyro."""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import tyro

from ps_solvers.protocol import EPISODES_PER_ITERATION

TABLE = str(Path(__file__).resolve().parents[2] / "hyperparameters.json")
"""The hyperparameter table, ``benchmarks/hyperparameters.json``."""
PROG = "python -m benchmarks.leaderboard"


def _shown(default: str, metavar: str) -> Any:
    """The default as --help shows it, for a field whose None or () stands for that default."""
    return tyro.conf.arg(metavar=metavar, help_behavior_hint=f"(default: {default})")


Names = Annotated[tuple[str, ...], _shown("the preset's", "NAME [NAME ...]")]
FromPreset = Annotated[int | None, _shown("the preset's", "INT")]
Sources = Annotated[
    tuple[str, ...], tyro.conf.UseAppendAction, tyro.conf.arg(metavar="MODULE:ATTRIBUTE")
]
Settings = Annotated[
    tuple[str, ...], tyro.conf.UseAppendAction, tyro.conf.arg(name="set", metavar="NAME=VALUE")
]


@dataclasses.dataclass(frozen=True)
class Config:
    """Leaderboard: every solver on every task over many seeds; tables, claims and plots."""

    out: str
    """Output directory (results.jsonl, run.json, leaderboard.md, PNGs)."""
    preset: str = "quick"
    """Which runs: quick, full, ablation-cov, ablation-eta, ablation-v, ablation-restart,
    ablation-gamma, tuned (tune every solver and reading on tuning seeds, then compare), crn (the
    tuned values under common random numbers)."""
    tasks: Names = ()
    """Only these tasks (IDs or short names such as LQR3)."""
    solvers: Names = ()
    """Only these solvers (DMD ADMD-1 ADMD-2 REPS PGPE CMA-ES, or a --solver plug-in's name;
    naming only plug-ins runs only them)."""
    solver: Sources = ()
    """Add your solver (repeatable): a solver object or zero-argument factory, from an importable
    module or a .py file (e.g. docs/examples/ars.py:ARS); labelled by its name, run on the last
    stage's tasks, seeds and epochs (docs/extending.md)."""
    set_: Settings = ()
    """A hyperparameter of the --solver plug-ins (repeatable; their params must be a dataclass;
    the value a Python literal); it appears in their label, e.g. ARS[alpha=0.02]."""
    seeds: FromPreset = None
    """Number of seeds per (task, label), seeds FIRST..FIRST+N-1 (tuned: of the final stage)."""
    policy: Literal["fourier", "rbf", "mlp"] = "fourier"
    """The policy class of every run: the source's (fourier: Fourier features, identity on
    Segway and LQR) or ours, rbf (Gaussian RBF features) or mlp (a tanh network, 8 hidden
    units) (ps_solvers.protocol.policy_for; part of the numbers)."""
    first_seed: int = 0
    """The first seed of the final stage (e.g. 100 for the confirmation seed set 100..124)."""
    epochs: FromPreset = None
    """Epochs per run (tuned: of the final stage)."""
    tune_seeds: int = 5
    """Tuned preset: seeds per grid point of the tuning stage, 1000..1000+N-1."""
    tune_epochs: int = 30
    """Tuned preset: epochs per run of the tuning stage."""
    keep_tuning: bool = False
    """Tuned preset: skip the two tuning stages and run the final stage on the choices already
    in the table's tuned section (e.g. to rerun the comparison with new code)."""
    seeds_per_job: Annotated[int | None, _shown("all seeds", "INT")] = None
    """Seeds batched in one vector env per job (not part of the numbers: each run is seeded on
    its own, so --resume may change it)."""
    episodes: int = EPISODES_PER_ITERATION
    """Episodes per iteration (the protocol's 100 by default; part of the numbers)."""
    eval_episodes: int = EPISODES_PER_ITERATION
    """Episodes of each of the two evaluations per epoch (the protocol's 100 by default; part
    of the numbers)."""
    jobs: int = os.cpu_count() or 1
    """Local worker processes (1: run in this process)."""
    scheduler: Annotated[str | None, _shown("none: local processes", "ADDRESS")] = None
    """Address of a Dask distributed scheduler, e.g. tcp://host:8786 (replaces --jobs)."""
    resume: bool = False
    """Continue the run in --out: skip its finished runs (all finished: only rewrite the report)."""
    sweep: bool = False
    """Sweep the table cells not from the thesis (REPS, PGPE); the table with the choice goes
    to --out (hyperparameters.json), with the command that applies it."""
    sweep_seeds: int = 3
    """Seeds per grid value of --sweep."""
    sweep_epochs: int = 20
    """Epochs per run of --sweep."""
    crn: Annotated[int, _shown("0: off", "[M]")] = 0
    """Train under common random numbers (evaluations stay independent): --crn, per iteration
    each seed's population shares its start state and noise (labels CMA-ES+CRN); --crn M (M >= 2
    dividing --episodes), episodes // M candidates each rolled out on the same M starts and told
    the mean of its M returns (labels CMA-ES+CRN4). The crn preset sets --crn."""
    compare: Annotated[str | None, _shown("none", "DIR")] = None
    """A leaderboard directory whose rows the report compares with (not part of the numbers):
    for the tuned preset, the full preset's (the claims' thesis-table reading); for the crn
    preset, the tuned preset's (each label with and without CRN)."""
    confirm: Annotated[str | None, _shown("none", "DIR")] = None
    """A leaderboard directory of the same runs on another seed set (e.g. ``--first-seed
    100``): the claims are tested on both, and a verdict is confirmed where both agree (not
    part of the numbers)."""
    config: str = TABLE
    """The hyperparameter table (JSON)."""
    quiet: bool = False
    """No progress bar."""
    traceback: bool = False
    """Print the traceback of an error: of a refused --solver, and of each failed run (its
    worker's) as it fails (not part of the numbers)."""


def _bare_crn(argv: Sequence[str]) -> list[str]:
    """``argv`` with a bare ``--crn`` (no number after it) written ``--crn 1``."""
    out = list(argv)
    for i in reversed(range(len(out))):
        if out[i] == "--crn" and (i + 1 == len(out) or out[i + 1].startswith("-")):
            out.insert(i + 1, "1")
    return out


def parse(argv: Sequence[str] | None) -> Config:
    """A :class:`Config` from command-line arguments (exits 0 after --help, 2 on bad syntax).

    ``--crn`` alone is ``--crn 1`` (one shared start).
    """
    args = _bare_crn(sys.argv[1:] if argv is None else argv)
    return tyro.cli(Config, args=args, prog=PROG, config=(tyro.conf.FlagCreatePairsOff,))
