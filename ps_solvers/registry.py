"""Solvers by name, with strict hyperparameter handling (for the runner and the CLI).

``make_solver("REPS", epsilon=0.5)`` builds a solver; unknown names raise ``ValueError`` and
unknown hyperparameters ``TypeError`` (both list what is allowed), never warn-and-ignore. Bad
values raise the ``ValueError`` of the Params dataclass.

Per-name defaults are the source's protocol: DMD eta 0.1; ADMD-1 eta 0.1, v 3, gamma 1,
restart 30 epochs; ADMD-2 eta 0.1, v 3, gamma 1, no restart; REPS epsilon 0.5; PGPE eta 0.1;
all with init_cov 0.05. They are the Params dataclasses' defaults (so ``ADMD()`` is ADMD-1),
except ADMD-2's ``restart=None``. The ADMD variant is fixed by the name ("ADMD-1" Gaussian,
"ADMD-2" mixture) and is not a settable hyperparameter.

CMA-ES also takes pycma's options, as ``make_solver("CMA-ES", options={"CMA_diagonal": True})``
or, in :func:`parse_assignments` (the CLI's ``--set``), one at a time as ``cma.CMA_diagonal=True``
(see :mod:`ps_solvers.cmaes_options`).

Each hyperparameter's meaning is documented once, in the ``Attributes:`` section of its Params
docstring; :func:`hyperparameter_docs` reads it from there (for ``ps-solve --help``).
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import inspect
import re
import types
import typing
from collections.abc import Callable
from typing import Any

from ps_solvers.admd import ADMD
from ps_solvers.admd import NAMES as ADMD_NAMES
from ps_solvers.assignments import split as split_assignment
from ps_solvers.base import AskTell, Solver
from ps_solvers.cmaes import CMAES
from ps_solvers.cmaes_options import check_options, parse_option
from ps_solvers.dmd import DMD
from ps_solvers.pgpe import PGPE
from ps_solvers.reps import REPS


@dataclasses.dataclass(frozen=True)
class _Spec:
    """How to build one named solver: its class, and the fields fixed or defaulted by the name."""

    solver: type[AskTell[Any, Any]]
    fixed: dict[str, Any] = dataclasses.field(default_factory=dict)
    defaults: dict[str, Any] = dataclasses.field(default_factory=dict)
    option_prefix: str | None = None
    """``PREFIX.NAME=VALUE`` assignments set pycma's ``options[NAME]`` (CMA-ES: ``cma``)."""

    @property
    def params(self) -> type:
        """The solver's Params dataclass."""
        return self.solver.algorithm.params


_ADMD_VARIANT = {name: variant for variant, name in ADMD_NAMES.items()}
"""ADMD's ``variant`` by solver name (:data:`ps_solvers.admd.NAMES` reversed)."""

_SPECS: dict[str, _Spec] = {
    "DMD": _Spec(DMD),
    "ADMD-1": _Spec(ADMD, {"variant": _ADMD_VARIANT["ADMD-1"]}),
    "ADMD-2": _Spec(ADMD, {"variant": _ADMD_VARIANT["ADMD-2"]}, {"restart": None}),
    "REPS": _Spec(REPS),
    "PGPE": _Spec(PGPE),
    "CMA-ES": _Spec(CMAES, option_prefix="cma"),
}


def did_you_mean(name: str, names: list[str] | tuple[str, ...]) -> str:
    """``" (did you mean 'DMD'?)"`` for a near miss of ``names`` (case first, then spelling)."""
    lowered = {n.lower(): n for n in names}
    close = difflib.get_close_matches(name.lower(), list(lowered), n=1, cutoff=0.6)
    return f" (did you mean {lowered[close[0]]!r}?)" if close else ""


def _spec(name: str) -> _Spec:
    if name not in _SPECS:
        hint = did_you_mean(name, tuple(_SPECS))
        raise ValueError(f"unknown solver {name!r}{hint}; allowed: {', '.join(_SPECS)}")
    return _SPECS[name]


def hyperparameter_types(name: str) -> dict[str, Any]:
    """Settable hyperparameters of solver ``name`` and their annotated types.

    Types are the Params annotations (``float``, ``int``, ``bool``, ``str``, or unions such as
    ``int | None``); :func:`parse_hyperparameter` turns a string into a value of that type.
    """
    spec = _spec(name)
    hints = typing.get_type_hints(spec.params)
    return {
        f.name: hints[f.name] for f in dataclasses.fields(spec.params) if f.name not in spec.fixed
    }


def default_hyperparameters(name: str) -> dict[str, Any]:
    """Default value of every settable hyperparameter of solver ``name``."""
    spec = _spec(name)
    base = {f.name: getattr(spec.params(), f.name) for f in dataclasses.fields(spec.params)}
    merged = {**base, **spec.defaults}
    return {k: v for k, v in merged.items() if k not in spec.fixed}


def make_solver(name: str, **hyperparameters: Any) -> Solver:
    """Builds solver ``name`` ("DMD", "ADMD-1", "ADMD-2", "REPS", "PGPE", "CMA-ES").

    Raises:
        ValueError: Unknown name (lists the allowed ones) or an out-of-range value.
        TypeError: Unknown hyperparameter (lists the allowed fields).
    """
    spec = _spec(name)
    allowed = hyperparameter_types(name)
    unknown = sorted(set(hyperparameters) - set(allowed))
    if unknown:
        raise TypeError(
            f"unknown hyperparameter(s) {unknown} for {name}; allowed: {', '.join(allowed)}"
        )
    params = spec.params(**{**spec.defaults, **hyperparameters, **spec.fixed})
    return spec.solver(params)


def hyperparameter_docs(name: str) -> dict[str, str]:
    """Meaning of each settable hyperparameter of solver ``name``, from its Params docstring.

    The text of the field's entry in the ``Attributes:`` section (Google style, continuation
    lines joined), markup included; a field without an entry is missing from the result.
    """
    doc = inspect.getdoc(_spec(name).params) or ""
    section = re.search(r"^Attributes:\n((?:[ \t]+\S.*\n?|\n)+)", doc, re.MULTILINE)
    docs: dict[str, str] = {}
    field = None
    for line in section.group(1).splitlines() if section else []:
        entry = re.match(r"    (\w+): (.*)", line)
        if entry:
            field = entry.group(1)
            docs[field] = entry.group(2).strip()
        elif field is not None and line.startswith("     "):
            docs[field] += " " + line.strip()
    settable = hyperparameter_types(name)
    return {k: v for k, v in docs.items() if k in settable}


SOLVERS: dict[str, Callable[..., Solver]] = {n: functools.partial(make_solver, n) for n in _SPECS}

_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


def _parse(tp: Any, text: str) -> Any:
    """Parses ``text`` as a value of annotation ``tp``; raises ValueError if impossible."""
    if isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union:
        args = typing.get_args(tp)
        if type(None) in args and text.strip().lower() == "none":
            return None
        for arg in (a for a in args if a is not type(None)):
            try:
                return _parse(arg, text)
            except ValueError:
                continue
        raise ValueError(f"cannot parse {text!r} as {tp}")
    if tp is bool:
        low = text.strip().lower()
        if low in _TRUE or low in _FALSE:
            return low in _TRUE
        raise ValueError(f"cannot parse {text!r} as bool (use true/false)")
    if tp in (int, float):
        return tp(text)
    if tp is str:
        return text
    raise ValueError(f"unsupported hyperparameter type {tp}")


def parse_hyperparameter(name: str, field: str, text: str) -> Any:
    """Value of hyperparameter ``field`` of solver ``name`` parsed from ``text``.

    Raises:
        TypeError: Unknown field (lists the allowed ones).
        ValueError: ``text`` is not a value of the field's type (message names the field).
    """
    types_ = hyperparameter_types(name)
    if field not in types_:
        raise TypeError(
            f"unknown hyperparameter {field!r} for {name}; allowed: {', '.join(types_)}"
        )
    prefix = _spec(name).option_prefix
    if prefix is not None and field == "options":
        raise ValueError(f"set {name}'s options one at a time, as {prefix}.NAME=VALUE")
    try:
        return _parse(types_[field], text)
    except ValueError as err:
        raise ValueError(f"bad value for {name} hyperparameter {field}: {err}") from None


def parse_assignments(name: str, assignments: list[str]) -> dict[str, Any]:
    """Parses ``["eta=0.1", "restart=none"]`` into keyword arguments for :func:`make_solver`.

    For CMA-ES, ``cma.NAME=VALUE`` is pycma's option NAME, collected in ``options`` (the value
    parsed by :func:`ps_solvers.cmaes_options.parse_option`, the name and value checked by
    :func:`ps_solvers.cmaes_options.check_options`).

    Raises:
        TypeError: Unknown hyperparameter, or an option prefix the solver does not take.
        ValueError: Not ``name=value``, or a value that does not parse.
    """
    out: dict[str, Any] = {}
    prefix = _spec(name).option_prefix
    for item in assignments:
        field, text = split_assignment(item)
        head, dot, option = field.partition(".")
        if not dot:
            out[head] = parse_hyperparameter(name, head, text)
        elif head == prefix and option:
            out.setdefault("options", {})[option] = parse_option(option, text)
        else:
            hint = f"only {prefix}.NAME" if prefix else "no NAME.OPTION assignments"
            raise TypeError(f"{name} takes {hint}, got {field!r}")
    if "options" in out:
        out["options"] = check_options(out["options"])
    return out
