"""Checks of the tasks' keyword arguments, and values shown in error messages.

A task validates its arguments once, in its constructor. An argument of the wrong type raises
``TypeError`` naming the argument, the type given and what is allowed; a value of the right type
outside its range raises ``ValueError``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["check_bool", "check_int", "check_number", "shown"]


def shown(value: Any) -> str:
    """``repr(value)`` for messages, NumPy scalars and 0-d arrays as Python numbers.

    ``200.0``, not ``np.float64(200.0)``.
    """
    if isinstance(value, np.generic) or (isinstance(value, np.ndarray) and value.ndim == 0):
        value = value.item()
    return repr(value)


def _given(value: Any) -> str:
    """What was given, with its type: ``str 'no'``, ``float 2.5``, ``NoneType None``."""
    return f"{type(value).__name__} {shown(value)}"


def check_bool(name: str, value: Any) -> bool:
    """``value`` as a bool; it must be a ``bool`` or ``np.bool_``.

    Raises:
        TypeError: any other type (``"no"``, ``0``, ``None``, ...).
    """
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be a bool (True or False), got {_given(value)}")
    return bool(value)


def _integer(minimum: int | None, or_none: bool) -> str:
    if minimum is None:
        what = "an integer"
    else:
        what = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
    return what + (" or None" if or_none else "")


def check_int(name: str, value: Any, minimum: int | None = None, or_none: bool = False) -> int:
    """``value`` as an int; it must be an integer (``int`` or ``np.integer``, not a bool).

    ``or_none`` only adds "or None" to the messages (for an argument whose caller takes None).

    Raises:
        TypeError: a bool, a float or any other non-integer.
        ValueError: an integer below ``minimum``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be {_integer(minimum, or_none)}, got {_given(value)}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be {_integer(minimum, or_none)}, got {shown(value)}")
    return int(value)


def check_number(
    name: str, value: Any, allowed: str, valid: Callable[[float], bool] | None = None
) -> float:
    """``value`` as a float; it must be a real number (``int``, ``float`` or NumPy's, not a bool).

    Args:
        name: the argument's name, for the messages.
        value: the value given.
        allowed: what the messages say is allowed, e.g. ``"a positive number or inf"``.
        valid: the range test of the float (None: any number, NaN and inf included).

    Raises:
        TypeError: a bool or a non-number (complex numbers included).
        ValueError: a number that fails ``valid``.
    """
    real = isinstance(value, (int, float, np.integer, np.floating))
    if isinstance(value, (bool, np.bool_)) or not real:
        raise TypeError(f"{name} must be {allowed}, got {_given(value)}")
    x = float(value)
    if valid is not None and not valid(x):
        raise ValueError(f"{name} must be {allowed}, got {shown(value)}")
    return x
