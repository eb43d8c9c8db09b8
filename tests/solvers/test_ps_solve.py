"""``ps-solve`` for a new user (issue 17): diverged and interrupted runs, env kwargs, bad input."""

import contextlib
import io
import json
import os
import signal
import subprocess
import sys

import pytest

import ps_solvers.cli as cli
from ps_solvers import make_solver, optimize
from ps_solvers.cli import main as ps_solve
from tests.paths import PLUGINS

DIVERGING = ["ps_envs/LQR7-v0", "--solver", "PGPE", "--set", "eta=10", "--seed", "2"]
"""PGPE with a huge step on LQR7: a training batch has non-finite returns (epoch 7 today)."""


def _read(path):
    with open(path) as f:
        return json.load(f)


def _timeless(history):
    return [{k: v for k, v in rec.items() if k != "wall_time"} for rec in history]


def _rows(out):
    """The epoch rows of ps-solve's table (the lines after its header), split into columns."""
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.split()[:1] == ["epoch"]) + 1
    return [line.split() for line in lines[start:] if line.split()[0].isdigit()]


@pytest.fixture(scope="module")
def diverged(tmp_path_factory):
    """The diverging run with --epochs 30 --out: (exit status, stdout, stderr, JSON)."""
    path = tmp_path_factory.mktemp("diverged") / "r.json"
    out, err = io.StringIO(), io.StringIO()  # (capsys is per test; this run is shared)
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = ps_solve([*DIVERGING, "--epochs", "30", "--out", str(path)])
    return code, out.getvalue(), err.getvalue(), _read(path)


def _diverged_at(diverged):
    """The epoch whose training batch diverged: the one after the finished ones (>= 3)."""
    at = len(diverged[3]["history"]) + 1
    assert at >= 3, "the diverging run must finish 2 epochs for these tests"
    return at


def test_a_diverged_run_says_so_names_the_option_and_exits_2(diverged):
    code, _, err, _ = diverged
    assert code == 2
    assert err.startswith("ps-solve: error: the policy diverged (non-finite returns at sample")
    assert "--nonfinite worst" in err and len(err.splitlines()) == 1


def test_a_diverged_run_writes_its_finished_epochs_as_a_shorter_run_would(diverged, tmp_path):
    """The partial JSON is that of a run of the finished epochs but for stop, mean and J*."""
    _, _, _, partial = diverged
    at = _diverged_at(diverged)
    assert [rec["epoch"] for rec in partial["history"]] == list(range(1, at))
    assert partial["stop"].startswith("error: the policy diverged (non-finite returns")
    assert partial["mean"] is None and partial["nonfinite"] == "raise"
    path = tmp_path / "short.json"
    assert ps_solve([*DIVERGING, "--epochs", str(at - 1), "--out", str(path)]) == 0
    full = _read(path)
    assert full["stop"] == "epochs" and len(full["mean"]) == 49  # 7 x 7 gain
    assert set(partial) == set(full)
    assert _timeless(partial["history"]) == _timeless(full["history"])
    for key in ("solver", "env_id", "seed", "hyperparameters", "episodes", "crn", "env_kwargs"):
        assert partial[key] == full[key], key


def test_nonfinite_worst_runs_on_through_the_divergence(diverged, tmp_path, capsys):
    """In the leaderboard's mode the run goes on; its epochs before the divergence are the same."""
    path = tmp_path / "worst.json"
    at = _diverged_at(diverged)
    epochs = at + 1
    code = ps_solve(
        [*DIVERGING, "--epochs", str(epochs), "--nonfinite", "worst", "--out", str(path)]
    )
    assert code == 0 and "error" not in capsys.readouterr().err
    doc = _read(path)
    assert doc["stop"] == "epochs" and doc["nonfinite"] == "worst"
    assert len(doc["history"]) == epochs
    assert _timeless(doc["history"][: at - 1]) == _timeless(diverged[3]["history"])


def test_the_gap_column_has_a_fixed_width(diverged):
    """``lqr_gap`` is printed with %.3g (it reached 2.8e+52 here, 53 digits in %.4f)."""
    _, out, _, doc = diverged
    rows = _rows(out)
    assert len(rows) == _diverged_at(diverged) - 1
    assert max(rec["gap"] for rec in doc["history"]) > 1e20  # 21 digits and more in %.4f
    for row, rec in zip(rows, doc["history"], strict=True):
        assert row[-1] == f"{rec['gap']:.3g}"
    widths = {len(line) for line in out.splitlines()[1 : 1 + len(rows)]}
    assert widths == {len(out.splitlines()[0])}  # every row as wide as the header


def _interrupt_after(monkeypatch, epochs, error=KeyboardInterrupt):
    """Makes ps-solve's run raise ``error`` (default: Ctrl-C) after ``epochs`` epochs."""
    real = cli.optimize

    def interrupted(*args, callback, **kwargs):
        def on_epoch(run, record):
            callback(run, record)
            if record.epoch == epochs:
                raise error

        return real(*args, callback=on_epoch, **kwargs)

    monkeypatch.setattr(cli, "optimize", interrupted)


def test_ctrl_c_prints_one_line_exits_130_and_writes_the_finished_epochs(
    monkeypatch, tmp_path, capsys
):
    _interrupt_after(monkeypatch, 2)
    path = tmp_path / "r.json"
    assert (
        ps_solve(["ps_envs/LQR3-v0", "--solver", "REPS", "--epochs", "5", "--out", str(path)])
        == 130
    )
    err = capsys.readouterr().err
    assert err == f"ps-solve: interrupted after 2 epochs; wrote the 2 finished epochs to {path}\n"
    doc = _read(path)
    assert doc["stop"] == "interrupted" and [r["epoch"] for r in doc["history"]] == [1, 2]


def test_an_unexpected_error_keeps_its_traceback_and_writes_the_finished_epochs(
    monkeypatch, tmp_path
):
    _interrupt_after(monkeypatch, 3, RuntimeError("a bug"))
    path = tmp_path / "r.json"
    with pytest.raises(RuntimeError, match="a bug"):
        ps_solve(["ps_envs/LQR3-v0", "--solver", "DMD", "--epochs", "5", "--out", str(path)])
    doc = _read(path)
    assert doc["stop"] == "error: a bug" and len(doc["history"]) == 3


def test_ctrl_c_before_the_first_epoch_writes_nothing(monkeypatch, tmp_path, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "optimize", interrupted)
    path = tmp_path / "r.json"
    assert ps_solve(["ps_envs/LQR3-v0", "--solver", "REPS", "--out", str(path)]) == 130
    assert capsys.readouterr().err == "ps-solve: interrupted after 0 epochs\n"
    assert not path.exists()


_MAIN_WITH_SIGINT = (
    "import signal, sys; from ps_solvers.cli import main; "
    "signal.signal(signal.SIGINT, signal.default_int_handler); sys.exit(main(sys.argv[1:]))"
)
"""ps-solve's entry point with Python's own SIGINT handler: a shell without job control starts
background jobs with SIGINT ignored, and Python keeps an ignored SIGINT ignored."""


_INTERRUPTED_IMPORT = (
    "import builtins, sys; real = builtins.__import__\n"
    "def hook(name, *args, **kwargs):\n"
    "    if name == 'gymnasium':\n"
    "        raise KeyboardInterrupt\n"
    "    return real(name, *args, **kwargs)\n"
    "builtins.__import__ = hook\n"
    "from ps_solvers._console import main\n"
    "sys.exit(main())\n"
)
"""The console script with Ctrl-C arriving while ``ps_solvers.cli`` imports Gymnasium."""


def test_ctrl_c_while_importing_exits_130_without_a_traceback():
    proc = subprocess.run(
        [sys.executable, "-c", _INTERRUPTED_IMPORT, "ps_envs/LQR3-v0", "--solver", "DMD"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 130
    assert proc.stderr == "ps-solve: interrupted\n"


def test_the_console_script_is_the_light_entry_point():
    import importlib.metadata

    (script,) = importlib.metadata.entry_points(group="console_scripts", name="ps-solve")
    assert script.value == "ps_solvers._console:main"


def test_sigint_in_a_real_process(tmp_path):
    """SIGINT to a ps-solve process after its first epoch: one line, 130, the JSON."""
    path = tmp_path / "r.json"
    args = ["ps_envs/LQR3-v0", "--solver", "DMD", "--epochs", "2000", "--out", str(path)]
    proc = subprocess.Popen(
        [sys.executable, "-c", _MAIN_WITH_SIGINT, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().split()[0] == "epoch"  # the header
        assert proc.stdout.readline().split()[0] == "1"  # the first epoch is done
        os.kill(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 130
    assert err.startswith("ps-solve: interrupted after ") and len(err.splitlines()) == 1
    doc = _read(path)
    assert doc["stop"] == "interrupted" and len(doc["history"]) >= 1


def test_env_arg_reaches_the_env_and_the_json(tmp_path, capsys):
    path = tmp_path / "r.json"
    args = ["ps_envs/LQR-v0", "--solver", "REPS", "--epochs", "1", "--episodes", "10"]
    assert ps_solve([*args, "--env-arg", "dim=2", "--out", str(path)]) == 0
    doc = _read(path)
    assert doc["env_kwargs"] == {"dim": 2} and len(doc["mean"]) == 4  # a 2 x 2 gain
    direct = optimize(
        make_solver("REPS"), "ps_envs/LQR-v0", epochs=1, episodes=10, env_kwargs={"dim": 2}
    )
    assert _timeless(doc["history"]) == _timeless(direct.to_dict()["history"])
    assert doc["mean"] == direct.mean.tolist()


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("5", 5),
        ("0.5", 0.5),
        ("true", True),
        ("False", False),
        ("[1, 2]", [1, 2]),
        ("null", None),
        ("None", None),
        ("rgb_array", "rgb_array"),
    ],
)
def test_env_arg_values_are_json_or_python_literals_else_text(text, value):
    assert cli._env_kwargs([f"key={text}"]) == {"key": value}
    assert type(cli._env_kwargs([f"key={text}"])["key"]) is type(value)


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("dim", "--env-arg: expected NAME=VALUE with NAME a Python name, got 'dim'"),
        ("=5", "--env-arg: expected NAME=VALUE with NAME a Python name, got '=5'"),
        ("x=1j", "--env-arg x: '1j' is not a JSON value"),
    ],
)
def test_bad_env_arg_names_the_option_and_exits_2(item, message, capsys):
    assert ps_solve(["ps_envs/LQR-v0", "--solver", "REPS", "--env-arg", item]) == 2
    assert capsys.readouterr().err == f"ps-solve: error: {message}\n"


def test_env_arg_given_twice_is_an_error(capsys):
    code = ps_solve(
        ["ps_envs/LQR-v0", "--solver", "REPS", "--env-arg", "dim=2", "--env-arg", "dim=3"]
    )
    assert (
        code == 2 and capsys.readouterr().err == "ps-solve: error: --env-arg dim is given twice\n"
    )


def test_a_negative_seed_names_the_option_and_exits_2(capsys):
    assert ps_solve(["ps_envs/LQR3-v0", "--solver", "REPS", "--seed", "-1"]) == 2
    assert (
        capsys.readouterr().err
        == "ps-solve: error: --seed must be a non-negative integer, got -1\n"
    )


def test_help_describes_the_new_options(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    with pytest.raises(SystemExit, match="0"):
        ps_solve(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--env-arg KEY=VALUE" in text and "dim=5 for ps_envs/LQR-v0" in text
    assert "--nonfinite" in text and "(worst, the leaderboard's mode)" in text


def test_ps_solve_runs_a_plugin_solver_with_settings(tmp_path, capsys):
    spec = PLUGINS + ":Hill"
    out = tmp_path / "hill.json"
    argv = ["ps_envs/LQR3-v0", "--solver", spec, "--set", "sigma=0.1", "--epochs", "2"]
    assert ps_solve([*argv, "--episodes", "6", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["solver"] == "Hill" and data["hyperparameters"] == {"sigma": 0.1}
    assert len(data["history"]) == 2 and data["history"][-1]["gap"] is not None
    assert ps_solve(["ps_envs/LQR3-v0", "--solver", spec, "--set", "eta=1"]) == 2
    assert "Hill has no hyperparameter ['eta']" in capsys.readouterr().err


def test_traceback_shows_where_a_plugin_failed(capsys):
    spec = PLUGINS + ":ScalarBug"
    argv = ["ps_envs/LQR3-v0", "--solver", spec, "--epochs", "1", "--episodes", "4"]
    assert ps_solve(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ps-solve: error: ") and err.count("\n") == 1
    assert ps_solve([*argv, "--traceback"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last)") and "in tell" in err
    assert "float(returns)" in err and err.splitlines()[-1].startswith("ps-solve: error: ")


def test_set_of_a_wrong_type_is_refused_by_ps_solve_too(capsys):
    spec = PLUGINS + ":Typed"
    argv = ["ps_envs/LQR3-v0", "--solver", spec, "--set", "sigma=abc", "--epochs", "1"]
    assert ps_solve(argv) == 2
    err = capsys.readouterr().err
    assert err == "ps-solve: error: --set: Typed's sigma is float; got str 'abc'\n"


@pytest.mark.parametrize(
    "item, expected",
    [
        ("sigma=0.5", ("sigma", 0.5)),
        ("sigma=inf", ("sigma", float("inf"))),
        ("greedy=true", ("greedy", True)),
        ("greedy=True", ("greedy", True)),
        ("shape=(1, 2)", ("shape", (1, 2))),
        (" name = hill", ("name", " hill")),
    ],
)
def test_set_and_env_arg_read_values_alike(item, expected):
    from ps_solvers.plugins import parse_setting

    assert parse_setting(item) == expected
    assert cli._env_kwargs([item.replace(" ", "")]) == {
        expected[0]: expected[1].strip() if isinstance(expected[1], str) else expected[1]
    }


def test_an_item_without_a_name_is_refused_naming_the_option():
    from ps_solvers.plugins import parse_setting

    with pytest.raises(ValueError, match=r"--set: expected NAME=VALUE, got '=1'"):
        parse_setting("=1")
