"""The ranking rules: tasks with an exact optimum by the exact gap, the others by return.

On a task whose envs carry the exact optimum (the LQR tasks, :func:`.model.has_exact_optimum`)
a result is judged by ``gap``, the exact optimality gap ``(J* - J) / |J*|`` of the mean policy
(lower is better): one unstable sampled policy can dominate a sampled LQR return.

* The task tables rank by the final mean policy, the policy a user would deploy: on the other
  tasks its discounted return ``mean_discounted`` (what the solvers train on), on exact tasks
  its mean log10 gap (:func:`final_key`); the claims and the across-tasks section read the same
  policy as a normalized score (:func:`.across.normalized`).
* Tuning and ``--sweep`` choose by the sampled-policy ``eval_return`` (on exact tasks
  ``-log10`` of the gap) over the epochs (:func:`tuning_score`): the committed tuning choices
  were made so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from benchmarks.leaderboard.model import Row, has_exact_optimum

GAP_FLOOR = 1e-12
"""LQR gaps below this (0, or rounding below 0) count as this in ``log10(gap)``."""
METRIC_EXACT, METRIC_RETURN = "gap", "return"
"""What a task is judged by (:func:`metric`)."""


def metric(task: str) -> str:
    """``"gap"`` on a task with an exact optimum, else ``"return"``."""
    return METRIC_EXACT if has_exact_optimum(task) else METRIC_RETURN


def epoch_score(row: Row) -> float:
    """Higher is better: ``eval_return``, on exact tasks ``-log10(max(gap, GAP_FLOOR))``.

    An exact task's row without a gap counts as diverged (``-inf``); so does a non-finite value.
    """
    if has_exact_optimum(row.task):
        gap = math.inf if row.record.gap is None else row.record.gap
        x = -math.log10(max(gap, GAP_FLOOR))
    else:
        x = row.record.eval_return
    return x if math.isfinite(x) else -math.inf


def log_gaps(gaps: np.ndarray) -> np.ndarray:
    """``log10(max(gap, GAP_FLOOR))`` elementwise."""
    return np.log10(np.maximum(gaps, GAP_FLOOR))


def final_key(exact: bool, final_return: float, final_log_gap: float | None) -> float:
    """Sort key of a label on a task, best first (NaN or no gap last).

    The mean final log10 gap on exact tasks, else minus the mean final mean-policy return.
    """
    x = (math.nan if final_log_gap is None else final_log_gap) if exact else -final_return
    return x if x == x else math.inf


def tuning_score(rows: Sequence[Row]) -> float:
    """Mean over epochs of the mean over seeds of :func:`epoch_score` (-inf if any is).

    Raises:
        ValueError: no rows.
    """
    epochs: dict[int, list[float]] = {}
    for r in rows:
        epochs.setdefault(r.epoch, []).append(epoch_score(r))
    if not epochs:
        raise ValueError("no rows to score")
    return float(np.mean([np.mean(v) for _, v in sorted(epochs.items())]))


TUNING_CRITERION = (
    "mean over epochs of the mean over seeds of eval_return (LQR: of -log10(max(gap, "
    f"{GAP_FLOOR:g}))); a non-finite value counts as -inf; ties go to the smaller step, then to "
    "the earlier grid point"
)
"""How :func:`tuning_score` and :func:`best` choose, in words (recorded with every choice)."""


def best(scores: Sequence[float], steps: Sequence[float]) -> int:
    """Index of the highest score; ties go to the smaller step, then to the earlier index."""
    order = sorted(range(len(scores)), key=lambda i: (steps[i], i))
    return max(order, key=lambda i: scores[i])
