"""LQR env and its exact optimality maths (ps_envs.lqr, ps_envs.lqr_math)."""

from __future__ import annotations

import math
import re
from functools import partial

import control
import gymnasium as gym
import numpy as np
import pytest

import ps_envs
from ps_envs import lqr_math
from ps_envs.lqr import LQREnv, LQRTask, LQRVectorEnv, default_system
from ps_envs.lqr_math import LQRSystem

GAMMA = ps_envs.LQR_DISCOUNT
SEED = 20240611


def random_system(rng: np.random.Generator, d: int, m: int) -> LQRSystem:
    """A random (a.s. controllable) system with full-rank PSD Q and PD R."""
    A = rng.normal(size=(d, d))
    B = rng.normal(size=(d, m))
    C = rng.normal(size=(d, d))
    D = rng.normal(size=(m, m))
    return LQRSystem(A, B, C @ C.T + 0.1 * np.eye(d), D @ D.T + 0.5 * np.eye(m))


def dlqr_gain(system: LQRSystem, gamma):
    s = math.sqrt(gamma)
    return np.asarray(control.dlqr(s * system.A, s * system.B, system.Q, system.R)[0])


# ---------------------------------------------------------------------------- optimality maths
@pytest.mark.parametrize("d", range(1, 8))
def test_gain_matches_dlqr_default_systems(d):
    system = default_system(d)
    K = lqr_math.optimal_gain(system, GAMMA)
    assert K.shape == (d, d)
    assert np.max(np.abs(K - dlqr_gain(system, GAMMA))) < 1e-10


@pytest.mark.parametrize("case", range(6))
def test_gain_and_riccati_residual_random_systems(case):
    rng = np.random.default_rng(SEED + case)
    d, m = int(rng.integers(2, 7)), int(rng.integers(1, 4))
    gamma = float(rng.uniform(0.5, 1.0))
    system = random_system(rng, d, m)
    A, B, Q, R = system.A, system.B, system.Q, system.R
    K = lqr_math.optimal_gain(system, gamma)
    K_ref = dlqr_gain(system, gamma)
    assert K.shape == (m, d)
    assert np.max(np.abs(K - K_ref)) < 1e-10 * max(1.0, np.max(np.abs(K_ref)))
    P = lqr_math.riccati(system, gamma)
    g = gamma
    rhs = (
        Q + g * A.T @ P @ A - g**2 * A.T @ P @ B @ np.linalg.solve(R + g * B.T @ P @ B, B.T @ P @ A)
    )
    assert np.max(np.abs(P - rhs)) < 1e-9 * np.max(np.abs(P))
    assert np.allclose(P, P.T) and np.linalg.eigvalsh(P)[0] > 0
    # The optimal closed loop of the scaled system is stable.
    assert np.max(np.abs(np.linalg.eigvals(math.sqrt(g) * (A - B @ K)))) < 1.0


def test_scalar_case_is_the_golden_ratio():
    one = np.ones((1, 1))
    system = LQRSystem(one, one, one, one)
    P = lqr_math.riccati(system, 1.0)
    K = lqr_math.optimal_gain(system, 1.0)
    phi = (1 + math.sqrt(5)) / 2
    assert P[0, 0] == pytest.approx(phi, abs=1e-12)
    assert K[0, 0] == pytest.approx(phi / (1 + phi), abs=1e-12)


@pytest.mark.parametrize(("d", "ref"), [(3, -162.2364), (5, -225.4819)])
def test_reference_optimal_returns(d, ref):
    system = default_system(d)
    x0 = 10 * np.ones(d)
    assert lqr_math.optimal_return(system, GAMMA, 50, x0=x0) == pytest.approx(ref, abs=1e-4)
    env = gym.make("ps_envs/LQR-v0", dim=d)
    assert env.unwrapped.optimal_return() == pytest.approx(ref, abs=1e-4)
    # Over 50 steps the value equals the infinite-horizon -x0' P x0 up to O(gamma^50) terms.
    P = lqr_math.riccati(system, GAMMA)
    assert env.unwrapped.optimal_return() == pytest.approx(-x0 @ P @ x0, rel=1e-10)


def test_expected_return_closed_form_for_unstable_gains():
    # A = B = I, K = k I: x_t = (1 - k)^t x0, so the return is a geometric sum.
    d, x0 = 3, np.array([1.0, -2.0, 0.5])
    system = default_system(d)
    Q, R = system.Q, system.R
    for k, horizon in [(3.0, 50), (1.0 + 1e6, 20)]:
        c = x0 @ (Q + k**2 * R) @ x0
        ratio = GAMMA * (1 - k) ** 2
        ref = -c * (ratio**horizon - 1) / (ratio - 1)
        got = lqr_math.expected_return(k * np.eye(d), system, GAMMA, horizon, x0=x0)
        assert got == pytest.approx(ref, rel=1e-12)
    assert abs(ref) > 1e230  # no overflow warning (warnings are errors) and still finite
    # P_0 ~ 1e359 overflows, x0' P_0 x0 ~ 1e159 does not: the log-scale recursion is used.
    k, horizon, tiny = 1.0 + 1e6, 30, 1e-100 * x0
    c, ratio = tiny @ (Q + k**2 * R) @ tiny, GAMMA * (1 - k) ** 2
    ref = -sum(math.exp(math.log(c) + t * math.log(ratio)) for t in range(horizon))
    got = lqr_math.expected_return(k * np.eye(d), system, GAMMA, horizon, x0=tiny)
    assert got == pytest.approx(ref, rel=1e-11) and 1e150 < -got < 1e170
    huge = lqr_math.expected_return(1e200 * np.eye(d), system, GAMMA, 50, x0=x0)
    assert huge == -math.inf
    assert lqr_math.expected_return(np.eye(d), system, GAMMA, 50, x0=np.zeros(d)) == 0.0


def test_optimal_gain_beats_perturbations():
    rng = np.random.default_rng(SEED)
    systems = [default_system(3), random_system(rng, 4, 2)]
    for system in systems:
        d, m = system.B.shape
        K = lqr_math.optimal_gain(system, GAMMA)
        best = lqr_math.expected_return(K, system, GAMMA, 50, Sigma0=3 * np.eye(d))
        assert best == pytest.approx(
            lqr_math.optimal_return(system, GAMMA, 50, Sigma0=3 * np.eye(d))
        )
        for _ in range(20):
            noisy = K + 1e-2 * rng.normal(size=(m, d))
            assert lqr_math.expected_return(noisy, system, GAMMA, 50, Sigma0=3 * np.eye(d)) < best


S2 = default_system(2)
A2, B2, Q2, R2 = S2.A, S2.B, S2.Q, S2.R
K2, X2 = np.eye(2), np.ones(2)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        pytest.param(
            partial(LQRSystem, np.ones((2, 3)), B2, Q2, R2),
            "A must be a square",
            id="A-not-square",
        ),
        pytest.param(
            partial(LQRSystem, A2, np.ones((3, 2)), Q2, R2),
            "B must have shape",
            id="B-shape",
        ),
        pytest.param(
            partial(LQRSystem, A2, B2, np.ones((3, 3)), R2),
            "Q must have shape",
            id="Q-shape",
        ),
        pytest.param(
            partial(LQRSystem, A2, B2, [[1, 1], [0, 1]], R2),
            "Q must be symmetric",
            id="Q-asymmetric",
        ),
        pytest.param(
            partial(LQRSystem, A2, B2, -np.eye(2), R2),
            "Q must be positive semidefinite",
            id="Q-indefinite",
        ),
        pytest.param(
            partial(LQRSystem, A2, B2, Q2, np.diag([1, 0])),
            "R must be positive definite",
            id="R-singular",
        ),
        pytest.param(
            partial(LQRSystem, [[np.nan, 0], [0, 1]], B2, Q2, R2),
            "A must be finite",
            id="A-nan",
        ),
        pytest.param(partial(lqr_math.riccati, S2, 0.0), "gamma", id="gamma-0"),
        pytest.param(partial(lqr_math.riccati, S2, 1.5), "gamma", id="gamma-1.5"),
        pytest.param(
            partial(lqr_math.riccati, LQRSystem(2 * A2, 0 * B2, Q2, R2), 1.0),
            "stabilizable",
            id="not-stabilizable",
        ),
        pytest.param(
            partial(lqr_math.expected_return, np.eye(3), S2, 0.9, 5, x0=X2),
            "K must have",
            id="K-shape",
        ),
        pytest.param(
            partial(lqr_math.expected_return, K2, S2, 0.9, 0, x0=X2),
            "horizon",
            id="horizon-0",
        ),
        pytest.param(
            partial(lqr_math.expected_return, K2, S2, 0.9, 5),
            "exactly one of x0",
            id="no-start",
        ),
        pytest.param(
            partial(lqr_math.expected_return, K2, S2, 0.9, 5, X2, np.eye(2)),
            "exactly one",
            id="x0-and-Sigma0",
        ),
        pytest.param(
            partial(lqr_math.expected_return, K2, S2, 0.9, 5, x0=np.ones(3)),
            "x0 must",
            id="x0-shape",
        ),
        pytest.param(
            partial(lqr_math.expected_return, K2, S2, 0.9, 5, Sigma0=-A2),
            "Sigma0 must",
            id="Sigma0-indefinite",
        ),
    ],
)
def test_math_validation_errors(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize(
    "call",
    [
        partial(lqr_math.riccati, (A2, B2, Q2, R2), 0.9),
        partial(lqr_math.optimal_gain, (A2, B2, Q2, R2), 0.9),
        partial(lqr_math.expected_return, K2, (A2, B2, Q2, R2), 0.9, 5, x0=X2),
        partial(lqr_math.optimal_return, (A2, B2, Q2, R2), 0.9, 5, x0=X2),
    ],
)
def test_math_functions_take_an_lqr_system(call):
    with pytest.raises(TypeError, match="system must be an LQRSystem"):
        call()


def test_lqr_system_holds_read_only_float64_copies_with_exactly_symmetric_costs():
    Q = np.array([[2.0, 1.0], [1.0 + 1e-13, 3.0]])  # asymmetric within the tolerance
    A = [[1, 0], [0, 1]]
    system = LQRSystem(A, np.eye(2), Q, np.eye(2))
    assert system.A.dtype == np.float64 and system.A is not A
    assert np.array_equal(system.Q, system.Q.T) and system.Q[0, 1] == 0.5 * (Q[0, 1] + Q[1, 0])
    for m in (system.A, system.B, system.Q, system.R):
        with pytest.raises(ValueError, match="read-only"):
            m[0, 0] = 5.0
    assert (system.state_dim, system.action_dim) == (2, 2)


# ---------------------------------------------------------------------------- env vs maths
def discounted_rollout(env, K, gamma):
    """Plays u = -K x on the float64 state until the episode ends; returns (return, steps)."""
    env.reset(seed=0)
    total, t, done = 0.0, 0, False
    while not done:
        x = env.unwrapped.state
        _, r, term, trunc, _ = env.step(-K @ x)
        total += gamma**t * r
        t += 1
        done = term or trunc
    return total, t


def test_deterministic_rollout_equals_expected_return():
    rng = np.random.default_rng(SEED)
    system = random_system(rng, 3, 2)
    A, B, Q, R = system.A, system.B, system.Q, system.R
    A = 0.6 * A / np.max(np.abs(np.linalg.eigvals(A)))  # stable, so any small K is fine
    envs = [gym.make("ps_envs/LQR-v0", dim=3), gym.make("ps_envs/LQR-v0", A=A, B=B, Q=Q, R=R)]
    for env in envs:
        K_star = env.unwrapped.optimal_gain()
        for K in (K_star, 0.5 * K_star, K_star + 0.1):
            total, steps = discounted_rollout(env, K, GAMMA)
            assert steps == 50 == env.unwrapped.horizon
            assert total == pytest.approx(env.unwrapped.expected_return(K), rel=1e-9)


def test_monte_carlo_matches_expected_return():
    n, gamma = 2000, ps_envs.TASKS["ps_envs/LQR3-v0"].discount
    envs = gym.make_vec("ps_envs/LQR3-v0", num_envs=n)
    K_star = envs.optimal_gain()
    for K in (K_star, 0.3 * np.eye(3)):
        obs, _ = envs.reset(seed=SEED)
        total = np.zeros(n)
        for t in range(envs.horizon):
            obs, r, term, trunc, _ = envs.step(-obs @ K.T)
            total += gamma**t * r
        assert trunc.all() and not term.any()
        se = total.std(ddof=1) / math.sqrt(n)
        assert abs(total.mean() - envs.expected_return(K)) < 4 * se
    # The single env through gym.make, fewer episodes.
    env = gym.make("ps_envs/LQR3-v0")
    env.reset(seed=SEED)
    totals = []
    for _ in range(200):
        obs, _ = env.reset()
        total, done, t = 0.0, False, 0
        while not done:
            obs, r, term, trunc, _ = env.step(-K_star @ obs)
            total, t, done = total + gamma**t * r, t + 1, term or trunc
        totals.append(total)
    se = np.std(totals, ddof=1) / math.sqrt(len(totals))
    assert abs(np.mean(totals) - env.unwrapped.optimal_return()) < 4 * se


def test_env_methods_agree_between_single_and_vector():
    single = gym.make("ps_envs/LQR5-v0").unwrapped
    vector = gym.make_vec("ps_envs/LQR5-v0", num_envs=3)
    for name in "ABQR":
        assert np.array_equal(getattr(single, name), getattr(vector, name))
        assert np.array_equal(getattr(single, name), getattr(single.task, name))
    assert np.array_equal(single.optimal_gain(), vector.optimal_gain())
    assert single.optimal_return() == vector.optimal_return()
    ref = lqr_math.optimal_return(default_system(5), GAMMA, 50, Sigma0=3 * np.eye(5))
    assert single.optimal_return() == ref
    assert single.discount == vector.discount == GAMMA
    assert single.horizon == vector.horizon == gym.spec("ps_envs/LQR5-v0").max_episode_steps
    assert LQRVectorEnv(max_episode_steps=20).horizon == 20
    K = single.optimal_gain()
    one_step = -3 * np.trace(single.Q + K.T @ single.R @ K)  # E[x0'Mx0] with E[x0 x0'] = 3 I
    assert single.optimal_return(horizon=1) == pytest.approx(one_step, rel=1e-14)


# ---------------------------------------------------------------------------- env rules
def test_step_matches_matrix_formula():
    rng = np.random.default_rng(SEED)
    system = random_system(rng, 3, 2)
    A, B, Q, R = system.A, system.B, system.Q, system.R
    for task in (LQRTask(dim=4), LQRTask(A=A, B=B, Q=Q, R=R)):  # fast and general path
        d, m = task.B.shape
        x, u = rng.normal(size=(64, d)), rng.normal(size=(64, m))
        nxt, reward, term = task.step(x, u, rng)
        assert np.allclose(nxt, x @ task.A.T + u @ task.B.T, rtol=1e-14, atol=1e-14)
        cost = np.einsum("ni,ij,nj->n", x, task.Q, x) + np.einsum("ni,ij,nj->n", u, task.R, u)
        assert np.allclose(reward, -cost, rtol=1e-14, atol=0)
        assert reward.dtype == np.float64 and not term.any()
        for i in range(len(x)):  # bit-identical one row at a time (single vs vector env)
            n1, r1, _ = task.step(x[i : i + 1], u[i : i + 1], rng)
            assert np.array_equal(n1[0], nxt[i]) and r1[0] == reward[i]


def test_default_system_and_start():
    env = gym.make("ps_envs/LQR-v0")
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and np.array_equal(obs, 10 * np.ones(3))
    assert np.array_equal(env.unwrapped.Q, np.diag([0.9, 0.1, 0.1]))
    assert np.array_equal(env.unwrapped.R, np.diag([0.1, 0.9, 0.9]))
    assert np.array_equal(env.unwrapped.A, np.eye(3)) and np.array_equal(env.unwrapped.B, np.eye(3))
    _, r, *_ = env.step(np.array([1.0, 0.0, -1.0]))
    assert r == pytest.approx(-(100 * 1.1 + 0.1 + 0.9))  # x'Qx + u'Ru on the state before
    assert np.array_equal(env.unwrapped.state, [11.0, 10.0, 9.0])
    fixed = gym.make("ps_envs/LQR-v0", dim=2, max_pos=5.0)
    assert np.array_equal(fixed.reset(seed=0)[0], [4.5, 4.5])
    random = gym.make("ps_envs/LQR7-v0")
    starts = np.array([random.reset(seed=s)[0] for s in range(200)])
    assert starts.shape == (200, 7) and np.all(np.abs(starts) < 3) and starts.std() > 1.5


@pytest.mark.parametrize("episodic", [False, True])
def test_max_pos_rule(episodic):
    env = gym.make("ps_envs/LQR-v0", dim=2, max_pos=5.0, episodic=episodic)
    env.reset(seed=0)  # x0 = [4.5, 4.5]
    obs, r, term, _, _ = env.step(np.array([0.2, 0.0]))  # stays inside
    assert not term and r == pytest.approx(-(4.5**2 + 0.1 * 0.2**2))
    assert np.allclose(obs, [4.7, 4.5])
    obs, r, term, _, _ = env.step(np.array([1.0, -0.5]))  # first component leaves to 5.7
    assert env.observation_space.contains(obs)
    if episodic:
        assert term and r == -10 * 5.0**2
        assert np.allclose(obs, [5.7, 4.0]) and env.observation_space.high[0] == np.inf
    else:
        assert not term and r == pytest.approx(-(0.9 * 4.7**2 + 0.1 * 4.5**2 + 0.1 + 0.225))
        assert np.array_equal(obs, np.float32([5.0, 4.0]))
        assert env.observation_space.high[0] == np.float32(5.0)


def test_actions_are_clipped_to_max_action():
    env = gym.make("ps_envs/LQR-v0", dim=2, max_action=0.5)
    env.reset(seed=0)
    _, r, *_ = env.step(np.array([2.0, -3.0]))
    assert np.array_equal(env.unwrapped.state, [10.5, 9.5])
    assert r == pytest.approx(-(100.0 + 0.1 * 0.25 + 0.9 * 0.25))
    vec = gym.make_vec("ps_envs/LQR-v0", num_envs=2, dim=2, max_action=0.5)
    vec.reset(seed=0)
    vec.step(np.array([[2.0, -3.0], [0.1, 0.2]]))
    assert np.array_equal(vec.state, [[10.5, 9.5], [10.1, 10.2]])


def test_custom_system_via_make():
    A = np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.1], [0.0, 0.0, 0.9]])
    B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    Q, R = np.diag([1.0, 0.5, 0.0]), np.array([[1.0, 0.2], [0.2, 2.0]])
    env = gym.make("ps_envs/LQR-v0", A=A, B=B, Q=Q, R=R)
    assert env.action_space.shape == (2,) and env.observation_space.shape == (3,)
    x, _ = env.reset(seed=0, options={"state": [1.0, -1.0, 2.0]})
    u = np.array([0.5, -1.0])
    _, r, *_ = env.step(u)
    assert np.allclose(env.unwrapped.state, A @ [1.0, -1.0, 2.0] + B @ u, rtol=1e-15)
    assert r == pytest.approx(-(1.0 + 0.5 + u @ R @ u), rel=1e-15)
    assert np.array_equal(
        env.unwrapped.optimal_gain(), lqr_math.optimal_gain(LQRSystem(A, B, Q, R), GAMMA)
    )


LQR_WARNINGS = [  # conftest.py's names for Gymnasium's full warning texts
    "observation low -inf",
    "observation high inf",
    "action low -inf",
    "action high inf",
    "action not normalized",
]


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        pytest.param({}, LQR_WARNINGS, id="defaults"),
        pytest.param({"max_pos": 5.0, "episodic": True}, LQR_WARNINGS, id="episodic"),
        pytest.param({"max_pos": 5.0, "max_action": 1.0}, [], id="bounded"),
    ],
)
def test_check_env_only_accepted_warnings(kwargs, expected, check_env_warnings):
    env = gym.make("ps_envs/LQR-v0", **kwargs).unwrapped
    assert sorted(check_env_warnings(env)) == sorted(expected)


def test_render_modes_declared():
    assert LQREnv.metadata["render_modes"] == ["human", "rgb_array"]
    assert LQRVectorEnv.metadata["render_modes"] == ["rgb_array"]


@pytest.mark.parametrize(
    ("kwargs", "state_scale", "action_scale"),
    [
        pytest.param({"dim": 2}, 10.0, 10.0, id="unbounded-fixed-start"),
        pytest.param({"dim": 2, "random_init": True}, 3.0, 3.0, id="unbounded-random-start"),
        pytest.param({"dim": 2, "max_pos": 5.0, "max_action": 2.0}, 5.0, 2.0, id="bounded"),
        pytest.param({"dim": 2, "max_action": 2.0}, 10.0, 2.0, id="bounded-action"),
    ],
)
def test_render_scales(kwargs, state_scale, action_scale):
    task = LQRTask(**kwargs)
    assert (task.state_scale, task.action_scale) == (state_scale, action_scale)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        pytest.param({"dim": 0}, "dim must be a positive integer", id="dim-0"),
        pytest.param({"A": np.eye(2)}, "missing", id="only-A"),
        pytest.param(
            {"dim": 3, "A": np.eye(2), "B": np.eye(2), "Q": np.eye(2), "R": np.eye(2)},
            "dim=3",
            id="dim-and-matrices",
        ),
        pytest.param(
            {"A": np.eye(2), "B": np.eye(3), "Q": np.eye(2), "R": np.eye(3)},
            "B must have shape",
            id="B-shape",
        ),
        pytest.param(
            {"A": np.eye(2), "B": np.eye(2), "Q": -np.eye(2), "R": np.eye(2)},
            "Q must be positive",
            id="Q-indefinite",
        ),
        pytest.param(
            {"A": np.eye(2), "B": np.eye(2), "Q": np.eye(2), "R": [[1, 2], [0, 1]]},
            "R must be sym",
            id="R-asymmetric",
        ),
        pytest.param(
            {"A": np.full((2, 2), np.inf), "B": np.eye(2), "Q": np.eye(2), "R": np.eye(2)},
            "finite",
            id="A-inf",
        ),
        pytest.param({"max_pos": -1.0}, "max_pos must be a positive", id="max_pos-negative"),
        pytest.param({"max_pos": np.nan}, "max_pos must be a positive", id="max_pos-nan"),
        pytest.param({"max_action": 0.0}, "max_action must be a positive", id="max_action-0"),
        pytest.param(
            {"max_pos": 2.0, "random_init": True}, "max_pos must be >= 3", id="max_pos-below-start"
        ),
    ],
)
def test_env_validation_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("ps_envs/LQR-v0", **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        pytest.param({"dim": 2.5}, "dim must be a positive integer, got float 2.5", id="dim-float"),
        pytest.param({"dim": True}, "dim must be a positive integer, got bool True", id="dim-bool"),
        pytest.param(
            {"dim": 2.0, "A": np.eye(2), "B": np.eye(2), "Q": np.eye(2), "R": np.eye(2)},
            "dim must be a positive integer, got float 2.0",
            id="dim-float-with-matrices",
        ),
        pytest.param({"max_pos": "5"}, "max_pos must be a positive number or inf, got str '5'"),
        pytest.param({"max_action": None}, "max_action must be a positive number or inf, got "),
        pytest.param({"episodic": 1}, "episodic must be a bool"),
        pytest.param({"random_init": "yes"}, "random_init must be a bool"),
    ],
)
def test_env_argument_type_errors(kwargs, match):
    with pytest.raises(TypeError, match=match):
        gym.make("ps_envs/LQR-v0", **kwargs)


def test_range_errors_show_numpy_numbers_as_numbers():
    with pytest.raises(ValueError, match=r"max_pos must be a positive number or inf, got -1\.0$"):
        LQRTask(max_pos=np.float64(-1.0))
    with pytest.raises(ValueError, match=r"dim must be a positive integer, got 0$"):
        LQRTask(dim=np.int64(0))


@pytest.mark.parametrize(
    ("cls", "mode"),
    [(LQREnv, "rgb"), (LQRVectorEnv, "rgb"), (LQRVectorEnv, "human")],
)
def test_render_mode_rejected(cls, mode):
    with pytest.raises(ValueError, match="render_mode"):
        cls(render_mode=mode)


def test_start_state_outside_max_pos_rejected():
    env = gym.make("ps_envs/LQR-v0", dim=2, max_pos=5.0)
    with pytest.raises(ValueError, match="max_pos"):
        env.reset(options={"state": [6.0, 0.0]})


@pytest.mark.parametrize(
    ("action", "match"),
    [
        pytest.param(np.zeros(3), "shape", id="shape"),
        pytest.param(np.array([np.nan, 0.0]), "finite", id="nan"),
    ],
)
def test_bad_action_rejected(action, match):
    env = gym.make("ps_envs/LQR-v0", dim=2, max_pos=5.0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_env_system_is_the_tasks_lqr_system():
    env = gym.make("ps_envs/LQR-v0", dim=2).unwrapped
    assert isinstance(env.system, LQRSystem) and env.system is env.task.system
    assert env.A is env.system.A and env.R is env.system.R
    np.testing.assert_array_equal(env.system.Q, default_system(2).Q)


# ------------------------------------------------------------------ bounds and exactness
def _rollout_return(env, K):
    """The discounted return of ``u = -K x`` on the float64 state, one episode of ``env``."""
    env.reset(seed=0)
    total, t, done = 0.0, 0, False
    while not done:
        _, r, term, trunc, _ = env.step(-K @ env.unwrapped.state)
        total, t, done = total + GAMMA**t * r, t + 1, term or trunc
    return total


def test_peak_magnitudes_by_hand():
    """A = B = I, so x_1 = (I - K) x0; over the box [-3, 3]^3 the peak is 3 times a row's 1-norm."""
    K = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5]])
    system = default_system(3)
    u, x = lqr_math.peak_magnitudes(K, system, 2, half_width=3.0)
    assert (u[0], x[0], x[1]) == (3.0, 3.0, 3.0)  # rows (0.5, 0.5, 0) and (0.5, -0.5, 0)
    u, x = lqr_math.peak_magnitudes(K, system, 2, x0=np.array([1.0, 2.0, 3.0]))
    assert (u[0], x[1]) == (1.5, 1.5)  # K x0 = (1.5, 1, 1.5), x_1 = (-0.5, 1, 1.5)
    with pytest.raises(ValueError, match="give exactly one of x0"):
        lqr_math.peak_magnitudes(K, system, 2)


def test_peak_magnitudes_over_a_box_are_those_of_its_vertices():
    """The maximum of |linear function| over a box is at a vertex: enumerate the 8 vertices."""
    rng = np.random.default_rng(SEED)
    system, K = random_system(rng, 3, 2), rng.normal(size=(2, 3))
    u, x = lqr_math.peak_magnitudes(K, system, 6, half_width=2.0)
    states = 2.0 * np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1)  # vertex columns
    F = system.A - system.B @ K
    for t in range(7):
        assert x[t] == pytest.approx(np.abs(states).max(), rel=1e-12)
        if t < 6:
            assert u[t] == pytest.approx(np.abs(K @ states).max(), rel=1e-12)
        states = F @ states


def test_peak_magnitudes_of_an_overflowing_gain_are_inf():
    u, x = lqr_math.peak_magnitudes(-1e200 * np.eye(2), default_system(2), 5, half_width=3.0)
    assert u[-1] == x[-1] == np.inf


@pytest.mark.parametrize(
    ("kwargs", "gain", "acting"),
    [
        pytest.param({"max_action": 10.0}, "optimal", None, id="max_action-never-acts"),
        pytest.param(
            {"max_action": 5.0},
            "optimal",
            r"max_action=5\.0 clips the actions .* at step 0\)",
            id="max_action-acts",
        ),
        pytest.param({"max_pos": 12.0}, 0.0, None, id="max_pos-never-acts"),  # x0 = 10.8
        pytest.param(  # x_t = 10.8 * 1.05^t: 11.34, 11.91, 12.5 after step 2
            {"max_pos": 12.0},
            -0.05,
            r"max_pos=12\.0 clips the states .* after step 2\)",
            id="max_pos-clips",
        ),
        pytest.param(
            {"max_pos": 12.0, "episodic": True},
            -0.05,
            r"max_pos=12\.0 ends the episodes",
            id="max_pos-terminates",
        ),
    ],
)
def test_acting_bound_decides_whether_the_exact_return_is_the_episodes(kwargs, gain, acting):
    """Fixed start: one rollout is the return; it equals expected_return iff no bound acts."""
    env = gym.make("ps_envs/LQR-v0", dim=2, **kwargs)
    lqr = env.unwrapped
    K = lqr.optimal_gain() if gain == "optimal" else gain * np.eye(2)
    why = lqr.acting_bound(K)
    exact, rollout = lqr.expected_return(K), _rollout_return(env, K)
    if acting is None:
        assert why is None
        assert rollout == pytest.approx(exact, rel=1e-12)
    else:
        assert re.search(acting, why), why
        assert abs(rollout - exact) > 1e-6 * abs(exact)


def test_acting_bound_over_the_random_start_box():
    """LQR3-v0 starts in [-3, 3]^3: u = -0.5 x has |u| <= 1.5, reached at the box's corners."""
    K = 0.5 * np.eye(3)
    assert gym.make("ps_envs/LQR3-v0", max_action=1.5).unwrapped.acting_bound(K) is None
    why = gym.make("ps_envs/LQR3-v0", max_action=1.4).unwrapped.acting_bound(K)
    assert why == "max_action=1.4 clips the actions of u = -K x (|u| reaches 1.5 at step 0)"


def test_unknown_optimum():
    """J* is the env's optimum unless max_action acts on K* or max_pos is finite."""
    assert gym.make("ps_envs/LQR-v0", max_action=10.0).unwrapped.unknown_optimum() is None
    clipped = gym.make("ps_envs/LQR-v0", max_action=5.0).unwrapped.unknown_optimum()
    assert clipped.startswith("for the optimal gain, max_action=5.0 clips the actions")
    bounded = gym.make("ps_envs/LQR-v0", max_pos=100.0).unwrapped.unknown_optimum()
    assert bounded.startswith("the state clipping at max_pos=100.0 changes the dynamics")


def test_single_env_horizon_is_not_its_time_limit():
    """gym.make's TimeLimit is out of the env's sight: its horizon stays 50 (documented);
    ``horizon=env.spec.max_episode_steps`` gives the vector env's numbers for that limit."""
    env = gym.make("ps_envs/LQR3-v0", max_episode_steps=20)
    vector = gym.make_vec("ps_envs/LQR3-v0", num_envs=1, max_episode_steps=20)
    assert env.spec.max_episode_steps == vector.unwrapped.horizon == 20
    assert env.unwrapped.horizon == 50
    assert env.unwrapped.optimal_return(horizon=env.spec.max_episode_steps) == (
        vector.unwrapped.optimal_return()
    )
    ref = lqr_math.optimal_return(default_system(3), GAMMA, 20, Sigma0=3 * np.eye(3))
    assert vector.unwrapped.optimal_return() == ref
