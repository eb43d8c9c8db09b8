"""Metrics of the leaderboard per (task, label): pure functions of the result rows.

Over the seeds of the results:

* final return: ``eval_return`` at the last epoch (mean undiscounted return of policies sampled
  from the search distribution), mean and 95% Student-t interval ``t_{0.975,n-1} s / sqrt(n)``;
* AUC: mean ``eval_return`` over all epochs (and seeds);
* epochs to 95%: first epoch whose seed-mean curve reaches ``start + 0.95 (best - start)``, where
  ``start`` is the mean first-epoch ``eval_return`` over all labels of the task and ``best`` the
  best label's final mean; "-" if never;
* mean-policy return: ``mean_return`` at the last epoch; LQR: final exact optimality ``gap``.

:func:`welch_p` is the test of :mod:`.claims`: Welch's t-test
(``scipy.stats.ttest_ind(equal_var=False)``). When both groups have zero variance the test is
undefined; the difference is then decided exactly (p = 0 if the means differ in the tested
direction, else p = 1).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from scipy import stats


@dataclasses.dataclass(frozen=True)
class Stats:
    """Per-seed numbers of one (task, label); arrays over seeds (sorted by seed)."""

    curve: np.ndarray
    """eval_return, shape (seeds, epochs)."""
    mean_return: np.ndarray
    """Final mean-policy return per seed."""
    gap: np.ndarray | None
    """Final LQR gap per seed (None off LQR)."""

    @property
    def final(self) -> np.ndarray:
        """Final eval_return per seed."""
        return self.curve[:, -1]

    def summary(self) -> dict[str, float]:
        """Final mean and 95% CI half-width."""
        return {"final_mean": float(np.mean(self.final)), "final_ci95": ci95(self.final)}


def ci95(x: np.ndarray) -> float:
    """Half-width of the 95% Student-t interval of the mean (nan for fewer than 2 values)."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        return float("nan")
    return float(stats.t.ppf(0.975, len(x) - 1) * np.std(x, ddof=1) / math.sqrt(len(x)))


def final_stats(rows: list[dict[str, Any]]) -> dict[tuple[str, str], Stats]:
    """Groups result rows into :class:`Stats` per (task, label)."""
    groups: dict[tuple[str, str], dict[int, list[dict]]] = {}
    for r in rows:
        groups.setdefault((r["task"], r["label"]), {}).setdefault(r["seed"], []).append(r)
    out = {}
    for key, seeds in groups.items():
        runs = [sorted(seeds[s], key=lambda r: r["epoch"]) for s in sorted(seeds)]
        n = min(len(run) for run in runs)
        last = [run[n - 1] for run in runs]
        gaps = [r.get("gap") for r in last]
        out[key] = Stats(
            np.array([[r["eval_return"] for r in run[:n]] for run in runs], dtype=float),
            np.array([r["mean_return"] for r in last], dtype=float),
            None if any(g is None for g in gaps) else np.array(gaps, dtype=float),
        )
    return out


def welch_p(a: np.ndarray, b: np.ndarray, alternative: str) -> float:
    """Welch t-test p-value for mean(a) vs mean(b) (``alternative`` as in scipy)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(a) < 2 or len(b) < 2:
        return float("nan")
    if np.ptp(a) == 0 and np.ptp(b) == 0:
        d = a[0] - b[0]
        hit = {"two-sided": d != 0, "greater": d > 0, "less": d < 0}[alternative]
        return 0.0 if hit else 1.0
    return float(stats.ttest_ind(a, b, equal_var=False, alternative=alternative).pvalue)


def _rank_key(row: dict[str, Any]) -> float:
    """Best final mean first, NaN last."""
    return -row["final_mean"] if row["final_mean"] == row["final_mean"] else math.inf


def task_table(st: dict[tuple[str, str], Stats], task: str) -> list[dict[str, Any]]:
    """Ranked rows (best final mean first) of the metrics of one task."""
    labels = {lab: s for (t, lab), s in st.items() if t == task}
    start = float(np.mean([np.mean(s.curve[:, 0]) for s in labels.values()]))
    best = max(float(np.mean(s.final)) for s in labels.values())
    threshold = start + 0.95 * (best - start)
    out = []
    for lab, s in labels.items():
        mean_curve = s.curve.mean(axis=0)
        reached = np.flatnonzero(mean_curve >= threshold)
        out.append(
            {
                "label": lab,
                "seeds": len(s.final),
                "epochs": s.curve.shape[1],
                **s.summary(),
                "auc": float(np.mean(mean_curve)),
                "epochs_to_95": int(reached[0]) + 1 if len(reached) else None,
                "mean_return": float(np.mean(s.mean_return)),
                "gap_mean": None if s.gap is None else float(np.mean(s.gap)),
                "gap_ci95": None if s.gap is None else ci95(s.gap),
            }
        )
    return sorted(out, key=_rank_key)
