"""``NAME=VALUE`` items of the command lines: ``--set``, ``--env-arg`` and hyperparameters.

One way to split an item (:func:`split`) and one reading of an untyped value
(:func:`literal`); typed values (a solver's hyperparameters, pycma's options) are parsed by
:mod:`ps_solvers.registry` and :mod:`ps_solvers.cmaes_options` from the text :func:`split`
returns.
"""

from __future__ import annotations

import ast
import json
from typing import Any

__all__ = ["literal", "split"]


def split(item: str, option: str | None = None, identifier: bool = False) -> tuple[str, str]:
    """``(NAME, VALUE)`` of ``NAME=VALUE``: the name stripped, the value's text as written.

    Args:
        item: The text, split at its first ``=``.
        option: The option it came with, for the error (``--set``); None: none named.
        identifier: Require the name to be a Python identifier (keyword arguments).

    Raises:
        ValueError: no ``=``, an empty name, or (with ``identifier``) a name that is not one.
    """
    name, sep, value = item.partition("=")
    name = name.strip()
    if not sep or not (name.isidentifier() if identifier else name):
        rule = "NAME=VALUE with NAME a Python name" if identifier else "NAME=VALUE"
        where = f"{option}: " if option else ""
        raise ValueError(f"{where}expected {rule}, got {item!r}")
    return name, value


def literal(text: str) -> Any:
    """An untyped value: JSON, a Python literal, a float, else the text itself.

    Tried in that order on the stripped text: JSON (``true``, ``null``, ``[1, 2]``), a Python
    literal (``(1, 2)``, ``None``, ``'a'``), a float (``inf``); nothing is evaluated.
    """
    for parse in (json.loads, ast.literal_eval, float):
        try:
            return parse(text.strip())
        except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
            continue
    return text
