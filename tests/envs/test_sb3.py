"""Stable-Baselines3: its check_env on every ID, a short PPO run, and the README's snippet."""

import re
import warnings

import gymnasium as gym
import numpy as np
import pytest

import ps_envs
from tests.paths import ROOT

pytest.importorskip(
    "stable_baselines3",
    reason="Stable-Baselines3 is not installed: pip install torch==2.13.0 (a CPU build), "
    'then pip install -e ".[sb3]" (README: Use with Stable-Baselines3)',
)
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402


@pytest.fixture(autouse=True)
def _sb3_logs_in_tmp_path(tmp_path, monkeypatch):
    """SB3's logger makes a folder per model (default: the system's temp directory)."""
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path))


IDS = sorted(k for k in gym.registry if k.startswith("ps_envs/"))
LQR_IDS = [i for i in IDS if ps_envs.task_info(i).exact_optimum]
SB3_KWARGS = {i: {"max_action": 10.0} for i in LQR_IDS}
"""What an SB3 user passes (README, docs/envs.md): a finite action box for the LQR IDs."""

# SB3's check_env warnings by the start of their text; any other warning fails the test.
SB3_WARNINGS = {
    "We recommend you to use a symmetric and normalized Box action space": "action not normalized",
    "Your action space has dtype float64, we recommend using np.float32": "action float64",
}
EXPECTED = {
    "ps_envs/Pendulum-v0": ["action not normalized"],
    "ps_envs/PendulumFixed-v0": ["action not normalized"],
    "ps_envs/CartPole-v0": [],
    "ps_envs/ShipSteering-v0": ["action not normalized"],
    "ps_envs/Segway-v0": ["action not normalized"],
    **{i: ["action float64", "action not normalized"] for i in LQR_IDS},
}


def _named_warnings(run):
    """Runs ``run()``; the warnings it gave, by SB3_WARNINGS' names (others verbatim), sorted."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run()
    names = []
    for w in caught:
        text = str(w.message)
        names.append(next((n for s, n in SB3_WARNINGS.items() if text.startswith(s)), text))
    return sorted(names)


def test_every_id_has_an_expectation():
    assert set(EXPECTED) == set(IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    env = gym.make(env_id, **SB3_KWARGS.get(env_id, {}))
    assert _named_warnings(lambda: check_env(env)) == EXPECTED[env_id]


@pytest.mark.parametrize("env_id", LQR_IDS)
def test_sb3_refuses_the_unbounded_lqr_default(env_id):
    env = gym.make(env_id)
    with pytest.raises(AssertionError, match="finite lower and upper bound"):
        _named_warnings(lambda: check_env(env))


@pytest.mark.parametrize(
    "env_id", ["ps_envs/PendulumFixed-v0", "ps_envs/CartPole-v0"], ids=["continuous", "discrete"]
)
def test_ppo_learns_a_few_hundred_steps(env_id):
    env = gym.make(env_id)
    model = PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=384)
    assert model.num_timesteps == 384
    episodes = list(model.ep_info_buffer)  # SB3's Monitor: return "r" and length "l"
    assert episodes, "no episode finished"
    horizon = gym.spec(env_id).max_episode_steps
    for ep in episodes:  # the registry's time limit reaches SB3
        assert 1 <= ep["l"] <= horizon
        if env_id == "ps_envs/CartPole-v0":  # -1 when the pole falls, else 0
            assert ep["r"] == (0.0 if ep["l"] == horizon else -1.0)
        else:
            assert ep["l"] == horizon  # the pendulum never terminates
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(np.asarray(action, dtype=env.action_space.dtype))


def test_readme_snippet_runs():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Use with Stable-Baselines3", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.DOTALL)
    assert len(blocks) == 1, "the section has one python block"
    code = compile(blocks[0], "README.md (Use with Stable-Baselines3)", "exec")
    # the snippet's comment: check_env warns only about the box's range and dtype
    assert _named_warnings(lambda: exec(code, {})) == EXPECTED["ps_envs/LQR3-v0"]
