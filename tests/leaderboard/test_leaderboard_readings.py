"""The claims per reading (tuned preset) and the comparison with and without CRN (crn preset)."""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from benchmarks.leaderboard.analysis import readings
from benchmarks.leaderboard.data.model import Entry, Experiment, Label
from benchmarks.leaderboard.presets.registry import PRESETS
from benchmarks.leaderboard.presets.standard import CRN_REPORT
from benchmarks.leaderboard.report import claims_section as report_claims
from benchmarks.leaderboard.report import crn_section as report_crn
from benchmarks.leaderboard.report.page import write_report
from ps_solvers.registry import default_hyperparameters
from tests.rowkit import as_rows

NOISE = np.array([0.3, -0.2, 0.5, -0.4, 0.1, -0.3, 0.2, -0.2, 0.4, -0.4])  # 10 seeds, sum 0
NOISE12 = np.array([0.6, -0.6, 0.2, -0.2, 0.9, -0.9, 0.1, -0.1, 0.4, -0.4, 0.0, 0.0])  # sum 0
PEND, PF, SHIP = (f"ps_envs/{n}-v0" for n in ("Pendulum", "PendulumFixed", "ShipSteering"))
LQRS = [f"ps_envs/LQR{n}-v0" for n in (3, 5, 7)]
TASKS = [PEND, PF, SHIP, *LQRS]
NOT_RANK = "not tested (no REPS/PGPE in the rank reading)"

ONE_SECOND = ([1.0], False)
"""write_report's wall times: one invocation of 1 s, none missing."""


def _rows(finals, gaps=None):
    """Two epochs per seed: 0 (gap 1), then the final return finals[(task, label)][seed]."""
    rows = []
    for (task, label), final in finals.items():
        for seed, x in enumerate(final):
            g = (gaps or {}).get((task, label))
            for epoch, value in ((1, 0.0), (2, float(x))):
                gap = None if g is None else (1.0 if epoch == 1 else float(g[seed]))
                row = {"task": task, "label": label, "solver": label, "seed": seed}
                row |= {"epoch": epoch, "eval_return": value, "mean_return": value, "gap": gap}
                row["mean_discounted"] = value  # the score's return (LQR: no exact one here)
                rows.append({**row, "job_wall_time": 1.0})
    return as_rows(rows)


def _levels(suffix, admd=0.0, gap_dmd=(1.0, 2.0, 3.0), reps=0.0, with_reps=True):
    """Final levels and LQR gaps of DMD, ADMD-1, ADMD-2 (and REPS) labelled ``S + suffix``.

    ADMD: ``admd`` above DMD; REPS: ``reps`` above ADMD-1; final gaps: DMD ``gap_dmd`` on LQR3,
    5, 7, every other label 0.5 (no spread: the trend test decides exactly).
    """
    finals, gaps = {}, {}
    for t in TASKS:
        a1 = admd
        levels = {"DMD": 0.0, "ADMD-1": a1, "ADMD-2": admd} | (
            {"REPS": a1 + reps} if with_reps else {}
        )
        finals |= {(t, s + suffix): v + NOISE for s, v in levels.items()}
        if t in LQRS:
            gaps |= {(t, s + suffix): np.full(10, 0.5) for s in levels}
            gaps[(t, "DMD" + suffix)] = np.full(10, gap_dmd[LQRS.index(t)])
    return finals, gaps


def _shared():
    """PGPE 10 below and CMA-ES level with DMD: one label each, in every reading but rank."""
    finals = {(t, s): v + NOISE for t in TASKS for s, v in (("PGPE", -10.0), ("CMA-ES", 0.0))}
    return finals, {k: np.full(10, 0.5) for k in finals if k[0] in LQRS}


def _merge(*parts):
    return _rows(
        {k: v for f, _ in parts for k, v in f.items()},
        {k: v for _, g in parts for k, v in g.items()},
    )


def _tuned_rows():
    # full: every claim holds (ADMD 10 above DMD and level with REPS, PGPE 10 below, the gap
    # advantage growing); diagonal: every claim fails (ADMD 100 below DMD and below PGPE, the
    # advantage shrinking, REPS 1000 above ADMD-1); rank: 1, 2 hold, 3 fails
    full = _levels("[full]", admd=10.0)
    diagonal = _levels("[diagonal]", admd=-100.0, gap_dmd=(3.0, 2.0, 1.0), reps=1000.0)
    rank = _levels("[rank]", admd=10.0, gap_dmd=(3.0, 2.0, 1.0), with_reps=False)
    return _merge(full, diagonal, rank, _shared())


def _thesis_rows():
    # plain labels: ADMD level with DMD (claims 1, 2 inconclusive), the rest hold; an ablation
    # label must be ignored
    finals, gaps = _levels("")
    finals[(PEND, "ADMD-1[init_cov=0.5]")] = NOISE - 100.0
    return _merge((finals, gaps), _shared())


def _summary(lines):
    """Claim number -> the cells of its row in the summary table."""
    rows = [line for line in lines if re.match(r"\| \d\. ", line)]
    return {int(r[2]): [c.strip() for c in r.strip("|").split("|")[1:]] for r in rows}


HOLDS, FAILS, INC = "HOLDS", "DOES NOT HOLD", "INCONCLUSIVE"


def test_summary_table_gives_each_claim_under_each_reading():
    lines = report_claims.readings_section(readings.TUNED, _tuned_rows(), _thesis_rows())
    head = [line for line in lines if line.startswith("| claim |")]
    assert head == ["| claim | thesis table | tuned full | tuned diagonal | tuned rank |"]
    assert _summary(lines) == {
        1: [INC, HOLDS, FAILS, HOLDS],
        2: [INC, HOLDS, FAILS, HOLDS],
        3: [HOLDS, HOLDS, FAILS, FAILS],
        4: [HOLDS, HOLDS, FAILS, NOT_RANK],
        5: [HOLDS, HOLDS, FAILS, NOT_RANK],
    }
    # each reading's claims under its name, each tested claim with its hypothesis
    text = "\n".join(lines)
    names = [line.removeprefix("### Reading: ") for line in lines if line.startswith("### Read")]
    assert names == ["thesis table", "tuned full", "tuned diagonal", "tuned rank"]
    assert text.count("- Hypothesis: ") == 3 * (5 + 3) + 4  # 3 second lines; rank: claims 1-3
    rank = text.split("### Reading: tuned rank")[1]
    statement = "PGPE is worse than REPS and ADMD on the pendulums and ship steering."
    assert f"#### 4. {statement} **{NOT_RANK}**" in rank
    # rank claim 3: advantage log10(DMD gap / 0.5) = 0.778, 0.602, 0.301 decades: shrinking
    assert "the opposite for 2" in rank and "LQR3 +0.778, LQR5 +0.602, LQR7 +0.301" in rank


def test_thesis_table_reading_needs_the_reference_rows():
    lines = report_claims.readings_section(readings.TUNED, _tuned_rows(), None)
    summary = _summary(lines)
    assert [summary[i][0] for i in range(1, 6)] == [readings.NO_REFERENCE] * 5
    assert summary[1][1:] == [HOLDS, FAILS, HOLDS]  # the other readings still tested
    thesis = "\n".join(lines).split("### Reading: thesis table")[1].split("### Reading:")[0]
    assert "pass `--compare DIR` with the full preset's directory" in thesis
    assert "####" not in thesis  # one line, no claim subsections
    # the tuned rows have no plain DMD: read as a thesis table they would be missing results
    plain = readings.evaluate(readings.THESIS, _tuned_rows())
    assert [c.verdict for c in plain][:3] == ["not tested (missing results)"] * 3


def _plain(reading, text):
    found = reading.plain(Label.parse(text))
    return None if found is None else str(found)


def test_readings_relabel_to_the_plain_solver_labels():
    full, diagonal, rank, crn = readings.FULL, readings.DIAGONAL, readings.RANK, readings.TUNED_CRN
    assert [_plain(full, x) for x in ("DMD[full]", "PGPE", "CMA-ES")] == ["DMD", "PGPE", "CMA-ES"]
    assert _plain(full, "DMD[diagonal]") is None and _plain(full, "DMD[rank]") is None
    assert _plain(diagonal, "REPS[diagonal]") == "REPS" and _plain(diagonal, "REPS[full]") is None
    assert _plain(rank, "ADMD-1[rank]") == "ADMD-1" and _plain(rank, "PGPE") is None
    assert _plain(readings.THESIS, "ADMD-2") == "ADMD-2"
    for label in ("DMD[full]", "ADMD-1[init_cov=0.5]", "CMA-ES+CRN"):
        assert _plain(readings.THESIS, label) is None
    assert [_plain(crn, x) for x in ("DMD[rank]+CRN", "CMA-ES+CRN", "DMD[rank]")] == [
        "DMD",
        "CMA-ES",
        None,
    ]
    rows = _tuned_rows()
    kept = readings.relabel(rows, rank)
    assert len(kept) == 3 * len(TASKS) * 10 * 2  # 3 labels, 10 seeds, 2 epochs
    assert {str(r.label) for r in kept} == {"DMD", "ADMD-1", "ADMD-2"}
    source = {
        (r.task, r.seed, r.epoch, r.record.eval_return) for r in rows if str(r.label) == "DMD[rank]"
    }
    assert {
        (r.task, r.seed, r.epoch, r.record.eval_return) for r in kept if str(r.label) == "DMD"
    } == source
    both = _rows({(PF, "DMD[full]+CRN"): NOISE, (PF, "DMD[rank]+CRN"): NOISE})
    with pytest.raises(ValueError, match="DMD.full.\\+CRN and DMD.rank.\\+CRN on PendulumFixed"):
        readings.relabel(both, crn)
    assert {c.verdict for c in readings.evaluate(crn, both)} == {readings.AMBIGUOUS}


def _welch(a, b):
    ci = sps.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    return float(np.mean(a) - np.mean(b)), float(ci.low), float(ci.high)


def _crn_rows():
    without = _rows(
        {
            (PF, "DMD[rank]"): NOISE - 100,
            (LQRS[0], "DMD[rank]"): NOISE - 50,
            (PF, "REPS[full]"): NOISE,
        },
        {(LQRS[0], "DMD[rank]"): 0.2 + 0.01 * NOISE},
    )
    with_ = _rows(
        {
            (PF, "DMD[rank]+CRN"): NOISE12 - 90,
            (LQRS[0], "DMD[rank]+CRN"): NOISE12 - 40,
            (PF, "PGPE+CRN"): NOISE12,
        },
        {(LQRS[0], "DMD[rank]+CRN"): 0.05 + 0.02 * NOISE12},
    )
    return with_, without


def test_crn_effects_are_differences_of_means_with_welch_intervals():
    with_, without = _crn_rows()
    found = report_crn.effects(with_, without)
    # REPS[full] has no +CRN run, PGPE+CRN no run without: left out
    assert [(e.task, str(e.label)) for e in found] == [(LQRS[0], "DMD[rank]"), (PF, "DMD[rank]")]
    lqr, pf = found
    assert pf.seeds == (10, 12) and pf.final == pytest.approx((-100.0, -90.0))
    d, lo, hi = _welch(NOISE12 - 90, NOISE - 100)  # with minus without, both noises sum to 0
    assert d == pytest.approx(10.0) and pf.final_diff == pytest.approx((d, lo, hi))
    assert pf.gap is None and pf.gap_diff is None
    assert lqr.gap == pytest.approx((0.2, 0.05))
    g, glo, ghi = _welch(0.05 + 0.02 * NOISE12, 0.2 + 0.01 * NOISE)
    assert g == pytest.approx(-0.15) and lqr.gap_diff == pytest.approx((g, glo, ghi))
    assert glo < g < ghi < 0  # CRN lowered the gap significantly
    text = "\n".join(report_crn.crn_section(with_, without, [PF, LQRS[0]]))
    assert text.index(f"### {PF}") < text.index(f"### {LQRS[0]}")  # the task tables' order
    lqr_part = text.split(f"### {LQRS[0]}")[1]
    head = "| label | seeds | final gap without | with | with - without (95% Welch CI) |"
    assert f"{head} final return without |" in lqr_part
    assert (
        f"| DMD[rank] | 10 / 12 | 0.2 | 0.05 | -0.15 [{glo:.3g}, {ghi:.3g}] | -50 | -40 |"
        in lqr_part
    )
    pf_part = text.split(f"### {PF}")[1].split("###")[0]
    assert f"| DMD[rank] | 10 / 12 | -100 | -90 | 10 [{lo:.3g}, {hi:.3g}] |" in pf_part
    assert "final gap" not in pf_part and "lower is better" in text


def test_crn_section_marks_labels_identical_with_and_without():
    with_, without = _crn_rows()
    assert not any(e.identical for e in report_crn.effects(with_, without))
    same = _rows({(PF, "CMA-ES"): NOISE - 7}, None)
    crn = [dataclasses.replace(r, label=Label.parse(f"{r.label}+CRN")) for r in same]
    found = report_crn.effects(with_ + crn, without + same)
    assert [(str(e.label), e.identical) for e in found if e.task == PF] == [
        ("CMA-ES", True),
        ("DMD[rank]", False),
    ]
    pf_part = "\n".join(report_crn.crn_section(with_ + crn, without + same, [PF, LQRS[0]]))
    pf_part = pf_part.split(f"### {PF}")[1].split("###")[0]
    assert "Identical with and without CRN, every seed's curve bit for bit: CMA-ES (" in pf_part
    # one epoch of one seed differs: no longer identical
    record = dataclasses.replace(crn[0].record, eval_return=crn[0].record.eval_return + 1e-12)
    crn[0] = dataclasses.replace(crn[0], record=record)
    found = report_crn.effects(crn, same)
    assert [e.identical for e in found] == [False]
    only = "\n".join(report_crn.crn_section(crn[1:] + crn[:1], same, [PF]))
    assert "Identical" not in only
    same_crn = [
        dataclasses.replace(r, label=r.label.__class__.parse(f"{r.label}+CRN")) for r in same
    ]
    assert "bit for bit: every label (" in "\n".join(report_crn.crn_section(same_crn, same, [PF]))


def test_crn_section_without_reference_or_matching_labels():
    with_, without = _crn_rows()
    alone = report_crn.crn_section(with_, None, [PF])
    assert (
        alone[0] == report_crn.TITLE and "needs `--compare DIR` with the tuned preset's" in alone[2]
    )
    unrelated = [r for r in without if str(r.label) == "REPS[full]"]
    assert "No label `L+CRN`" in report_crn.crn_section(with_, unrelated, [PF])[2]


def _experiment(preset, rows):
    keys = dict.fromkeys((r.task, r.label) for r in rows)
    entries = tuple(Entry(t, lab, default_hyperparameters(lab.solver)) for t, lab in keys)
    seeds = max(r.seed for r in rows) + 1
    return Experiment(preset, entries, tuple(range(seeds)), 2, seeds, 5, 5)


TUNED_REPORT = PRESETS["tuned"].report(None)


@pytest.mark.slow
def test_reports_of_the_tuned_and_crn_presets(tmp_path):
    keep = {PF, LQRS[0]}
    tuned = [r for r in _tuned_rows() if r.task in keep and "ADMD" not in str(r.label)]
    (tmp_path / "t").mkdir()
    text = Path(
        write_report(
            str(tmp_path / "t"), _experiment("tuned", tuned), tuned, ONE_SECOND, TUNED_REPORT
        )
    ).read_text()
    claims = text.split("## Claims")[1]
    assert "| claim | thesis table | tuned full | tuned diagonal | tuned rank |" in claims
    assert claims.index("| 5. ") < claims.index("### Reading: thesis")
    assert "common random numbers" not in text
    with_, without = _crn_rows()
    for name, ref in (("c", without), ("n", None)):
        (tmp_path / name).mkdir()
        path = write_report(
            str(tmp_path / name), _experiment("crn", with_), with_, ONE_SECOND, CRN_REPORT, ref
        )
        text = Path(path).read_text()
        assert text.index(report_crn.TITLE) < text.index("## Claims")
        assert "| claim | tuned + CRN |" in text and "evaluated in its own reading" in text
        assert ("10 / 12" in text) == (ref is not None)
    assert "| PGPE+CRN |" in text  # the task table: hyperparameters of the entry's solver
