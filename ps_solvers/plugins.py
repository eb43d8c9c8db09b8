"""Solvers from outside the registry: ``module:attr``, ``path/to/file.py:attr``, ``nevergrad:NAME``.

``nevergrad:NAME`` is any optimizer of Nevergrad's registry (:mod:`ps_solvers.nevergrad_adapter`).

The attribute is a solver object (meeting :mod:`ps_solvers.contracts`) or a zero-argument
factory of one (a class, a function). ``ps-solve --solver`` and the leaderboard's ``--solver``
load solvers this way (docs/extending.md).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import importlib
import importlib.util
import os
import sys
import types
import typing
from collections.abc import Mapping
from typing import Any

from ps_solvers import assignments, nevergrad_adapter
from ps_solvers.contracts import SOLVER_REQUIRED, check_solver

__all__ = ["checked_value", "is_plugin", "load_solver", "parse_setting", "with_settings"]


def is_plugin(spec: str) -> bool:
    """Whether a ``--solver`` value names an import (``module:attribute``), not a registry name."""
    return ":" in spec


def _module(name: str) -> Any:
    """The module of a spec: imported by name, or loaded from a ``.py`` file (once per path)."""
    if not name.endswith(".py"):
        return importlib.import_module(name)
    path = os.path.abspath(name)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no file {name}")
    key = "ps_solvers_plugin_" + hashlib.sha1(path.encode()).hexdigest()[:12]
    if key in sys.modules:
        return sys.modules[key]
    spec = importlib.util.spec_from_file_location(key, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[key] = module  # dataclasses and pickling look their module up here
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[key]
        raise
    return module


def load_solver(spec: str) -> Any:
    """The solver that ``spec`` (``module:attribute`` or ``file.py:attribute``) names.

    The attribute may be dotted (``module:Class.factory``). A solver object is taken as it is;
    anything else callable is called with no arguments and must return one.
    ``nevergrad:NAME`` is the optimizer ``NAME`` of Nevergrad's registry
    (:class:`ps_solvers.nevergrad_adapter.Nevergrad`).

    Raises:
        ValueError: a spec without ``:``, a module that does not import, a missing attribute,
            a factory that fails, or a result lacking part of the solver contract (the one
            line names what is missing); ``nevergrad:NAME`` without Nevergrad installed or
            with a name not in its registry.
    """
    module_name, sep, attribute = spec.rpartition(":")
    if not sep or not module_name or not attribute:
        raise ValueError(f"--solver {spec!r}: expected MODULE:ATTRIBUTE or FILE.py:ATTRIBUTE")
    if module_name == nevergrad_adapter.PREFIX:
        try:
            return nevergrad_adapter.Nevergrad(attribute)
        except (ImportError, ValueError) as err:
            raise ValueError(f"--solver {spec}: {err}") from err
    try:
        obj = _module(module_name)
    except Exception as err:
        hint = ""
        if isinstance(err, ModuleNotFoundError) and not module_name.endswith(".py"):
            path = module_name.replace(".", os.sep) + ".py"
            hint = f" (a file? write --solver {path}:{attribute}, the FILE.py:ATTRIBUTE form)"
        raise ValueError(
            f"--solver {spec}: cannot import {module_name}: {type(err).__name__}: {err}{hint}"
        ) from err
    for part in attribute.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"--solver {spec}: {module_name} has no attribute {attribute!r}")
        obj = getattr(obj, part)
    looks_done = not isinstance(obj, type) and all(hasattr(obj, m) for m in SOLVER_REQUIRED)
    if not looks_done and callable(obj):
        try:
            obj = obj()
        except Exception as err:
            raise ValueError(
                f"--solver {spec}: calling {attribute}() failed: {type(err).__name__}: {err}"
            ) from err
    try:
        check_solver(obj)
    except TypeError as err:
        raise ValueError(f"--solver {spec}: {err}") from err
    return obj


def parse_setting(text: str) -> tuple[str, Any]:
    """``NAME=VALUE`` of ``--set``, the value read by :func:`ps_solvers.assignments.literal`.

    JSON, a Python literal, a float such as ``inf``, else the text itself.

    Raises:
        ValueError: no ``=`` or an empty name.
    """
    name, value = assignments.split(text, "--set")
    return name, assignments.literal(value)


def with_settings(solver: Any, settings: Mapping[str, Any]) -> Any:
    """A copy of ``solver`` whose dataclass ``params`` have ``settings`` replaced.

    Each value is checked against its field's annotation (:func:`checked_value`) first.

    Raises:
        ValueError: settings for a solver whose ``params`` is not a dataclass, a name that
            is not one of its fields (the allowed ones listed), or a value not of its field's
            type (the field, its type and the value named).
    """
    if not settings:
        return solver
    params = getattr(solver, "params", None)
    if not dataclasses.is_dataclass(params) or isinstance(params, type):
        raise ValueError(
            f"--set applies to solvers whose params is a dataclass; {solver.name}'s is "
            f"{type(params).__name__}"
        )
    names = [f.name for f in dataclasses.fields(params) if f.init]
    unknown = sorted(set(settings) - set(names))
    if unknown:
        raise ValueError(f"--set: {solver.name} has no hyperparameter {unknown}; allowed: {names}")
    hints = _hints(type(params))
    values = {
        k: checked_value(f"{solver.name}'s {k}", hints.get(k, Any), v) for k, v in settings.items()
    }
    changed = copy.copy(solver)
    changed.params = dataclasses.replace(params, **values)
    return changed


def _hints(cls: type) -> dict[str, Any]:
    """The resolved field annotations of a dataclass (none where they do not resolve)."""
    try:
        return typing.get_type_hints(cls)
    except Exception:  # a forward reference the module cannot resolve: checked as Any
        return {}


def _name(kind: Any) -> str:
    return kind.__name__ if isinstance(kind, type) else str(kind).replace("typing.", "")


def checked_value(what: str, kind: Any, value: Any) -> Any:
    """``value`` for a field annotated ``kind``: as it is, an int made a float for a float field.

    Understands ``float``, ``int``, ``bool``, ``str``, unions (``X | None``), ``Literal`` and
    the origin of generics (``tuple[int, ...]`` needs a tuple); ``Any`` and anything else is
    not checked.

    Raises:
        ValueError: ``value`` is not of ``kind``, e.g. ``--set: Hill's sigma is float; got
            str 'abc'``.
    """
    ok, value = _fits(kind, value)
    if not ok:
        raise ValueError(f"--set: {what} is {_name(kind)}; got {type(value).__name__} {value!r}")
    return value


def _fits(kind: Any, value: Any) -> tuple[bool, Any]:
    """Whether ``value`` is of ``kind``, and the value to use (an int as float for a float)."""
    origin = typing.get_origin(kind)
    if kind is Any or isinstance(kind, typing.TypeVar):
        return True, value
    if origin in (typing.Union, types.UnionType):
        for arm in typing.get_args(kind):
            ok, used = _fits(arm, value)
            if ok:
                return True, used
        return False, value
    if origin is typing.Literal:
        return value in typing.get_args(kind), value
    if kind is type(None):
        return value is None, value
    if kind is float:
        real = isinstance(value, (int, float)) and not isinstance(value, bool)
        return real, float(value) if real else value
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool), value
    if isinstance(origin, type):
        return isinstance(value, origin), value
    if isinstance(kind, type):
        return isinstance(value, kind), value
    return True, value  # an annotation this check does not read
