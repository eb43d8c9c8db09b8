"""Tables, learning-curve plots and the claims of the leaderboard (pure functions of the rows).

Metrics per (task, label), over the seeds of the results:

* final return: ``eval_return`` at the last epoch (mean undiscounted return of policies sampled
  from the search distribution), mean and 95% Student-t interval ``t_{0.975,n-1} s / sqrt(n)``;
* AUC: mean ``eval_return`` over all epochs (and seeds);
* epochs to 95%: first epoch whose seed-mean curve reaches ``start + 0.95 (best - start)``, where
  ``start`` is the mean first-epoch ``eval_return`` over all labels of the task and ``best`` the
  best label's final mean; "-" if never;
* mean-policy return: ``mean_return`` at the last epoch; LQR: final exact optimality ``gap``.

Claims use Welch t-tests (``scipy.stats.ttest_ind(equal_var=False)``) on the final returns.
When both groups have zero variance the test is undefined; the difference is then decided exactly
(p = 0 if the means differ in the tested direction, else p = 1).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from scipy import stats

ALPHA = 0.05
PEND, PEND_FIXED, SHIP = (
    "ps_envs/Pendulum-v0",
    "ps_envs/PendulumFixed-v0",
    "ps_envs/ShipSteering-v0",
)
LQRS = ("ps_envs/LQR3-v0", "ps_envs/LQR5-v0", "ps_envs/LQR7-v0")
ADMDS = ("ADMD-1", "ADMD-2")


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
        """Final mean, 95% CI half-width and number of seeds."""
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


@dataclasses.dataclass(frozen=True)
class Claim:
    """One of the source's conclusions, tested on the results."""

    number: int
    statement: str
    rule: str
    verdict: str
    """"HOLDS", "DOES NOT HOLD" or "NOT TESTED"."""
    evidence: str


def _verdict(ok: bool) -> str:
    return "HOLDS" if ok else "DOES NOT HOLD"


def _by_task(st: dict[tuple[str, str], Stats]) -> dict[str, dict[str, np.ndarray]]:
    """Final returns of plain solver labels (no ablation overrides), task -> solver -> array."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for (task, label), s in st.items():
        if "[" not in label and len(s.final) >= 2:
            out.setdefault(task, {})[label] = s.final
    return out


def _claim1(f: dict) -> tuple[str, str]:
    tests = [
        (t, a, welch_p(f[t][a], f[t]["DMD"], "less"))
        for t in sorted(f)
        if "DMD" in f[t]
        for a in ADMDS
        if a in f[t]
    ]
    if not tests:
        return "NOT TESTED", "no task has DMD and an ADMD variant with >= 2 seeds"
    ev = "; ".join(f"{t[8:]} {a}: p={p:.3g}" for t, a, p in tests)
    return _verdict(all(not p < ALPHA for _, _, p in tests)), ev


def _claim2(f: dict) -> tuple[str, str]:
    g = f.get(PEND, {})
    tests = [(a, welch_p(g[a], g["DMD"], "greater")) for a in ADMDS if a in g and "DMD" in g]
    if not tests:
        return "NOT TESTED", "Pendulum-v0 lacks DMD or ADMD results"
    return _verdict(any(p < ALPHA for _, p in tests)), "; ".join(
        f"{a}: p={p:.3g}" for a, p in tests
    )


def _claim3(st: dict[tuple[str, str], Stats]) -> tuple[str, str]:
    adv = []
    for t in LQRS:
        gaps = {lab: s.gap for (task, lab), s in st.items() if task == t and s.gap is not None}
        admd = [float(np.mean(gaps[a])) for a in ADMDS if a in gaps]
        if "DMD" not in gaps or not admd:
            return "NOT TESTED", f"{t[8:]} lacks DMD or ADMD gap results"
        adv.append(float(np.mean(gaps["DMD"])) - min(admd))
    ev = ", ".join(f"{t[8:-3]} {a:.4g}" for t, a in zip(LQRS, adv, strict=True))
    return _verdict(adv[0] < adv[1] < adv[2]), f"advantage {ev}"


def _claim4(f: dict) -> tuple[str, str]:
    tasks = (PEND_FIXED, PEND, SHIP)
    missing = [t[8:] for t in tasks if "PGPE" not in f.get(t, {}) or len(f[t]) < 2]
    if missing:
        return "NOT TESTED", f"missing PGPE or another solver on {missing}"
    tests = [
        (t, o, welch_p(f[t]["PGPE"], f[t][o], "less")) for t in tasks for o in f[t] if o != "PGPE"
    ]
    ev = "; ".join(f"{t[8:]} vs {o}: p={p:.3g}" for t, o, p in tests)
    return _verdict(all(p < ALPHA for _, _, p in tests)), ev


def _claim5(f: dict) -> tuple[str, str]:
    tests = []
    for t in sorted(f):
        variants = [a for a in ADMDS if a in f[t]]
        if "REPS" in f[t] and variants:
            best = max(variants, key=lambda a: np.mean(f[t][a]))
            tests.append((t, best, welch_p(f[t][best], f[t]["REPS"], "two-sided")))
    if not tests:
        return "NOT TESTED", "no task has REPS and an ADMD variant with >= 2 seeds"
    ev = "; ".join(f"{t[8:]} {a} vs REPS: p={p:.3g}" for t, a, p in tests)
    return _verdict(all(p > ALPHA for _, _, p in tests)), ev


CLAIMS = (
    (
        "ADMD is at least as good as DMD on every task.",
        "on every task with results, neither ADMD variant's final return is significantly below "
        "DMD's (one-sided Welch, H1: ADMD < DMD, p < 0.05 counts as worse)",
    ),
    (
        "ADMD clearly beats DMD on the random-start pendulum.",
        "on Pendulum-v0 at least one ADMD variant's final return is significantly above DMD's "
        "(one-sided Welch, H1: ADMD > DMD, p < 0.05)",
    ),
    (
        "ADMD's advantage over DMD grows with the LQR dimension.",
        "the advantage = DMD's mean final gap minus the best ADMD variant's mean final gap "
        "strictly increases LQR3 < LQR5 < LQR7 (all three needed)",
    ),
    (
        "PGPE is worse than the others on the pendulums and ship steering.",
        "on PendulumFixed, Pendulum and ShipSteering PGPE's final return is significantly below "
        "every other solver's (one-sided Welch, H1: PGPE < other, p < 0.05 for every pair)",
    ),
    (
        "REPS and ADMD perform alike.",
        "on every task with results, the ADMD variant with the higher mean final return and REPS "
        "do not differ significantly (two-sided Welch p > 0.05)",
    ),
)


def evaluate_claims(rows: list[dict[str, Any]]) -> list[Claim]:
    """Tests the source's claims (1)-(5) on result rows; see :data:`CLAIMS` for the rules.

    Only labels without ablation overrides and with >= 2 seeds enter the tests.
    """
    st = final_stats(rows)
    f = _by_task(st)
    outcomes = (_claim1(f), _claim2(f), _claim3(st), _claim4(f), _claim5(f))
    return [
        Claim(i + 1, statement, rule, verdict, evidence)
        for i, ((statement, rule), (verdict, evidence)) in enumerate(
            zip(CLAIMS, outcomes, strict=True)
        )
    ]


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
    return sorted(
        out, key=lambda r: -r["final_mean"] if r["final_mean"] == r["final_mean"] else 1e300
    )
