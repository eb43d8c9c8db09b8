"""Ship steering: the segment test, hand-derived sub-steps, the exit and gate rules, bounds."""

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import ps_envs  # noqa: F401
from ps_envs.ship_steering import (
    LARGE_FIELD,
    ShipSteeringParams,
    ShipSteeringTask,
    segments_intersect,
)

R_MAX = float(np.float32(np.pi / 12))  # the float32 action bound

# (p1, p2, q1, q2, expected)
CASES = [
    ((0, 0), (2, 2), (0, 2), (2, 0), True),  # proper crossing
    ((0, 0), (1, 1), (1, 1), (2, 0), True),  # shared endpoint
    ((0, 0), (2, 0), (1, 0), (1, 1), True),  # endpoint touching the other's interior
    ((0, 0), (1, 0), (0, 1), (1, 1), False),  # parallel
    ((0, 0), (2, 0), (1, 0), (3, 0), True),  # collinear, overlapping
    ((0, 0), (1, 0), (1, 0), (2, 0), True),  # collinear, touching at one point
    ((0, 0), (1, 0), (2, 0), (3, 0), False),  # collinear, disjoint
    ((0, 0), (1, 1), (3, 0), (2, 1), False),  # lines cross at (1.5, 1.5), beyond both
    ((0, 0), (1, 0), (1.001, -1), (1.001, 1), False),  # near miss
    ((1, 0), (1, 0), (0, 0), (2, 0), True),  # a point on the segment
    ((1, 1), (1, 1), (0, 0), (2, 0), False),  # a point off the segment
    ((3, 0), (3, 0), (0, 0), (2, 0), False),  # a point on the line, off the segment
]


def _coords(i):
    return tuple(np.array([float(c[i][k]) for c in CASES]) for k in range(2))


def test_segments_intersect_hand_cases():
    expected = np.array([c[4] for c in CASES])
    p1, p2, q1, q2 = (_coords(i) for i in range(4))
    np.testing.assert_array_equal(segments_intersect(p1, p2, q1, q2), expected)
    # symmetric in the two segments and in the direction of each
    np.testing.assert_array_equal(segments_intersect(q1, q2, p1, p2), expected)
    np.testing.assert_array_equal(segments_intersect(p2, p1, q2, q1), expected)
    for p1, p2, q1, q2, hit in CASES:  # scalars broadcast too
        assert bool(segments_intersect(p1, p2, q1, q2)) is hit


def step(state, r=0.0, small=True):
    """One single-env step from an exact state."""
    env = gym.make("ps_envs/ShipSteering-v0", small=small)
    env.reset(options={"state": state})
    obs, reward, term, trunc, _ = env.step(np.array([r], dtype=np.float32))
    assert not trunc
    return env.unwrapped.state, obs, reward, term


def test_straight_line_steps():
    s, obs, reward, term = step([50.0, 50.0, np.pi / 2, 0.0])
    np.testing.assert_allclose(s, [50.0, 50.0 + 3 * 3 * 0.2, np.pi / 2, 0.0], atol=1e-12)
    assert (reward, term) == (-1.0, False)
    np.testing.assert_array_equal(obs, s.astype(np.float32))
    s, _, _, _ = step([50.0, 50.0, 0.0, 0.0])
    np.testing.assert_allclose(s, [51.8, 50.0, 0.0, 0.0], atol=1e-12)


def test_turning_step_by_hand():
    """Three Euler sub-steps from theta = theta_dot = 0 with r = pi/12, unrolled by hand."""
    r = R_MAX
    s, _, reward, _ = step([50.0, 50.0, 0.0, 0.0], r)
    th2 = 0.2 * 0.04 * r  # theta after sub-step 2 (theta_dot after sub-step 1 is 0.04 r)
    x = 50.0 + 0.6 + 0.6 + 0.6 * math.cos(th2)
    y = 50.0 + 0.6 * math.sin(th2)
    th3 = th2 + 0.2 * r * (1 - 0.96**2)
    np.testing.assert_allclose(s, [x, y, th3, r * (1 - 0.96**3)], rtol=0, atol=1e-12)
    assert reward == -1.0


def test_turning_rate_is_clipped():
    s_big, _, _, _ = step([50.0, 50.0, 0.0, 0.0], 10.0)
    s_max, _, _, _ = step([50.0, 50.0, 0.0, 0.0], R_MAX)
    s_neg, _, _, _ = step([50.0, 50.0, 0.0, 0.0], -10.0)
    np.testing.assert_array_equal(s_big, s_max)
    np.testing.assert_allclose(s_neg[3], -R_MAX * (1 - 0.96**3), rtol=1e-14)


def test_leaving_the_field_clips_and_terminates():
    # heading -x from x = 1, turning at the constant rate w = r: x = 0.4 after sub-step 1,
    # 0.4 - 0.6 cos(0.2 w) < 0 after sub-step 2 (clipped to 0), then frozen
    w = float(np.float32(-0.1))
    s, obs, reward, term = step([1.0, 75.0, np.pi, w], w)
    assert (reward, term) == (-100.0, True)
    assert s[0] == 0.0
    expected = [75.0 + 0.6 * math.sin(-0.2 * w), np.pi + 2 * 0.2 * w, w]
    np.testing.assert_allclose(s[1:], expected, rtol=0, atol=1e-12)
    s, _, reward, term = step([75.0, 149.5, np.pi / 2, 0.0])  # out in sub-step 1
    assert (reward, term, s[1]) == (-100.0, True, 150.0)
    np.testing.assert_allclose(s, [75.0, 150.0, np.pi / 2, 0.0], atol=1e-12)


def test_field_boundary_is_inside():
    _, _, reward, term = step([0.0, 0.0, np.pi / 2, 0.0])  # the start corner
    assert (reward, term) == (-1.0, False)
    s, _, reward, term = step([150.0, 10.0, np.pi / 2, 0.0])  # sailing along x = 150
    assert (reward, term, s[0]) == (-1.0, False, 150.0)


def test_gate_in_second_sub_step():
    # heading +x at y = 110: crosses the gate line x + y = 220 between x = 109.6 and 110.2
    s, _, reward, term = step([109.0, 110.0, 0.0, 0.0])
    assert (reward, term) == (0.0, True)
    np.testing.assert_allclose(s, [110.2, 110.0, 0.0, 0.0], atol=1e-12)  # not 110.8


def test_gate_in_first_sub_step_freezes_the_ship():
    s, _, reward, term = step([109.5, 110.0, 0.0, 0.2], 0.0)
    assert (reward, term) == (0.0, True)
    # one sub-step only (theta = 0 + 0.2 * 0.2, theta_dot = 0.2 - 0.04 * 0.2), then frozen
    np.testing.assert_allclose(s, [110.1, 110.0, 0.04, 0.192], rtol=0, atol=1e-12)


def test_gate_is_inclusive_and_finite():
    x0 = 100.0 - 3.0 * 0.2
    assert x0 + 3.0 * 0.2 == 100.0  # the first move ends exactly on the gate's end (100, 120)
    s, _, reward, term = step([x0, 120.0, 0.0, 0.0])
    assert (reward, term) == (0.0, True)
    np.testing.assert_array_equal(s, [100.0, 120.0, 0.0, 0.0])
    # just above the gate's end the line x + y = 220 is crossed outside the gate segment
    _, _, reward, term = step([99.5, 120.001, 0.0, 0.0])
    assert (reward, term) == (-1.0, False)


def test_large_field_gate_and_exit():
    s, _, reward, term = step([400.0, 399.5, np.pi / 2, 0.0], small=False)
    assert (reward, term) == (0.0, True)
    np.testing.assert_allclose(s[:2], [400.0, 400.1], atol=1e-12)
    _, _, reward, term = step([500.0, 999.0, np.pi / 2, 0.0], small=False)
    assert (reward, term) == (-100.0, True)
    _, _, reward, term = step([140.0, 149.0, np.pi / 2, 0.0], small=False)  # inside 1000
    assert (reward, term) == (-1.0, False)


def test_batched_step_freezes_rows_independently():
    task = ShipSteeringTask()
    states = np.array(
        [
            [109.5, 110.0, 0.0, 0.2],  # gate, sub-step 1
            [109.0, 110.0, 0.0, 0.0],  # gate, sub-step 2
            [1.0, 75.0, np.pi, 0.1],  # exit, sub-step 2
            [50.0, 50.0, 0.0, 0.0],  # ordinary
        ]
    )
    actions = np.array([[0.0], [0.1], [-0.2], [R_MAX]], dtype=np.float32)
    rng = np.random.default_rng(0)
    s, reward, term = task.step(states, actions, rng)
    np.testing.assert_array_equal(reward, [0.0, 0.0, -100.0, -1.0])
    np.testing.assert_array_equal(term, [True, True, True, False])
    for i in range(len(states)):
        si, ri, ti = task.step(states[i : i + 1], actions[i : i + 1], rng)
        np.testing.assert_array_equal(si[0], s[i])


def test_observations_stay_in_declared_space():
    """theta_dot' = (1 - dt/T) theta_dot + (dt/T) r stays within |r| <= pi/12, even at the bound."""
    venv = gym.make_vec("ps_envs/ShipSteering-v0", num_envs=64, small=False)
    venv.reset(seed=1)
    venv.reset(options={"state": np.tile([500.0, 500.0, 0.0, R_MAX], (64, 1))})
    space = venv.single_observation_space
    rng = np.random.default_rng(2)
    for t in range(300):
        a = rng.choice([-1.0, 1.0], size=(64, 1)) if t % 50 else np.full((64, 1), 1.0)
        obs, _, _, _, _ = venv.step(a.astype(np.float32))
        assert all(space.contains(o) for o in obs)
    assert np.all(np.abs(venv.unwrapped.state[:, 3]) <= R_MAX)


def test_reset_rejects_states_outside_the_space():
    env = gym.make("ps_envs/ShipSteering-v0")
    for bad, name in [
        ([-1.0, 0.0, 0.0, 0.0], "x"),
        ([0.0, 150.5, 0.0, 0.0], "y"),
        ([0.0, 0.0, 0.0, 0.3], "theta_dot"),
    ]:
        with pytest.raises(ValueError, match=f"{name} = .* outside"):
            env.reset(options={"state": bad})
    obs, _ = env.reset(options={"state": [150.0, 0.0, 4.0, -np.pi / 12]})  # theta wrapped
    np.testing.assert_allclose(env.unwrapped.state, [150.0, 0.0, 4.0 - 2 * np.pi, -np.pi / 12])
    assert env.observation_space.contains(obs)


def test_params_validation():
    with pytest.raises(ValueError, match="dt < time_constant"):
        ShipSteeringParams(dt=6.0)


def test_start_states():
    env = gym.make("ps_envs/ShipSteering-v0")
    env.reset(seed=0)
    np.testing.assert_array_equal(env.unwrapped.state, [0.0, 0.0, np.pi / 2, 0.0])
    n = 4000
    venv = gym.make_vec("ps_envs/ShipSteering-v0", num_envs=n, small=False)
    venv.reset(seed=0)
    s = venv.unwrapped.state
    f = LARGE_FIELD.field
    assert stats.kstest(s[:, 0], stats.uniform(0, f).cdf).pvalue > 1e-3
    assert stats.kstest(s[:, 1], stats.uniform(0, f).cdf).pvalue > 1e-3
    assert stats.kstest(s[:, 2], stats.uniform(-np.pi, 2 * np.pi).cdf).pvalue > 1e-3
    assert np.all(s[:, 3] == 0.0) and len(np.unique(s[:, 0])) == n


def test_heading_controller_reaches_the_gate():
    """A proportional heading controller aimed at the gate's middle ends with reward 0."""
    env = gym.make("ps_envs/ShipSteering-v0")
    obs, _ = env.reset(seed=0)
    for t in range(400):  # noqa: B007
        x, y, th, w = (float(v) for v in obs)
        err = math.remainder(math.atan2(110.0 - y, 110.0 - x) - th, 2 * math.pi)
        obs, reward, term, trunc, _ = env.step(np.array([2.0 * err - 5.0 * w], dtype=np.float32))
        if term or trunc:
            break
    assert (reward, term, trunc) == (0.0, True, False)
    assert t < 100  # about 155 m at 1.8 m per step


def test_state_errors_show_numbers_as_numbers():
    env = gym.make("ps_envs/ShipSteering-v0")
    match = r"component x = -1\.0 is outside the allowed range \[0\.0, 150\.0\]$"
    with pytest.raises(ValueError, match=match):
        env.reset(options={"state": [-1.0, 0.0, 0.0, 0.0]})
