"""Importance weights: what their exponent sees, self-normalization and the effective sample size.

DMD and ADMD weight each sample by ``log w_m = eta s_m`` (times their own constants), where the
score ``s`` is chosen by the ``returns`` hyperparameter (:func:`scores`):

* ``"raw"`` (default, the source's formulas): ``s = r``, the returns themselves;
* ``"standardized"``: ``s = (r - mean r) / std r`` over the batch (``std`` with ddof 0; all
  scores 0 if all returns are equal);
* ``"rank"``: ``s_m = Phi^-1((rank_m - 1/2) / n)``, the normal scores of the returns' ranks
  (rank 1 the lowest return, ties share their mean rank, ``-inf`` ranks last).

The last two are **this project's extension, not the source's**: they make eta dimensionless
(a temperature per standard deviation of the batch); why, and what raw returns do to the
weights, is in docs/solvers.md ("Options", "Why DMD and ADMD stall").

Both are exact functions of the order or of the affine class of the returns: rank scores use
only comparisons, and standardized scores are computed in integer arithmetic and rounded once
(:func:`standardized_scores`), so returns ``a r + b`` (a > 0, represented exactly) give
bit-identical scores, and so bit-identical updates, as ``r``.

All weights are handled in log space (max subtracted, then log-sum-exp), so returns of any finite
magnitude never overflow.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtri
from scipy.stats import rankdata

from ps_solvers.logsumexp import logsumexp

RETURNS = ("raw", "standardized", "rank")
"""Allowed values of the ``returns`` hyperparameter."""


def _sqrt_ratio(p: int, q: int) -> float:
    """``sqrt(p / q)`` for positive integers, correctly rounded to float64.

    The integer square root at >= 64 bits, with a sticky bit when inexact, rounds like the exact
    value (no rounding midpoint can lie between them).
    """
    shift = max(0, 130 - (p.bit_length() - q.bit_length()))
    shift += shift % 2
    num = p << shift
    root = math.isqrt(num // q)
    if root * root * q == num:
        return root / (1 << (shift // 2))
    return (2 * root + 1) / (1 << (shift // 2 + 1))


def standardized_scores(returns: np.ndarray) -> np.ndarray:
    """``(r - mean r) / std r`` (ddof 0), each the correctly rounded value of the exact one.

    Every float is an integer times a power of two, so with ``R_m = r_m / 2^e`` integers,
    ``D_m = n R_m - sum R`` and ``Q = sum D_m^2``, the exact score is ``D_m sqrt(n / Q)``: it
    depends only on the affine class of the returns. All scores are 0 if the returns are equal.
    """
    values = np.asarray(returns, dtype=np.float64)
    if not np.all(np.isfinite(values)):
        raise ValueError("standardized returns must be finite")
    parts = [math.frexp(v) for v in values.tolist()]  # v = m 2^e, m 2^53 an integer
    exponent = min((e for m, e in parts if m), default=0) - 53
    ints = [int(m * 2**53) << (e - 53 - exponent) if m else 0 for m, e in parts]
    n, total = len(ints), sum(ints)
    dev = [n * x - total for x in ints]
    q = sum(d * d for d in dev)
    if q == 0:
        return np.zeros(n)
    root = [_sqrt_ratio(n * d * d, q) if d else 0.0 for d in dev]
    return np.array([-x if d < 0 else x for x, d in zip(root, dev, strict=True)])


def rank_scores(returns: np.ndarray) -> np.ndarray:
    """Normal scores ``Phi^-1((rank - 1/2) / n)`` of the ranks (ties: mean rank; -inf last)."""
    ranks = rankdata(returns, method="average")  # 1 = lowest; -inf ties among itself, lowest
    return np.asarray(ndtri((ranks - 0.5) / ranks.size), dtype=np.float64)


def scores(returns: np.ndarray, how: str) -> np.ndarray:
    """What the exponent of the weights sees: ``how`` is one of :data:`RETURNS`.

    ``"raw"`` returns ``returns`` itself (the source's ``log w = eta r``, unchanged bit for bit).

    Raises:
        ValueError: If ``how`` is not one of :data:`RETURNS`.
    """
    if how == "raw":
        return returns
    if how == "standardized":
        return standardized_scores(returns)
    if how == "rank":
        return rank_scores(returns)
    raise ValueError(f"returns must be one of {RETURNS!r}, got {how!r}")


def normalized_weights(log_weights: np.ndarray) -> np.ndarray:
    """Self-normalized weights ``exp(l - logsumexp(l))`` (sum to 1), max subtracted first."""
    log_weights = np.asarray(log_weights, dtype=np.float64)
    if not np.all(np.isfinite(log_weights)):
        bad = np.flatnonzero(~np.isfinite(log_weights))[:10].tolist()
        raise ValueError(f"log-weights must be finite, got non-finite values at indices {bad}")
    shifted = log_weights - np.max(log_weights)  # exact: max becomes 0 (no absorption of 1e23)
    return np.exp(shifted - logsumexp(shifted))


def effective_sample_size(weights: np.ndarray) -> float:
    """Kish's effective sample size ``1 / sum w^2`` of normalized weights."""
    return float(1.0 / np.sum(weights**2))


def log_weights_ess(log_weights: np.ndarray) -> float:
    """Kish's ``(sum w)^2 / sum w^2`` of the weights ``exp(log_weights)``: n if equal, 1 if one."""
    return effective_sample_size(normalized_weights(log_weights))
