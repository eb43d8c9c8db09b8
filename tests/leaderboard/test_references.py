"""The external references of the scores' 1 (benchmarks/references.py), recomputed coarsely."""

import math

import control
import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

import ps_envs
from benchmarks import references as refs
from ps_envs.pendulum import PendulumTask
from ps_envs.segway import SegwayTask
from ps_envs.ship_steering import ShipSteeringTask


def one(env_id):
    return ps_envs.TASKS[env_id].scale.one


# --- pendulum: the DP's pieces against hand-computed values ---------------------------------


def test_interpolation_is_exact_on_the_grid_and_periodic_in_theta():
    grid = refs.pendulum_grid(PendulumTask(), 8, 5, 3)
    values = np.arange(40.0)  # any values: at grid points interpolation returns them
    states = grid.states
    index, weight = refs.interpolation(grid, states)
    np.testing.assert_allclose(np.einsum("nk,nk->n", weight, values[index]), values, atol=1e-12)
    shifted = states + [2 * np.pi, 0.0]  # one turn later: the same grid values
    index, weight = refs.interpolation(grid, shifted)
    np.testing.assert_allclose(np.einsum("nk,nk->n", weight, values[index]), values, atol=1e-9)


def test_one_step_backup_matches_a_hand_computed_value():
    """Q(s, u) at theta = 0.3, theta_dot = 0.5, u = 1, for V_next(theta, w) = w.

    Pendulum-v1 (g = 10, m = l = 1, dt = 0.05): w' = 0.5 + (15 sin 0.3 + 3) 0.05, the reward
    -(0.3^2 + 0.1 * 0.5^2 + 0.001 * 1^2); V_next is linear in w, so the bilinear interpolation
    returns w' exactly.
    """
    grid = refs.pendulum_grid(PendulumTask(), 12, 17, 3)  # torques -2, 0, 2 ...
    grid = refs.PendulumGrid(grid.theta, grid.rate, np.array([1.0], dtype=np.float32))
    v_next = np.tile(grid.rate, len(grid.theta))  # V(theta, w) = w on the theta-major grid
    q = refs.backup(*refs.lookahead(PendulumTask(), grid, np.array([[0.3, 0.5]])), v_next, 0.9)
    w_next = 0.5 + (15 * math.sin(0.3) + 3.0) * 0.05
    assert q[0, 0] == pytest.approx(-(0.09 + 0.025 + 0.001) + 0.9 * w_next, abs=1e-6)


def test_dp_values_at_the_top_are_zero_when_holding_is_free():
    """At rest upright, u = 0 keeps the pendulum there at no cost: V_t(0, 0) = 0 for all t."""
    grid = refs.pendulum_grid(PendulumTask(), 24, 17, 5)
    values = refs.pendulum_values(PendulumTask(), grid, 10, 1.0)
    top = int(np.flatnonzero((grid.states == [0.0, 0.0]).all(axis=1))[0])
    assert np.all(values[:, top] == 0.0) and np.all(values <= 0.0)


# --- pendulum: the coarse DP against the committed references -------------------------------

COARSE = refs.Config(theta_points=120, rate_points=101, torques=15, episodes=2000)
"""A 120 x 101 x 15 grid. Its DP policy is worse than that of the committed 360 x 301 x 41 grid
(measured: hanging start -309.6 vs -300.8; random start, seeds 0-1999, -138.5 vs -136.2 over
seeds 0-4999)."""
GRID_TOLERANCE = 15.0
"""How much worse the coarse grid's policy may be: the measured 8.7, with a margin."""


def test_hanging_start_coarse_dp_is_near_the_committed_reference():
    """Deterministic: one episode; the coarse policy is worse by at most the grid tolerance."""
    got = refs.pendulum_reference(refs.PENDULUM_FIXED, COARSE)
    assert one(refs.PENDULUM_FIXED) - GRID_TOLERANCE <= got["one"] <= one(refs.PENDULUM_FIXED)
    assert got["dp_predicted"] == pytest.approx(got["one"], abs=GRID_TOLERANCE)


def test_random_start_coarse_dp_is_near_the_committed_reference():
    """2000 episodes (seeds 0-1999): within the grid tolerance plus 4 standard errors."""
    got = refs.pendulum_reference(refs.PENDULUM, COARSE)
    assert abs(got["one"] - one(refs.PENDULUM)) <= GRID_TOLERANCE + 4 * got["se"]


# --- segway: the LQR start and the refined gain ----------------------------------------------


def _segway_continuous():
    """The linearization about upright of SegwayEnv's documented equations (alpha_dot = w_p)."""
    p = SegwayTask().params
    h1, h2, h3 = (p.Mr + p.Mp) * p.r**2 + p.Ir, p.Mp * p.r * p.l, p.l**2 * p.Mp + p.Ip
    d = h1 * h3 - h2**2
    a = np.array([[0, 1, 0], [p.g * h1 * p.l * p.Mp / d, 0, 0], [-p.g * h2 * p.l * p.Mp / d, 0, 0]])
    b = np.array([[0.0], [-(h2 + h1) / d], [(h3 + h2) / d]])
    return a, b, p.dt


def test_segway_linearization_is_the_zero_order_hold_of_the_documented_equations():
    """The env's one DOP853 step, differentiated, equals expm of the continuous linearization."""
    a, b, dt = _segway_continuous()
    m = scipy.linalg.expm(np.block([[a, b], [np.zeros((1, 4))]]) * dt)  # Van Loan: ZOH
    ad, bd = refs.segway_linearization(SegwayTask())
    np.testing.assert_allclose(ad, m[:3, :3], atol=1e-7)
    np.testing.assert_allclose(bd, m[:3, 3:], atol=1e-7)


def test_next_state_lqr_matches_control_dlqr_with_cross_term():
    a, b = refs.segway_linearization(SegwayTask())
    q, g = refs.SEGWAY_Q, ps_envs.TASKS[refs.SEGWAY].discount
    s = math.sqrt(g)
    k, _, _ = control.dlqr(s * a, s * b, a.T @ q @ a, b.T @ q @ b, a.T @ q @ b)
    np.testing.assert_allclose(refs.next_state_lqr(a, b, q, g), k, rtol=1e-8)


def test_scalar_next_state_lqr_steers_the_next_state_to_zero():
    """A = B = 1, Q = 1, gamma = 1: the stage cost (x + u)^2 is zeroed by u = -x, so K = 1."""
    k = refs.next_state_lqr(np.eye(1), np.eye(1), np.eye(1), 1.0)
    assert k[0, 0] == pytest.approx(1.0, abs=1e-6)


def test_segway_reference_is_a_local_maximum_near_the_lqr_gain():
    """The committed gain's exact return is the committed one; no step of 1e-3 along an axis
    improves it; the LQR gain it was refined from is within 1 below it."""
    gain = np.array(refs.SEGWAY_GAIN)
    steps = np.concatenate([np.eye(3), -np.eye(3)]) * 1e-3
    rows = np.concatenate([gain[None], gain + steps, refs.segway_lqr_gain()[None]])
    got = refs.segway_returns(rows)[:, 0]
    assert got[0] == pytest.approx(one(refs.SEGWAY), abs=1e-9)
    assert np.all(got[1:7] <= got[0] + 1e-9)
    assert got[0] - 1.0 <= got[7] <= got[0]


# --- ship steering ----------------------------------------------------------------------------


def test_ship_straight_line_bound_by_geometry():
    """Start (0, 0), gate x + y = 220 for 100 <= x <= 120: its nearest point (110, 110) is
    110 sqrt(2) = 155.56 m away; a sub-step moves 3 m/s * 0.2 s = 0.6 m, so 260 sub-steps,
    ceil(260 / 3) = 87 env steps."""
    assert math.ceil(110 * math.sqrt(2) / 0.6) == 260
    assert refs.ship_straight_line_steps(ShipSteeringTask()) == 87


def test_ship_coarse_search_reaches_the_committed_reference_and_obeys_the_bound():
    """A coarse programme family (phases up to 10 steps, 3 levels) finds the same best return;
    the straight-line bound's return (86 steps of -1) is at least as high."""
    got = refs.ship_reference(phase=10, levels=3)
    assert got["one"] == one(refs.SHIP)
    assert got["undiscounted"] == -88.0 and got["steps"] == 89
    assert got["bound"] >= got["one"] and got["bound_undiscounted"] == -86.0


def test_ship_best_programme_replayed_in_the_single_env():
    """The programme found (turn at full rate for 6 steps, then r = 0) in gym.make's env."""
    got = refs.ship_reference(phase=10, levels=3)
    env = gym.make(refs.SHIP)
    env.reset(seed=0)
    gamma, ret, t, done = ps_envs.TASKS[refs.SHIP].discount, 0.0, 0, False
    rates = [rate for rate, n in got["programme"] for _ in range(n)]
    while not done:
        _, r, terminated, truncated, _ = env.step(np.array([rates[t] * np.pi / 12]))
        ret, t, done = ret + gamma**t * r, t + 1, terminated or truncated
    assert t == 89 and terminated and ret == pytest.approx(one(refs.SHIP), abs=1e-9)


def test_ship_zero_is_an_exit_worth_minus_100_discounted():
    """W = 0 sails straight up x = 0 and leaves the field: m steps of -1 and then -100 give
    -(1 - g^m) / (1 - g) - 100 g^m = -100 with 1 / (1 - g) = 100 (g = 0.99), whatever m."""
    assert ps_envs.TASKS[refs.SHIP].scale.zero == pytest.approx(-100.0, abs=1e-9)


# --- cart-pole ---------------------------------------------------------------------------------


def test_cartpole_reference_is_zero_the_supremum_attained():
    """Rewards are -1 (the fall) or 0, so every return is <= 0; the bang-bang rule keeps the
    pole up in all of 300 episodes (seeds 0-299): 0 is attained."""
    assert one(refs.CARTPOLE) == 0.0
    assert np.all(refs.cartpole_bang_bang(300) == 0.0)


def test_cli_runs_one_task_at_the_coarse_sizes(capsys):
    out = refs.main(["--coarse", "--tasks", refs.SHIP])
    assert out[refs.SHIP]["one"] == one(refs.SHIP)
    assert out[refs.SHIP]["zero"] == ps_envs.TASKS[refs.SHIP].scale.zero
    assert "ps_envs/ShipSteering-v0" in capsys.readouterr().out
