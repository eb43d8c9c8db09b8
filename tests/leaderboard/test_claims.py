"""The source's claims as hypotheses: the tests against scipy and hand computations, and tables
built to hold, to fail and to be inconclusive, judged so
(benchmarks/leaderboard/analysis/claims.py)."""

import math

import numpy as np
import pytest
from scipy import stats as sps

from benchmarks.leaderboard.analysis import claims, stats
from benchmarks.leaderboard.report.claims_section import plain_section
from tests.rowkit import scored_rows as _rows

LQRS = claims.LQRS
ALL = [f"ps_envs/{n}-v0" for n in ("Pendulum", "PendulumFixed", "CartPole", "ShipSteering")]
ALL += ["ps_envs/Segway-v0", *LQRS]
SOLVERS = ("DMD", "ADMD-1", "ADMD-2", "REPS", "PGPE", "CMA-ES")
NOISE = np.linspace(-1.0, 1.0, 10)  # 10 seeds: a verdict's minimum
RNG = np.random.default_rng(3)


# ---- the tests themselves --------------------------------------------------------------------


def test_rank_tests_equal_scipys_mann_whitney_on_the_shifted_samples():
    x, y = RNG.normal(0.3, 1.0, 25), RNG.normal(0.0, 1.0, 25)
    for alt in ("greater", "less"):
        assert stats.shift_p(x, y, alt) == sps.mannwhitneyu(x, y, alternative=alt).pvalue
    m = claims.MARGIN
    noninf = sps.mannwhitneyu(x + m, y, alternative="greater").pvalue
    assert stats.shift_p(x, y, "greater", m) == noninf
    tost = max(noninf, sps.mannwhitneyu(x - m, y, alternative="less").pvalue)
    assert stats.equivalence_p(x, y, m) == tost
    beyond = min(
        sps.mannwhitneyu(x - m, y, alternative="greater").pvalue,
        sps.mannwhitneyu(x + m, y, alternative="less").pvalue,
    )
    assert stats.beyond_margin_p(x, y, m) == min(1.0, 2 * beyond)


def test_diverged_runs_rank_last_and_finitely():
    x = np.array([1.0, 2.0, -np.inf, np.nan])
    assert stats.floored(x).tolist() == [1.0, 2.0, stats.FLOOR, stats.FLOOR]
    # the floored sample is what scipy sees
    y = np.array([0.0, 0.5, 3.0])
    assert (
        stats.shift_p(x, y, "greater")
        == sps.mannwhitneyu(stats.floored(x), y, alternative="greater").pvalue
    )


def test_hodges_lehmann_shift_and_superiority_probability_by_hand():
    x, y = np.array([1.0, 2.0, 3.0]), np.array([0.0, 1.0])
    # pairwise differences 1, 0, 2, 1, 3, 2 -> median 1.5; P(x > y): 5 of 6 pairs, 1 tie
    est, lo, hi = stats.shift_estimate(x, y)
    assert est == 1.5 and math.isnan(lo) and math.isnan(hi)  # too few pairs for an interval
    assert stats.superiority_probability(x, y) == pytest.approx((5 + 0.5) / 6)
    # Moses interval, 10 vs 10: k = floor(50 - 1.959964 * sqrt(100 * 21 / 12)) = 24
    a, b = NOISE + 1.0, NOISE
    d = np.sort((a[:, None] - b[None, :]).ravel())
    est, lo, hi = stats.shift_estimate(a, b)
    assert est == pytest.approx(1.0) and (lo, hi) == (d[24], d[100 - 1 - 24])


def test_welch_contrast_of_two_groups_is_scipys_welch_test():
    a, b = RNG.normal(0.5, 1.0, 12), RNG.normal(0.0, 2.0, 20)
    c = stats.welch_contrast([a, b], [1, -1])
    for alt in ("greater", "less"):
        expected = sps.ttest_ind(a, b, equal_var=False, alternative=alt).pvalue
        assert c.p(alt) == pytest.approx(expected, rel=1e-12)
    # four groups: se^2 = sum of s_i^2 / n_i (weights +-1)
    groups = [RNG.normal(0, s, 15) for s in (1.0, 2.0, 0.5, 1.5)]
    c4 = stats.welch_contrast(groups, [1, -1, -1, 1])
    se2 = sum(np.var(g, ddof=1) / 15 for g in groups)
    assert c4.se == pytest.approx(math.sqrt(se2))
    assert c4.value == pytest.approx(
        np.mean(groups[0]) - np.mean(groups[1]) - np.mean(groups[2]) + np.mean(groups[3])
    )


def test_detectable_effect_at_80_percent_power_by_hand():
    # 25 vs 25 seeds, Holm over 16 (first level 0.05/16), one-sided: (z + z_0.8) sqrt(2/25),
    # divided by sqrt(3/pi) for the Mann-Whitney test: about 1.04 standard deviations
    z = sps.norm.ppf(1 - 0.05 / 16) + sps.norm.ppf(0.8)
    expected = z * math.sqrt(2 / 25) / math.sqrt(3 / math.pi)
    assert stats.detectable_shift(25, 25, 1.0, 16) == pytest.approx(expected)
    assert 1.0 < expected < 1.1
    # a detectable effect scales as 1/sqrt(n): a quarter of it needs 16 times the seeds
    assert stats.seeds_needed(25, 0.4, 0.1) == 25 * 16
    assert stats.seeds_needed(25, 0.0, 0.1) is None


# ---- claims on tables built to hold, to fail and to be inconclusive ----------------------------


def _levels(level):
    """Scores ``level(task, solver) + 0.01 * NOISE`` for every task and solver."""
    return {(t, s): level(t, s) + 0.01 * NOISE for t in ALL for s in SOLVERS}


def _verdicts(rows):
    return [c.verdict for c in claims.evaluate_claims(rows)]


def test_a_table_built_to_hold_holds():
    def level(task, solver):
        if solver.startswith("ADMD") or solver == "REPS":
            return 0.8
        return 0.2 if solver == "PGPE" else 0.5

    # DMD's log10 gap above ADMD's by 0.3, 1 and 2 decades on LQR3, LQR5, LQR7: growing
    log_gaps = {}
    for t, dmd in zip(LQRS, (-1.7, -1.0, 0.0), strict=True):
        log_gaps |= {(t, s): np.full(10, -2.0) + 0.01 * NOISE for s in SOLVERS}
        log_gaps[(t, "DMD")] = dmd + 0.01 * NOISE
    assert _verdicts(_rows(_levels(level), log_gaps)) == ["HOLDS"] * 5


def test_a_table_built_to_fail_does_not_hold():
    def level(task, solver):
        if solver.startswith("ADMD"):
            return 0.2
        return {"REPS": 0.9, "PGPE": 0.95}.get(solver, 0.6)

    log_gaps = {}
    for t, dmd in zip(LQRS, (0.0, -1.0, -1.7), strict=True):  # the advantage shrinks
        log_gaps |= {(t, s): np.full(10, -2.0) + 0.01 * NOISE for s in SOLVERS}
        log_gaps[(t, "DMD")] = dmd + 0.01 * NOISE
        log_gaps[(t, "ADMD-1")] = log_gaps[(t, "ADMD-2")] = np.full(10, -1.0) + 0.01 * NOISE
    found = claims.evaluate_claims(_rows(_levels(level), log_gaps))
    assert [c.verdict for c in found] == ["DOES NOT HOLD"] * 5
    assert all(c.comparisons for c in found)  # effect sizes shown with every verdict


def test_a_table_of_alike_noisy_solvers_is_inconclusive_not_holds_or_alike():
    rows = _rows({(t, s): 0.5 + 0.3 * RNG.permutation(NOISE) for t in ALL for s in SOLVERS})
    found = claims.evaluate_claims(rows)
    assert [c.verdict for c in found] == ["INCONCLUSIVE"] * 5
    for c in found:  # the power line says what the data could have detected
        assert c.lines[0].power.startswith("80% power at these seeds: detects")


def test_diverged_lqr_runs_cannot_make_claim_3_hold_from_a_mean():
    """LQR7: every DMD and ADMD run diverged (gaps 1e6 to 1e8, two DMD seeds at 1e12): DMD's
    mean gap is far above ADMD's, so a comparison of mean gaps grows with the dimension, yet
    the log10 gaps of the two are alike: inconclusive."""
    log_gaps = {}
    for t in LQRS[:2]:
        log_gaps |= {(t, s): -1.0 + 0.3 * RNG.permutation(NOISE) for s in SOLVERS}
    diverged = np.linspace(6.0, 8.0, 10)
    log_gaps |= {(LQRS[2], s): RNG.permutation(diverged) for s in SOLVERS}
    dmd = diverged.copy()
    dmd[[0, -1]] = [6.0, 12.0]  # one far outlier: the arithmetic mean of DMD's gaps is 1e11
    log_gaps[(LQRS[2], "DMD")] = dmd
    scores = {(t, s): np.zeros(10) for t in LQRS for s in SOLVERS}
    rows = _rows(scores, log_gaps)
    gaps = {s: 10.0 ** log_gaps[(LQRS[2], s)] for s in ("DMD", "ADMD-1")}
    assert np.mean(gaps["DMD"]) - np.mean(gaps["ADMD-1"]) > 1e10  # a mean "advantage"
    c3 = claims.evaluate_claims(rows)[2]
    assert c3.verdict == "INCONCLUSIVE"
    assert {x.measure for x in c3.comparisons} == {claims.ADVANTAGE, claims.TREND}


def test_a_shrinking_deficit_is_no_growing_advantage():
    """DMD at round-off on LQR3 (log10 gap -16), ADMD behind it on every LQR but less so on
    LQR7: the "advantage" -14, -8, -1 decades grows, yet there is none; DOES NOT HOLD."""
    log_gaps = {}
    for t, dmd in zip(LQRS, (-16.0, -10.0, -3.0), strict=True):
        log_gaps |= {(t, s): -2.0 + 0.01 * NOISE for s in SOLVERS}
        log_gaps[(t, "DMD")] = dmd + 0.01 * NOISE
    rows = _rows({(t, s): np.zeros(10) for t in LQRS for s in SOLVERS}, log_gaps)
    c3 = claims.evaluate_claims(rows)[2]
    trend = [x for x in c3.comparisons if x.measure == claims.TREND]
    assert all(x.p < 0.05 for x in trend)  # the trend alone would hold
    assert c3.verdict == "DOES NOT HOLD"


def test_claims_need_ten_seeds_and_say_so_in_words():
    rows = _rows({(t, s): 0.5 + 0.01 * NOISE[:3] for t in ALL for s in SOLVERS})
    found = claims.evaluate_claims(rows)
    assert [c.verdict for c in found] == ["not tested (fewer than 10 seeds)"] * 5
    assert found[0].evidence == "CartPole-v0 ADMD-1: 3 seeds; a verdict needs 10"
    assert [c.verdict for c in claims.evaluate_claims([])] == ["not tested (missing results)"] * 5


def test_each_claim_is_tested_in_the_sources_scope_with_a_labelled_wider_line():
    rows = _rows({(t, s): 0.5 + 0.3 * RNG.permutation(NOISE) for t in ALL for s in SOLVERS})
    c1, c2, c3, c4, c5 = claims.evaluate_claims(rows)
    assert len(c1.comparisons) == 16 and c1.lines[1].scope.startswith("project reading")
    assert {x.measure for x in c2.comparisons} == {claims.SCORE, claims.AUC}
    assert {x.task for x in c4.comparisons} == set(claims.SOURCE_TASKS)
    assert {x.second for x in c4.comparisons} == {"REPS", "ADMD-1", "ADMD-2"}
    assert len(c4.lines[1].comparisons) == 8 * 5  # wider: every task, every other solver
    assert c4.lines[1].scope.startswith("project's wider scope")
    assert {x.task for x in c5.comparisons} == set(claims.SOURCE_TASKS)
    text = "\n".join(plain_section(rows))
    assert "- Hypothesis: " in text and "- Power: 80% power" in text
    assert "#### project's wider scope: every task" in text


def test_the_confirmation_seed_set_confirms_only_where_both_agree():
    hold = _rows({(t, s): 0.5 + 0.01 * NOISE for t in ALL for s in SOLVERS})
    noisy = _rows({(t, s): 0.5 + 0.3 * RNG.permutation(NOISE) for t in ALL for s in SOLVERS})
    assert [c.verdict for c in claims.evaluate_claims(hold)][4] == "HOLDS"  # ties: alike
    text = "\n".join(plain_section(noisy, confirm=hold))
    assert "| claim | verdict | verdict, confirmation seeds | verdict: confirmed? |" in text
    assert "(confirmation seeds: **HOLDS**)" in text
    table = [line for line in text.splitlines() if line.startswith("| 5. ")][0]
    assert table.endswith("| INCONCLUSIVE | HOLDS | not confirmed |")
    assert "| inconclusive on both |" in text
    both = "\n".join(plain_section(hold, confirm=hold))
    assert "| HOLDS | HOLDS | confirmed |" in both
