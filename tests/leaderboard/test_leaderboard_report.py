"""The leaderboard's report on synthetic rows: bands, LQR ranking, claims' statistics, figures."""

import math
from pathlib import Path

import numpy as np
import pytest

from benchmarks.leaderboard.analysis import stats
from benchmarks.leaderboard.data.model import Entry, Experiment, Label
from benchmarks.leaderboard.report import plots
from benchmarks.leaderboard.report.page import write_report
from ps_solvers.registry import default_hyperparameters
from tests.rowkit import as_rows

LQR3, PF = "ps_envs/LQR3-v0", "ps_envs/PendulumFixed-v0"
NOISE = np.array([0.3, -0.2, 0.5, -0.4, 0.1, -0.3, 0.2, -0.2, 0.4, -0.4])  # 10 seeds, sum 0

ONE_SECOND = ([1.0], False)
"""write_report's wall times: one invocation of 1 s, none missing."""


def _rows(curves, gaps=None, extra=None):
    """Rows from (task, label) -> eval_return array (seeds, epochs); optional gaps and fields."""
    rows = []
    for (task, label), curve in curves.items():
        for (seed, epoch), value in np.ndenumerate(np.asarray(curve, dtype=float)):
            row = {"task": task, "label": label, "solver": label, "seed": seed}
            row |= {"epoch": epoch + 1, "eval_return": value, "mean_return": value}
            row["mean_discounted"] = value
            row["gap"] = None if gaps is None else float(gaps[(task, label)][seed, epoch])
            for name, values in (extra or {}).get((task, label), {}).items():
                row[name] = None if values is None else float(values[seed, epoch])
            rows.append({**row, "job_wall_time": 1.0})
    return as_rows(rows)


def _finals(levels, noise=NOISE):
    """Two epochs per seed: 0, then level + noise (the final return)."""
    return {k: np.stack([np.zeros(len(noise)), v + noise], axis=1) for k, v in levels.items()}


# ---- bands -----------------------------------------------------------------------------------


def test_bands_and_table_intervals_stay_within_the_data_range():
    rng = np.random.default_rng(7)
    curve = -np.exp(rng.normal(0.0, 1.0, (12, 30)))  # heavy-tailed negative returns
    curve[0] *= 1e6  # one diverged seed, as PGPE on LQR
    st = stats.final_stats(_rows({(PF, "DMD"): curve, (PF, "REPS"): curve[::-1] * 0.5}))
    for series in plots.curves(st, PF):
        data = st[(PF, series.label)].curve
        assert np.all(series.lo >= data.min(axis=0)) and np.all(series.hi <= data.max(axis=0))
        assert np.all(series.lo <= series.mean) and np.all(series.mean <= series.hi)
    final = st[(PF, Label("DMD"))].final
    assert final.mean() + stats.ci95(final) > final.max()  # a Student-t band would leave it
    for row in stats.task_table(st, PF):
        data = st[(PF, row.label)].final
        assert data.min() <= row.final.lo <= row.final.mean <= row.final.hi <= data.max()
    again = plots.curves(stats.final_stats(_rows({(PF, "DMD"): curve})), PF)[0]
    assert np.array_equal(again.lo, plots.curves(st, PF)[0].lo)  # seeded: deterministic


def test_bootstrap_interval_of_degenerate_data():
    lo, hi = stats.bootstrap_interval(np.full((5, 2), 3.0))
    assert lo.tolist() == [3.0, 3.0] and hi.tolist() == [3.0, 3.0]
    lo, hi = stats.bootstrap_interval(np.array([[1.0, -np.inf], [2.0, 0.0]]))
    assert 1.0 <= lo[0] <= hi[0] <= 2.0 and np.isnan(lo[1]) and np.isnan(hi[1])
    assert np.isnan(stats.bootstrap_interval(np.ones((1, 3)))[0]).all()  # one seed: no band


# ---- LQR ranking -----------------------------------------------------------------------------


def test_lqr_ranked_by_final_gap_not_by_sampled_return():
    ones = np.ones((10, 2))
    # A: the better (smaller) gap but a worse sampled return than B
    curves = {(LQR3, "A"): -100.0 * ones, (LQR3, "B"): -10.0 * ones}
    gaps = {(LQR3, "A"): np.array([1.0, 0.01]) * ones, (LQR3, "B"): np.array([1.0, 0.1]) * ones}
    table = stats.task_table(stats.final_stats(_rows(curves, gaps)), LQR3)
    assert [str(r.label) for r in table] == ["A", "B"]
    a, b = table
    assert a.gap.mean == pytest.approx(0.01) and a.final.mean == -100.0  # kept as a column
    assert a.auc == pytest.approx((0 - 2) / 2) and b.auc == pytest.approx((0 - 1) / 2)


def test_lqr_ranked_by_the_geometric_mean_gap_that_one_diverged_run_cannot_decide():
    ones = np.ones((10, 1))
    a_gaps = np.full((10, 1), 1e-3)
    a_gaps[0] = 1e6  # one diverged seed: the arithmetic mean gap 1e5 would rank A last
    gaps = {(LQR3, "A"): a_gaps, (LQR3, "B"): 0.1 * ones}
    table = stats.task_table(stats.final_stats(_rows(dict.fromkeys(gaps, ones), gaps)), LQR3)
    assert [str(r.label) for r in table] == ["A", "B"]
    assert table[0].log_gap.mean == pytest.approx((9 * -3 + 6) / 10)  # 10**-2.1 < 0.1
    assert table[0].gap.mean == pytest.approx((9e-3 + 1e6) / 10)  # kept as a column


def test_tables_rank_by_the_mean_policy_not_by_the_sampled_policies():
    rows = []
    for label, sampled, policy in (("A", -10.0, -300.0), ("B", -100.0, -200.0)):
        for seed in range(3):
            rows.append({"task": PF, "label": label, "seed": seed, "epoch": 1,
                         "eval_return": sampled, "mean_discounted": policy})  # fmt: skip
    table = stats.task_table(stats.final_stats(as_rows(rows)), PF)
    assert [str(r.label) for r in table] == ["B", "A"]
    assert table[0].policy.mean == -200.0 and table[0].final.mean == -100.0


# ---- claims ----------------------------------------------------------------------------------


def test_holm_adjustment_on_hand_computed_p_values():
    # sorted 0.005, 0.01, 0.03, 0.04 -> 4*0.005, 3*0.01, 2*0.03, max(0.06, 1*0.04)
    adjusted = stats.holm([0.01, 0.04, 0.03, 0.005])
    assert adjusted == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert stats.holm([0.5, 0.6]).tolist() == [1.0, 1.0]  # capped at 1, monotone
    with_nan = stats.holm([0.02, float("nan")])
    assert with_nan[0] == pytest.approx(0.04) and math.isnan(with_nan[1])


def test_effect_size_is_the_difference_of_means_with_its_welch_interval():
    d, lo, hi = stats.difference(NOISE + 3.0, NOISE[::-1])
    # equal variances and sizes: df = 2 (n - 1) = 18, t_{0.975,18} = 2.100922
    half = 2.100922 * np.sqrt(2 * np.var(NOISE, ddof=1) / 10)
    assert d == pytest.approx(3.0) and (lo, hi) == pytest.approx((3.0 - half, 3.0 + half))
    assert stats.difference(np.full(10, 2.0), np.full(10, 1.0)) == (1.0, 1.0, 1.0)


# ---- figures in the report -------------------------------------------------------------------


def _experiment(labels, seeds, epochs):
    entries = tuple(Entry(t, Label.parse(lab), default_hyperparameters(lab)) for t, lab in labels)
    return Experiment("test", entries, tuple(range(seeds)), epochs, seeds, 5, 5)


def test_diagnostics_figure_written_when_rows_carry_them_and_skipped_otherwise(tmp_path):
    keys = [(PF, "DMD"), (PF, "CMA-ES")]
    curve = -np.arange(1.0, 13.0).reshape(3, 4)
    diag = {
        (PF, "DMD"): {"log_std": -0.1 * curve, "ess": 10 - curve / 4},
        (PF, "CMA-ES"): {"log_std": 0.2 * curve, "ess": None},  # no weights: null ESS
    }
    exp = _experiment(keys, 3, 4)
    new, old = tmp_path / "new", tmp_path / "old"
    new.mkdir()
    old.mkdir()
    text = Path(
        write_report(str(new), exp, _rows(dict.fromkeys(keys, curve), extra=diag), ONE_SECOND)
    )
    assert (new / "PendulumFixed-v0-diagnostics.png").stat().st_size > 0
    assert "![ps_envs/PendulumFixed-v0 search diagnostics](PendulumFixed-v0-diagnostics.png)" in (
        text.read_text()
    )
    assert "mean over 3 seeds per label" in text.read_text()
    text = Path(
        write_report(str(old), exp, _rows(dict.fromkeys(keys, curve)), ONE_SECOND)
    ).read_text()
    assert not (old / "PendulumFixed-v0-diagnostics.png").exists()
    assert "No diagnostics figure: the rows carry no search diagnostics" in text
    assert (old / "PendulumFixed-v0.png").exists() and (old / "overview.png").exists()


def test_every_figure_has_a_caption_and_labels_keep_distinct_styles(tmp_path):
    keys = [(PF, "DMD"), (PF, "REPS"), (LQR3, "DMD"), (LQR3, "REPS")]
    curve = -np.arange(1.0, 13.0).reshape(3, 4)
    gaps = dict.fromkeys(keys, -curve / 10)
    rows = _rows(dict.fromkeys(keys, curve), gaps)
    text = Path(write_report(str(tmp_path), _experiment(keys, 3, 4), rows, ONE_SECOND)).read_text()
    lines = text.splitlines()
    figures = [i for i, line in enumerate(lines) if line.startswith("![")]
    # two tasks, the across-tasks figure (LQR3 has a scale) and the overview (no diagnostics)
    assert len(figures) == 4
    assert all(lines[i + 2].startswith("*Figure:") and "3 seeds" in lines[i + 2] for i in figures)
    assert "bootstrap percentile" in lines[figures[0] + 2]
    lqr = text.split("## ps_envs/LQR3-v0")[1]
    assert "final gap, geometric mean (95% CI) | final gap, mean | score | AUC log10 gap" in lqr
    assert "sampled-policy return, median" in lqr  # no sampled LQR return as a headline
    assert "optimality gap" in lqr.split("*Figure:")[1].split("*")[0]
    styles = plots.line_styles(map(Label.parse, ["B", "A", "B", *"CDEFGHIJ"]))
    assert [str(lab) for lab in styles] == sorted(set("ABCDEFGHIJ"))
    looks = {(s["color"], str(s["linestyle"]), s["marker"]) for s in styles.values()}
    assert len(looks) == 10  # no two labels alike


def test_labels_keep_their_styles_when_plug_ins_join():
    names = ["DMD", "ADMD-1", "ADMD-2", "REPS", "PGPE", "CMA-ES", "DMD[rank]", "DMD+CRN"]
    built_in = [Label.parse(x) for x in names]
    plug_ins = [Label.parse(x) for x in ("1,lambda-ES[sigma=0.1]", "ARS", "TBPSA", "NGOpt")]
    alone = plots.line_styles(built_in)
    joined = plots.line_styles([*built_in, *plug_ins])
    assert all(joined[lab] == alone[lab] for lab in built_in)
    colours = [alone[s]["color"] for s in built_in[:6]]
    assert colours == list(plots.OKABE_ITO[:6])  # one colour per built-in solver
    dmd, admd, rank, ars = (Label.parse(x) for x in ("DMD", "ADMD-1", "DMD[rank]", "ARS"))
    assert alone[rank]["color"] == alone[dmd]["color"] != alone[admd]["color"]
    assert plots.line_styles([ars, dmd])[ars] == joined[ars]  # a plug-in keeps its own
    looks = {(s["color"], str(s["linestyle"]), s["marker"]) for s in joined.values()}
    assert len(looks) == len(joined)
