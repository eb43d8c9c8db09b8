"""The source's five claims as stated hypotheses, each tested on the results.

Every claim is tested in the source's own scope (its tasks, its solvers) by the test its
statement needs, with three outcomes (:data:`HOLDS`, :data:`DOES_NOT_HOLD`,
:data:`INCONCLUSIVE`); where the project widens the scope (all tasks, CMA-ES and DMD among "the
others") or reads the statement another way, that is a second, labelled line under the claim,
never its verdict.

The measure is the normalized score of the final mean policy (:func:`.across.normalized`: the
discounted return the solvers train on, scaled between the task's W = 0 policy and its external
reference; on the LQR tasks it is linear in the exact gap). Diverged runs make it heavy-tailed,
so the comparisons are Mann-Whitney rank tests (:func:`.stats.shift_p`: superiority one-sided,
non-inferiority with a margin, equivalence by two one-sided tests) with the Hodges-Lehmann shift
and its distribution-free interval as the effect (:func:`.stats.shift_estimate`). Claim 3 is a
trend on the exact LQR gaps and is tested on log10 gaps (Welch's test of the linear contrast,
:func:`.stats.welch_contrast`). The p-values of one line are Holm-adjusted together
(:func:`.stats.holm`). Each line gives the effect its test could detect with 80% power at its
seeds and the seeds its margin would need (:func:`.stats.detectable_shift`).

A line tests its hypotheses against their opposites:

* ``all`` (the statement holds for every comparison): HOLDS when every Holm-adjusted p is below
  :data:`ALPHA`; DOES NOT HOLD when the opposite is shown for some comparison;
* ``any`` (for some ADMD variant): HOLDS when one comparison shows it; DOES NOT HOLD when every
  comparison shows the opposite;
* otherwise INCONCLUSIVE. A verdict needs at least :data:`MIN_SEEDS` seeds per compared label.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from benchmarks.leaderboard.analysis.across import curves
from benchmarks.leaderboard.analysis.scoring import log_gaps
from benchmarks.leaderboard.analysis.stats import (
    Contrast,
    beyond_margin_p,
    detectable_shift,
    equivalence_p,
    final_stats,
    holm,
    robust_sd,
    seeds_needed,
    shift_estimate,
    shift_p,
    superiority_probability,
    welch_contrast,
)
from benchmarks.leaderboard.data.model import Row, task_title
from ps_envs import short_name

ALPHA = 0.05
MIN_SEEDS = 10
"""Fewest seeds per compared label for a verdict."""
MARGIN = 0.1
"""The margin of the non-inferiority and equivalence tests and the effect of interest of the
superiority tests, in normalized-score units (a tenth of the way from the W = 0 policy to the
task's reference)."""
TREND_EFFECT = 0.5
"""Claim 3's effect of interest: the growth of the advantage from LQR3 to LQR7, in decades of
the exact gap (a factor of about 3)."""
HOLDS, DOES_NOT_HOLD, INCONCLUSIVE = "HOLDS", "DOES NOT HOLD", "INCONCLUSIVE"
FEW_SEEDS = f"not tested (fewer than {MIN_SEEDS} seeds)"
MISSING = "not tested (missing results)"
PEND, PEND_FIXED, SHIP = (
    "ps_envs/Pendulum-v0",
    "ps_envs/PendulumFixed-v0",
    "ps_envs/ShipSteering-v0",
)
SOURCE_TASKS = (PEND_FIXED, PEND, SHIP)
"""The tasks on which the source compared PGPE, REPS and ADMD (claims 4 and 5)."""
LQRS = ("ps_envs/LQR3-v0", "ps_envs/LQR5-v0", "ps_envs/LQR7-v0")
ADMDS = ("ADMD-1", "ADMD-2")
SCORE, AUC = "final score", "score AUC"
ADVANTAGE, TREND = "log10-gap advantage on LQR7", "log10-gap advantage, LQR7 - LQR3"


@dataclasses.dataclass(frozen=True)
class Comparison:
    """One comparison of a claim's line: ``first`` against ``second`` on ``task``."""

    task: str
    first: str
    second: str
    measure: str
    """:data:`SCORE` (final normalized score), :data:`AUC` (its mean over epochs) or
    :data:`ADVANTAGE` and :data:`TREND` (claim 3: the log10-gap advantage over DMD on LQR7 and
    its linear contrast over the dimensions)."""
    estimate: float
    """Hodges-Lehmann shift first - second (claim 3: the contrast, decades)."""
    low: float
    high: float
    """Its two-sided 95% interval (not adjusted for the line's several comparisons)."""
    p: float
    """p-value of the line's hypothesis for this comparison."""
    p_holm: float
    """``p`` Holm-adjusted over the line (claim 2: over the variants, each the larger p of its
    two parts)."""
    opposite_p: float
    """p-value of the opposite (a deficit, or a difference beyond the margin)."""
    opposite_holm: float
    detectable: float
    """The effect the test detects with 80% power at these seeds (same units as ``estimate``;
    for an equivalence test the smallest margin it shows)."""
    needed: int | None
    """Seeds per label at which the detectable effect is the line's margin (None: nothing
    varies, or it cannot be said)."""
    probability: float | None = None
    """P(first > second) over the pairs of seeds (None for claim 3's contrasts)."""


@dataclasses.dataclass(frozen=True)
class Line:
    """One tested reading of a claim: its hypothesis, its test, the outcome."""

    scope: str
    """``"source"`` (the verdict), or what the project's line reads otherwise."""
    hypothesis: str
    test: str
    verdict: str
    evidence: str
    power: str = ""
    comparisons: tuple[Comparison, ...] = ()


@dataclasses.dataclass(frozen=True)
class Claim:
    """One of the source's conclusions: its statement and the lines that test it."""

    number: int
    statement: str
    lines: tuple[Line, ...]

    @property
    def verdict(self) -> str:
        """The verdict: the source-scope line's."""
        return self.lines[0].verdict

    @property
    def evidence(self) -> str:
        """The source-scope line's evidence."""
        return self.lines[0].evidence

    @property
    def comparisons(self) -> tuple[Comparison, ...]:
        """The source-scope line's comparisons."""
        return self.lines[0].comparisons


Finals = dict[str, dict[str, dict[str, np.ndarray]]]
"""measure -> task -> plain solver -> per-seed values (sorted by seed)."""
Pair = tuple[str, str, str]
"""(task, first solver, second solver)."""


def _finals(rows: Sequence[Row]) -> Finals:
    """Per task and plain solver: final scores, score AUCs and (LQR) final log10 gaps."""
    out: Finals = {SCORE: {}, AUC: {}, TREND: {}}
    for (task, label), c in sorted(curves(rows).items()):
        if label.plain:
            out[SCORE].setdefault(task, {})[label.solver] = c.scores[:, -1]
            out[AUC].setdefault(task, {})[label.solver] = c.scores.mean(axis=1)
    for (task, label), s in sorted(final_stats(rows).items()):
        if label.plain and s.gap is not None:
            out[TREND].setdefault(task, {})[label.solver] = log_gaps(s.gap)
    return out


def _few(values: dict[str, dict[str, np.ndarray]], pairs: Sequence[Pair]) -> str | None:
    """The reason no verdict is given when a compared label has too few seeds, else None."""
    n, task, label = min((len(values[t][s]), t, s) for t, a, b in pairs for s in (a, b))
    if n >= MIN_SEEDS:
        return None
    return f"{task_title(task)} {label}: {n} seed{'s' * (n != 1)}; a verdict needs {MIN_SEEDS}"


def _decide(kind: str, holds: np.ndarray, opposite: np.ndarray) -> str:
    """The outcome of a line from its Holm-adjusted p-values (see the module docstring)."""
    agg: Callable[[np.ndarray], bool] = all if kind == "all" else any
    other: Callable[[np.ndarray], bool] = any if kind == "all" else all
    shown, refuted = agg(holds < ALPHA), other(opposite < ALPHA)
    if shown and not refuted:
        return HOLDS
    if refuted and not shown:
        return DOES_NOT_HOLD
    return INCONCLUSIVE


def _evidence(found: Sequence[Comparison], what: str, opposite: str) -> str:
    k = sum(c.p_holm < ALPHA for c in found)
    j = sum(c.opposite_holm < ALPHA for c in found)
    return (
        f"{what} shown in {k} of {len(found)} comparisons, {opposite} in {j} (Holm-adjusted "
        f"p < {ALPHA})"
    )


CAP = 100_000
"""Seed counts above this are printed as "more than 100,000"."""


def _power(found: Sequence[Comparison], kind: str, units: str, effect: float) -> str:
    """The line's power sentence: detectable effects and the seeds its effect of interest needs.

    The seeds are those of the hardest comparison (``all``: every one must show it) or the
    easiest (``any``), named.
    """
    d = [c.detectable for c in found if np.isfinite(c.detectable)]
    needed = [c for c in found if c.needed is not None]
    if not d:
        return "80% power: not computable (no finite spread)"
    span = f"{min(d):.3g}" if min(d) == max(d) else f"{min(d):.3g} to {max(d):.3g}"
    text = f"80% power at these seeds: detects {span} {units}"
    if needed:
        pick = max if kind == "all" else min
        c = pick(needed, key=lambda x: x.needed or 0)
        assert c.needed is not None
        n = f"{c.needed:,}" if c.needed <= CAP else f"more than {CAP:,}"
        where = c.task if c.measure == TREND else f"{task_title(c.task)} {c.first} - {c.second}"
        text += f"; {effect:g} {units} would need {n} seeds per label ({where})"
    return text


@dataclasses.dataclass(frozen=True)
class _Test:
    """A rank test of one line: its p, its opposite's p and its power, per pair."""

    hypothesis: Callable[[np.ndarray, np.ndarray], float]
    opposite: Callable[[np.ndarray, np.ndarray], float]
    equivalence: bool = False


SUPERIOR = _Test(lambda x, y: shift_p(x, y, "greater"), lambda x, y: shift_p(x, y, "less"))
"""H1: first > second; opposite: first < second."""
INFERIOR = _Test(lambda x, y: shift_p(x, y, "less"), lambda x, y: shift_p(x, y, "greater"))
"""H1: first < second; opposite: first > second."""
NONINFERIOR = _Test(
    lambda x, y: shift_p(x, y, "greater", MARGIN), lambda x, y: shift_p(x, y, "less", MARGIN)
)
"""H1: first - second > -MARGIN; opposite: first - second < -MARGIN."""
EQUIVALENT = _Test(
    lambda x, y: equivalence_p(x, y, MARGIN), lambda x, y: beyond_margin_p(x, y, MARGIN), True
)
"""H1: |first - second| < MARGIN (TOST); opposite: |first - second| > MARGIN."""


def _rank_line(
    values: dict[str, dict[str, np.ndarray]],
    pairs: Sequence[Pair],
    test: _Test,
    kind: str,
    scope: str,
    hypothesis: str,
    how: str,
    words: tuple[str, str],
    measure: str = SCORE,
) -> Line:
    """A line of rank tests over ``pairs`` (Holm over them), its outcome and power."""
    if not pairs:
        return Line(scope, hypothesis, how, MISSING, "no task has both compared solvers")
    few = _few(values, pairs)
    if few:
        return Line(scope, hypothesis, how, FEW_SEEDS, few)
    p = [test.hypothesis(values[t][a], values[t][b]) for t, a, b in pairs]
    q = [test.opposite(values[t][a], values[t][b]) for t, a, b in pairs]
    found = []
    for (t, a, b), pi, hi, qi, hq in zip(pairs, p, holm(p), q, holm(q), strict=True):
        x, y = values[t][a], values[t][b]
        sd = robust_sd(x, y)
        mde = detectable_shift(len(x), len(y), sd, len(pairs), test.equivalence)
        needed = seeds_needed(min(len(x), len(y)), mde, MARGIN)
        est = shift_estimate(x, y)
        found.append(
            Comparison(
                t, a, b, measure, *est, pi, hi, qi, hq, mde, needed, superiority_probability(x, y)
            )
        )
    verdict = _decide(
        kind, np.array([c.p_holm for c in found]), np.array([c.opposite_holm for c in found])
    )
    evidence = _evidence(found, *words)
    units = "normalized-score units" + " (margin)" * test.equivalence
    return Line(
        scope, hypothesis, how, verdict, evidence, _power(found, kind, units, MARGIN), tuple(found)
    )


def _tasks_with(values: dict[str, dict[str, np.ndarray]], *solvers: str) -> list[str]:
    return [t for t in sorted(values) if all(s in values[t] for s in solvers)]


MW = "one-sided Mann-Whitney"
HOLM = f"Holm over the line's comparisons, alpha {ALPHA}"


def _claim1(f: Finals) -> tuple[Line, ...]:
    v = f[SCORE]
    pairs = [(t, a, "DMD") for t in _tasks_with(v, "DMD") for a in ADMDS if a in v[t]]
    source = _rank_line(
        v, pairs, SUPERIOR, "all", "source",
        "on every task, each ADMD variant's final score is above DMD's",
        f"{MW} (H1: ADMD > DMD) per task and variant; {HOLM}; opposite: ADMD < DMD",
        ("superiority", "a deficit"),
    )  # fmt: skip
    reading = _rank_line(
        v, pairs, NONINFERIOR, "all", f"project reading: at least as good (margin {MARGIN})",
        f"on every task, each ADMD variant's final score is above DMD's minus {MARGIN}",
        f"{MW} on the shifted scores (H1: ADMD - DMD > -{MARGIN}); {HOLM}; opposite: a "
        f"deficit beyond {MARGIN}",
        ("non-inferiority", f"a deficit beyond {MARGIN}"),
    )  # fmt: skip
    return source, reading


def _claim2(f: Finals) -> tuple[Line, ...]:
    hypothesis = (
        "on Pendulum-v0 some ADMD variant is above DMD both in the final score and in the "
        "score AUC (faster convergence)"
    )
    how = (
        f"{MW} (H1: ADMD > DMD) on the final score and on the AUC (the seed's mean score over "
        "epochs); a variant shows it when both parts do (its p: the larger of the two); Holm "
        "over the two variants; opposite: the variant's final score below DMD's"
    )
    score, auc = f[SCORE].get(PEND, {}), f[AUC].get(PEND, {})
    variants = [a for a in ADMDS if a in score and "DMD" in score]
    if not variants:
        return (Line("source", hypothesis, how, MISSING, "Pendulum-v0 lacks DMD or ADMD results"),)
    pairs = [(PEND, a, "DMD") for a in variants]
    few = _few(f[SCORE], pairs)
    if few:
        return (Line("source", hypothesis, how, FEW_SEEDS, few),)
    parts = {a: [SUPERIOR.hypothesis(m[a], m["DMD"]) for m in (score, auc)] for a in variants}
    p_variant = [max(parts[a]) for a in variants]
    q_variant = [SUPERIOR.opposite(score[a], score["DMD"]) for a in variants]
    found = []
    for a, hp, hq, q in zip(variants, holm(p_variant), holm(q_variant), q_variant, strict=True):
        for measure, m, pi in zip((SCORE, AUC), (score, auc), parts[a], strict=True):
            x, y = m[a], m["DMD"]
            mde = detectable_shift(len(x), len(y), robust_sd(x, y), len(variants))
            needed = seeds_needed(min(len(x), len(y)), mde, MARGIN)
            found.append(
                Comparison(
                    PEND, a, "DMD", measure, *shift_estimate(x, y), pi, hp,
                    q if measure == SCORE else float("nan"),
                    hq if measure == SCORE else float("nan"),
                    mde, needed, superiority_probability(x, y),
                )
            )  # fmt: skip
    verdict, evidence = _by_variant(p_variant, q_variant)
    power = _power(found, "any", "normalized-score units", MARGIN)
    return (Line("source", hypothesis, how, verdict, evidence, power, tuple(found)),)


def _by_variant(p: list[float], q: list[float]) -> tuple[str, str]:
    """An ``any`` line's outcome and evidence from its per-variant p-values (Holm over them).

    ``p``: each variant's p of the hypothesis, ``q``: of its opposite.
    """
    hp, hq = holm(p), holm(q)
    k, j = sum(x < ALPHA for x in hp), sum(x < ALPHA for x in hq)
    evidence = (
        f"shown for {k} of {len(p)} variants, the opposite for {j} (Holm-adjusted p < {ALPHA})"
    )
    return _decide("any", hp, hq), evidence


def _claim3(f: Finals) -> tuple[Line, ...]:
    hypothesis = (
        "for some ADMD variant, the advantage over DMD in mean log10 final gap exists on LQR7 "
        "and grows from LQR3 to LQR7"
    )
    how = (
        "two one-sided Welch tests per variant (adv_d = mean log10 gap of DMD minus the "
        "variant's on LQR d): the advantage on LQR7 (H1: adv7 > 0) and the linear trend "
        "contrast (H1: adv7 - adv3 > 0; equally spaced dimensions, so LQR5 has weight 0); a "
        "variant shows it when both do (its p: the larger), Holm over the two variants; "
        "opposite: a deficit on LQR7 or a shrinking advantage (the smaller p, doubled)"
    )
    g = f[TREND]
    variants = [a for a in ADMDS if all(a in g.get(t, {}) and "DMD" in g[t] for t in LQRS)]
    if not variants:
        return (Line("source", hypothesis, how, MISSING, "an LQR task lacks DMD or ADMD gaps"),)
    few = _few(g, [(t, a, "DMD") for t in LQRS for a in variants])
    if few:
        return (Line("source", hypothesis, how, FEW_SEEDS, few),)
    seven, three = g[LQRS[2]], g[LQRS[0]]
    parts: dict[str, list[tuple[str, Contrast]]] = {}
    for a in variants:
        parts[a] = [
            (ADVANTAGE, welch_contrast([seven["DMD"], seven[a]], [1, -1])),
            (
                TREND,
                welch_contrast([seven["DMD"], seven[a], three["DMD"], three[a]], [1, -1, -1, 1]),
            ),
        ]
    p = [max(c.p("greater") for _, c in parts[a]) for a in variants]
    q = [min(1.0, 2 * min(c.p("less") for _, c in parts[a])) for a in variants]
    found = []
    for a, hp, hq in zip(variants, holm(p), holm(q), strict=True):
        n = min(len(g[t][s]) for t in LQRS for s in (a, "DMD"))
        for measure, c in parts[a]:
            mde = c.detectable(len(variants))
            lo, hi = c.interval()
            found.append(
                Comparison(
                    LQRS[2] if measure == ADVANTAGE else "LQR3-LQR7", a, "DMD", measure,
                    c.value, lo, hi, c.p("greater"), hp, c.p("less"), hq, mde,
                    seeds_needed(n, mde, TREND_EFFECT),
                )
            )  # fmt: skip
    verdict, shown = _by_variant(p, q)
    adv = "; ".join(
        f"{a}: "
        + ", ".join(f"{short_name(t)} {np.mean(g[t]['DMD']) - np.mean(g[t][a]):+.3g}" for t in LQRS)
        for a in variants
    )
    evidence = f"{shown}; advantages in decades: {adv}"
    power = _power(found, "any", "decades", TREND_EFFECT)
    return (Line("source", hypothesis, how, verdict, evidence, power, tuple(found)),)


def _claim4(f: Finals) -> tuple[Line, ...]:
    v = f[SCORE]
    others = ("REPS", *ADMDS)
    source = [
        (t, "PGPE", o)
        for t in SOURCE_TASKS
        if t in v and "PGPE" in v[t]
        for o in others
        if o in v[t]
    ]
    wider = [(t, "PGPE", o) for t in _tasks_with(v, "PGPE") for o in sorted(v[t]) if o != "PGPE"]
    how = f"{MW} (H1: PGPE < other) per task and other solver; {HOLM}; opposite: PGPE > other"
    words = ("PGPE worse", "PGPE better")
    return (
        _rank_line(
            v, source, INFERIOR, "all", "source",
            "on PendulumFixed, Pendulum and ShipSteering, PGPE's final score is below REPS's, "
            "ADMD-1's and ADMD-2's", how, words,
        ),
        _rank_line(
            v, wider, INFERIOR, "all", "project's wider scope: every task, every other solver "
            "(DMD and CMA-ES included)",
            "on every task, PGPE's final score is below every other solver's", how, words,
        ),
    )  # fmt: skip


def _claim5(f: Finals) -> tuple[Line, ...]:
    v = f[SCORE]
    source = [
        (t, a, "REPS")
        for t in SOURCE_TASKS
        if t in v and "REPS" in v[t]
        for a in ADMDS
        if a in v[t]
    ]
    wider = [(t, a, "REPS") for t in _tasks_with(v, "REPS") for a in ADMDS if a in v[t]]
    how = (
        f"equivalence by two one-sided Mann-Whitney tests on the shifted scores (TOST, margin "
        f"{MARGIN}) per task and variant; {HOLM}; opposite: a difference beyond {MARGIN} (the "
        "two one-sided tests of it, Bonferroni over the sides)"
    )
    words = (f"equivalence within {MARGIN}", f"a difference beyond {MARGIN}")
    return (
        _rank_line(
            v, source, EQUIVALENT, "all", "source",
            f"on PendulumFixed, Pendulum and ShipSteering, each ADMD variant's final score is "
            f"within {MARGIN} of REPS's", how, words,
        ),
        _rank_line(
            v, wider, EQUIVALENT, "all", "project's wider scope: every task",
            f"on every task, each ADMD variant's final score is within {MARGIN} of REPS's",
            how, words,
        ),
    )  # fmt: skip


STATEMENTS = (
    "ADMD improves on DMD.",
    "ADMD clearly beats DMD on the random-start pendulum, and converges faster there.",
    "ADMD's advantage over DMD grows with the LQR dimension.",
    "PGPE is worse than REPS and ADMD on the pendulums and ship steering.",
    "REPS and ADMD perform alike on the pendulums and ship steering.",
)
"""The source's five conclusions, as the project records them (docs/leaderboard.md)."""
_TESTS = (_claim1, _claim2, _claim3, _claim4, _claim5)


def evaluate_claims(rows: Sequence[Row]) -> list[Claim]:
    """Tests the source's claims (1)-(5) on result rows (plain labels only).

    Only plain labels enter (:attr:`.model.Label.plain`); each compared one needs at least
    :data:`MIN_SEEDS` seeds, and its task a score scale (:func:`.across.scale_of`).
    """
    f = _finals(rows)
    return [
        Claim(i, statement, test(f))
        for i, (statement, test) in enumerate(zip(STATEMENTS, _TESTS, strict=True), 1)
    ]


def untested(verdict: str, evidence: str) -> list[Claim]:
    """The five claims, none tested, each with ``verdict`` and ``evidence``."""
    return [
        Claim(i, statement, (Line("source", "", "", verdict, evidence),))
        for i, statement in enumerate(STATEMENTS, 1)
    ]
