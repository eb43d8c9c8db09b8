"""Input checks shared by all solvers: told samples/returns and hyperparameter ranges.

Every check raises ``ValueError`` naming what is wrong and what is allowed; nothing is silently
repaired. Non-finite returns are an error (an unstable policy should be scored with a large but
finite penalty by the caller, never ``inf``/``nan``).
"""

from __future__ import annotations

import numpy as np

from ps_envs.checks import shown

_MAX_LISTED = 10  # offending indices quoted in an error message


def _indices(mask: np.ndarray) -> str:
    """Comma-separated indices where ``mask`` holds (at most ``_MAX_LISTED``)."""
    idx = np.flatnonzero(mask)
    shown = ", ".join(str(i) for i in idx[:_MAX_LISTED])
    return shown + (f", ... ({idx.size} in total)" if idx.size > _MAX_LISTED else "")


def check_told(samples: np.ndarray, returns: np.ndarray, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Validates the arguments of ``tell`` and returns them as float64 arrays.

    Args:
        samples: Parameter vectors, shape ``(n, dim)``.
        returns: Their returns (to be maximized), shape ``(n,)``.
        dim: Dimension of the search space.

    Returns:
        ``(samples, returns)`` as float64 arrays of shapes ``(n, dim)`` and ``(n,)``.

    Raises:
        ValueError: On a shape mismatch, fewer than 2 samples, or non-finite entries (the
            message names the offending sample indices).
    """
    samples = np.asarray(samples, dtype=np.float64)
    returns = np.asarray(returns, dtype=np.float64)
    if samples.ndim != 2 or samples.shape[1] != dim:
        raise ValueError(f"samples must have shape (n, {dim}), got {samples.shape}")
    if returns.shape != (samples.shape[0],):
        raise ValueError(
            f"returns must have shape ({samples.shape[0]},) to match samples, got {returns.shape}"
        )
    if samples.shape[0] < 2:
        raise ValueError(f"tell needs at least 2 samples, got {samples.shape[0]}")
    bad = ~np.isfinite(returns)
    if bad.any():
        raise ValueError(f"non-finite returns at sample indices [{_indices(bad)}]")
    bad = ~np.isfinite(samples).all(axis=1)
    if bad.any():
        raise ValueError(f"non-finite samples at indices [{_indices(bad)}]")
    return samples, returns


def check_dim(dim: int) -> int:
    """Returns ``dim`` as an int, raising ``ValueError`` unless it is a positive integer."""
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
        raise ValueError(f"dim must be a positive integer, got {shown(dim)}")
    return int(dim)


def check_n(n: int, minimum: int = 1) -> int:
    """Returns the sample count ``n`` as an int, raising ``ValueError`` if below ``minimum``."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < minimum:
        raise ValueError(f"n must be an integer >= {minimum}, got {shown(n)}")
    return int(n)


def require_positive(name: str, value: float) -> None:
    """Raises ``ValueError`` unless hyperparameter ``name`` is a finite number > 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name} must be a number > 0, got {shown(value)}")
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {shown(value)}")


def require_positive_fields(params: object, *names: str) -> None:
    """:func:`require_positive` for each named field of a Params dataclass."""
    for name in names:
        require_positive(name, getattr(params, name))


def require_choice(name: str, value: object, allowed: tuple) -> None:
    """Raises ``ValueError`` unless hyperparameter ``name`` is one of ``allowed``."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed!r}, got {shown(value)}")


def require_int(name: str, value: object, minimum: int, allow_none: bool = False) -> None:
    """Raises ``ValueError`` unless ``name`` is an integer >= ``minimum`` (or None if allowed)."""
    if allow_none and value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        extra = " or None" if allow_none else ""
        raise ValueError(f"{name} must be an integer >= {minimum}{extra}, got {shown(value)}")
