"""Metrics of the leaderboard per (task, label): pure functions of the result rows.

The ranking rule is :mod:`.scoring`'s. Over the seeds of the results:

* final return: ``eval_return`` at the last epoch (mean undiscounted return of policies sampled
  from the search distribution), its mean;
* LQR: final ``gap``, the exact optimality gap ``(J* - J) / |J*|`` of the mean policy, its mean;
* AUC: mean ``eval_return`` over all epochs (and seeds); LQR: mean ``log10(gap)`` over all
  epochs and seeds (gaps floored at :data:`.scoring.GAP_FLOOR`);
* epochs to 95%: first epoch whose seed-mean score curve reaches ``start + 0.95 (best - start)``,
  where ``start`` is the mean first-epoch score over all labels of the task and ``best`` the best
  label's final mean score; the score is ``eval_return``, on LQR ``-log10(gap)``; "-" if never;
* mean-policy return: ``mean_return`` at the last epoch;
* search diagnostics (when the rows carry them): ``log_std`` and ``ess`` per epoch.

Intervals of a mean over seeds are bootstrap percentile intervals (:func:`bootstrap_interval`,
``scipy.stats.bootstrap``): they never leave the range of the data, unlike a Student-t interval
on the heavy tails of LQR returns and gaps. :func:`ci95` (Student-t) remains for the sweep.

:func:`welch_p` is the test of :mod:`.claims`: Welch's t-test
(``scipy.stats.ttest_ind(equal_var=False)``). When both groups have zero variance the test is
undefined; the difference is then decided exactly (p = 0 if the means differ in the tested
direction, else p = 1). :func:`difference` gives the effect size with its Welch interval and
:func:`holm` the Holm adjustment of a claim's several p-values.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import stats

from benchmarks.leaderboard.model import Label, Row, has_exact_optimum
from benchmarks.leaderboard.scoring import final_key, log_gaps

LEVEL = 0.95
"""Confidence level of every bootstrap interval."""
DIAGNOSTICS = ("log_std", "ess")
"""The search diagnostics of the rows that the report plots (absent keys read as None)."""
RESAMPLES = 9999
"""Bootstrap resamples of an interval in a table."""
BAND_RESAMPLES = 2000
"""Bootstrap resamples of a band in a figure (every epoch of every label: kept fast)."""
BOOTSTRAP_SEED = 0
"""Seed of the ``np.random.Generator`` of every bootstrap: the report is deterministic."""


@dataclasses.dataclass(frozen=True)
class Stats:
    """Per-seed numbers of one (task, label); arrays over seeds (sorted by seed)."""

    curve: np.ndarray
    """eval_return, shape (seeds, epochs)."""
    mean_return: np.ndarray
    """Final mean-policy return per seed."""
    gaps: np.ndarray | None
    """LQR gap, shape (seeds, epochs) (None off LQR)."""
    diagnostics: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    """:data:`DIAGNOSTICS` name -> shape (seeds, epochs), NaN where a row lacks the value."""
    mean_discounted: np.ndarray | None = None
    """Final discounted mean-policy return per seed (``mean_discounted``; None: not given)."""

    @property
    def final(self) -> np.ndarray:
        """Final eval_return per seed."""
        return self.curve[:, -1]

    @property
    def gap(self) -> np.ndarray | None:
        """Final LQR gap per seed (None off LQR)."""
        return None if self.gaps is None else self.gaps[:, -1]

    @property
    def log_gaps(self) -> np.ndarray | None:
        """``log10(max(gap, .scoring.GAP_FLOOR))``, shape (seeds, epochs) (None off LQR)."""
        return None if self.gaps is None else log_gaps(self.gaps)

    def summary(self) -> dict[str, float]:
        """Final mean and 95% Student-t half-width (the sweep's record)."""
        return {"final_mean": float(np.mean(self.final)), "final_ci95": ci95(self.final)}


def ci95(x: np.ndarray) -> float:
    """Half-width of the 95% Student-t interval of the mean (nan for fewer than 2 values)."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        return float("nan")
    return float(stats.t.ppf(0.975, len(x) - 1) * np.std(x, ddof=1) / math.sqrt(len(x)))


def bootstrap_interval(x: np.ndarray, resamples: int = RESAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """:data:`LEVEL` (95%) bootstrap percentile interval of the mean over axis 0 (the seeds).

    ``x`` has shape (seeds, ...); the interval has shape (...). The seeds are resampled jointly
    over the other axes (a resample takes whole learning curves). Each resample's mean lies in the
    data's range, so the interval does too (clipped to it against rounding). NaN where a column
    holds a non-finite value or there are fewer than 2 seeds; constant data give [c, c].
    """
    x = np.asarray(x, dtype=float)
    flat = x.reshape(len(x), -1)
    lo, hi = np.full(flat.shape[1], np.nan), np.full(flat.shape[1], np.nan)
    ok = np.isfinite(flat).all(axis=0)
    if len(x) >= 2 and ok.any():
        res = stats.bootstrap(
            (flat[:, ok],),
            np.mean,
            n_resamples=resamples,
            vectorized=True,
            axis=0,
            confidence_level=LEVEL,
            method="percentile",
            rng=np.random.default_rng(BOOTSTRAP_SEED),
        )
        low, high = flat[:, ok].min(axis=0), flat[:, ok].max(axis=0)
        lo[ok] = np.clip(res.confidence_interval.low, low, high)
        hi[ok] = np.clip(res.confidence_interval.high, low, high)
    return lo.reshape(x.shape[1:]), hi.reshape(x.shape[1:])


def _value(row: Row, key: str) -> Any:
    """A record field or a diagnostic of the row (None if it has neither)."""
    if hasattr(row.record, key):
        return getattr(row.record, key)
    return getattr(getattr(row.record, "diagnostics", None), key, None)


def _column(runs: list[list[Row]], key: str) -> np.ndarray:
    """The rows' ``key`` as float array (seeds, epochs); None reads as NaN."""
    values = [[_value(r, key) for r in run] for run in runs]
    return np.array([[np.nan if v is None else v for v in run] for run in values], dtype=float)


Key = tuple[str, Label]
"""(task, label)."""


def final_stats(rows: Sequence[Row]) -> dict[Key, Stats]:
    """Groups result rows into :class:`Stats` per (task, label); gaps on exact tasks only."""
    groups: dict[Key, dict[int, list[Row]]] = {}
    for r in rows:
        groups.setdefault((r.task, r.label), {}).setdefault(r.seed, []).append(r)
    out = {}
    for key, seeds in groups.items():
        runs = [sorted(seeds[s], key=lambda r: r.epoch) for s in sorted(seeds)]
        n = min(len(run) for run in runs)
        runs = [run[:n] for run in runs]
        out[key] = Stats(
            _column(runs, "eval_return"),
            _column(runs, "mean_return")[:, -1],
            _column(runs, "gap") if has_exact_optimum(key[0]) else None,
            {name: _column(runs, name) for name in DIAGNOSTICS},
            _column(runs, "mean_discounted")[:, -1],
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


def difference(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """Effect size ``mean(a) - mean(b)`` and its two-sided 95% Welch interval.

    Welch: standard error ``sqrt(s_a^2/n_a + s_b^2/n_b)``, Welch-Satterthwaite degrees of freedom;
    [d, d] when both groups are constant, NaN interval for fewer than 2 values in a group.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = float(np.mean(a) - np.mean(b))
    if len(a) < 2 or len(b) < 2:
        return d, float("nan"), float("nan")
    va, vb = np.var(a, ddof=1) / len(a), np.var(b, ddof=1) / len(b)
    if va + vb == 0:
        return d, d, d
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    half = float(stats.t.ppf(0.975, df) * math.sqrt(va + vb))
    return d, d - half, d + half


def holm(p: list[float] | np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values: ``max_{j <= i} min(1, (m - j + 1) p_(j))``.

    ``p_(1) <= ... <= p_(m)`` are the sorted p-values; rejecting every hypothesis whose adjusted
    p is below alpha controls the family-wise error at alpha. NaN stays NaN (sorted last).
    """
    p = np.asarray(p, dtype=float)
    order = np.argsort(np.where(np.isnan(p), np.inf, p), kind="stable")
    factors = len(p) - np.arange(len(p))
    adjusted = np.minimum(1.0, np.maximum.accumulate(factors * p[order]))
    out = np.empty_like(p)
    out[order] = adjusted
    return out


def _score(s: Stats, lqr: bool) -> np.ndarray:
    """Higher is better, (seeds, epochs): eval_return, on LQR -log10(gap)."""
    return -s.log_gaps if lqr and s.log_gaps is not None else s.curve


def _mean_and_interval(x: np.ndarray | None, prefix: str) -> dict[str, float | None]:
    if x is None:
        return {f"{prefix}_mean": None, f"{prefix}_lo": None, f"{prefix}_hi": None}
    lo, hi = bootstrap_interval(x)
    return {
        f"{prefix}_mean": float(np.mean(x)),
        f"{prefix}_lo": float(lo),
        f"{prefix}_hi": float(hi),
    }


def _rank_key(row: dict[str, Any]) -> float:
    return final_key(row["lqr"], row["final_mean"], row["gap_mean"])


def task_table(st: dict[Key, Stats], task: str) -> list[dict[str, Any]]:
    """Ranked rows (best first, :func:`.scoring.final_key`) of the metrics of one task."""
    labels = {lab: s for (t, lab), s in sorted(st.items()) if t == task}
    lqr = has_exact_optimum(task)
    scores = {lab: _score(s, lqr).mean(axis=0) for lab, s in labels.items()}
    out = []
    for lab, s in labels.items():
        out.append(
            {
                "label": lab,
                "lqr": lqr,
                "seeds": len(s.final),
                "epochs": s.curve.shape[1],
                **_mean_and_interval(s.final, "final"),
                "auc": float(-np.mean(scores[lab]) if lqr else np.mean(scores[lab])),
                "mean_return": float(np.mean(s.mean_return)),
                **_mean_and_interval(s.gap, "gap"),
            }
        )
    return sorted(out, key=_rank_key)
