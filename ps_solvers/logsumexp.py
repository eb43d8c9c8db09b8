"""``scipy.special.logsumexp`` for real arrays without weights, bit for bit, without its dispatch.

SciPy's function goes through its array-API layer (namespace lookup, promotion, ``at`` updates)
on every call: about 0.4-0.7 ms for 100 numbers, which the solvers pay per update and the REPS
dual per evaluation. :func:`logsumexp` runs the same numpy operations in the same order as
SciPy 1.17's ``logsumexp`` / ``_logsumexp`` for real input with ``b=None`` and
``return_sign=False`` (the largest elements taken out of the sum, ``log1p(s) + log(m) + a_max``,
and the direct ``log(sum(exp(a)))`` where that is not finite), so it returns the same bits;
``tests/solvers/test_logsumexp.py`` checks that against the installed SciPy on random, tied,
infinite and NaN inputs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["logsumexp"]


def logsumexp(a: Any, axis: int | tuple[int, ...] | None = None) -> Any:
    """``log(sum(exp(a), axis))``, computed stably: ``scipy.special.logsumexp(a, axis)``.

    Args:
        a: real array-like (integers are taken as float64).
        axis: axis or axes to reduce; None reduces all.

    Returns:
        The reduced array, or a numpy scalar when every axis is reduced (as SciPy's).

    Raises:
        TypeError: complex input (SciPy's own function handles it).
    """
    a = np.asarray(a)
    if np.iscomplexobj(a):
        raise TypeError("logsumexp here takes real arrays; use scipy.special.logsumexp")
    if not np.issubdtype(a.dtype, np.floating):
        a = a.astype(np.float64)
    if a.ndim == 0:
        a = a.reshape(1)
    axes = tuple(range(a.ndim)) if axis is None else axis
    if a.size == 0:
        shape = np.asarray(a.shape)
        shape[axes] = 1
        out = np.full(tuple(shape), -np.inf, dtype=a.dtype)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            a_max = np.max(a, axis=axes, keepdims=True)
            top = a == a_max
            rest = a.copy()
            rest[top] = -np.inf  # the largest elements are counted in m, not summed
            m = np.sum(top.astype(a.dtype), axis=axes, keepdims=True, dtype=a.dtype)
            terms = np.exp(rest - a_max)
            s = np.sum(terms, axis=axes, keepdims=True, dtype=terms.dtype)
            s = np.where(s == 0, s, s / m)
            sign = np.sign(s + 1) * np.sign(m)
            s = np.where(s < -1, -s - 2, s)
            out = np.log1p(s) + np.log(np.abs(m)) + a_max
            out[sign < 0] = np.nan
        finite = np.isfinite(out)
        if not finite.all():  # infinite or NaN input: the direct formula decides
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                direct = np.log(np.sum(np.exp(a), axis=axes, keepdims=True))
            out = np.where(finite, out, direct)
    out = np.squeeze(out, axis=axes)
    return out[()] if out.ndim == 0 else out
