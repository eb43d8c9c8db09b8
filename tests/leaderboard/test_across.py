"""Normalized scores and the across-tasks verdict (leaderboard.analysis.across), by hand."""

import math

import numpy as np
import pytest

import ps_envs
from benchmarks.leaderboard.analysis import across, aggregate
from benchmarks.leaderboard.report import across_section as report_across
from tests.rowkit import as_rows, scored_rows

LQR3, PF = "ps_envs/LQR3-v0", "ps_envs/PendulumFixed-v0"
S3 = ps_envs.TASKS[LQR3].scale


def _row(**fields):
    return as_rows([{"task": LQR3, "label": "DMD", "seed": 0, "epoch": 1, **fields}])[0]


def test_lqr_score_is_the_exact_return_between_zero_and_j_star():
    assert across.normalized(_row(expected_return=S3.zero)) == 0.0
    assert across.normalized(_row(expected_return=S3.one)) == 1.0
    half = (S3.zero + S3.one) / 2
    assert across.normalized(_row(expected_return=half)) == pytest.approx(0.5, rel=1e-15)
    # no exact return (a bound acts): the sampled discounted mean-policy return
    assert across.normalized(_row(mean_discounted=half)) == pytest.approx(0.5, rel=1e-15)
    assert across.normalized(_row(mean_discounted=-math.inf)) == -math.inf


def test_a_task_without_a_reference_has_no_score(monkeypatch):
    row = as_rows([{"task": PF, "label": "DMD", "seed": 0, "epoch": 1, "mean_discounted": -500.0}])
    if ps_envs.TASKS[PF].scale.one is None:
        assert across.normalized(row[0]) is None
    scale = ps_envs.ScoreScale(-2000.0, -200.0, "test")
    monkeypatch.setitem(ps_envs.TASKS, PF, ps_envs.TaskInfo(PF, 200, 1.0, "x", True, scale=scale))
    assert across.normalized(row[0]) == pytest.approx(1500 / 1800, rel=1e-15)


def test_episodes_to_a_level_counts_only_a_lasting_reach():
    """Seed means 0.2, 0.6, 0.4, 0.7, 0.95 at 200, 400, ... episodes: 0.5 is reached for good
    at epoch 4 (800 episodes; epoch 2 falls back), 0.9 at epoch 5, 0.99 never."""
    c = across.Curves(
        (0, 1), np.array([[0.1, 0.5, 0.4, 0.6, 0.9], [0.3, 0.7, 0.4, 0.8, 1.0]]),
        np.arange(1, 6) * 200,
    )  # fmt: skip
    assert across.episodes_to(c, 0.5) == 800
    assert across.episodes_to(c, 0.9) == 1000
    assert across.episodes_to(c, 0.99) is None
    assert across.episodes_to(c, 0.0) == 200


def _rows(finals):
    """LQR3 rows: per label, seed -> final normalized score (2 epochs, the first at 0)."""
    out = []
    for label, scores in finals.items():
        for seed, x in enumerate(scores):
            for epoch, y in ((1, 0.0), (2, x)):
                j = S3.zero + y * (S3.one - S3.zero)
                out.append(
                    {"task": LQR3, "label": label, "seed": seed, "epoch": epoch,
                     "episodes": 200 * epoch, "expected_return": j}
                )  # fmt: skip
    return as_rows(out)


def test_summary_is_the_aggregates_of_the_final_score_matrix():
    rng = np.random.default_rng(5)
    finals = {"CMA-ES": rng.uniform(0, 1, 12), "DMD": rng.uniform(0.2, 1.2, 12)}
    rows = _rows(finals)
    summary = across.summarize(rows)
    assert summary.tasks == (LQR3,) and summary.seeds == 12
    by = {str(s.label): s for s in summary.labels}
    for label, x in finals.items():
        m = x[:, None]
        assert by[label].iqm.value == pytest.approx(float(aggregate.iqm(m)), rel=1e-9)
        assert by[label].mean.value == pytest.approx(float(np.mean(x)), rel=1e-9)
        assert by[label].iqm.lo <= by[label].iqm.value <= by[label].iqm.hi
    assert by["CMA-ES"].improvement is None
    expected = aggregate.probability_of_improvement(
        finals["DMD"][:, None], finals["CMA-ES"][:, None]
    )
    assert by["DMD"].improvement.value == pytest.approx(expected, rel=1e-12)
    assert [str(s.label) for s in summary.labels] == sorted(by, key=lambda k: -by[k].iqm.value)


def test_labels_missing_a_task_are_left_out_and_named():
    rows = _rows({"CMA-ES": [0.5, 0.6]})
    lqr5 = {"task": "ps_envs/LQR5-v0", "epoch": 1, "expected_return": -10.0}
    other = as_rows({**lqr5, "label": lab, "seed": s} for lab in ("CMA-ES", "DMD") for s in (0, 1))
    summary = across.summarize(rows + other)
    assert [str(s.label) for s in summary.labels] == ["CMA-ES"]
    assert [(str(lab), why) for lab, why in summary.left_out] == [("DMD", "no rows on LQR3")]


def _lqr5(finals):
    """LQR5 rows of one epoch whose exact returns have the given normalized scores per seed."""
    s5 = ps_envs.TASKS["ps_envs/LQR5-v0"].scale
    return as_rows(
        [
            {"task": "ps_envs/LQR5-v0", "label": lab, "seed": s, "epoch": 1, "episodes": 200,
             "expected_return": s5.zero + x * (s5.one - s5.zero)}
            for lab, xs in finals.items()
            for s, x in enumerate(xs)
        ]
    )  # fmt: skip


def test_a_solver_run_in_one_reading_per_task_is_joined_and_crn_cma_es_is_the_reference():
    """The CRN preset's labels: DMD[rank]+CRN on LQR3, DMD[full]+CRN on LQR5."""
    rows = _rows({"CMA-ES+CRN": [0.5, 0.7], "DMD[rank]+CRN": [0.2, 0.4]})
    lqr5 = _lqr5({"CMA-ES+CRN": [0.9, 0.1], "DMD[full]+CRN": [0.6, 1.0]})
    summary = across.summarize(rows + lqr5)
    by = {str(s.label): s for s in summary.labels}
    assert sorted(by) == ["CMA-ES+CRN", "DMD[per-task]+CRN"] and summary.left_out == ()
    assert str(summary.reference) == "CMA-ES+CRN"
    assert [(str(j), [(t, str(p)) for t, p in parts]) for j, parts in summary.joined] == [
        ("DMD[per-task]+CRN", [(LQR3, "DMD[rank]+CRN"), ("ps_envs/LQR5-v0", "DMD[full]+CRN")])
    ]
    dmd = by["DMD[per-task]+CRN"]
    assert dmd.mean.value == pytest.approx(np.mean([0.3, 0.8]), rel=1e-9)
    # P(DMD > CMA-ES): LQR3 0.2, 0.4 vs 0.5, 0.7 -> 0; LQR5 0.6, 1.0 vs 0.9, 0.1 -> 3/4
    assert dmd.improvement.value == pytest.approx((0 + 0.75) / 2, rel=1e-12)


def test_a_solver_run_on_a_number_of_shared_starts_chosen_per_task_is_joined():
    """The crn-starts preset's labels: CMA-ES+CRN4 on LQR3, CMA-ES+CRN2 on LQR5."""
    rows = _rows({"CMA-ES+CRN4": [0.5, 0.7], "DMD[rank]+CRN": [0.2, 0.4]})
    lqr5 = _lqr5({"CMA-ES+CRN2": [0.9, 0.1], "DMD[rank]+CRN": [0.6, 1.0]})
    summary = across.summarize(rows + lqr5)
    by = {str(s.label): s for s in summary.labels}
    assert sorted(by) == ["CMA-ES[per-task]+CRN", "DMD[rank]+CRN"] and summary.left_out == ()
    assert [(str(j), [(t, str(p)) for t, p in parts]) for j, parts in summary.joined] == [
        ("CMA-ES[per-task]+CRN", [(LQR3, "CMA-ES+CRN4"), ("ps_envs/LQR5-v0", "CMA-ES+CRN2")])
    ]
    assert by["CMA-ES[per-task]+CRN"].mean.value == pytest.approx(np.mean([0.6, 0.5]), rel=1e-9)
    text = "\n".join(report_across.section(summary, [LQR3, "ps_envs/LQR5-v0"]))
    joins = "CMA-ES[per-task]+CRN joins the labels the run chose task by task: "
    assert joins + "CMA-ES+CRN4 on LQR3; CMA-ES+CRN2 on LQR5." in text


def test_the_headline_gives_p_accelerated_over_dmd_and_the_best_seen_per_task():
    tasks = list(ps_envs.TASKS)
    noise = np.linspace(-0.01, 0.01, 5)
    scores = {(t, "DMD"): 0.5 + noise for t in tasks}
    scores |= {(t, "ADMD-1"): 0.7 + noise for t in tasks}  # above DMD in every pair
    scores |= {(t, "ADMD-2"): 0.5 + noise for t in tasks}  # alike: ties count one half
    summary = across.summarize(scored_rows(scores))
    found = {str(a): (str(b), p.value) for a, b, p in summary.acceleration}
    assert found == {"ADMD-1": ("DMD", 1.0), "ADMD-2": ("DMD", pytest.approx(0.5))}
    assert {t for t, _, _ in summary.best_seen} == set(tasks)
    assert all(str(lab) == "ADMD-1" and x == pytest.approx(0.7) for _, x, lab in summary.best_seen)
