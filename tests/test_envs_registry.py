"""Registry-driven tests: every registered ps_envs ID gets the same checks."""

import inspect
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import load_env_creator

import ps_envs

IDS = sorted(k for k in gym.registry if k.startswith("ps_envs/"))

# The check_env warnings each ID gives, as listed in docs/envs.md (short names from conftest.py's
# CHECK_ENV_WARNINGS, matched by their full text): unbounded observation or action components and
# action boxes that are not normalized to [-1, 1]. Any other warning, or a missing one, fails.
UNBOUNDED_OBS = ("observation low -inf", "observation high inf")
UNBOUNDED_ACTION = ("action low -inf", "action high inf")
EXPECTED_WARNINGS = {
    "ps_envs/Pendulum-v0": ("action not normalized",),
    "ps_envs/PendulumFixed-v0": ("action not normalized",),
    "ps_envs/CartPole-v0": UNBOUNDED_OBS,
    "ps_envs/ShipSteering-v0": (),
    "ps_envs/Segway-v0": (*UNBOUNDED_OBS, "action not normalized"),
    **{
        f"ps_envs/{name}-v0": (*UNBOUNDED_OBS, *UNBOUNDED_ACTION, "action not normalized")
        for name in ("LQR", "LQR3", "LQR5", "LQR7")
    },
}


def make_checked(env_id, **kwargs):
    kwargs = {**kwargs}
    if env_id == "ps_envs/CartPole-v0":
        kwargs.setdefault("noise", 0.0)
    return kwargs


def test_all_tasks_registered():
    expected = set(ps_envs.TASKS) | {"ps_envs/LQR-v0"}
    assert set(IDS) == expected
    for env_id, info in ps_envs.TASKS.items():
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == info.horizon
        assert spec.vector_entry_point is not None
        assert 0.0 < info.discount <= 1.0


def test_module_prefixed_make():
    env = gym.make("ps_envs:ps_envs/Pendulum-v0")
    assert env.spec.id == "ps_envs/Pendulum-v0"


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id, check_env_warnings):
    env = gym.make(env_id).unwrapped
    got = check_env_warnings(env, skip_render_check=False)
    assert sorted(got) == sorted(EXPECTED_WARNINGS[env_id])


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_trajectory(env_id):
    def run():
        env = gym.make(env_id)
        env.action_space.seed(5)
        obs, _ = env.reset(seed=123)
        out = [obs]
        for _ in range(30):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            out.append(np.append(obs, r))
            if term or trunc:
                out.append(env.reset()[0])
        return out

    a, b = run(), run()
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("env_id", IDS)
def test_observations_are_float32_copies(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    state = env.unwrapped.state
    assert state.dtype == np.float64
    assert obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    obs[...] = 123.0
    np.testing.assert_array_equal(env.unwrapped.state, state)
    assert not np.shares_memory(env.step(env.action_space.sample())[0], env.unwrapped.state)


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_roundtrip(env_id):
    env = gym.make(env_id)
    env.reset(seed=7)
    env.step(env.action_space.sample())
    clone = pickle.loads(pickle.dumps(env))
    action = env.action_space.sample()
    a = env.step(action)
    b = clone.step(action)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1:4] == b[1:4]


@pytest.mark.parametrize("env_id", IDS)
def test_single_and_vector_agree(env_id):
    """Same states and actions give identical next states, rewards and terminations."""
    kwargs = make_checked(env_id)
    n = 16
    venv = gym.make_vec(env_id, num_envs=n, **kwargs)
    envs = [gym.make(env_id, **kwargs) for _ in range(n)]
    obs, _ = venv.reset(seed=3)
    states = venv.unwrapped.state.copy()
    for env, s in zip(envs, states, strict=True):
        env.reset(options={"state": s})
    venv.single_action_space.seed(0)
    for _ in range(5):
        actions = np.stack([venv.single_action_space.sample() for _ in range(n)])
        vobs, vrew, vterm, _, _ = venv.step(actions)
        for i, env in enumerate(envs):
            o, r, t, _, _ = env.step(actions[i])
            np.testing.assert_array_equal(env.unwrapped.state, venv.unwrapped.state[i])
            np.testing.assert_array_equal(o, vobs[i])
            assert r == vrew[i] and t == vterm[i]
        if vterm.any():
            break


@pytest.mark.parametrize("env_id", IDS)
def test_bad_actions_raise(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete):
        bad = [space.n, -1, 1.5, np.array([0, 1])]
    else:
        good = space.sample()
        bad = [np.append(good, 0.0), np.full(space.shape, np.nan), np.full(space.shape, np.inf)]
        bad.append(np.array(["a"] * space.shape[0]))
    for action in bad:
        with pytest.raises(ValueError, match="action"):
            env.step(action)


@pytest.mark.parametrize("env_id", IDS)
def test_reset_options(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    s = env.unwrapped.state.copy()
    env.step(env.action_space.sample())
    env.reset(options={"state": s})
    np.testing.assert_array_equal(env.unwrapped.state, s)
    assert env.unwrapped.state is not s
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"stat": s})
    with pytest.raises(ValueError, match="shape"):
        env.reset(options={"state": np.append(s, 0.0)})
    with pytest.raises(ValueError, match="finite"):
        env.reset(options={"state": np.full_like(s, np.nan)})


def _classes(env_id):
    spec = gym.spec(env_id)
    return [load_env_creator(spec.entry_point), load_env_creator(spec.vector_entry_point)]


@pytest.mark.parametrize("env_id", IDS)
def test_env_classes_take_their_tasks_arguments(env_id):
    """Both env classes of an ID build their task from its keyword arguments (but ``params``)."""
    single, vector = _classes(env_id)
    assert single.task_class is vector.task_class
    task_args = [p for p in inspect.signature(single.task_class).parameters if p != "params"]
    assert list(inspect.signature(single).parameters) == ["render_mode", *task_args]
    env_args = ["num_envs", "max_episode_steps", "render_mode", "autoreset_mode"]
    assert list(inspect.signature(vector).parameters) == [*env_args, *task_args]
    for cls in (single, vector):
        env = gym.make(env_id) if cls is single else gym.make_vec(env_id, num_envs=2)
        assert type(env.unwrapped.task) is single.task_class
        with pytest.raises(TypeError, match=rf"{cls.__name__} got unexpected .*\['colour'\]"):
            cls(colour=1)
        with pytest.raises(TypeError, match=r"\['params'\]"):
            cls(params=None)


def test_env_classes_pass_task_arguments_to_the_task():
    single, vector = _classes("ps_envs/CartPole-v0")
    assert single(noise=0.0).task.noise == 0.0
    assert vector(3, noise=2.5).task.noise == 2.5
    with pytest.raises(ValueError, match="noise must be a finite number >= 0"):
        vector(2, noise=-1.0)
