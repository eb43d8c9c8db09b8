"""Aggregate metrics across tasks (Agarwal et al., NeurIPS 2021; the statistics of rliable).

Scores are per label a ``(runs, tasks)`` matrix of normalized final scores. The point estimates
are rliable's: the interquartile mean (IQM, the 25%-trimmed mean over all runs and tasks), the
median and the mean of the per-task mean scores, the score distribution (performance profile:
the fraction of all runs and tasks with score > tau) and the probability of improvement
``P(X > Y)`` (Mann-Whitney, ties counted one half) averaged over tasks. Their 95% intervals are
percentile intervals of a stratified bootstrap: runs are resampled with replacement within
each task (rliable's ``StratifiedBootstrap``; for the probability of improvement the runs of the
two labels independently, its ``StratifiedIndependentBootstrap``).

Written with NumPy and SciPy instead of importing rliable: rliable 1.2.0 needs ``arch < 8``, and
``arch`` 7.2 does not import under pandas 3 (the environment of this project), so rliable would
pin pandas below 3 for every user of the benchmarks. ``tests/leaderboard/test_aggregate.py``
checks the point estimates against rliable's on a fixed score matrix to 1e-12 and the intervals
to within their bootstrap noise (the reference numbers and the script that computed them with
rliable are in ``tests/data/``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.stats

__all__ = [
    "LEVEL",
    "REPS",
    "interval",
    "iqm",
    "mean",
    "median",
    "probability_of_improvement",
    "probability_of_improvement_interval",
    "score_distribution",
    "score_distribution_band",
]

LEVEL = 0.95
"""Coverage of the intervals."""
REPS = 50_000
"""Bootstrap resamples of the aggregate intervals (rliable's default for them)."""
_CHUNK = 1000  # resamples evaluated at once


def iqm(scores: np.ndarray) -> np.ndarray:
    """Interquartile mean: the 25%-trimmed mean of all runs and tasks.

    ``scores``: ``(..., runs, tasks)``; one value per leading index (a 0-d array for a matrix).
    """
    s = np.asarray(scores, dtype=np.float64)
    return scipy.stats.trim_mean(s.reshape(*s.shape[:-2], -1), proportiontocut=0.25, axis=-1)


def median(scores: np.ndarray) -> np.ndarray:
    """Median over tasks of the mean score of each task (``scores``: ``(..., runs, tasks)``)."""
    return np.median(np.mean(scores, axis=-2), axis=-1)


def mean(scores: np.ndarray) -> np.ndarray:
    """Mean over tasks of the mean score of each task (``scores``: ``(..., runs, tasks)``)."""
    return np.mean(np.mean(scores, axis=-2), axis=-1)


def score_distribution(scores: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """Fraction of all runs and tasks with a score above each ``tau`` (performance profile)."""
    flat = np.asarray(scores, dtype=np.float64).ravel()
    return np.mean(flat[None, :] > np.asarray(taus)[:, None], axis=1)


def _task_probabilities(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Per task ``P(X > Y) + P(X = Y) / 2`` over all pairs of runs.

    The Mann-Whitney U over ``n_x n_y``, rliable's per-task probability (which it sets to 0.5
    for identical runs, as this is then). ``x``: ``(..., runs_x, tasks)``, ``y``:
    ``(..., runs_y, tasks)``; returns ``(..., tasks)``.
    """
    xi, yj = x[..., :, None, :], y[..., None, :, :]
    return np.mean((xi > yj) + 0.5 * (xi == yj), axis=(-3, -2))


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """Probability that a run of X beats a run of Y on a task, averaged over the tasks."""
    return float(np.mean(_task_probabilities(np.asarray(x), np.asarray(y))))


def _percentile(values: np.ndarray, level: float) -> tuple[float, float]:
    lo, hi = np.percentile(values, [50 * (1 - level), 50 * (1 + level)], axis=0)
    return float(lo), float(hi)


def _resampled(scores: np.ndarray, rng: np.random.Generator, reps: int) -> np.ndarray:
    """``reps`` stratified resamples of ``scores``: ``(reps, runs, tasks)``."""
    runs, tasks = scores.shape
    idx = rng.integers(0, runs, size=(reps, runs, tasks))
    return scores[idx, np.arange(tasks)]


def interval(
    scores: np.ndarray,
    statistic: Callable[[np.ndarray], np.ndarray],
    rng: np.random.Generator,
    reps: int = REPS,
    level: float = LEVEL,
) -> tuple[float, float]:
    """Percentile interval of ``statistic`` under the stratified bootstrap of ``scores``.

    ``statistic`` takes ``(..., runs, tasks)`` arrays: :func:`iqm`, :func:`median`, :func:`mean`.
    """
    values = [
        statistic(_resampled(scores, rng, min(_CHUNK, reps - start)))
        for start in range(0, reps, _CHUNK)
    ]
    return _percentile(np.concatenate(values), level)


def probability_of_improvement_interval(
    x: np.ndarray, y: np.ndarray, rng: np.random.Generator, reps: int = 2000, level: float = LEVEL
) -> tuple[float, float]:
    """Percentile interval of :func:`probability_of_improvement`.

    X's and Y's runs are resampled independently within each task (rliable's
    ``StratifiedIndependentBootstrap``, its default of 2000 resamples).
    """
    values = []
    for start in range(0, reps, _CHUNK // 10):
        n = min(_CHUNK // 10, reps - start)
        xs, ys = _resampled(x, rng, n), _resampled(y, rng, n)
        values.append(np.mean(_task_probabilities(xs, ys), axis=-1))
    return _percentile(np.concatenate(values), level)


def score_distribution_band(
    scores: np.ndarray,
    taus: np.ndarray,
    rng: np.random.Generator,
    reps: int = 2000,
    level: float = LEVEL,
) -> tuple[np.ndarray, np.ndarray]:
    """Pointwise percentile band of :func:`score_distribution` (rliable's 2000 resamples)."""
    profiles = np.array([score_distribution(s, taus) for s in _resampled(scores, rng, reps)])
    lo, hi = np.percentile(profiles, [50 * (1 - level), 50 * (1 + level)], axis=0)
    return lo, hi
