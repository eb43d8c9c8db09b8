"""``--preset tuned`` (presets/tuned.py): scores, ties, ADMD's two grids, the tuned
section of the table with its provenance, the final stage's values, resume, disjoint seeds."""

import json
import math
import os
import shutil
from pathlib import Path

import pytest

from benchmarks.leaderboard.analysis.scoring import tuning_score
from benchmarks.leaderboard.data import store, table
from benchmarks.leaderboard.data.config import parse
from benchmarks.leaderboard.data.model import Label
from benchmarks.leaderboard.presets import tuned as tune
from benchmarks.leaderboard.presets import tuning
from benchmarks.leaderboard.presets.spaces import RAW_ETA
from benchmarks.leaderboard.run.cli import main
from tests.budgets import flags
from tests.paths import TABLE
from tests.rowkit import as_rows, untimed_rows

LQR3, PF = "ps_envs/LQR3-v0", "ps_envs/PendulumFixed-v0"
TINY = flags(episodes=8, eval_episodes=4, epochs=2, tune_epochs=2, seeds=1, tune_seeds=1, jobs=1)


def _reading(label):
    return next(r for r in tuning.READINGS if str(r.label) == label)


def _choose(points, scores):
    return tuning.choose(points, {Label.parse(str(k)): v for k, v in scores.items()})


def test_score_is_the_mean_over_epochs_of_the_mean_over_seeds():
    def rows(values, key):
        task = LQR3 if key == "gap" else PF  # gaps count on the tasks with an exact optimum
        return as_rows(
            {"task": task, "label": "DMD", "epoch": e, "seed": s, "eval_return": 0.0, key: v}
            for (e, s), v in values.items()
        )

    # eval_return: epoch 1 mean (1 + 3) / 2 = 2, epoch 2 mean (5 + 7) / 2 = 6 -> 4
    assert (
        tuning_score(rows({(1, 0): 1.0, (1, 1): 3.0, (2, 0): 5.0, (2, 1): 7.0}, "eval_return")) == 4
    )
    # LQR: -log10 gap; epoch 1 (-1 - 2) / 2 = -1.5, epoch 2 (12 [floor 1e-12] + 0) / 2 = 6
    gaps = {(1, 0): 10.0, (1, 1): 100.0, (2, 0): 0.0, (2, 1): 1.0}
    assert tuning_score(rows(gaps, "gap")) == pytest.approx((-1.5 + 6.0) / 2, abs=1e-12)
    # one epoch has three seeds, the other one: still the mean of the two epoch means
    assert (
        tuning_score(rows({(1, 0): 0.0, (1, 1): 0.0, (1, 2): 3.0, (2, 0): 5.0}, "eval_return")) == 3
    )
    assert tuning_score(rows({(1, 0): 1.0, (1, 1): math.nan}, "eval_return")) == -math.inf
    assert tuning_score(rows({(1, 0): 1.0, (1, 1): math.inf}, "gap")) == -math.inf
    assert tuning_score(rows({(1, 0): 1.0, (1, 1): None}, "gap")) == -math.inf


def test_ties_go_to_the_smaller_step_then_the_earlier_point():
    full = _reading("DMD[full]")
    pts = [tuning.Point(PF, full, {"eta": eta}) for eta in (10.0, 0.01, 1.0)]
    scores = {p.label: 1.0 for p in pts} | {"DMD[full,eta=10]": 0.5}
    assert _choose(pts, scores).values == {"eta": 0.01}
    assert _choose(pts, scores | {"DMD[full,eta=1]": 2.0}).values == {"eta": 1.0}
    rank = _reading("DMD[rank]")
    grid = tuning._points(PF, rank, rank.grid)
    assert [str(p.label) for p in grid[:2]] == [
        "DMD[rank,eta=0.25,covariance=full]",
        "DMD[rank,eta=0.25,covariance=diagonal]",
    ]
    scores = {p.label: 0.0 for p in grid}
    scores |= {"DMD[rank,eta=1,covariance=full]": 3.0, "DMD[rank,eta=0.5,covariance=diagonal]": 3.0}
    assert str(_choose(grid, scores).label) == "DMD[rank,eta=0.5,covariance=diagonal]"
    scores["DMD[rank,eta=0.5,covariance=full]"] = 3.0  # same step: the earlier point
    assert str(_choose(grid, scores).label) == "DMD[rank,eta=0.5,covariance=full]"
    reps = _reading("REPS[diagonal]")  # REPS's step is epsilon
    pts = [tuning.Point(PF, reps, {"epsilon": e}) for e in (4.0, 0.25)]
    assert _choose(pts, {p.label: 1.0 for p in pts}).values == {"epsilon": 0.25}


def test_readings_grids_and_the_source_value():
    labels = [str(r.label) for r in tuning.READINGS]
    assert labels == [
        *(f"{s}[{r}]" for s in ("DMD", "ADMD-1", "ADMD-2") for r in ("full", "diagonal", "rank")),
        "REPS[full]", "REPS[diagonal]", "PGPE", "CMA-ES",
    ]  # fmt: skip
    assert _reading("REPS[diagonal]").fixed == {"covariance": "diagonal"}
    assert _reading("ADMD-2[rank]").fixed == {"returns": "rank", "v": 10.0, "gamma": 1.0,
                                              "restart": None}  # fmt: skip
    assert _reading("CMA-ES").grid == {}
    doc = table.load_table(TABLE)
    cfg = parse(["--out", "x", "--tasks", "PendulumFixed", "--solvers", "DMD", "ADMD-1", "CMA-ES"])
    pts = tuning.first_points(cfg, doc)
    assert len(pts) == (7 + 7 + 10) * 2  # CMA-ES: not tuned, no point
    # the source's values (DMD eta 0.01, ADMD-1 eta 0.1) are in the raw grid; the rank grid
    # is dimensionless and has no source value
    assert {p.values["eta"] for p in pts if p.reading.name == "full"} == set(RAW_ETA)
    odd = doc.with_doc({**doc.doc, "tasks": {PF: {**doc.doc["tasks"][PF], "DMD": {
        "values": {"eta": 0.3}, "source": "thesis"}}}})  # fmt: skip
    etas = [
        p.values["eta"] for p in tuning.first_points(cfg, odd) if str(p.label).startswith("DMD[f")
    ]
    assert etas == sorted({*RAW_ETA, 0.3})


def test_admd_second_grid_at_the_best_first_point():
    doc = table.load_table(TABLE)
    cfg = parse(["--out", "x", "--tasks", "PendulumFixed", "--solvers", "ADMD-1", *TINY])
    rows = []
    for p in tuning.first_points(cfg, doc):  # best: eta 1 (full, diagonal), eta 2 (rank)
        target = 2.0 if p.reading.name == "rank" else 1.0
        value = -abs(math.log10(p.values["eta"] / target))
        rows += [{"task": PF, "label": str(p.label), "seed": 1000, "epoch": e, "eval_return": value,
                  "gap": None} for e in (1, 2)]  # fmt: skip
    second = tuning.stage_two(cfg, doc, as_rows(rows))
    # the thesis cell has v 30 and restart 50: restart 50 joins the raw readings' grid (3 v x 4
    # restarts; rank: 3 x 3); the point with v 10, no restart is the first grid's best, not rerun
    assert len(second.entries) == 2 * (3 * 4 - 1) + (3 * 3 - 1)
    assert second.seeds == (1000,)
    for e in second.entries:
        assert e.hp["eta"] == (2.0 if "[rank" in str(e.label) else 1.0)
        assert (e.hp["v"], e.hp["restart"]) != (10.0, None)
        assert e.hp["gamma"] == 1.0
    assert {e.hp["restart"] for e in second.entries if "[full" in str(e.label)} == {None, 5, 30, 50}
    assert {e.hp["restart"] for e in second.entries if "[rank" in str(e.label)} == {None, 5, 30}
    assert {e.hp["covariance"] for e in second.entries if "[rank" in str(e.label)} == {"full"}


def _tuned(tmp_path, out, *extra):
    cfg = str(tmp_path / "table.json")
    if not os.path.exists(cfg):
        shutil.copy(TABLE, cfg)
    argv = ["--out", str(out), "--preset", "tuned", "--tasks", "LQR3", *TINY, "--config", cfg]
    return main([*argv, *extra]), cfg


@pytest.mark.slow
def test_tiny_tuned_run_writes_choices_uses_them_and_resumes(tmp_path):
    out = tmp_path / "run"
    status, cfg = _tuned(tmp_path, out)
    assert status == 0
    one, two = untimed_rows(out / tuning.STAGES[0]), untimed_rows(out / tuning.STAGES[1])
    final = untimed_rows(out)
    assert {r["seed"] for r in one + two} == {1000} and {r["seed"] for r in final} == {0}
    assert {r["label"] for r in final} == {str(r.label) for r in tuning.READINGS}
    # the choices go to OUT/hyperparameters.json (it passes the table's validation), and the
    # --config table stays as it was
    doc = table.load_table(str(out / tune.TABLE_COPY))
    assert Path(cfg).read_text() == Path(TABLE).read_text()
    section = doc.doc["tuned"]["tasks"][LQR3]
    assert section == json.loads((out / tune.TUNING).read_text())[LQR3]
    by_label = {}
    for r in one + two:
        by_label.setdefault(r["label"], []).append(r)
    runs = {
        e["label"]: e["hp"] for e in json.loads((out / store.RUN).read_text())["experiment"]["runs"]
    }
    for label, entry in section.items():
        for key in ("grids", "seeds", "epochs", "score", "git_commit", "criterion", "results"):
            assert key in entry
        assert entry["seeds"] == [1000] and entry["epochs"] == 2
        for res in entry["results"]:  # every grid point's score, from its rows
            assert res["score"] == pytest.approx(
                tuning_score(as_rows(by_label[res["label"]])), abs=0
            )
        if label == "CMA-ES":
            assert entry["results"] == [] and "not tuned" in entry["source"]
            continue
        last = [r for r in entry["results"] if r["step"] == len(entry["grids"])]
        assert entry["score"] == max(r["score"] for r in last)
        # the final stage runs the chosen values
        assert {k: runs[label][k] for k in entry["values"]} == entry["values"]
    text = (out / tune.TUNING_MD).read_text()
    assert "| CMA-ES | pycma defaults (not tuned) |" in text
    assert "| ADMD-1[rank] | 2 | eta=" in text
    admd = section["ADMD-1[rank]"]
    assert len(admd["grids"]) == 2 and len(admd["results"]) == 10 + 9
    assert admd["values"]["gamma"] == 1.0 and admd["values"]["returns"] == "rank"
    # a kill during the tuning stage: half of stage 1's rows, nothing after; resume
    again = tmp_path / "again"
    shutil.copytree(out, again)
    lines = (again / tuning.STAGES[0] / store.RESULTS).read_text().splitlines(keepends=True)
    (again / tuning.STAGES[0] / store.RESULTS).write_text("".join(lines[: len(lines) // 2]))
    shutil.rmtree(again / tuning.STAGES[1])
    for name in (store.RUN, store.RESULTS, tune.TUNING):
        os.remove(again / name)
    assert _tuned(tmp_path, again)[0] == 2  # no --resume: refused
    assert _tuned(tmp_path, again, "--resume")[0] == 0
    for sub in ("", *tuning.STAGES):
        assert untimed_rows(again / sub) == untimed_rows(out / sub)
    assert (again / tune.TUNING).read_text() == (out / tune.TUNING).read_text()
    # a rerun on the finished stages keeps the commit that computed their rows
    doc = json.loads((again / tune.TUNING).read_text())
    for cells in doc.values():
        for entry in cells.values():
            entry["git_commit"] = "0" * 40
    (again / tune.TUNING).write_text(json.dumps(doc))
    assert _tuned(tmp_path, again, "--resume")[0] == 0
    assert json.loads((again / tune.TUNING).read_text()) == doc
    again_table = table.load_table(str(again / tune.TABLE_COPY))
    assert again_table.doc["tuned"]["tasks"][LQR3]["DMD[full]"]["git_commit"] == "0" * 40
    # --keep-tuning: only the final stage, on the choices the table holds: the same final rows
    kept = tmp_path / "kept"
    argv = ["--out", str(kept), "--preset", "tuned", "--tasks", "LQR3", *TINY, "--keep-tuning"]
    assert main([*argv, "--config", str(out / tune.TABLE_COPY)]) == 0
    assert untimed_rows(kept) == untimed_rows(out)
    assert not any(os.path.exists(kept / stage) for stage in tuning.STAGES)


@pytest.mark.parametrize("preset", ["quick", "full", "crn", "ablation-eta"])
def test_keep_tuning_is_refused_off_the_tuned_preset(tmp_path, preset, capsys):
    argv = ["--out", str(tmp_path / "x"), "--preset", preset, "--keep-tuning", *TINY]
    assert main(argv) == 2
    assert "--keep-tuning applies to --preset tuned only" in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "x")


@pytest.mark.parametrize(
    "extra",
    [["--seeds", "1001"], ["--tune-seeds", "0"], ["--epochs", "0"], ["--sweep"], ["--tasks", "X"]],
)
def test_bad_tuned_options_are_refused(tmp_path, extra):
    argv = ["--out", str(tmp_path / "x"), "--preset", "tuned", "--tasks", "LQR3", *TINY]
    assert main([*argv, *extra]) == 2
    assert not os.path.exists(tmp_path / "x" / tuning.STAGES[0])


def test_tuned_section_is_validated(tmp_path):
    doc = json.loads(Path(TABLE).read_text())
    entry = {"solver": "DMD", "reading": "rank", "values": {"eta": 1, "returns": "rank"}}
    for bad, why in (
        ({"DMD[full]": entry}, "label does not match solver 'DMD', reading 'rank'"),
        ({"DMD[rank]": {**entry, "values": {"v": 3.0}}}, "unknown hyperparameter 'v' for DMD"),
        ({"DMD[rank]": {**entry, "extra": 1}}, r"unknown key\(s\) \['extra'\]"),
    ):
        path = tmp_path / "t.json"
        path.write_text(json.dumps({**doc, "tuned": {"tasks": {LQR3: bad}}}))
        with pytest.raises(ValueError, match=why):
            table.load_table(str(path))
    path.write_text(json.dumps({**doc, "tuned": {"tasks": {LQR3: {"DMD[rank]": entry}}}}))
    assert (
        table.load_table(str(path)).doc["tuned"]["tasks"][LQR3]["DMD[rank]"]["values"]["eta"] == 1.0
    )
