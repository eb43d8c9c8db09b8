"""The source's five claims, tested on the results (Welch t-tests on the final results).

Each task's results are judged by the one ranking rule (:mod:`.scoring`): the final return, on
the LQR tasks the final exact gap of the mean policy (lower is better).

Every comparison reports its effect size, the difference of the means over seeds (first minus
second) with its 95% Welch interval (:func:`.stats.difference`); the p-values of one claim are
Holm-adjusted together (:func:`.stats.holm`) and the verdict reads the adjusted ones. A verdict
needs at least :data:`MIN_SEEDS` seeds for every label the claim compares.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from benchmarks.leaderboard.model import Row, task_title
from benchmarks.leaderboard.scoring import METRIC_EXACT, metric
from benchmarks.leaderboard.stats import Key, Stats, difference, final_stats, holm, welch_p
from ps_envs import short_name

ALPHA = 0.05
MIN_SEEDS = 10
"""Fewest seeds per compared label for a verdict."""
FEW_SEEDS = f"not tested (n seeds < {MIN_SEEDS})"
MISSING = "not tested (missing results)"
PEND, PEND_FIXED, SHIP = (
    "ps_envs/Pendulum-v0",
    "ps_envs/PendulumFixed-v0",
    "ps_envs/ShipSteering-v0",
)
LQRS = ("ps_envs/LQR3-v0", "ps_envs/LQR5-v0", "ps_envs/LQR7-v0")
ADMDS = ("ADMD-1", "ADMD-2")


@dataclasses.dataclass(frozen=True)
class Comparison:
    """One two-sample comparison inside a claim: ``first`` minus ``second`` on ``task``."""

    task: str
    first: str
    second: str
    diff: float
    """mean(first) - mean(second) over seeds."""
    low: float
    high: float
    """The two-sided 95% Welch interval of ``diff`` (not adjusted for the several comparisons)."""
    p: float
    """Welch p-value with the claim's alternative (NaN when the claim tests no hypothesis)."""
    p_holm: float
    """``p`` Holm-adjusted over the claim's comparisons."""
    metric: str = "return"
    """What is compared: the final ``"return"``, or the final exact ``"gap"`` (LQR)."""


@dataclasses.dataclass(frozen=True)
class Claim:
    """One of the source's conclusions, tested on the results."""

    number: int
    statement: str
    rule: str
    verdict: str
    """"HOLDS", "DOES NOT HOLD", :data:`FEW_SEEDS` or :data:`MISSING`."""
    evidence: str
    comparisons: tuple[Comparison, ...] = ()


Outcome = tuple[str, str, tuple[Comparison, ...]]
Pair = tuple[str, str, str]
"""(task, first label, second label)."""


def _verdict(ok: bool) -> str:
    return "HOLDS" if ok else "DOES NOT HOLD"


def _by_task(st: dict[Key, Stats]) -> dict[str, dict[str, np.ndarray]]:
    """Final results of plain solver labels, task -> solver -> array over seeds.

    The task's metric (:func:`.scoring.metric`): final gaps on exact tasks (the only ones whose
    :class:`.stats.Stats` have gaps), else final returns.
    Tasks and solvers in sorted order, so the report does not depend on the rows' order.
    """
    out: dict[str, dict[str, np.ndarray]] = {}
    for (task, label), s in sorted(st.items()):  # not in the rows' (completion) order
        if label.plain:
            out.setdefault(task, {})[label.solver] = s.final if s.gap is None else s.gap
    return out


def _alternative(task: str, worse: bool | None) -> str:
    """Scipy's alternative for H1 "first is worse" (True), "better" (False) or two-sided (None).

    Lower is better on exact tasks (gaps), higher elsewhere (returns).
    """
    if worse is None:
        return "two-sided"
    greater = worse ^ (metric(task) != METRIC_EXACT)
    return "greater" if greater else "less"


def _best(f: dict, task: str, labels: Iterable[str]) -> str:
    """The label with the best mean on ``task`` (first of equals)."""
    sign = 1.0 if metric(task) == METRIC_EXACT else -1.0
    return min(labels, key=lambda a: sign * float(np.mean(f[task][a])))


def _few_seeds(f: dict, labels: Iterable[tuple[str, str]]) -> str | None:
    """Evidence of a label with fewer than MIN_SEEDS seeds, else None."""
    n, task, label = min((len(f[t][lab]), t, lab) for t, lab in labels)
    return None if n >= MIN_SEEDS else f"{task_title(task)} {label} has {n} seeds"


def _compare(f: dict, pairs: list[Pair], worse: bool | None) -> tuple[Comparison, ...]:
    p = [welch_p(f[t][a], f[t][b], _alternative(t, worse)) for t, a, b in pairs]
    return tuple(
        Comparison(t, a, b, *difference(f[t][a], f[t][b]), pi, qi, metric(t))
        for (t, a, b), pi, qi in zip(pairs, p, holm(p), strict=True)
    )


def _tested(
    f: dict,
    pairs: list[Pair],
    worse: bool | None,
    decide: Callable[[list[float]], bool],
    also: Iterable[tuple[str, str]] = (),
) -> Outcome:
    """The verdict ``decide(Holm-adjusted p)`` over ``pairs``; ``also``: more compared labels."""
    few = _few_seeds(f, [*also, *((t, lab) for t, a, b in pairs for lab in (a, b))])
    if few:
        return FEW_SEEDS, few, ()
    found = _compare(f, pairs, worse)
    k = sum(c.p_holm < ALPHA for c in found)
    evidence = f"{k} of {len(found)} significant (Holm-adjusted p < {ALPHA})"
    return _verdict(decide([c.p_holm for c in found])), evidence, found


def _claim1(f: dict) -> Outcome:
    pairs = [(t, a, "DMD") for t in sorted(f) if "DMD" in f[t] for a in ADMDS if a in f[t]]
    if not pairs:
        return MISSING, "no task has DMD and an ADMD variant", ()
    return _tested(f, pairs, True, lambda q: all(not x < ALPHA for x in q))


def _claim2(f: dict) -> Outcome:
    g = f.get(PEND, {})
    pairs = [(PEND, a, "DMD") for a in ADMDS if a in g and "DMD" in g]
    if not pairs:
        return MISSING, "Pendulum-v0 lacks DMD or ADMD results", ()
    return _tested(f, pairs, False, lambda q: any(x < ALPHA for x in q))


def _claim3(st: dict[Key, Stats]) -> Outcome:
    gaps: dict[str, dict[str, np.ndarray]] = {}
    for (task, label), s in sorted(st.items()):
        if task in LQRS and label.plain and label.solver in ("DMD", *ADMDS) and s.gap is not None:
            gaps.setdefault(task, {})[label.solver] = s.gap
    for t in LQRS:
        if "DMD" not in gaps.get(t, {}) or not set(ADMDS) & set(gaps[t]):
            return MISSING, f"{task_title(t)} lacks DMD or ADMD gap results", ()
    few = _few_seeds(gaps, [(t, lab) for t in LQRS for lab in gaps[t]])
    if few:
        return FEW_SEEDS, few, ()
    found = []
    for t in LQRS:
        best = min((a for a in ADMDS if a in gaps[t]), key=lambda a: float(np.mean(gaps[t][a])))
        d = difference(gaps[t]["DMD"], gaps[t][best])
        found.append(Comparison(t, "DMD", best, *d, float("nan"), float("nan"), METRIC_EXACT))
    adv = [c.diff for c in found]
    ev = ", ".join(f"{short_name(t)} {a:.4g}" for t, a in zip(LQRS, adv, strict=True))
    return _verdict(adv[0] < adv[1] < adv[2]), f"advantage {ev}", tuple(found)


def _claim4(f: dict) -> Outcome:
    tasks = (PEND_FIXED, PEND, SHIP)
    missing = [task_title(t) for t in tasks if "PGPE" not in f.get(t, {}) or len(f[t]) < 2]
    if missing:
        return MISSING, f"missing PGPE or another solver on {missing}", ()
    pairs = [(t, "PGPE", o) for t in tasks for o in f[t] if o != "PGPE"]
    return _tested(f, pairs, True, lambda q: all(x < ALPHA for x in q))


def _claim5(f: dict) -> Outcome:
    pairs, variants = [], []
    for t in sorted(f):
        found = [a for a in ADMDS if a in f[t]]
        if "REPS" in f[t] and found:
            pairs.append((t, _best(f, t, found), "REPS"))
            variants += [(t, a) for a in found]
    if not pairs:
        return MISSING, "no task has REPS and an ADMD variant", ()
    return _tested(f, pairs, None, lambda q: all(x > ALPHA for x in q), also=variants)


CLAIMS = (
    (
        "ADMD is at least as good as DMD on every task.",
        "on every task with results, neither ADMD variant's final result is significantly worse "
        "than DMD's (final return; LQR: final exact gap, lower is better; one-sided Welch, H1: "
        "ADMD worse than DMD, Holm-adjusted p < 0.05 counts as worse)",
    ),
    (
        "ADMD clearly beats DMD on the random-start pendulum.",
        "on Pendulum-v0 at least one ADMD variant's final return is significantly above DMD's "
        "(one-sided Welch, H1: ADMD > DMD, Holm-adjusted p < 0.05)",
    ),
    (
        "ADMD's advantage over DMD grows with the LQR dimension.",
        "the advantage = DMD's mean final gap minus the best ADMD variant's mean final gap "
        "strictly increases LQR3 < LQR5 < LQR7 (all three needed; a comparison of the estimates, "
        "no test)",
    ),
    (
        "PGPE is worse than the others on the pendulums and ship steering.",
        "on PendulumFixed, Pendulum and ShipSteering PGPE's final return is significantly below "
        "every other solver's (one-sided Welch, H1: PGPE < other, Holm-adjusted p < 0.05 for "
        "every pair)",
    ),
    (
        "REPS and ADMD perform alike.",
        "on every task with results, the ADMD variant with the better mean final result and REPS "
        "do not differ significantly (final return; LQR: final exact gap; two-sided Welch, "
        "Holm-adjusted p > 0.05)",
    ),
)


def evaluate_claims(rows: Sequence[Row]) -> list[Claim]:
    """Tests the source's claims (1)-(5) on result rows; see :data:`CLAIMS` for the rules.

    Only plain labels enter (:attr:`.model.Label.plain`); each needs >= :data:`MIN_SEEDS` seeds.
    """
    st = final_stats(rows)
    f = _by_task(st)
    outcomes = (_claim1(f), _claim2(f), _claim3(st), _claim4(f), _claim5(f))
    return [
        Claim(i + 1, statement, rule, verdict, evidence, found)
        for i, ((statement, rule), (verdict, evidence, found)) in enumerate(
            zip(CLAIMS, outcomes, strict=True)
        )
    ]
