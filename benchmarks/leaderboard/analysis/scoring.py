"""The ranking rules: tasks with an exact optimum by the exact gap, the others by return.

On a task whose envs carry the exact optimum (the LQR tasks, :func:`.model.has_exact_optimum`)
a result is judged by ``gap``, the exact optimality gap ``(J* - J) / |J*|`` of the mean policy
(lower is better): one unstable sampled policy can dominate a sampled LQR return. That rule is
:class:`Metric` (``Metric.of(task)``); the tables, claims, figures and reports all read it.

* The task tables rank by the final mean policy, the policy a user would deploy: on the other
  tasks its discounted return ``mean_discounted`` (what the solvers train on), on exact tasks
  its mean log10 gap (:meth:`Metric.rank_key`); the claims and the across-tasks section read
  the same policy as a normalized score (:meth:`Metric.value`, :func:`.across.normalized`).
* Tuning and ``--sweep`` choose by the sampled-policy ``eval_return`` (on exact tasks
  ``-log10`` of the gap) over the epochs (:func:`tuning_score`): the committed tuning choices
  were made so.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from benchmarks.leaderboard.data.model import Row, has_exact_optimum
from ps_solvers.runner import EpochRecord

GAP_FLOOR = 1e-12
"""LQR gaps below this (0, or rounding below 0) count as this in ``log10(gap)``."""


def log_gaps(gaps: np.ndarray) -> np.ndarray:
    """``log10(max(gap, GAP_FLOOR))`` elementwise."""
    return np.log10(np.maximum(gaps, GAP_FLOOR))


@dataclasses.dataclass(frozen=True)
class Metric:
    """How a task's results are judged: the one ranking rule every table, claim and figure uses.

    ``exact`` (a task whose envs carry the exact optimum, :func:`.model.has_exact_optimum`): by
    the exact gap of the mean policy, lower is better, read as ``log10(max(gap, GAP_FLOOR))``;
    otherwise by return, higher is better. Every method's "score" is higher-is-better.
    """

    exact: bool

    @classmethod
    def of(cls, task: str) -> Metric:
        """The metric of ``task``."""
        return cls(has_exact_optimum(task))

    def value(self, record: EpochRecord) -> float:
        """The mean policy's discounted return of ``record``, what a normalized score scales.

        Exact (``expected_return``) where the task has it, else the sampled ``mean_discounted``.
        """
        exact = record.expected_return if self.exact else None
        return record.mean_discounted if exact is None else exact

    def epoch_score(self, record: EpochRecord) -> float:
        """Tuning's per-epoch score: ``eval_return``, exact: ``-log10(max(gap, GAP_FLOOR))``.

        An exact task's record without a gap counts as diverged (``-inf``); so does a
        non-finite value.
        """
        if self.exact:
            gap = math.inf if record.gap is None else record.gap
            x = -math.log10(max(gap, GAP_FLOOR))
        else:
            x = record.eval_return
        return x if math.isfinite(x) else -math.inf

    def scores(self, eval_curve: np.ndarray, gaps: np.ndarray | None) -> np.ndarray:
        """Per-epoch scores ``(seeds, epochs)``: ``eval_curve``; exact: ``-log10`` of ``gaps``."""
        return -log_gaps(gaps) if self.exact and gaps is not None else eval_curve

    def shown_auc(self, mean_score: float) -> float:
        """The AUC a table shows for a mean of :meth:`scores`: exact, the mean log10 gap."""
        return -mean_score if self.exact else mean_score

    def rank_key(self, final_return: float | None, final_log_gap: float | None) -> float:
        """Sort key of a label on a task, best first (NaN or None last).

        The mean final log10 gap on exact tasks, else minus the mean final mean-policy return.
        """
        x = final_log_gap if self.exact else None if final_return is None else -final_return
        x = math.nan if x is None else x
        return x if x == x else math.inf

    def curve(
        self, policy_curve: np.ndarray, gaps: np.ndarray | None
    ) -> tuple[np.ndarray, bool] | None:
        """What a learning-curve figure draws, ``(seeds, epochs)``, and whether it is a log10.

        The mean policy's discounted return; exact: its log10 gap (drawn as ``10**``, so the
        line is the geometric-mean gap), None without gaps (nothing to draw).
        """
        if not self.exact:
            return policy_curve, False
        return None if gaps is None else (log_gaps(gaps), True)


def tuning_score(rows: Sequence[Row]) -> float:
    """Mean over epochs of the mean over seeds of :meth:`Metric.epoch_score` (-inf if any is).

    Raises:
        ValueError: no rows.
    """
    epochs: dict[int, list[float]] = {}
    for r in rows:
        epochs.setdefault(r.epoch, []).append(Metric.of(r.task).epoch_score(r.record))
    if not epochs:
        raise ValueError("no rows to score")
    return float(np.mean([np.mean(v) for _, v in sorted(epochs.items())]))


TUNING_CRITERION = (
    "mean over epochs of the mean over seeds of eval_return (LQR: of -log10(max(gap, "
    f"{GAP_FLOOR:g}))); a non-finite value counts as -inf; ties go to the smaller step, then to "
    "the earlier grid point"
)
"""How :func:`tuning_score` and :func:`best` choose, in words (recorded with every choice)."""


def best(scores: Sequence[float], ties: Sequence[Any]) -> int:
    """Index of the highest score; ties go to the smallest ``ties`` entry, then the earliest.

    ``ties`` holds one sortable key per score: the step (the tuned preset and ``--sweep``), or
    ``(starts, step)`` (the crn-starts preset: fewer starts first).
    """
    order = sorted(range(len(scores)), key=lambda i: (ties[i], i))
    return max(order, key=lambda i: scores[i])
