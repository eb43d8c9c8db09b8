"""Your solver next to the built-in ones: ``--solver MODULE:ATTRIBUTE`` and ``--set NAME=VALUE``.

Each plug-in solver is loaded and checked before anything runs (one line naming what is wrong,
exit 2), labelled by its ``name`` (with the ``--set`` values, e.g. ``ARS[alpha=0.02]``) and
added to the last stage of the preset on every task of that stage, with the stage's seeds,
epochs and CRN setting. Its entries record the import path (``run.json``), so ``--resume``
refuses a directory run with another; a worker loads the solver from that path.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.data.model import Entry, Experiment, Label
from ps_solvers.contracts import hyperparameters_of
from ps_solvers.plugins import load_solver, parse_setting, with_settings
from ps_solvers.registry import SOLVERS

__all__ = ["Plugin", "extend", "load", "resolve", "selected", "solver_of"]


@dataclasses.dataclass(frozen=True)
class Plugin:
    """A loaded plug-in solver: where it comes from, its label and its recorded params."""

    source: str
    label: Label
    hp: dict[str, Any]


def load(sources: Sequence[str], settings: Sequence[str]) -> tuple[Plugin, ...]:
    """The plug-ins of ``--solver`` (with ``--set`` applied), loaded and checked.

    Raises:
        ValueError: a source that does not load or is not a solver, a name that clashes with a
            built-in solver or another plug-in or cannot be written in a label
            (:meth:`.model.Label.check`), ``--set`` without ``--solver``, or settings a solver
            does not take (an unknown field, a value not of the field's type).
    """
    sets = tuple(parse_setting(s) for s in settings)
    if sets and not sources:
        raise ValueError("--set applies to --solver plug-ins; without one there is nothing to set")
    plugins: list[Plugin] = []
    for source in sources:
        solver = with_settings(load_solver(source), dict(sets))
        if solver.name in SOLVERS:
            raise ValueError(
                f"--solver {source}: its name {solver.name!r} is a built-in solver's; "
                f"rename it (built-in: {list(SOLVERS)})"
            )
        if any(p.label.solver == solver.name for p in plugins):
            raise ValueError(f"--solver {source}: two plug-ins are named {solver.name!r}")
        label = Label(solver.name, None, tuple((k, getattr(solver.params, k)) for k, _ in sets))
        try:
            label.check()
        except ValueError as err:
            raise ValueError(f"--solver {source}: {err}") from None
        plugins.append(Plugin(source, label, hyperparameters_of(solver)))
    return tuple(plugins)


def resolve(cfg: Config) -> tuple[Config, tuple[Plugin, ...], bool]:
    """The plug-ins of the options, the options the preset plans with, and ``only``.

    :func:`load` of ``--solver`` / ``--set``, then :func:`selected`: the one call the CLI
    makes (the last stage's experiment then takes them with :func:`extend`).

    Raises:
        ValueError: as :func:`load`.
    """
    plugins = load(cfg.solver, cfg.set_)
    planning, only = selected(cfg, plugins)
    return planning, plugins, only


def selected(cfg: Config, plugins: Sequence[Plugin]) -> tuple[Config, bool]:
    """The options the preset plans with, and whether ``--solvers`` names only plug-ins.

    ``--solvers`` may name plug-ins by their ``name``: they are taken out of the options the
    preset sees (which know only the built-in solvers). When it names nothing else, the preset
    plans as without ``--solvers`` and :func:`extend` then keeps only the plug-ins.
    """
    names = {p.label.solver for p in plugins}
    builtin = tuple(s for s in cfg.solvers if s not in names)
    only = bool(cfg.solvers) and not builtin
    return dataclasses.replace(cfg, solvers=builtin), only


def extend(exp: Experiment, plugins: Sequence[Plugin], only: bool = False) -> Experiment:
    """``exp`` with every plug-in added on each of its tasks (in the tasks' order).

    With ``only``, the plug-ins replace the experiment's entries.
    """
    if not plugins:
        return exp
    tasks = list(dict.fromkeys(e.task for e in exp.entries))
    added = [
        Entry(task, dataclasses.replace(p.label, crn=exp.crn), p.hp, p.source)
        for task in tasks
        for p in plugins
    ]
    return dataclasses.replace(exp, entries=(*(() if only else exp.entries), *added))


def solver_of(entry: Entry) -> Any:
    """The solver object of a plug-in entry (loaded from its source, its label's settings)."""
    assert entry.source is not None
    return with_settings(load_solver(entry.source), dict(entry.label.overrides))
