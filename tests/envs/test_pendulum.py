"""Pendulum: identical to Gymnasium's own Pendulum-v1, plus hand-derivable steps."""

import gymnasium as gym
import numpy as np
import pytest

import ps_envs  # noqa: F401


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_gymnasium_pendulum_v1(seed):
    ours, ref = gym.make("ps_envs/Pendulum-v0"), gym.make("Pendulum-v1")
    o1, _ = ours.reset(seed=seed)
    o2, _ = ref.reset(seed=seed)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(seed)
    for _ in range(200):
        a = rng.uniform(-3.0, 3.0, size=1).astype(np.float32)  # beyond the bounds: clipping
        o1, r1, t1, tr1, _ = ours.step(a)
        o2, r2, t2, tr2, _ = ref.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert abs(r1 - r2) <= 1e-9
        assert (t1, tr1) == (t2, tr2)
    assert tr1 and tr2  # both truncated at 200 steps


def test_fixed_start_and_hand_step():
    env = gym.make("ps_envs/PendulumFixed-v0")
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(env.unwrapped.state, [np.pi, 0.0])
    u = np.float32(1.5)
    obs, r, *_ = env.step(np.array([u]))
    # reward on the state before the step: theta = pi, theta_dot = 0; the torque term in float32
    assert r == pytest.approx(-(np.pi**2 + float(0.001 * (u**2))), abs=1e-12)
    thdot = (15.0 * np.sin(np.pi) + 3.0 * 1.5) * 0.05
    np.testing.assert_allclose(env.unwrapped.state, [np.pi + thdot * 0.05, thdot], atol=1e-7)
    np.testing.assert_allclose(
        obs, [np.cos(np.pi + thdot * 0.05), np.sin(np.pi + 0.05 * thdot), thdot], atol=1e-6
    )


def test_speed_clip_and_upright_rest():
    env = gym.make("ps_envs/Pendulum-v0")
    env.reset(options={"state": [0.0, 0.0]})
    obs, r, *_ = env.step(np.zeros(1, np.float32))
    assert r == 0.0 and env.unwrapped.state.tolist() == [0.0, 0.0]
    env.reset(options={"state": [np.pi / 2, 7.99]})
    env.step(np.full(1, 2.0, np.float32))
    assert env.unwrapped.state[1] == 8.0
    env.reset(options={"state": [3 * np.pi, 0.0]})  # angles are wrapped on reset
    assert env.unwrapped.state[0] == pytest.approx(np.pi)
