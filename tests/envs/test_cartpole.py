"""CartPole (Lagoudakis & Parr): integrator accuracy, hand-derivable steps, noise, rules."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from scipy.integrate import solve_ivp

import ps_envs  # noqa: F401  (registers the IDs)
from ps_envs.cartpole import CartPoleParams, CartPoleTask
from ps_envs.task import wrap_angle

ID = "ps_envs/CartPole-v0"
M_POLE, M_CART, L, G = 2.0, 8.0, 0.5, 9.8
ALPHA = 1.0 / (M_POLE + M_CART)


def omega_dot(theta, omega, u):
    """The issue's formula, written out literally."""
    num = (
        G * np.sin(theta)
        - ALPHA * M_POLE * (L / 2) * omega**2 * np.sin(2 * theta) / 2
        - ALPHA * np.cos(theta) * u
    )
    return num / (2 * L / 3 - ALPHA * M_POLE * (L / 2) * np.cos(theta) ** 2)


def reference_step(state, u, dt=0.1):
    sol = solve_ivp(
        lambda t, y: [y[1], omega_dot(y[0], y[1], u)],
        (0.0, dt),
        state,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
    )
    return sol.y[:, -1]


def max_error(new, ref):
    """Max abs error over components; angles compared modulo 2 pi (one side may be wrapped)."""
    return max(np.abs(wrap_angle(new[:, 0] - ref[:, 0])).max(), np.abs(new[:, 1] - ref[:, 1]).max())


def random_states(n, seed):
    rng = np.random.default_rng(seed)  # -U[-pi, pi) is in (-pi, pi]
    return np.column_stack([-rng.uniform(-np.pi, np.pi, n), rng.uniform(-10.0, 10.0, n)])


@pytest.mark.parametrize("action", [0, 1, 2])
def test_step_matches_solve_ivp(action):
    states = random_states(200, seed=10 + action)
    task = CartPoleTask(noise=0.0)
    new, _, _ = task.step(states, np.full(200, action), np.random.default_rng(0))
    ref = np.array([reference_step(s, 50.0 * (action - 1)) for s in states])
    assert max_error(new, ref) < 1e-6  # measured: 1.4e-7 to 5.1e-7


@pytest.mark.parametrize("force", [-60.0, -42.7, 7.3, 60.0])
def test_noisy_force_matches_solve_ivp(force):
    """Nominal force plus a fixed noise value (|u| <= 50 + 10), fed to the integrator."""
    states = random_states(200, seed=int(force * 10) % 997)
    new = CartPoleTask().advance(states, np.full(200, force))
    ref = np.array([reference_step(s, force) for s in states])
    assert max_error(new, ref) < 1e-6  # measured: 2.5e-7 to 6.7e-7


def test_upright_at_rest_stays_put():
    new, reward, term = CartPoleTask(noise=0.0).step(
        np.zeros((1, 2)), np.array([1]), np.random.default_rng(0)
    )
    assert np.array_equal(new, np.zeros((1, 2))) and reward[0] == 0.0 and not term[0]


def test_omega_dot_by_hand():
    """theta = pi/6, omega = 2, u = 50:
    num = 9.8 * 0.5 - 0.05 * 4 * sin(pi/3)/2 - 0.1 cos(pi/6) * 50 = 4.9 - 0.0866025 - 4.3301270
    den = 1/3 - 0.05 * cos^2(pi/6) = 1/3 - 0.0375, omega_dot = 0.4832705 / 0.2958333 = 1.633590.
    """
    expected = (4.9 - 0.2 * np.sqrt(3) / 4 - 5 * np.sqrt(3) / 2) / (1 / 3 - 0.0375)
    assert expected == pytest.approx(1.633590, abs=1e-6)
    task = CartPoleTask(noise=0.0)
    z = np.array([[np.pi / 6], [2.0]])
    out = np.empty_like(z)
    task.rhs(z, out, task._u_scale * np.array([50.0]))
    assert out[0, 0] == 2.0
    assert out[1, 0] == pytest.approx(expected, rel=1e-12)
    # A tiny step moves omega by omega_dot dt and theta by omega dt (up to O(dt^2)).
    dt = 1e-7
    tiny = CartPoleTask(noise=0.0, params=CartPoleParams(dt=dt))
    new = tiny.advance(np.array([[np.pi / 6, 2.0]]), np.array([50.0]))[0]
    assert (new[1] - 2.0) / dt == pytest.approx(expected, rel=1e-5)
    assert (new[0] - np.pi / 6) / dt == pytest.approx(2.0, rel=1e-5)


def test_mirror_symmetry():
    """(theta, omega, u) -> (-theta, -omega, -u) maps trajectories to mirrored ones."""
    states = random_states(50, seed=4)
    task = CartPoleTask(noise=0.0)
    rng = np.random.default_rng(0)
    for a in (0, 1, 2):
        plus, _, _ = task.step(states, np.full(50, a), rng)
        minus, _, _ = task.step(-states, np.full(50, 2 - a), rng)
        np.testing.assert_allclose(wrap_angle(plus[:, 0] + minus[:, 0]), 0.0, atol=1e-14)
        np.testing.assert_allclose(plus[:, 1], -minus[:, 1], rtol=1e-14)


def test_noise_is_one_uniform_draw_per_env_from_the_given_generator():
    states = random_states(7, seed=5)
    actions = np.array([0, 1, 2, 2, 1, 0, 1])
    rng, twin = np.random.default_rng(42), np.random.default_rng(42)
    new, _, _ = CartPoleTask(noise=10.0).step(states, actions, rng)
    force = 50.0 * (actions - 1) + twin.uniform(-10.0, 10.0, size=7)
    expected = CartPoleTask().advance(states, force)
    expected[:, 0] = wrap_angle(expected[:, 0])
    assert np.array_equal(new, expected)
    assert rng.random() == twin.random()  # both generators advanced by the same draws


def test_noise_zero_draws_nothing_and_is_deterministic():
    rng = np.random.default_rng(1)
    before = rng.bit_generator.state
    CartPoleTask(noise=0.0).step(random_states(5, seed=6), np.array([0, 1, 2, 0, 1]), rng)
    assert rng.bit_generator.state == before
    trajectories = []
    for seed in (0, 1):
        env = gym.make(ID, noise=0.0)
        env.reset(seed=seed, options={"state": [0.05, 0.0]})
        trajectories.append(_until_terminated(env, [t % 3 for t in range(30)]))
    assert np.array_equal(trajectories[0], trajectories[1])


def _until_terminated(env, actions):
    """The observations of the steps of ``actions``, up to the one that terminates."""
    obs = []
    for a in actions:
        o, _, terminated, _, _ = env.step(a)
        obs.append(o)
        if terminated:
            break
    return np.array(obs)


def test_same_seed_same_noisy_trajectory_and_other_seed_differs():
    def rollout(seed):
        env = gym.make(ID)
        first = env.reset(seed=seed)[0]
        return np.vstack([first, _until_terminated(env, [1] * 20)])

    assert np.array_equal(rollout(3), rollout(3))
    assert not np.array_equal(rollout(3), rollout(4))


def test_termination_and_reward():
    env = gym.make(ID, noise=0.0)
    env.reset(seed=0, options={"state": [0.1, 0.0]})
    _, reward, term, trunc, _ = env.step(1)
    assert (reward, term, trunc) == (0.0, False, False)
    env.reset(options={"state": [1.5, 3.0]})
    obs, reward, term, _, _ = env.step(1)
    assert obs[0] > np.pi / 2 and (reward, term) == (-1.0, True)
    env.reset(options={"state": [-3.0, 0.0]})  # hanging down
    assert env.step(1)[1:3] == (-1.0, True)


def test_a_full_turn_in_one_step_terminates():
    """The rule uses the unwrapped angle: a pole that spins round is fallen even if it ends up."""
    task = CartPoleTask(noise=0.0)
    omegas = np.linspace(50.0, 80.0, 301)
    end = task.advance(np.column_stack([np.zeros_like(omegas), omegas]), np.zeros_like(omegas))
    i = np.argmin(np.abs(end[:, 0] - 2 * np.pi))
    assert abs(end[i, 0] - 2 * np.pi) < 0.2
    new, reward, term = task.step(np.array([[0.0, omegas[i]]]), np.array([1]), None)
    assert abs(new[0, 0]) < 0.2 and term[0] and reward[0] == -1.0


def test_start_distribution():
    envs = gym.make_vec(ID, num_envs=2000)
    obs, _ = envs.reset(seed=7)
    # sub-env i is seeded with 7 + i; its start angle is its generator's first uniform draw
    expected = [seeding.np_random(7 + i)[0].uniform(-np.pi / 8, np.pi / 8) for i in range(2000)]
    assert np.array_equal(envs.unwrapped.state[:, 0], expected)
    assert np.all(envs.unwrapped.state[:, 1] == 0.0)
    assert np.abs(obs[:, 0]).max() < np.pi / 8
    assert np.abs(obs[:, 0]).max() > 0.99 * np.pi / 8  # spread over the whole interval


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ([0.3, -2.0], [0.3, -2.0]),
        ([4.0, 1.0], [4.0 - 2 * np.pi, 1.0]),
        ([-np.pi, 0.5], [np.pi, 0.5]),
        ([-7.0, 20.0], [-7.0 + 2 * np.pi, 20.0]),
    ],
)
def test_reset_to_exact_state_with_wrapping(given, expected):
    env = gym.make(ID)
    given = np.array(given)
    obs, _ = env.reset(seed=0, options={"state": given})
    np.testing.assert_allclose(env.unwrapped.state, expected, rtol=0, atol=1e-15)
    assert env.unwrapped.state.dtype == np.float64 and obs.dtype == np.float32
    assert np.array_equal(obs, env.unwrapped.state.astype(np.float32))
    assert env.observation_space.contains(obs)
    env.unwrapped.state[0] = 0.123  # the observation is a copy
    assert obs[0] != np.float32(0.123)


@pytest.mark.parametrize("bad", [3, -1, 1.5, np.array([1, 1]), "1"])
def test_invalid_actions_raise(bad):
    env = gym.make(ID)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_invalid_noise_raises(bad):
    with pytest.raises(ValueError, match=r"noise must be a finite number >= 0 \(N\), got"):
        CartPoleTask(noise=bad)


@pytest.mark.parametrize(("bad", "given"), [("10", "str '10'"), (True, "bool True")])
def test_noise_of_the_wrong_type_raises_type_error(bad, given):
    with pytest.raises(TypeError, match=rf"noise must be a finite number >= 0 \(N\), got {given}"):
        CartPoleTask(noise=bad)


def test_spaces_contain_extreme_observations():
    task = CartPoleTask()
    space = task.observation_space
    assert np.all(space.low < space.high) and space.dtype == np.float32
    states = np.array([[np.pi, 0.0], [np.nextafter(-np.pi, 0.0), -1e6], [1.0, 1e30]])
    for obs in task.observe(states):
        assert space.contains(obs)
    assert task.action_space == gym.spaces.Discrete(3)


def test_single_and_vector_env_agree_exactly():
    start = np.array([0.2, -0.5])
    env = gym.make(ID, noise=0.0)
    envs = gym.make_vec(ID, num_envs=3, noise=0.0)
    env.reset(seed=0, options={"state": start})
    envs.reset(seed=0, options={"state": start})
    for t in range(15):
        obs, reward, term, _, _ = env.step(t % 3)
        vobs, vreward, vterm, _, _ = envs.step(np.full(3, t % 3))
        assert np.array_equal(vobs, np.tile(obs, (3, 1))) and np.all(vreward == reward)
        assert np.all(vterm == term)
        if term:
            break
