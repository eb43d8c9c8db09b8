"""benchmarks.leaderboard.analysis.aggregate against rliable 1.2.0's numbers on a fixed matrix.

tests/data/rliable_reference.json holds rliable's point estimates and intervals (computed by
tests/data/make_rliable_reference.py, which says how). The point estimates are deterministic and
must agree to round-off; the intervals come from independent bootstrap draws (rliable's global
numpy state, ours an explicit Generator), so they agree within their Monte Carlo noise.
"""

import json

import numpy as np
import pytest
import scipy.stats

from benchmarks.leaderboard.analysis import aggregate as ag
from tests.paths import DATA

REF = json.loads((DATA / "rliable_reference.json").read_text())
X, Y, TAUS = np.array(REF["x"]), np.array(REF["y"]), np.array(REF["taus"])


def test_point_estimates_are_rliables():
    iqm, median, mean = REF["aggregates"]["point"]
    assert float(ag.iqm(X)) == pytest.approx(iqm, rel=1e-12)
    assert float(ag.median(X)) == pytest.approx(median, rel=1e-12)
    assert float(ag.mean(X)) == pytest.approx(mean, rel=1e-12)
    assert ag.probability_of_improvement(X, Y) == pytest.approx(REF["poi"]["point"], rel=1e-12)
    np.testing.assert_allclose(ag.score_distribution(X, TAUS), REF["profile"]["point"], rtol=1e-12)


def test_by_hand():
    """IQM of 1..8 (one task, eight runs): the middle four, 3..6, mean 4.5; median and mean of
    task means; P(X > Y) of (1, 2) vs (1, 3): pairs (1>1? tie 0.5), 1>3 no, 2>1 yes, 2>3 no ->
    1.5 / 4."""
    s = np.arange(1.0, 9.0)[:, None]
    assert float(ag.iqm(s)) == 4.5
    t = np.array([[1.0, 10.0, 4.0], [3.0, 20.0, 4.0]])  # task means 2, 15, 4
    assert float(ag.median(t)) == 4.0 and float(ag.mean(t)) == 7.0
    assert (
        ag.probability_of_improvement(np.array([[1.0], [2.0]]), np.array([[1.0], [3.0]])) == 0.375
    )
    assert ag.probability_of_improvement(X, X) == 0.5


@pytest.mark.parametrize("which, statistic", [(0, ag.iqm), (1, ag.median), (2, ag.mean)])
def test_aggregate_intervals_agree_within_their_noise(which, statistic):
    lo_ref, hi_ref = REF["aggregates"]["ci"][0][which], REF["aggregates"]["ci"][1][which]
    lo, hi = ag.interval(X, statistic, np.random.default_rng(0))
    width = hi_ref - lo_ref
    assert abs(lo - lo_ref) < 0.03 * width and abs(hi - hi_ref) < 0.03 * width


def test_the_bootstrap_is_stratified_by_task():
    """Each resample keeps every task's column drawn from that task's own runs."""
    rng = np.random.default_rng(3)
    s = np.arange(24.0).reshape(6, 4)  # task t holds t, t+4, ..., t+20
    r = ag._resampled(s, rng, 50)
    assert r.shape == (50, 6, 4) and np.all(r % 4 == np.arange(4))


def test_probability_of_improvement_interval_agrees_within_its_noise():
    lo_ref, hi_ref = REF["poi"]["ci"]
    lo, hi = ag.probability_of_improvement_interval(X, Y, np.random.default_rng(1))
    width = hi_ref - lo_ref
    assert abs(lo - lo_ref) < 0.1 * width and abs(hi - hi_ref) < 0.1 * width


def test_profile_band_agrees_within_its_noise():
    lo, hi = ag.score_distribution_band(X, TAUS, np.random.default_rng(2))
    np.testing.assert_allclose(lo, REF["profile"]["band"][0], atol=0.02)
    np.testing.assert_allclose(hi, REF["profile"]["band"][1], atol=0.02)


def test_iqm_is_scipys_trimmed_mean_of_all_runs_and_tasks():
    assert float(ag.iqm(X)) == pytest.approx(scipy.stats.trim_mean(X.ravel(), 0.25), rel=1e-15)
