"""--solver MODULE:ATTRIBUTE: a reader's solver ranked with the built-ins on the leaderboard."""

import json
import os

import pytest
from rowkit import read_dicts

from benchmarks.leaderboard import store
from benchmarks.leaderboard.cli import main
from ps_solvers import optimize

HERE = os.path.dirname(__file__)
FILE = os.path.join(HERE, "plugin_solvers.py")
TINY = ["--tasks", "LQR3", "PendulumFixed", "--solvers", "DMD", "--seeds", "2", "--epochs", "2"]
TINY += ["--episodes", "6", "--eval-episodes", "3", "--quiet"]


def _rows(out):
    return read_dicts(os.path.join(out, store.RESULTS))


@pytest.mark.parametrize("jobs", ["1", "2"])  # 2: spawned workers load the file themselves
def test_a_plugin_is_ranked_with_the_builtins_and_reproduces_optimize(tmp_path, jobs):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", jobs, "--solver", f"{FILE}:Hill"]
    assert main(argv) == 0
    rows = _rows(out)
    assert {(r["task"], r["label"]) for r in rows} == {
        (t, s) for t in ("ps_envs/LQR3-v0", "ps_envs/PendulumFixed-v0") for s in ("DMD", "Hill")
    }
    report = (out / "leaderboard.md").read_text()
    assert "| Hill |" in report and f"sigma=0.3 (`--solver {FILE}:Hill`)" in report
    runs = json.loads((out / store.RUN).read_text())["experiment"]["runs"]
    hill = [r for r in runs if r["label"] == "Hill"]
    assert hill and all(r["source"] == f"{FILE}:Hill" and r["hp"] == {"sigma": 0.3} for r in hill)
    assert all("source" not in r for r in runs if r["label"] == "DMD")
    # seed 1 of the leaderboard is optimize(seed=1) of the same object
    from plugin_solvers import Hill

    mine = optimize(Hill(), "ps_envs/LQR3-v0", seed=1, epochs=2, episodes=6, eval_episodes=3)
    board = sorted(
        (r for r in rows if r["label"] == "Hill" and r["seed"] == 1 and "LQR3" in r["task"]),
        key=lambda r: r["epoch"],
    )
    assert [r["gap"] for r in board] == [rec.gap for rec in mine.history]
    assert [r["eval_return"] for r in board] == [rec.eval_return for rec in mine.history]


def test_set_and_factories(tmp_path):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", "1", "--solver", f"{FILE}:Hill"]
    assert main([*argv, "--set", "sigma=0.1", "--tasks", "LQR3"]) == 0
    assert {r["label"] for r in _rows(out)} == {"DMD", "Hill[sigma=0.1]"}
    assert "sigma=0.1 (`--solver" in (out / "leaderboard.md").read_text()
    out2 = tmp_path / "factory"
    argv = ["--out", str(out2), *TINY, "--jobs", "1", "--solver", f"{FILE}:make_hill"]
    assert main([*argv, "--tasks", "LQR3"]) == 0
    runs = json.loads((out2 / store.RUN).read_text())["experiment"]["runs"]
    assert [r["hp"] for r in runs if r["label"] == "Hill"] == [{"sigma": 0.2}]


def test_resume_refuses_another_import_path(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", "1", "--tasks", "LQR3"]
    assert main([*argv, "--solver", f"{FILE}:Hill"]) == 0
    assert main([*argv, "--solver", f"{FILE}:make_hill", "--resume"]) == 2
    assert "holds results of a different configuration" in capsys.readouterr().err


@pytest.mark.parametrize(
    "spec, message",
    [
        ("no_such_module_xyz:Thing", "cannot import no_such_module_xyz: ModuleNotFoundError"),
        (f"{FILE}:Missing", "has no attribute 'Missing'"),
        (f"{FILE}:NoTell", "NoTell object is not a solver: it lacks tell;"),
        (f"{FILE}:Clash", "its name 'DMD' is a built-in solver's"),
        ("Hill", "expected MODULE:ATTRIBUTE or FILE.py:ATTRIBUTE"),
    ],
)
def test_a_bad_plugin_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, spec, message):
    out = tmp_path / "x"
    assert main(["--out", str(out), *TINY, "--solver", spec]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--set", "sigma=0.1"], "--set applies to --solver plug-ins"),
        (["--solver", f"{FILE}:Hill", "--set", "eta=1"], "Hill has no hyperparameter ['eta']"),
        (["--solver", f"{FILE}:Hill", "--set", "sigma"], "expected NAME=VALUE"),
        (["--solver", f"{FILE}:Hill", "--sweep"], "--solver and --sweep exclude each other"),
    ],
)
def test_bad_settings_exit_2(tmp_path, capsys, extra, message):
    assert main(["--out", str(tmp_path / "x"), *TINY, *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_solvers_naming_only_the_plugin_runs_only_it(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", "1", "--solver", f"{FILE}:Hill"]
    argv = [a if a != "DMD" else "Hill" for a in argv]  # --solvers Hill
    assert main(argv) == 0
    assert {r["label"] for r in _rows(out)} == {"Hill"}
    title = (out / "leaderboard.md").read_text().splitlines()[0]
    assert "--solvers" in title
    tuned = ["--preset", "tuned", "--out", str(tmp_path / "t"), "--solvers", "Hill"]
    assert main([*tuned, "--solver", f"{FILE}:Hill", "--tasks", "LQR3"]) == 2
    assert "names only plug-ins, but --preset tuned has 3 stages" in capsys.readouterr().err


def test_a_solver_with_plain_params_and_no_diagnostics_is_ranked(tmp_path):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", "1", "--solver", f"{FILE}:PlainHill"]
    assert main([*argv, "--tasks", "LQR3"]) == 0
    rows = [r for r in _rows(out) if r["label"] == "PlainHill"]
    assert len(rows) == 2 * 2 and all(r["ess"] is None and "extra" not in r for r in rows)
    runs = json.loads((out / store.RUN).read_text())["experiment"]["runs"]
    assert [r["hp"] for r in runs if r["label"] == "PlainHill"] == [
        {"repr": "Settings(sigma=0.25)"}
    ]
    report = (out / "leaderboard.md").read_text()
    assert "| PlainHill |" in report and "repr=Settings(sigma=0.25)" in report
    argv = ["--out", str(tmp_path / "x"), *TINY, "--solver", f"{FILE}:PlainHill"]
    assert main([*argv, "--set", "sigma=0.1"]) == 2  # --set needs dataclass params
