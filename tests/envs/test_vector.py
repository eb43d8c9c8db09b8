"""Native vector envs: reset masks, truncation at max_episode_steps and the autoreset modes."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import ps_envs

ALL = sorted(ps_envs.TASKS) + ["ps_envs/LQR-v0"]
SEED = 20240611


def zeros(venv):
    return np.stack([np.zeros_like(venv.single_action_space.sample())] * venv.num_envs)


def assert_finite_bounds_hold(space, obs):
    """Each component of ``obs`` (a batch) with a finite bound in the Box ``space`` is within it.

    Infinite bounds are skipped per component, not per space; NaN fails a finite bound.
    """
    for name, bound, inside in (
        ("low", space.low, obs >= space.low),
        ("high", space.high, obs <= space.high),
    ):
        bad = np.isfinite(bound) & ~inside
        assert not bad.any(), f"[row, component] {np.argwhere(bad).tolist()} outside {name} {bound}"


@pytest.mark.parametrize("env_id", ALL)
def test_make_vec_is_native_and_truncates(env_id):
    venv = gym.make_vec(env_id, num_envs=3, max_episode_steps=4)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert type(venv).__module__.startswith("ps_envs.")
    venv.reset(seed=0)
    for _ in range(4):
        obs, rew, term, trunc, _ = venv.step(zeros(venv))
        assert obs.shape == (3, *venv.single_observation_space.shape)
        assert obs.dtype == np.float32 and rew.shape == (3,)
        assert_finite_bounds_hold(venv.single_observation_space, obs)
    assert np.all(trunc | term)
    assert np.all(trunc[~term])


@pytest.mark.parametrize("env_id", ALL)
def test_observations_within_finite_bounds(env_id):
    """Random actions over two horizons (with autoresets) never leave a finite bound."""
    venv = gym.make_vec(env_id, num_envs=8)
    space = venv.single_action_space
    space.seed(SEED)
    obs, _ = venv.reset(seed=SEED)
    assert_finite_bounds_hold(venv.single_observation_space, obs)
    for _ in range(2 * gym.spec(env_id).max_episode_steps):
        obs, *_ = venv.step(np.stack([space.sample() for _ in range(venv.num_envs)]))
        assert_finite_bounds_hold(venv.single_observation_space, obs)


def test_default_horizon_from_registry():
    venv = gym.make_vec("ps_envs/PendulumFixed-v0", num_envs=2)
    assert venv.unwrapped.max_episode_steps == 200


def test_next_step_autoreset():
    venv = gym.make_vec("ps_envs/PendulumFixed-v0", num_envs=2, max_episode_steps=2)
    venv.reset(seed=0)
    a = np.ones((2, 1), np.float32)
    venv.step(a)
    _, _, _, trunc, _ = venv.step(a)
    assert trunc.all()
    obs, rew, term, trunc, _ = venv.step(a)  # the reset step: action ignored, reward 0
    np.testing.assert_array_equal(rew, 0.0)
    assert not trunc.any() and not term.any()
    np.testing.assert_array_equal(venv.unwrapped.state, [[np.pi, 0.0]] * 2)
    np.testing.assert_allclose(obs[:, 0], -1.0)


def test_same_step_autoreset():
    venv = gym.make_vec(
        "ps_envs/PendulumFixed-v0", num_envs=2, max_episode_steps=1, autoreset_mode="SameStep"
    )
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    venv.reset(seed=0)
    obs, rew, term, trunc, info = venv.step(np.ones((2, 1), np.float32))
    assert trunc.all() and info["_final_obs"].all()
    assert info["final_obs"][0][2] == pytest.approx(3.0 * 0.05)  # theta_dot after one step
    np.testing.assert_array_equal(venv.unwrapped.state, [[np.pi, 0.0]] * 2)
    assert obs[0][2] == 0.0


def test_disabled_autoreset_and_reset_mask():
    venv = gym.make_vec(
        "ps_envs/PendulumFixed-v0",
        num_envs=3,
        max_episode_steps=1,
        autoreset_mode=AutoresetMode.DISABLED,
    )
    venv.reset(seed=0)
    venv.step(np.ones((3, 1), np.float32))
    moved = venv.unwrapped.state.copy()
    mask = np.array([True, False, True])
    obs, _ = venv.reset(options={"reset_mask": mask})
    np.testing.assert_array_equal(venv.unwrapped.state[mask], [[np.pi, 0.0]] * 2)
    np.testing.assert_array_equal(venv.unwrapped.state[1], moved[1])
    np.testing.assert_array_equal(venv.unwrapped.steps, [0, 1, 0])
    assert obs.shape == (3, 3)


def test_reset_state_option_and_errors():
    venv = gym.make_vec("ps_envs/Pendulum-v0", num_envs=2)
    venv.reset(options={"state": [[0.1, 0.2], [7.0, -0.5]]})
    np.testing.assert_allclose(venv.unwrapped.state, [[0.1, 0.2], [7.0 - 2 * np.pi, -0.5]])
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.array([1, 0])})
    with pytest.raises(ValueError, match="unknown reset option"):
        venv.reset(options={"bogus": 1})
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 1), np.float32))
    with pytest.raises(ValueError, match="autoreset_mode"):
        gym.make_vec("ps_envs/Pendulum-v0", num_envs=2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec("ps_envs/Pendulum-v0", num_envs=0)


# Fixed start and no noise (ps_envs.TASKS' `deterministic`, and LQR-v0's default x0 = 10 ones).
DETERMINISTIC = {i for i, t in ps_envs.TASKS.items() if t.deterministic} | {"ps_envs/LQR-v0"}


@pytest.mark.parametrize("horizon", ["registry", 8])
@pytest.mark.parametrize("env_id", ALL)
def test_next_step_autoreset_matches_sync_vector_env(env_id, horizon):
    """Same episodes as Gymnasium's SyncVectorEnv over ``gym.make`` envs (autoreset NEXT_STEP).

    Three horizons (at least 100 steps) of fixed actions give every sub-env several episodes, so
    the flags show that each episode's step count restarts at its own reset; the short horizon
    mixes truncated episodes with terminated ones that end at other steps. SyncVectorEnv seeds
    sub-env i with seed + i while the native env has one generator: with a random start the
    draws coincide only for one sub-env. The cart-pole runs without force noise (the native env
    also draws it for a sub-env in its reset step).
    """
    kwargs = {"noise": 0.0} if env_id == "ps_envs/CartPole-v0" else {}
    if horizon == "registry":
        horizon = gym.spec(env_id).max_episode_steps
    else:
        kwargs["max_episode_steps"] = horizon
    n = 3 if env_id in DETERMINISTIC else 1
    native = gym.make_vec(env_id, num_envs=n, **kwargs)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **kwargs)] * n)
    assert sync.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    space = native.single_action_space
    space.seed(SEED)
    np.testing.assert_array_equal(native.reset(seed=SEED)[0], sync.reset(seed=SEED)[0])
    ends = np.zeros(n, dtype=int)
    for t in range(max(3 * horizon, 100)):
        actions = np.stack([space.sample() for _ in range(n)])
        got, want = native.step(actions)[:4], sync.step(actions)[:4]
        for name, x, y in zip(("obs", "reward", "terminated", "truncated"), got, want, strict=True):
            np.testing.assert_array_equal(x, y, err_msg=f"{name} differ at step {t}")
        ends += got[2] | got[3]
    assert (ends >= 2).all(), ends  # episodes after an autoreset were compared


@pytest.mark.parametrize("mode", ["NextStep", "SameStep", "Disabled"])
def test_returned_arrays_are_not_written_by_later_calls(mode):
    """A caller may keep what a step returned: later steps and resets leave it as it was."""
    env = gym.make_vec(
        "ps_envs/CartPole-v0", num_envs=3, vectorization_mode="vector_entry_point",
        autoreset_mode=mode, noise=0.0,
    )  # fmt: skip
    env.reset(options={"state": np.array([[1.57, 5.0], [0.0, 0.0], [0.0, 0.0]])})
    out = env.step(np.array([1, 1, 1]))  # sub-env 0 falls
    kept = [np.copy(x) for x in out[:4]]
    assert kept[2].tolist() == [True, False, False]
    env.reset(options={"reset_mask": np.array([True, False, False])})
    env.step(np.array([0, 2, 1]))
    for x, y in zip(out[:4], kept, strict=True):
        np.testing.assert_array_equal(x, y)
