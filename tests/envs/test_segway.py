"""Segway (Jia 2015): integrator accuracy, hand-derivable steps, clipping, rules, spaces."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from scipy.integrate import solve_ivp

import ps_envs  # noqa: F401  (registers the IDs)
from ps_envs.segway import SegwayParams, SegwayTask
from ps_envs.task import wrap_angle

ID = "ps_envs/Segway-v0"
MR, MP, IP, IR, L, R, G = 0.6, 2.55, 0.026, 9.08e-4, 0.138, 0.055, 9.81
H1 = (MR + MP) * R**2 + IR
H3 = L**2 * MP + IP


def derivative(y, u):
    """The issue's formulas, written out literally."""
    alpha, wp = y[0], y[1]
    h2 = MP * R * L * np.cos(alpha)
    d = H1 * H3 - h2**2
    s = np.sin(alpha)
    wp_dot = -(h2 * L * MP * R * s * wp**2 - G * H1 * L * MP * s + (h2 + H1) * u) / d
    wr_dot = (H3 * L * MP * R * s * wp**2 - G * h2 * L * MP * s + (H3 + h2) * u) / d
    return [wp, wp_dot, wr_dot]


def reference_step(state, u, dt=0.01):
    sol = solve_ivp(
        lambda t, y: derivative(y, u),
        (0.0, dt),
        state,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
    )
    return sol.y[:, -1]


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    high = np.array([np.nextafter(np.pi / 2, 0.0), 20.0, 50.0])
    return rng.uniform(-high, high, size=(n, 3))


def test_step_matches_solve_ivp():
    states = random_states(300, seed=11)
    actions = np.random.default_rng(12).uniform(-5.0, 5.0, size=(300, 1)).astype(np.float32)
    actions[:6, 0] = [-5.0, 5.0, 0.0, -5.0, 5.0, 0.0]
    new, _, _ = SegwayTask().step(states, actions, None)
    ref = np.array([reference_step(s, float(a[0])) for s, a in zip(states, actions, strict=True)])
    err = max(
        np.abs(wrap_angle(new[:, 0] - ref[:, 0])).max(), np.abs(new[:, 1:] - ref[:, 1:]).max()
    )
    assert err < 1e-6  # measured: 1.2e-8


def test_upright_at_rest_stays_put():
    new, reward, term = SegwayTask().step(np.zeros((1, 3)), np.zeros((1, 1), np.float32), None)
    assert np.array_equal(new, np.zeros((1, 3))) and reward[0] == 0.0 and not term[0]


def test_accelerations_upright_by_hand():
    """At alpha = 0 the sine terms vanish: omega_p_dot = -(h2 + h1) u / D,
    omega_r_dot = (h3 + h2) u / D with h2 = Mp r l, D = h1 h3 - h2^2."""
    h1, h2, h3 = 0.6 * 0.055**2 + 2.55 * 0.055**2 + 9.08e-4, 2.55 * 0.055 * 0.138, 0.138**2 * 2.55
    h3 += 0.026
    d = h1 * h3 - h2**2
    u = 2.0
    task = SegwayTask()
    z = np.array([[0.0], [0.0], [0.0]])
    out = np.empty_like(z)
    task.rhs(z, out, np.array([u]))
    np.testing.assert_allclose(
        out[:, 0], [0.0, -(h2 + h1) * u / d, (h3 + h2) * u / d], rtol=1e-12, atol=0
    )


def test_small_step_matches_the_formulas():
    """A tiny step moves each component by its derivative times dt (up to O(dt^2))."""
    dt = 1e-7
    task = SegwayTask(params=SegwayParams(dt=dt))
    y = np.array([0.4, -3.0, 10.0])
    new = task.advance(y[None], np.array([1.5]))[0]
    np.testing.assert_allclose((new - y) / dt, derivative(y, 1.5), rtol=1e-5)


def test_mirror_symmetry():
    """(alpha, omega_p, omega_r, u) -> their negatives maps trajectories to mirrored ones."""
    states = random_states(50, seed=3)
    u = np.random.default_rng(4).uniform(-5, 5, size=(50, 1)).astype(np.float32)
    task = SegwayTask()
    plus, r_plus, _ = task.step(states, u, None)
    minus, r_minus, _ = task.step(-states, -u, None)
    np.testing.assert_allclose(plus, -minus, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(r_plus, r_minus, rtol=1e-13)


def test_torque_is_clipped():
    def step(a):
        env = gym.make(ID)
        env.reset(seed=0, options={"state": [0.1, 0.5, -1.0]})
        return env.step(np.array([a], dtype=np.float32))

    assert np.array_equal(step(7.0)[0], step(5.0)[0])
    assert np.array_equal(step(-1e6)[0], step(-5.0)[0])
    assert not np.array_equal(step(4.9)[0], step(5.0)[0])


@pytest.mark.parametrize(
    "bad", [np.array([np.nan], np.float32), np.array([np.inf]), np.zeros(2), 1.0, "a"]
)
def test_invalid_actions_raise(bad):
    env = gym.make(ID)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_reward_on_the_new_state_and_termination():
    env = gym.make(ID)
    env.reset(seed=0, options={"state": [0.2, -1.0, 3.0]})
    _, reward, term, trunc, _ = env.step(np.array([0.5], np.float32))
    a, wp, wr = env.unwrapped.state
    assert reward == pytest.approx(-(3 * a**2 + 0.1 * wp**2 + 0.1 * wr**2), rel=1e-15)
    assert not term and not trunc
    env.reset(options={"state": [1.5, 20.0, 0.0]})
    obs, reward, term, _, _ = env.step(np.array([0.0], np.float32))
    assert obs[0] > np.pi / 2 and reward == -10000.0 and term


def test_start_states():
    env = gym.make(ID)
    obs, _ = env.reset(seed=0)
    assert np.array_equal(env.unwrapped.state, [-np.pi / 8, 0.0, 0.0])
    envs = gym.make_vec(ID, num_envs=1000, random_start=True)
    obs, _ = envs.reset(seed=5)
    expected = [seeding.np_random(5 + i)[0].uniform(-np.pi / 2, np.pi / 2) for i in range(1000)]
    assert np.array_equal(envs.unwrapped.state[:, 0], expected)
    assert np.all(envs.unwrapped.state[:, 1:] == 0.0)
    assert np.abs(obs[:, 0]).max() > 0.99 * np.pi / 2


@pytest.mark.parametrize("bad", [1, "yes", None])
def test_invalid_random_start_raises(bad):
    with pytest.raises(TypeError, match="random_start must be a bool"):
        SegwayTask(random_start=bad)


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ([0.3, -2.0, 40.0], [0.3, -2.0, 40.0]),
        ([0.5 + 2 * np.pi, 1.0, 2.0], [0.5, 1.0, 2.0]),
        ([-np.pi, 0.0, 0.0], [np.pi, 0.0, 0.0]),
    ],
)
def test_reset_to_exact_state_with_wrapping(given, expected):
    env = gym.make(ID)
    obs, _ = env.reset(seed=0, options={"state": np.array(given)})
    np.testing.assert_allclose(env.unwrapped.state, expected, rtol=0, atol=1e-15)
    assert np.array_equal(obs, env.unwrapped.state.astype(np.float32))
    assert env.observation_space.contains(obs)


def test_spaces_are_valid_and_contain_observations():
    task = SegwayTask()
    space = task.observation_space
    assert np.all(space.low < space.high) and space.dtype == np.float32
    for obs in task.observe(np.array([[np.pi, 1e30, -1e30], [-3.14159, 0.0, 0.0]])):
        assert space.contains(obs)
    assert np.array_equal(task.action_space.low, [-5.0]) and task.action_space.high[0] == 5.0


def test_single_and_vector_env_agree_exactly():
    rng = np.random.default_rng(9)
    env = gym.make(ID)
    envs = gym.make_vec(ID, num_envs=4)
    env.reset(seed=0)
    envs.reset(seed=0)
    for _ in range(40):
        a = rng.uniform(-6, 6, size=1).astype(np.float32)
        obs, reward, term, _, _ = env.step(a)
        vobs, vreward, vterm, _, _ = envs.step(np.tile(a, (4, 1)))
        assert np.array_equal(vobs, np.tile(obs, (4, 1))) and np.all(vreward == reward)
        assert np.all(vterm == term)
        if term:
            break
