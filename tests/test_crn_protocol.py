"""Common random numbers in the solver protocol and the leaderboard (``crn=True``, ``--crn``,
``--preset crn``). The envs' ``shared_randomness`` option is tested in ``test_crn.py``."""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from recorder import Recorder

from benchmarks.leaderboard import store, table
from benchmarks.leaderboard.cli import main
from benchmarks.leaderboard.config import parse
from benchmarks.leaderboard.model import Label
from benchmarks.leaderboard.presets import crn, registry, tuned
from ps_solvers import optimize, optimize_many
from ps_solvers.cli import main as ps_solve

ROOT = Path(__file__).resolve().parents[1]
TABLE = str(ROOT / "benchmarks" / "hyperparameters.json")
TINY = ["--episodes", "6", "--eval-episodes", "4", "--epochs", "2", "--seeds", "2"]
TINY += ["--jobs", "1", "--quiet"]


@pytest.mark.parametrize("env_id", ["ps_envs/Pendulum-v0", "ps_envs/CartPole-v0", "Pendulum-v1"])
def test_crn_gives_one_return_per_population_and_fresh_draws(env_id):
    """Equal parameters: one return per seed and iteration with CRN, spread without it."""
    kw = {"epochs": 2, "episodes": 5, "eval_episodes": 3, "iterations_per_epoch": 1}
    with_crn, without = Recorder(same=True), Recorder(same=True)
    optimize_many(with_crn, env_id, [0, 1], crn=True, **kw)
    optimize_many(without, env_id, [0, 1], **kw)
    told = with_crn.told  # per iteration: seed 0's 5 returns, then seed 1's
    assert len(told) == 4 and all(np.all(t == t[0]) for t in told)
    if env_id == "ps_envs/CartPole-v0":  # returns count steps: equal lengths are common
        assert any(len(np.unique(t)) > 1 for t in without.told)
        return
    firsts = [t[0] for t in told]
    assert len(set(firsts)) == 4  # the seeds' groups and the iterations draw differently
    assert all(len(np.unique(t)) == len(t) for t in without.told)


def test_crn_leaves_the_evaluation_episodes_unchanged():
    """Same solver states (a tell that keeps them): evaluation numbers equal bit for bit."""
    kw = {"epochs": 3, "episodes": 6, "eval_episodes": 4}
    runs = [optimize(Recorder(), "ps_envs/Pendulum-v0", seed=3, crn=c, **kw) for c in (False, True)]
    keys = ("eval_return", "eval_discounted", "mean_return", "mean_discounted")
    for a, b in zip(runs[0].history, runs[1].history, strict=True):
        assert [getattr(a, k) for k in keys] == [getattr(b, k) for k in keys]
        assert a.train_return != b.train_return  # the training batches did change
    assert runs[1].crn and not runs[0].crn
    with pytest.raises(ValueError, match="crn must be True or False"):
        optimize(Recorder(), "ps_envs/LQR3-v0", crn="yes", epochs=1)


def test_ps_solve_crn_flag_and_result(tmp_path):
    out = tmp_path / "r.json"
    argv = ["ps_envs/LQR3-v0", "--solver", "DMD", "--epochs", "1", "--episodes", "4"]
    assert ps_solve([*argv, "--crn", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["crn"] is True
    assert ps_solve([*argv, "--out", str(out)]) == 0
    assert json.loads(out.read_text())["crn"] is False


def test_leaderboard_crn_labels_and_record(tmp_path):
    doc = table.load_table(TABLE)
    off = registry.plan(parse(["--out", "x", "--tasks", "LQR3", "--solvers", "DMD", *TINY]), doc)
    on = registry.plan(
        parse(["--out", "x", "--tasks", "LQR3", "--solvers", "DMD", "--crn", *TINY]), doc
    )
    assert [str(e.label) for e in off.entries] == ["DMD"]
    assert [str(e.label) for e in on.entries] == ["DMD+CRN"]
    assert (
        "crn" not in store.experiment_json(off) and store.experiment_json(on)["crn"] is True
    )  # old run.json still match
    assert all(j.crn for j in on.jobs()) and not any(j.crn for j in off.jobs())
    out = tmp_path / "run"
    argv = ["--out", str(out), "--tasks", "LQR3", "--solvers", "DMD", "--crn", *TINY]
    assert main(argv) == 0
    rows = store.read_rows(os.path.join(out, store.RESULTS))
    assert {str(r.label) for r in rows} == {"DMD+CRN"} and len(rows) == 4


def _section(scores):
    """A tuned section for LQR3: DMD's readings with the given scores, CMA-ES untuned."""
    cells = {
        label: {"solver": label.split("[")[0], "reading": label[4:-1], "score": s,
                "values": {"eta": 0.5 + i}}
        for i, (label, s) in enumerate(scores.items())
    }  # fmt: skip
    cells["CMA-ES"] = {"solver": "CMA-ES", "reading": None, "score": None, "values": {}}
    return {"tasks": {"ps_envs/LQR3-v0": cells}}


def test_crn_preset_takes_the_best_reading_by_tuning_score():
    doc = table.load_table(TABLE)
    argv = ["--out", "x", "--preset", "crn", "--tasks", "LQR3", "--solvers", "DMD", "CMA-ES"]
    cfg = parse([*argv, *TINY])
    scores = {"DMD[full]": 1.0, "DMD[diagonal]": 3.0, "DMD[rank]": None}
    exp = registry.plan(cfg, doc.with_doc({**doc.doc, "tuned": _section(scores)}))
    assert exp.crn and exp.preset == "crn"
    assert [str(e.label) for e in exp.entries] == ["DMD[diagonal]+CRN", "CMA-ES+CRN"]
    assert exp.entries[0].hp["eta"] == 1.5  # the diagonal reading's tuned value
    tie = {"DMD[full]": 2.0, "DMD[diagonal]": 2.0, "DMD[rank]": 1.0}  # ties: the earlier reading
    assert registry.plan(cfg, doc.with_doc({**doc.doc, "tuned": _section(tie)})).entries[
        0
    ].label == Label.parse("DMD[full]+CRN")
    assert crn.best_reading(_section(tie)["tasks"]["ps_envs/LQR3-v0"], "DMD").name == "full"
    with pytest.raises(ValueError, match="run --preset tuned first"):
        registry.plan(cfg, doc.with_doc({**doc.doc, "tuned": {"tasks": {}}}))
    # the tie rule above relies on this order of the readings the preset chooses among
    assert [r.name for r in tuned.READINGS if r.solver == "DMD"] == ["full", "diagonal", "rank"]


@pytest.mark.parametrize(
    "extra", [["--preset", "tuned", "--crn"], ["--compare", "/nonexistent/dir"]]
)
def test_bad_crn_and_compare_options_are_refused(tmp_path, extra, capsys):
    argv = ["--out", str(tmp_path / "x"), "--tasks", "LQR3", "--solvers", "DMD", *TINY, *extra]
    assert main(argv) == 2
    assert not os.path.exists(tmp_path / "x" / store.RESULTS)
    assert "error:" in capsys.readouterr().err
