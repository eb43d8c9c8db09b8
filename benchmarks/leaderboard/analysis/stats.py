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
* mean-policy return: ``mean_return`` (undiscounted) and ``mean_discounted`` (discounted with
  the protocol's discount) at the last epoch; the discounted one ranks the tasks without an
  exact optimum, the mean log10 final gap ranks the LQR tasks (:func:`task_table`);
* search diagnostics (when the rows carry them): ``log_std`` and ``ess`` per epoch.

Intervals of a mean over seeds are bootstrap percentile intervals (:func:`bootstrap_interval`,
``scipy.stats.bootstrap``): they never leave the range of the data, unlike a Student-t interval
on the heavy tails of LQR returns and gaps. :func:`ci95` (Student-t) remains for the sweep.

:mod:`.claims` tests with the rank tests of :func:`shift_p` (with a margin, TOST:
:func:`equivalence_p`), the effect :func:`shift_estimate`, Welch's contrast
(:func:`welch_contrast`) for claim 3, the power :func:`detectable_shift` and the Holm adjustment
:func:`holm`. :func:`difference` gives a difference of means with its Welch interval (the CRN
section).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import stats

from benchmarks.leaderboard.analysis.scoring import Metric, log_gaps
from benchmarks.leaderboard.data.model import Label, Row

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
    policy_curve: np.ndarray
    """Mean-policy discounted return (the protocol's discount), shape (seeds, epochs): the
    primary reading of a task without an exact optimum."""
    gaps: np.ndarray | None
    """LQR gap, shape (seeds, epochs) (None off LQR)."""
    diagnostics: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    """:data:`DIAGNOSTICS` name -> shape (seeds, epochs), NaN where a row lacks the value."""

    @property
    def final(self) -> np.ndarray:
        """Final eval_return per seed."""
        return self.curve[:, -1]

    @property
    def mean_discounted(self) -> np.ndarray:
        """Final mean-policy discounted return per seed."""
        return self.policy_curve[:, -1]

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
            _column(runs, "mean_discounted"),
            _column(runs, "gap") if Metric.of(key[0]).exact else None,
            {name: _column(runs, name) for name in DIAGNOSTICS},
        )
    return out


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


@dataclasses.dataclass(frozen=True)
class Interval:
    """A mean over seeds and its 95% bootstrap interval (None: no values, e.g. no gaps)."""

    mean: float | None
    lo: float | None
    hi: float | None

    @classmethod
    def of(cls, x: np.ndarray | None) -> Interval:
        """The interval of ``x`` (:func:`bootstrap_interval`); all None if ``x`` is None."""
        if x is None:
            return cls(None, None, None)
        lo, hi = bootstrap_interval(x)
        return cls(float(np.mean(x)), float(lo), float(hi))


@dataclasses.dataclass(frozen=True)
class TaskRow:
    """One label's line of a task table (:func:`task_table`)."""

    label: Label
    lqr: bool
    """The task has an exact optimum (:attr:`.scoring.Metric.exact`)."""
    seeds: int
    epochs: int
    final: Interval
    """The sampled policies' final return."""
    final_median: float
    """Its median over seeds."""
    policy: Interval
    """The final mean policy's discounted return."""
    auc: float
    """The area under the score curve as shown (:meth:`.scoring.Metric.shown_auc`)."""
    mean_return: float
    """The final mean policy's undiscounted return, mean over seeds."""
    gap: Interval
    """The final exact gap (None off the exact tasks)."""
    log_gap: Interval
    """Its log10 (the geometric mean gap is ``10**log_gap.mean``)."""


def task_table(st: dict[Key, Stats], task: str) -> list[TaskRow]:
    """Ranked rows (best first, :meth:`.scoring.Metric.rank_key`) of the metrics of one task.

    The primary reading is the final mean policy's: its discounted return (``policy``), on an
    exact task its exact gap, ranked by the mean log10 gap (``log_gap``, the geometric mean
    gap: one diverged run cannot decide it). The sampled-policy return (``final``) and the
    mean of the raw gaps (``gap``) stay as columns.
    """
    labels = {lab: s for (t, lab), s in sorted(st.items()) if t == task}
    metric = Metric.of(task)
    scores = {lab: metric.scores(s.curve, s.gaps).mean(axis=0) for lab, s in labels.items()}
    out = []
    for lab, s in labels.items():
        final_logs = None if s.log_gaps is None else s.log_gaps[:, -1]
        out.append(
            TaskRow(
                label=lab,
                lqr=metric.exact,
                seeds=len(s.final),
                epochs=s.curve.shape[1],
                final=Interval.of(s.final),
                final_median=float(np.median(s.final)),
                policy=Interval.of(s.mean_discounted),
                auc=float(metric.shown_auc(np.mean(scores[lab]))),
                mean_return=float(np.mean(s.mean_return)),
                gap=Interval.of(s.gap),
                log_gap=Interval.of(final_logs),
            )
        )
    return sorted(out, key=lambda r: metric.rank_key(r.policy.mean, r.log_gap.mean))


# ---- the claims' tests: rank tests with a margin, a Welch contrast, power -----------------------

POWER = 0.8
"""The power at which a claim's minimum detectable effect is given."""
MW_EFFICIENCY = 3 / math.pi
"""Asymptotic relative efficiency of the Mann-Whitney test to the t-test under normal data: the
Mann-Whitney test needs 1 / 0.955 times the seeds for the same power."""
FLOOR = -1e300
"""Non-finite normalized scores (diverged runs) enter the rank tests as this, the worst score."""


def floored(x: np.ndarray) -> np.ndarray:
    """``x`` as float with NaN and -inf replaced by :data:`FLOOR` (ranks them last, finitely)."""
    x = np.asarray(x, dtype=float)
    return np.where(np.isfinite(x) | (x == np.inf), x, FLOOR)


def shift_p(x: np.ndarray, y: np.ndarray, alternative: str, shift: float = 0.0) -> float:
    """One-sided Mann-Whitney p-value of H1 "x + shift is stochastically greater (less) than y".

    ``alternative`` is ``"greater"`` or ``"less"`` (scipy's). Under the location-shift model,
    ``alternative="greater", shift=m`` tests H0: x - y <= -m against H1: x - y > -m (the
    non-inferiority test with margin m); ``shift=0`` is the plain one-sided test. scipy's
    ``mannwhitneyu`` (method "auto": exact without ties for small samples, else the normal
    approximation with tie and continuity corrections).
    """
    a, b = floored(x) + shift, floored(y)
    if len(a) < 2 or len(b) < 2:
        return float("nan")
    return float(stats.mannwhitneyu(a, b, alternative=alternative).pvalue)


def equivalence_p(x: np.ndarray, y: np.ndarray, margin: float) -> float:
    """TOST p-value of H1: -margin < x - y < margin: the larger of two one-sided shift tests."""
    return max(shift_p(x, y, "greater", margin), shift_p(x, y, "less", -margin))


def beyond_margin_p(x: np.ndarray, y: np.ndarray, margin: float) -> float:
    """p-value of H1: |x - y| > margin (the opposite of equivalence), Bonferroni over the sides."""
    return min(1.0, 2 * min(shift_p(x, y, "greater", -margin), shift_p(x, y, "less", margin)))


def shift_estimate(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Hodges-Lehmann shift ``median(x_i - y_j)`` and its 95% distribution-free interval.

    The interval (Moses) takes the k-th smallest and largest pairwise differences, k from the
    normal approximation of the Mann-Whitney statistic: it is the set of shifts that the
    two-sided 5% test would not reject, so it matches the claims' tests.
    """
    a, b = floored(x), floored(y)
    d = np.sort((a[:, None] - b[None, :]).ravel())
    n1, n2 = len(a), len(b)
    est = float(np.median(d))
    k = int(
        math.floor(n1 * n2 / 2 - stats.norm.ppf(0.975) * math.sqrt(n1 * n2 * (n1 + n2 + 1) / 12))
    )
    if k < 0:
        return est, float("nan"), float("nan")
    return est, float(d[k]), float(d[len(d) - 1 - k])


def superiority_probability(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + P(X = Y) / 2 over the pairs of the two samples: U / (n1 n2)."""
    a, b = floored(x), floored(y)
    return float(np.mean((a[:, None] > b[None, :]) + 0.5 * (a[:, None] == b[None, :])))


def robust_sd(x: np.ndarray, y: np.ndarray) -> float:
    """Pooled robust standard deviation of two samples: IQR / 1.349 (the normal's), pooled."""
    s = [float(np.subtract(*np.percentile(floored(v), [75, 25]))) / 1.349 for v in (x, y)]
    return math.sqrt((s[0] ** 2 + s[1] ** 2) / 2)


def detectable_shift(
    n1: int, n2: int, sd: float, family: int, two_sided_power: bool = False
) -> float:
    """The shift a one-sided Mann-Whitney test at level 0.05 / ``family`` detects with 80% power.

    Normal shift model with standard deviation ``sd``, the Mann-Whitney test's efficiency
    :data:`MW_EFFICIENCY` (Noether's approximation): ``(z_{1 - a} + z_{0.8}) sd sqrt(1/n1 +
    1/n2) / sqrt(3 / pi)``, ``a`` the first (smallest) level of Holm's procedure. For an
    equivalence test (``two_sided_power``) the smallest margin it shows with 80% power when the
    true difference is 0: ``z_{0.9}`` in place of ``z_{0.8}``.
    """
    z = stats.norm.ppf(1 - 0.05 / family) + stats.norm.ppf(
        1 - (1 - POWER) / 2 if two_sided_power else POWER
    )
    return float(z * sd * math.sqrt(1 / n1 + 1 / n2) / math.sqrt(MW_EFFICIENCY))


def seeds_needed(n: int, detectable: float, effect: float) -> int | None:
    """Seeds per label at which ``detectable`` (found at ``n`` seeds) shrinks to ``effect``.

    A detectable effect scales as 1 / sqrt(seeds). None when it is 0 or not finite (nothing
    varies, or diverged runs make the spread infinite).
    """
    if not (detectable > 0 and math.isfinite(detectable)):
        return None
    return max(2, math.ceil(n * (detectable / effect) ** 2))


@dataclasses.dataclass(frozen=True)
class Contrast:
    """A Welch test of a contrast ``sum_i c_i mean(x_i)`` of independent groups."""

    value: float
    se: float
    df: float

    def p(self, alternative: str) -> float:
        """One-sided p-value of H1: contrast > 0 (``"greater"``) or < 0 (``"less"``)."""
        if self.se == 0:
            hit = self.value > 0 if alternative == "greater" else self.value < 0
            return 0.0 if hit else 1.0
        t = self.value / self.se
        return float(
            stats.t.sf(t, self.df) if alternative == "greater" else stats.t.cdf(t, self.df)
        )

    def interval(self) -> tuple[float, float]:
        """The two-sided 95% interval of the contrast."""
        half = float(stats.t.ppf(0.975, self.df) * self.se) if self.se > 0 else 0.0
        return self.value - half, self.value + half

    def detectable(self, family: int) -> float:
        """The contrast a one-sided test at 0.05 / ``family`` detects with 80% power."""
        q = stats.t.ppf(1 - 0.05 / family, self.df) + stats.t.ppf(POWER, self.df)
        return float(q * self.se)


def welch_contrast(groups: Sequence[np.ndarray], weights: Sequence[float]) -> Contrast:
    """The contrast ``sum_i w_i mean(g_i)`` with Welch's standard error and degrees of freedom.

    ``se^2 = sum_i w_i^2 s_i^2 / n_i``; Satterthwaite: ``df = se^4 / sum_i (w_i^2 s_i^2 /
    n_i)^2 / (n_i - 1)``. With two groups and weights (1, -1) this is Welch's t-test
    (``scipy.stats.ttest_ind(equal_var=False)``).
    """
    g = [np.asarray(x, dtype=float) for x in groups]
    value = float(sum(w * np.mean(x) for w, x in zip(weights, g, strict=True)))
    parts = [w**2 * np.var(x, ddof=1) / len(x) for w, x in zip(weights, g, strict=True)]
    se2 = float(sum(parts))
    if se2 == 0:
        return Contrast(value, 0.0, math.inf)
    df = se2**2 / sum(p**2 / (len(x) - 1) for p, x in zip(parts, g, strict=True))
    return Contrast(value, math.sqrt(se2), float(df))
