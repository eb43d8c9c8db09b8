"""The leaderboard's structure: its import layers, its labels, one ranking rule, one cell lookup."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks.leaderboard.analysis import stats
from benchmarks.leaderboard.data import table
from benchmarks.leaderboard.data.config import TABLE, parse
from benchmarks.leaderboard.data.model import Entry, Experiment, Label
from benchmarks.leaderboard.presets import sweep, tuned, tuning
from benchmarks.leaderboard.presets.base import Context
from benchmarks.leaderboard.presets.registry import PRESETS, SWEEP
from benchmarks.leaderboard.presets.spaces import space
from benchmarks.leaderboard.run.cli import main
from tests.paths import ROOT
from tests.rowkit import as_rows

LINT = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; "
        "sys.exit(lint_imports_command())", "--no-cache"]  # fmt: skip
LQR3, PF = "ps_envs/LQR3-v0", "ps_envs/PendulumFixed-v0"


def _lint(cwd):
    env = {**os.environ, "PYTHONPATH": str(cwd)}
    return subprocess.run(LINT, cwd=cwd, env=env, capture_output=True, text=True)


def test_the_import_layers_hold():
    res = _lint(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "7 kept, 0 broken" in res.stdout


@pytest.mark.parametrize(
    "planted",
    [
        "\n\ndef _planted():\n    from benchmarks.leaderboard.run import cli  # noqa\n",
        "\nfrom typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n"
        "    from benchmarks.leaderboard.run.cli import main  # noqa\n",
    ],
    ids=["inside-a-function", "under-TYPE_CHECKING"],
)
def test_a_planted_back_import_breaks_the_layers(tmp_path, planted):
    shutil.copytree(ROOT / "benchmarks", tmp_path / "benchmarks")
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    with open(tmp_path / "benchmarks" / "leaderboard" / "data" / "model.py", "a") as f:
        f.write(planted)
    res = _lint(tmp_path)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "benchmarks.leaderboard.data.model -> benchmarks.leaderboard.run.cli" in res.stdout


# ---- labels ----------------------------------------------------------------------------------


def _preset_labels():
    """Every label the presets produce from the committed table (all stages of the tuned one)."""
    doc = table.load_table(TABLE)
    labels = []
    for name, preset in PRESETS.items():
        cfg = parse(["--out", "x", "--preset", name])
        if name == "tuned":
            points = tuning.first_points(cfg, doc)
            labels += [p.label for p in points]
            for p in points:
                if space(p.reading.solver).second:
                    labels += [q.label for q in tuning.second_points(doc, p)]
            labels += [e.label for e in tuned.final_stage(cfg, doc).entries]
        else:
            labels += [e.label for e in preset.stages(cfg)[0].plan(Context(cfg, doc)).entries]
        crn = parse(["--out", "x", "--preset", name, "--crn"])
        if name not in ("tuned", "crn"):
            labels += [e.label for e in preset.stages(crn)[0].plan(Context(crn, doc)).entries]
    cfg = parse(["--out", "x", "--sweep"])
    labels += [e.label for e in SWEEP.stages(cfg)[0].plan(Context(cfg, doc)).entries]
    return labels


def test_every_label_the_presets_produce_round_trips():
    labels = _preset_labels()
    texts = {str(lab) for lab in labels}
    for expected in ("DMD", "ADMD-1[init_cov=0.5]", "ADMD-1[v=3,restart=never]", "CMA-ES+CRN",
                     "DMD[rank,eta=0.5,covariance=diagonal]", "DMD[rank]+CRN", "REPS[full]",
                     "ADMD-1[full,eta=0.1,v=30,restart=5]", "REPS[epsilon=0.1]"):  # fmt: skip
        assert expected in texts
    for lab in labels:
        assert str(Label.parse(str(lab))) == str(lab)
        assert Label.parse(str(lab)) == lab, lab


def test_label_parts_and_bad_labels():
    lab = Label.parse("ADMD-1[rank,eta=0.5,restart=never]+CRN")
    assert (lab.solver, lab.reading, lab.crn) == ("ADMD-1", "rank", True)
    assert lab.overrides == (("eta", 0.5), ("restart", None))
    assert lab.without_crn() == Label.parse("ADMD-1[rank,eta=0.5,restart=never]")
    assert Label.parse("PGPE").plain and not Label.parse("PGPE+CRN").plain
    for bad in ("DMD[", "DMD[full]x", "[eta=1]", "DMD[eta=1,full]"):
        with pytest.raises(ValueError, match="not a leaderboard label"):
            Label.parse(bad)


# ---- intervals -------------------------------------------------------------------------------


def test_bootstrap_interval_is_a_95_percent_percentile_interval():
    x = np.random.default_rng(7).normal(size=25)
    lo, hi = stats.bootstrap_interval(x)
    # independently: 40000 resampled means, their 2.5% and 97.5% quantiles
    rng = np.random.default_rng(11)
    means = x[rng.integers(0, len(x), size=(40000, len(x)))].mean(axis=1)
    ref_lo, ref_hi = np.quantile(means, [0.025, 0.975])
    width = ref_hi - ref_lo
    assert abs(lo - ref_lo) < 0.03 * width and abs(hi - ref_hi) < 0.03 * width
    lo90, hi90 = np.quantile(means, [0.05, 0.95])  # a 90% interval is clearly narrower
    assert (hi90 - lo90) < 0.9 * width and abs(lo - lo90) > 0.05 * width


# ---- one ranking rule ------------------------------------------------------------------------


def _two_labels(task, first, second, gap_first, gap_second):
    """REPS at epsilon 0.1 and 0.5 on ``task``: 10 seeds, 1 epoch, the given returns and gaps."""
    rows = []
    for label, ret, gap in ((first, -100.0, gap_first), (second, -10.0, gap_second)):
        for seed in range(10):
            rows.append({"task": task, "label": label, "seed": seed, "epoch": 1,
                         "eval_return": ret + 0.01 * seed, "gap": gap,
                         "mean_discounted": ret})  # fmt: skip
    return as_rows(rows)


@pytest.mark.parametrize("task", [LQR3, PF])
def test_tables_tuning_and_sweep_rank_by_one_rule(task):
    """LQR: the smaller gap wins although its sampled return is worse; elsewhere the return
    (the tables read the mean policy's, tuning the sampled policies': alike here)."""
    a, b = "REPS[epsilon=0.1]", "REPS[epsilon=0.5]"
    gaps = (0.01, 0.1) if task == LQR3 else (None, None)
    rows = _two_labels(task, a, b, *gaps)
    best = a if task == LQR3 else b
    ranked = stats.task_table(stats.final_stats(rows), task)
    assert str(ranked[0].label) == best
    scores = tuning.scores(rows)[task]
    assert str(max(scores, key=scores.get)) == best
    doc = table.load_table(TABLE)
    entries = tuple(
        Entry(task, Label.parse(lab), doc.hyperparameters(task, "REPS", {"epsilon": eps}))
        for lab, eps in ((a, 0.1), (b, 0.5))
    )
    exp = Experiment("sweep", entries, tuple(range(10)), 1, 10, 5, 5)
    chosen = sweep.choice(doc, exp, rows).doc["tasks"][task]["REPS"]["values"]["epsilon"]
    assert chosen == (0.1 if best == a else 0.5)


# ---- one table-cell lookup -------------------------------------------------------------------


def _first_cell(name):
    """(task, solver) of the first run a preset plans from the committed table."""
    doc = table.load_table(TABLE)
    cfg = parse(["--out", "x", *(["--sweep"] if name == "sweep" else ["--preset", name])])
    preset = SWEEP if name == "sweep" else PRESETS[name]
    entry = preset.stages(cfg)[0].plan(Context(cfg, doc)).entries[0]
    return entry.task, entry.solver


@pytest.mark.parametrize("name", list(PRESETS))  # --sweep sweeps the cells there are
def test_a_missing_table_cell_is_exit_2_with_a_clear_line(tmp_path, capsys, name):
    task, solver = _first_cell(name)
    doc = json.loads(Path(TABLE).read_text())
    del doc["tasks"][task][solver]
    config = tmp_path / "table.json"
    config.write_text(json.dumps(doc))
    option = ["--sweep"] if name == "sweep" else ["--preset", name]
    out = tmp_path / "out"
    assert main(["--out", str(out), *option, "--config", str(config), "--quiet"]) == 2
    assert f"error: {config} has no entry for {solver} on {task}" in capsys.readouterr().err
    assert not out.exists()
