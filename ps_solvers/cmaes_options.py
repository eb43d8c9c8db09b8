"""pycma's options for the CMA-ES wrapper: names checked against ``cma.CMAOptions``, JSON values.

pycma takes any option as a string too and evaluates it (``CMAOptions.__call__``: every option
whose name has no ``filename``, with ``N`` and ``popsize`` known, after pycma's ``safe_str`` check).
This module never evaluates a string: :func:`parse_option` reads Python literals with
``ast.literal_eval`` and leaves other text to pycma; :func:`check_options` refuses, when the
Params are built, the strings pycma would refuse, and the options that would bring in numpy's
global random state (``seed``, ``randn``, strings naming ``np.random`` or ``time``).
"""

from __future__ import annotations

import ast
import difflib
import re
from collections.abc import Mapping
from typing import Any

import cma
import numpy as np

try:  # pycma's check of the option strings it evaluates (cma >= 3.4 keeps it here)
    from cma.options_parameters import safe_str as _pycma_safe_str
except ImportError:  # pragma: no cover
    from cma.evolution_strategy import safe_str as _pycma_safe_str

__all__ = ["check_options", "evaluated_by_pycma", "parse_option"]

_REFUSED = {
    "seed": "pycma's seed sets numpy's global RNG; CMA-ES draws from the Generator of ask "
    "(the run's seed: optimize(seed=...), ps-solve --seed)",
    "randn": "CMA-ES draws from the Generator of ask (the run's seed)",
}
_GLOBAL_WORDS = re.compile(r"np\.random|\btime\b")  # safe for pycma, not for reproducibility


def check_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """A validated copy of pycma ``options`` (JSON values, tuples as lists).

    Raises:
        TypeError: Not a mapping, a name that is not a ``cma.CMAOptions`` name (the message lists
            close matches), a refused name (``seed``, ``randn``) or a value that is not JSON.
        ValueError: A string that pycma could not evaluate safely (``safe_str``) or that would
            use numpy's global RNG or the clock.
    """
    if not isinstance(options, Mapping):
        raise TypeError(f"CMA-ES options must be a dict of pycma options, got {options!r}")
    if not options:
        return {}
    known = cma.CMAOptions()
    for name in options:
        if name not in known:
            lower = {k.lower(): k for k in known}
            close = [known.corrected_key(str(name)) or ""]  # pycma's unique-prefix match
            close += difflib.get_close_matches(str(name).lower(), list(lower), n=4)
            names = list(dict.fromkeys(lower[c.lower()] for c in close if c))
            raise TypeError(
                f"unknown pycma option {name!r} for CMA-ES; close matches: {names or 'none'} "
                "(all names: cma.CMAOptions().keys())"
            )
        if name in _REFUSED:
            raise TypeError(f"CMA-ES refuses the pycma option {name!r}: {_REFUSED[name]}")
    return {name: _json_value(name, value, top=True) for name, value in options.items()}


def _json_value(name: str, value: Any, top: bool = False) -> Any:
    """``value`` as plain JSON data (numpy values converted); checks strings pycma evaluates."""
    if isinstance(value, np.ndarray | np.generic):
        value = value.tolist()
    if value is None or isinstance(value, bool | int | float):
        return value
    if isinstance(value, str):
        if top and evaluated_by_pycma(name):
            try:
                _pycma_safe_str(value)
            except ValueError:
                raise ValueError(
                    f"CMA-ES option {name}={value!r}: pycma evaluates option strings and knows "
                    "only numbers, arithmetic, N, popsize, True, False, None and inf"
                ) from None
            if _GLOBAL_WORDS.search(value):
                raise ValueError(
                    f"CMA-ES option {name}={value!r} would use numpy's global RNG or the clock"
                )
        return value
    if isinstance(value, list | tuple):
        return [_json_value(name, v) for v in value]
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {k: _json_value(name, v) for k, v in value.items()}
    raise TypeError(
        f"CMA-ES option {name}: {value!r} is not a JSON value (None, bool, number, string, "
        "list or dict with string keys)"
    )


def evaluated_by_pycma(name: str) -> bool:
    """Whether pycma evaluates a string value of option ``name`` (``CMAOptions.__call__``)."""
    return "filename" not in name and name != "CMA_const_trace"


def parse_option(name: str, text: str) -> Any:
    """The value of pycma option ``name`` written as ``text`` (as in ``--set cma.NAME=TEXT``).

    A Python literal (``True``, ``1e-8``, ``[0, 5]``, ``None``) becomes that value
    (``ast.literal_eval``, which evaluates nothing); any other text stays a string, which pycma
    evaluates itself (e.g. ``3 * N``, ``np.inf``). Filename options keep ``text`` as it is.
    """
    if not evaluated_by_pycma(name):
        return text
    try:
        return ast.literal_eval(text.strip())
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        return text
