"""--solver MODULE:ATTRIBUTE: a reader's solver ranked with the built-ins on the leaderboard."""

import gzip
import json
import os
import shutil

import pytest

from benchmarks.leaderboard.data import store
from benchmarks.leaderboard.run.cli import main
from ps_solvers import optimize
from tests.budgets import flags
from tests.paths import EXAMPLES
from tests.paths import PLUGINS as FILE  # tests/plugin_solvers.py
from tests.rowkit import stored_dicts

TINY = flags(
    tasks=["LQR3", "PendulumFixed"], solvers="DMD", seeds=2, epochs=2, episodes=6, eval_episodes=3
)


@pytest.mark.slow
@pytest.mark.parametrize("jobs", ["1", "2"])  # 2: spawned workers load the file themselves
def test_a_plugin_is_ranked_with_the_builtins_and_reproduces_optimize(tmp_path, jobs):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", jobs, "--solver", f"{FILE}:Hill"]
    assert main(argv) == 0
    rows = stored_dicts(out)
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
    from tests.plugin_solvers import Hill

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
    assert {r["label"] for r in stored_dicts(out)} == {"DMD", "Hill[sigma=0.1]"}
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
    assert {r["label"] for r in stored_dicts(out)} == {"Hill"}
    title = (out / "leaderboard.md").read_text().splitlines()[0]
    assert "--solvers" in title
    tuned = ["--preset", "tuned", "--out", str(tmp_path / "t"), "--solvers", "Hill"]
    assert main([*tuned, "--solver", f"{FILE}:Hill", "--tasks", "LQR3"]) == 2
    assert "names only plug-ins, but --preset tuned has 3 stages" in capsys.readouterr().err


def test_a_solver_with_plain_params_and_no_diagnostics_is_ranked(tmp_path):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", "1", "--solver", f"{FILE}:PlainHill"]
    assert main([*argv, "--tasks", "LQR3"]) == 0
    rows = [r for r in stored_dicts(out) if r["label"] == "PlainHill"]
    assert len(rows) == 2 * 2 and all(r["ess"] is None and "extra" not in r for r in rows)
    runs = json.loads((out / store.RUN).read_text())["experiment"]["runs"]
    assert [r["hp"] for r in runs if r["label"] == "PlainHill"] == [
        {"repr": "Settings(sigma=0.25)"}
    ]
    report = (out / "leaderboard.md").read_text()
    assert "| PlainHill |" in report and "repr=Settings(sigma=0.25)" in report
    argv = ["--out", str(tmp_path / "x"), *TINY, "--solver", f"{FILE}:PlainHill"]
    assert main([*argv, "--set", "sigma=0.1"]) == 2  # --set needs dataclass params


DOCS_EXAMPLE = str(EXAMPLES / "my_solver.py")


def test_the_docs_example_with_a_comma_in_its_name_runs_and_reports(tmp_path):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", "1", "--tasks", "LQR3"]
    assert main([*argv, "--solver", f"{DOCS_EXAMPLE}:OneCommaLambda", "--set", "sigma=0.1"]) == 0
    assert {r["label"] for r in stored_dicts(out)} == {"DMD", "1,lambda-ES[sigma=0.1]"}
    assert "| 1,lambda-ES[sigma=0.1] |" in (out / "leaderboard.md").read_text()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--solver", f"{FILE}:Bracketed"], "the solver name 'Hill[v2]' cannot be a leaderboard"),
        (["--solver", f"{FILE}:Typed", "--set", "shape=(1, 2)"], "the value (1, 2) of shape"),
    ],
)
def test_a_name_or_value_a_label_cannot_hold_is_refused_before_any_run(
    tmp_path, capsys, extra, message
):
    assert main(["--out", str(tmp_path / "x"), *TINY, *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    "setting, message",
    [
        ("sigma=abc", "--set: Typed's sigma is float; got str 'abc'"),
        ("sigma=True", "--set: Typed's sigma is float; got bool True"),
        ("steps=2.5", "--set: Typed's steps is int; got float 2.5"),
        ("mode=3", "--set: Typed's mode is str; got int 3"),
        ("restart='x'", "--set: Typed's restart is int | None; got str 'x'"),
    ],
)
def test_set_of_a_wrong_type_is_refused_before_any_run(tmp_path, capsys, setting, message):
    argv = ["--out", str(tmp_path / "x"), *TINY, "--solver", f"{FILE}:Typed"]
    assert main([*argv, "--set", setting]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {message}\n"
    assert not (tmp_path / "x").exists()


def test_set_of_the_right_types_is_taken_an_int_as_a_float(tmp_path):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", "1", "--tasks", "LQR3", "--solver", f"{FILE}:Typed"]
    assert main([*argv, "--set", "sigma=1", "--set", "restart=None", "--set", "steps=3"]) == 0
    runs = json.loads((out / store.RUN).read_text())["experiment"]["runs"]
    hp = [r["hp"] for r in runs if r["solver"] == "Typed"]
    assert hp == [{"sigma": 1.0, "steps": 3, "mode": "plain", "restart": None, "shape": [1]}]
    assert isinstance(hp[0]["sigma"], float)


def _section(report, title):
    """The text of the report's section ``## title`` up to the next one."""
    return report.split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]


@pytest.mark.slow
@pytest.mark.parametrize("jobs", ["1", "2"])  # 2: the failure comes back from a worker
def test_a_plugin_raising_in_tell_fails_alone_and_resume_retries_it(
    tmp_path, capsys, monkeypatch, jobs
):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", jobs, "--solver", f"{FILE}:TellBug"]
    assert main(argv) == 1
    labels = {(r["task"], r["label"]) for r in stored_dicts(out)}
    assert labels == {
        ("ps_envs/LQR3-v0", "DMD"),
        ("ps_envs/PendulumFixed-v0", "DMD"),
        ("ps_envs/PendulumFixed-v0", "TellBug"),
    }
    (failed,) = [json.loads(line) for line in (out / store.FAILED).read_text().splitlines()]
    assert (failed["task"], failed["label"], failed["seeds"]) == (
        "ps_envs/LQR3-v0",
        "TellBug",
        [0, 1],
    )
    assert failed["epoch"] == 2 and failed["error"] == "RuntimeError: a bug in tell"
    assert "in tell" in failed["traceback"]
    err = capsys.readouterr().err.splitlines()
    assert (
        "failed: ps_envs/LQR3-v0 TellBug (seeds 0, 1) in epoch 2: RuntimeError: a bug in tell"
        in err
    )
    assert err[-1].startswith("2 of 8 runs failed") and err[-1].endswith(
        f"{' '.join(argv)} --resume"
    )
    report = (out / "leaderboard.md").read_text()
    assert "| LQR3-v0 | TellBug | 0, 1 | 2 | RuntimeError: a bug in tell |" in _section(
        report, "Failed runs"
    )
    assert "| TellBug |" not in _section(report, "ps_envs/LQR3-v0")  # left out: ranked last
    assert "| TellBug |" in _section(report, "ps_envs/PendulumFixed-v0")
    assert len(json.loads((out / store.RUN).read_text())["invocations"]) == 1
    before = (out / store.RESULTS).read_bytes()

    monkeypatch.setenv("TELLBUG_FIXED", "1")  # the plug-in's bug fixed
    assert main([*argv, "--resume"]) == 0
    assert (
        "6 of 8 runs finished, running the rest (2 failed before: retried)"
        in capsys.readouterr().out
    )
    assert not (out / store.FAILED).exists()
    assert (out / store.RESULTS).read_bytes().startswith(before)
    report = (out / "leaderboard.md").read_text()
    assert "Failed runs" not in report and "| TellBug |" in _section(report, "ps_envs/LQR3-v0")


def test_traceback_prints_a_failed_runs_traceback(tmp_path, capsys):
    argv = ["--out", str(tmp_path / "run"), *TINY, "--jobs", "1", "--tasks", "LQR3"]
    assert main([*argv, "--solver", f"{FILE}:TellBug", "--traceback"]) == 1
    err = capsys.readouterr().err
    assert (
        "Traceback (most recent call last)" in err and 'raise RuntimeError("a bug in tell")' in err
    )


def _published_lines(out):
    with gzip.open(out / store.PUBLISHED, "rb") as f:
        return f.read().splitlines(keepends=True)


def test_adding_a_plugin_to_a_finished_run_runs_only_its_runs(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", "1", "--tasks", "LQR3"]
    assert main(argv) == 0
    rows, published = (out / store.RESULTS).read_bytes(), _published_lines(out)
    capsys.readouterr()
    assert main([*argv, "--solver", f"{FILE}:Hill", "--resume"]) == 0
    said = capsys.readouterr().out
    assert f"adding 1 entries (Hill) to the run in {out}" in said
    assert "2 of 4 runs finished, running the rest" in said
    now = (out / store.RESULTS).read_bytes()
    assert now.startswith(rows)  # the old rows byte-identical, the new ones after them
    assert {json.loads(line)["label"] for line in now[len(rows) :].splitlines()} == {"Hill"}
    assert _published_lines(out)[: len(published)] == published
    doc = json.loads((out / store.RUN).read_text())
    added = [{"entries": [{"task": "ps_envs/LQR3-v0", "label": "Hill"}], "after_invocations": 1}]
    assert doc["additions"] == added
    assert [r["label"] for r in doc["experiment"]["runs"]] == ["DMD", "Hill"]
    assert "| Hill |" in (out / "leaderboard.md").read_text()


def test_a_plugin_joins_published_rows_copied_into_a_directory(tmp_path, capsys):
    first = tmp_path / "published"
    argv = [*TINY, "--jobs", "1", "--tasks", "LQR3"]
    assert main(["--out", str(first), *argv]) == 0
    published = _published_lines(first)
    out = tmp_path / "mine"
    out.mkdir()
    shutil.copy(first / store.PUBLISHED, out / store.PUBLISHED)  # cp .../results.jsonl.gz DIR/
    capsys.readouterr()
    assert main(["--out", str(out), *argv, "--solver", f"{FILE}:Hill", "--resume"]) == 0
    assert "2 of 4 runs finished, running the rest" in capsys.readouterr().out
    assert _published_lines(out)[: len(published)] == published
    assert {json.loads(line)["label"] for line in _published_lines(out)[len(published) :]} == {
        "Hill"
    }
    doc = json.loads((out / store.RUN).read_text())
    assert doc["additions"][0]["entries"] == [{"task": "ps_envs/LQR3-v0", "label": "Hill"}]


def test_published_rows_of_other_options_are_refused_and_left_alone(tmp_path, capsys):
    first = tmp_path / "published"
    argv = [*TINY, "--jobs", "1", "--tasks", "LQR3"]
    assert main(["--out", str(first), *argv]) == 0
    out = tmp_path / "mine"
    out.mkdir()
    shutil.copy(first / store.PUBLISHED, out / store.PUBLISHED)
    capsys.readouterr()
    assert main(["--out", str(out), *argv, "--epochs", "1", "--resume"]) == 2
    err = capsys.readouterr().err
    assert "its rows are not of this configuration (ps_envs/LQR3-v0 DMD seed 0 epoch 2" in err
    assert sorted(os.listdir(out)) == [store.PUBLISHED]  # nothing written: a retry can fit


def test_seeds_per_job_is_not_part_of_a_runs_identity(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--jobs", "1", "--tasks", "LQR3"]
    assert main([*argv, "--seeds-per-job", "1"]) == 0
    rows = (out / store.RESULTS).read_bytes()
    assert main([*argv, "--seeds-per-job", "2", "--resume"]) == 0
    assert "all 2 runs finished already" in capsys.readouterr().out
    assert (out / store.RESULTS).read_bytes() == rows


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the overflow of the diverging episodes
def test_a_batch_whose_every_episode_diverged_is_a_failure_of_its_job():
    from benchmarks.leaderboard.data.model import Entry, Failure, Job, Label
    from benchmarks.leaderboard.run.execute import run_job

    entry = Entry("ps_envs/LQR3-v0", Label("Diverger"), {}, f"{FILE}:Diverger")
    failure = run_job(Job(entry, (3, 4), epochs=2, episodes=4, eval_episodes=2))
    assert isinstance(failure, Failure)
    assert (failure.task, failure.label, failure.seeds, failure.epoch) == (
        "ps_envs/LQR3-v0",
        Label("Diverger"),
        (3, 4),
        1,
    )
    assert failure.error == (
        "ValueError: every return of the batch is non-finite (all episodes diverged)"
    )
