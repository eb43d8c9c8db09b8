"""The source's five claims, tested on the results (Welch t-tests on the final returns)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from benchmarks.leaderboard.stats import Stats, final_stats, welch_p

ALPHA = 0.05
PEND, PEND_FIXED, SHIP = (
    "ps_envs/Pendulum-v0",
    "ps_envs/PendulumFixed-v0",
    "ps_envs/ShipSteering-v0",
)
LQRS = ("ps_envs/LQR3-v0", "ps_envs/LQR5-v0", "ps_envs/LQR7-v0")
ADMDS = ("ADMD-1", "ADMD-2")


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
    """Final returns of plain solver labels (no ablation overrides), task -> solver -> array.

    Tasks and solvers in sorted order, so the report does not depend on the rows' order.
    """
    out: dict[str, dict[str, np.ndarray]] = {}
    for (task, label), s in sorted(st.items()):  # not in the rows' (completion) order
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
