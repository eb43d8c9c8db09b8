"""``ps-solve --help`` answers the question, ``--list`` shows the tasks (issue 9, part 3)."""

import gymnasium as gym
import pytest

import ps_envs
from ps_solvers import SOLVERS
from ps_solvers.cli import main as ps_solve
from ps_solvers.protocol import default_discount
from ps_solvers.registry import default_hyperparameters, hyperparameter_docs, hyperparameter_types


@pytest.fixture
def help_text(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    with pytest.raises(SystemExit) as stop:
        ps_solve(["--help"])
    assert stop.value.code == 0
    return capsys.readouterr().out


def _words(text):
    return " ".join(text.replace("`", "").split())


def test_every_hyperparameter_is_documented_once_in_its_params_docstring():
    for name in SOLVERS:
        assert set(hyperparameter_docs(name)) == set(hyperparameter_types(name)), name


def test_help_lists_every_hyperparameter_with_default_and_meaning(help_text):
    flat = _words(help_text.split("solvers and their hyperparameters", 1)[1])
    names = list(SOLVERS)
    for name, after in zip(names, [*names[1:], "CMA-ES also takes"], strict=True):
        section = flat.split(f" {name} ", 1)[1].split(f" {after} ", 1)[0]  # the solver's lines
        for field, default in default_hyperparameters(name).items():
            assert f"{field} = {default!r}" in section, (name, field)
            start = " ".join(hyperparameter_docs(name)[field].split()[:3])
            assert _words(start) in section, (name, field)


def test_help_shows_defaults_and_no_rest_markup(help_text):
    for option, default in [("--epochs", 100), ("--episodes", 100), ("--seed", 0)]:
        entry = help_text.split(f"\n  {option} ", 1)[1].split("\n  -", 1)[0]  # with continuations
        assert _words(entry).endswith(f"(default: {default})"), entry
    assert "``" not in help_text and ":class:" not in help_text and ":func:" not in help_text
    assert "run one solver on one Gymnasium ID" in help_text
    assert "cma.NAME=VALUE" in help_text  # pycma options
    assert "ps-solve ps_envs/LQR3-v0 --solver REPS" in help_text  # the example


def test_list_prints_every_id_with_horizon_and_discount(capsys):
    assert ps_solve(["--list"]) == 0
    rows = {line.split()[0]: line.split() for line in capsys.readouterr().out.splitlines()[1:]}
    ids = [*ps_envs.TASKS, "ps_envs/LQR-v0"]
    assert sorted(rows) == sorted(ids)
    for env_id in ids:
        horizon = gym.registry[env_id].max_episode_steps
        assert rows[env_id][1:3] == [str(horizon), str(default_discount(env_id))]
    assert rows["ps_envs/CartPole-v0"][1:3] == ["300", "0.95"]


def test_env_id_and_solver_are_required_without_list(capsys):
    with pytest.raises(SystemExit) as stop:
        ps_solve(["ps_envs/LQR3-v0"])
    assert stop.value.code == 2 and "--solver" in capsys.readouterr().err
