"""Common random numbers in the solver protocol and the leaderboard (``crn=True``, ``--crn``,
``--preset crn``). The envs' ``shared_randomness`` option is tested in
``tests/envs/test_crn.py``."""

import json
import os

import numpy as np
import pytest

from benchmarks.leaderboard.data import store, table
from benchmarks.leaderboard.data.config import parse
from benchmarks.leaderboard.data.model import Label
from benchmarks.leaderboard.presets import crn, tuning
from benchmarks.leaderboard.run.cli import main
from ps_solvers import make_solver, optimize, optimize_many
from ps_solvers.cli import main as ps_solve
from ps_solvers.evaluation import evaluate, make_batch_env
from ps_solvers.protocol import default_discount, default_policy
from tests.budgets import flags
from tests.paths import TABLE
from tests.plans import first_plan
from tests.recorder import Recorder

TINY = flags(episodes=6, eval_episodes=4, epochs=2, seeds=2, jobs=1)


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
    with pytest.raises(ValueError, match="crn must be True, False or a number of shared starts"):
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
    off = first_plan(parse(["--out", "x", "--tasks", "LQR3", "--solvers", "DMD", *TINY]), doc)
    on = first_plan(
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
    exp = first_plan(cfg, doc.with_doc({**doc.doc, "tuned": _section(scores)}))
    assert exp.crn and exp.preset == "crn"
    assert [str(e.label) for e in exp.entries] == ["DMD[diagonal]+CRN", "CMA-ES+CRN"]
    assert exp.entries[0].hp["eta"] == 1.5  # the diagonal reading's tuned value
    tie = {"DMD[full]": 2.0, "DMD[diagonal]": 2.0, "DMD[rank]": 1.0}  # ties: the earlier reading
    assert first_plan(cfg, doc.with_doc({**doc.doc, "tuned": _section(tie)})).entries[
        0
    ].label == Label.parse("DMD[full]+CRN")
    assert crn.best_reading(_section(tie)["tasks"]["ps_envs/LQR3-v0"], "DMD").name == "full"
    with pytest.raises(ValueError, match="run --preset tuned first"):
        first_plan(cfg, doc.with_doc({**doc.doc, "tuned": {"tasks": {}}}))
    two = first_plan(
        parse([*argv, *TINY, "--crn", "2"]),
        doc.with_doc({**doc.doc, "tuned": _section(scores)}),
    )  # --crn M: the same entries on M shared starts
    assert two.crn == 2 and [str(e.label) for e in two.entries] == [
        "DMD[diagonal]+CRN2",
        "CMA-ES+CRN2",
    ]
    assert [e.hp for e in two.entries] == [e.hp for e in exp.entries]
    # the tie rule above relies on this order of the readings the preset chooses among
    assert [r.name for r in tuning.READINGS if r.solver == "DMD"] == ["full", "diagonal", "rank"]


@pytest.mark.parametrize(
    "extra", [["--preset", "tuned", "--crn"], ["--compare", "/nonexistent/dir"]]
)
def test_bad_crn_and_compare_options_are_refused(tmp_path, extra, capsys):
    argv = ["--out", str(tmp_path / "x"), "--tasks", "LQR3", "--solvers", "DMD", *TINY, *extra]
    assert main(argv) == 2
    assert not os.path.exists(tmp_path / "x" / store.RESULTS)
    assert "error:" in capsys.readouterr().err


# --- several shared starts: crn=m (issue: multi-start CRN) ---


def test_crn_true_and_crn_1_are_the_same_run_bit_for_bit():
    kw = {"epochs": 2, "episodes": 6, "eval_episodes": 4, "seed": 2}
    a = optimize(make_solver("CMA-ES"), "ps_envs/Pendulum-v0", crn=True, **kw)
    b = optimize(make_solver("CMA-ES"), "ps_envs/Pendulum-v0", crn=1, **kw)
    assert [r.to_dict() for r in a.history][0].keys() == [r.to_dict() for r in b.history][0].keys()
    keys = ("train_return", "eval_return", "mean_return", "mean_discounted")
    assert [[getattr(r, k) for k in keys] for r in a.history] == [
        [getattr(r, k) for k in keys] for r in b.history
    ]
    assert np.array_equal(a.mean, b.mean) and a.crn == b.crn == 1


@pytest.mark.parametrize("m", [2, 4])
def test_crn_m_rolls_each_candidate_out_on_the_same_m_starts_and_tells_their_mean(m):
    """Candidate c's episodes are rows c m .. c m + m - 1 on the iteration's first m seeds."""
    env_id, episodes = "ps_envs/Pendulum-v0", 8
    kw = {"epochs": 2, "episodes": episodes, "eval_episodes": 3, "iterations_per_epoch": 1}
    same = Recorder(same=True)  # every candidate the mean: equal told returns iff equal starts
    optimize_many(same, env_id, [0], crn=m, **kw)
    assert [len(t) for t in same.told] == [episodes // m] * 2
    assert all(np.all(t == t[0]) for t in same.told)  # every candidate on the same m starts
    assert same.told[0][0] != same.told[1][0]  # and other starts in the next iteration
    # by hand: the first iteration's m seeds, each candidate's m returns, their mean
    spread = Recorder()  # REPS's own samples: candidates differ
    optimize_many(spread, env_id, [0], crn=m, **kw)
    from ps_solvers.runner import _SEED_BOUND, _episode_seeds

    starts = _episode_seeds(0).integers(_SEED_BOUND, size=episodes)[:m]
    inner, policy = make_solver("REPS"), default_policy(env_id)
    state = inner.init(policy.n_params)
    thetas = inner.ask(state, np.random.default_rng(0), episodes // m)
    venv = make_batch_env(env_id, episodes)
    rows, seeds = np.repeat(thetas, m, axis=0), np.tile(starts, episodes // m).tolist()
    got = evaluate(venv, policy, rows, gamma=default_discount(env_id), seed=seeds)
    venv.close()
    np.testing.assert_array_equal(spread.told[0], got.discounted.reshape(-1, m).mean(axis=1))


def test_crn_m_tells_the_population_size_to_init_and_refuses_a_non_divisor():
    seen = {}

    class Sized(Recorder):
        def init(self, dim, population):
            seen["population"] = population
            return super().init(dim)

    optimize(Sized(), "ps_envs/LQR3-v0", crn=4, epochs=1, episodes=8, eval_episodes=2)
    assert seen["population"] == 2
    with pytest.raises(ValueError, match=r"crn=3 needs episodes divisible by 3 \(got 100\)"):
        optimize(Recorder(), "ps_envs/LQR3-v0", crn=3, epochs=1)
    with pytest.raises(ValueError, match="crn must be True, False or a number of shared starts"):
        optimize(Recorder(), "ps_envs/LQR3-v0", crn=-1, epochs=1)


def test_multi_start_crn_labels_cli_and_record(tmp_path, capsys):
    assert str(Label("CMA-ES", crn=4)) == "CMA-ES+CRN4" and str(Label("CMA-ES", crn=True)) == (
        "CMA-ES+CRN"
    )
    for text in ("CMA-ES+CRN4", "DMD[rank,eta=0.5]+CRN12", "CMA-ES+CRN"):
        assert str(Label.parse(text)) == text
    assert Label.parse("CMA-ES+CRN4").crn == 4 and Label.parse("CMA-ES+CRN").crn == 1
    with pytest.raises(ValueError, match=r"ends in \+CRN or \+CRNM"):
        Label("Mine+CRN4").check()
    out = tmp_path / "run"
    argv = ["--out", str(out), "--tasks", "LQR3", "--solvers", "CMA-ES", *TINY]
    assert main([*argv, "--crn", "4"]) == 2  # 4 does not divide the 6 episodes
    assert "--crn: crn=4 needs episodes divisible by 4 (got 6)" in capsys.readouterr().err
    assert not out.exists()
    assert main([*argv, "--crn", "2"]) == 0
    rows = store.read_rows(os.path.join(out, store.RESULTS))
    assert {str(r.label) for r in rows} == {"CMA-ES+CRN2"}
    assert json.loads((out / store.RUN).read_text())["experiment"]["crn"] == 2
    assert parse(["--out", "x", "--crn"]).crn == 1 and parse(["--out", "x", "--crn", "4"]).crn == 4
    assert parse(["--out", "x", "--crn", "--quiet"]).crn == 1
    r = tmp_path / "r.json"
    solve = ["ps_envs/LQR3-v0", "--solver", "DMD", "--epochs", "1", "--episodes", "4"]
    assert ps_solve([*solve, "--crn", "2", "--out", str(r)]) == 0
    assert json.loads(r.read_text())["crn"] == 2


def test_crn_starts_preset_tunes_starts_and_step_then_runs_the_choice(tmp_path):
    from benchmarks.leaderboard.presets import crn_starts
    from benchmarks.leaderboard.presets.tuning import scores

    out = tmp_path / "run"
    argv = ["--out", str(out), "--preset", "crn-starts", "--tasks", "LQR3"]
    argv += ["--solvers", "DMD", "CMA-ES", "--tune-seeds", "1", "--tune-epochs", "1"]
    argv += ["--seeds", "2", "--epochs", "1", "--episodes", "20", "--eval-episodes", "4"]
    assert main([*argv, "--jobs", "1", "--quiet"]) == 0
    tune = store.read_rows(os.path.join(out, crn_starts.STAGE, store.RESULTS))
    labels = {str(r.label) for r in tune}
    assert len(labels) == 5 * 4 + 5  # DMD: starts x step factors; CMA-ES: starts
    assert {"CMA-ES+CRN", "CMA-ES+CRN10"} <= labels
    found = scores(tune)["ps_envs/LQR3-v0"]
    chosen = json.loads((out / crn_starts.CHOICE).read_text())["ps_envs/LQR3-v0"]
    for final_label, e in chosen.items():
        solver = Label.parse(final_label).solver
        group = {Label.parse(r["label"]): r["score"] for r in e["results"]}
        assert group == {k: v for k, v in found.items() if k.solver == solver}
        best = max(v for v in group.values())
        assert e["score"] == best and Label.parse(final_label).crn == e["starts"]
    rows = store.read_rows(os.path.join(out, store.RESULTS))
    finals = {str(r.label) for r in rows}
    assert finals == set(chosen) and all("+CRN" in f for f in finals)
    dmd = next(k for k in chosen if k.startswith("DMD"))
    run = json.loads((out / store.RUN).read_text())["experiment"]["runs"]
    assert next(r for r in run if r["label"] == dmd)["hp"]["eta"] == chosen[dmd]["values"]["eta"]
    assert main([*argv, "--crn", "2", "--jobs", "1", "--quiet"]) == 2  # it chooses the starts
