"""External references for the normalized scores' 1, computed without any solver of the board.

Every reference is the discounted return (the task's protocol discount, ``ps_envs.TASKS``) of a
policy built from the task's own dynamics, run in the env itself:

* pendulums: finite-horizon dynamic programming over a ``(theta, theta_dot)`` grid and a torque
  grid (the env's batched transition gives the successors and rewards, the value function is
  interpolated bilinearly); its greedy time-dependent policy, run closed-loop in the vector env
  from the env's own reset (random start: the mean over episodes with its standard error);
* segway: the best linear state feedback (the protocol's policy class), from the discrete LQR of
  the env's step map linearized about upright, refined by Nelder-Mead on the exact return;
* ship steering: the best open-loop turn programme of two bang-bang phases and a constant third
  (simulated in the env), beside the straight-line bound on the steps to the gate;
* cart-pole: 0, the supremum (every reward is -1 or 0), attained by a bang-bang policy.

    python -m benchmarks.references            # the committed sizes
    python -m benchmarks.references --coarse   # the tests' sizes (seconds)
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import cast

import gymnasium as gym
import numpy as np
import scipy.linalg
import scipy.optimize
import tyro

import ps_envs
from benchmarks.score_scales import zero_return
from ps_envs.core import ControlVectorEnv
from ps_envs.pendulum import PendulumTask
from ps_envs.segway import SegwayTask
from ps_envs.ship_steering import ShipSteeringTask
from ps_envs.task import wrap_angle
from ps_solvers.evaluation import evaluate, make_batch_env
from ps_solvers.protocol import default_policy

PENDULUM, PENDULUM_FIXED = "ps_envs/Pendulum-v0", "ps_envs/PendulumFixed-v0"
CARTPOLE, SHIP, SEGWAY = "ps_envs/CartPole-v0", "ps_envs/ShipSteering-v0", "ps_envs/Segway-v0"
TASK_IDS = (PENDULUM, PENDULUM_FIXED, CARTPOLE, SHIP, SEGWAY)
"""The tasks without an exact optimum, whose 1 this module computes."""


@dataclasses.dataclass(frozen=True)
class Config:
    """Sizes of the references (defaults: the committed values)."""

    theta_points: int = 360
    """Pendulum DP: grid points of theta over [-pi, pi) (periodic)."""
    rate_points: int = 301
    """Pendulum DP: grid points of theta_dot over [-8, 8] (both ends included)."""
    torques: int = 41
    """Pendulum DP: torques over [-2, 2] (both ends included)."""
    episodes: int = 5000
    """Closed-loop episodes of the DP policy from the random start (seeds first_seed, ...)."""
    first_seed: int = 0
    """Seed of the first random-start episode."""
    zero_episodes: int = 100_000
    """Episodes of the W = 0 policy on the random-start tasks (seeds 0, 1, ...)."""
    coarse: bool = False
    """Use the tests' sizes instead (a 60 x 61 x 9 grid, 200 episodes, 2000 zero episodes)."""
    tasks: tuple[str, ...] = TASK_IDS
    """The tasks to compute."""


COARSE = dict(theta_points=60, rate_points=61, torques=9, episodes=200, zero_episodes=2000)
"""The sizes of ``--coarse``."""


def discounted_sum(rewards: np.ndarray, gamma: float) -> float:
    """``sum_t gamma^t r_t`` of one episode's rewards, summed as ps_solvers.evaluation does."""
    total, scale = 0.0, 1.0
    for r in rewards:
        total, scale = total + scale * float(r), scale * gamma
    return total


# ---------------------------------------------------------------------------------------------
# Pendulum: finite-horizon dynamic programming


@dataclasses.dataclass(frozen=True)
class PendulumGrid:
    """The DP's state grid (theta periodic, theta_dot with its ends) and torque grid."""

    theta: np.ndarray
    """``(n_theta,)`` rad, ``-pi + 2 pi k / n_theta``."""
    rate: np.ndarray
    """``(n_rate,)`` rad/s, from ``-max_speed`` to ``max_speed``."""
    torque: np.ndarray
    """``(n_torque,)`` float32 N m, the actions the env gets."""

    @property
    def states(self) -> np.ndarray:
        """All grid states, ``(n_theta * n_rate, 2)``, theta-major."""
        th, w = np.meshgrid(self.theta, self.rate, indexing="ij")
        return np.stack([th.ravel(), w.ravel()], axis=1)


def pendulum_grid(task: PendulumTask, theta_points: int, rate_points: int, torques: int):
    """The grids of a DP of ``task`` (sizes as in :class:`Config`)."""
    p = task.params
    theta = -np.pi + 2 * np.pi * np.arange(theta_points) / theta_points
    rate = np.linspace(-p.max_speed, p.max_speed, rate_points)
    torque = np.linspace(-p.max_torque, p.max_torque, torques).astype(np.float32)
    return PendulumGrid(theta, rate, torque)


def interpolation(grid: PendulumGrid, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear interpolation of grid values at ``states`` (theta any real, rate clipped).

    Returns:
        ``(index (n, 4), weight (n, 4))``: a value at state ``i`` is
        ``sum_j weight[i, j] * values[index[i, j]]`` over the flat (theta-major) grid.
    """
    n_th, n_w = len(grid.theta), len(grid.rate)
    pos = (wrap_angle(states[:, 0]) + np.pi) * (n_th / (2 * np.pi))
    i0 = np.floor(pos)
    f = pos - i0
    i0 = i0.astype(np.int64) % n_th
    i1 = (i0 + 1) % n_th
    q = (np.clip(states[:, 1], grid.rate[0], grid.rate[-1]) - grid.rate[0]) / (
        grid.rate[1] - grid.rate[0]
    )
    j0 = np.minimum(np.floor(q).astype(np.int64), n_w - 2)
    g = q - j0
    index = np.stack([i0 * n_w + j0, i0 * n_w + j0 + 1, i1 * n_w + j0, i1 * n_w + j0 + 1], 1)
    weight = np.stack([(1 - f) * (1 - g), (1 - f) * g, f * (1 - g), f * g], 1)
    return index, weight


def lookahead(
    task: PendulumTask, grid: PendulumGrid, states: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every torque of the grid applied at every state, by the env's own transition.

    Returns:
        ``(reward (n, U), index (n, U, 4), weight (n, U, 4))``: the step's rewards and the
        interpolation of the successors (:func:`interpolation`).
    """
    n, u = len(states), len(grid.torque)
    actions = np.tile(grid.torque, n)[:, None]  # float32, as the env passes them on
    succ, reward, _ = task.transition(np.repeat(states, u, axis=0), actions, None)
    index, weight = interpolation(grid, succ)
    return reward.reshape(n, u), index.reshape(n, u, 4), weight.reshape(n, u, 4)


def backup(
    reward: np.ndarray, index: np.ndarray, weight: np.ndarray, v_next: np.ndarray, gamma: float
) -> np.ndarray:
    """Q values ``r(s, u) + gamma V_next(f(s, u))``, ``(n, U)`` (Bellman's backup)."""
    return reward + gamma * np.einsum("nuk,nuk->nu", weight, v_next[index])


def pendulum_values(
    task: PendulumTask, grid: PendulumGrid, horizon: int, gamma: float
) -> np.ndarray:
    """The DP's values ``V_t`` on the grid, ``(horizon + 1, n_states)``; ``V_horizon = 0``.

    ``V_t(s) = max_u r(s, u) + gamma V_{t+1}(f(s, u))``: the best return of the steps
    ``t .. horizon - 1`` from ``s`` (the successors' values interpolated).
    """
    reward, index, weight = lookahead(task, grid, grid.states)
    values = np.zeros((horizon + 1, len(grid.states)))
    for t in range(horizon - 1, -1, -1):
        values[t] = backup(reward, index, weight, values[t + 1], gamma).max(axis=1)
    return values


def greedy_torques(
    task: PendulumTask, grid: PendulumGrid, v_next: np.ndarray, states: np.ndarray, gamma: float
) -> np.ndarray:
    """The greedy torques ``(n, 1)`` at exact states, one step ahead of the values ``v_next``."""
    q = backup(*lookahead(task, grid, states), v_next, gamma)
    return grid.torque[np.argmax(q, axis=1)][:, None]


def run_greedy(
    env_id: str, grid: PendulumGrid, values: np.ndarray, seeds: list[int], gamma: float
) -> tuple[np.ndarray, np.ndarray]:
    """The DP's time-dependent greedy policy run for one episode per seed.

    The episodes run in the ID's native vector env from its own reset; the policy reads the
    exact float64 state of each sub-env.

    Returns:
        ``(returns, predicted)``: the discounted returns and the DP's values ``V_0`` at the
        episodes' start states (interpolated).
    """
    venv = cast(ControlVectorEnv, make_batch_env(env_id, len(seeds)))
    try:
        venv.reset(seed=seeds)
        task = cast(PendulumTask, venv.task)
        assert venv.state is not None
        index, weight = interpolation(grid, venv.state)
        predicted = np.einsum("nk,nk->n", weight, values[0][index])
        returns, scale = np.zeros(len(seeds)), 1.0
        for t in range(len(values) - 1):
            assert venv.state is not None
            action = greedy_torques(task, grid, values[t + 1], venv.state, gamma)
            _, reward, terminated, truncated, _ = venv.step(action)
            returns += scale * reward  # the discount as ps_solvers.evaluation applies it
            scale *= gamma
        assert truncated.all() and not terminated.any()
        return returns, predicted
    finally:
        venv.close()


def pendulum_reference(env_id: str, cfg: Config) -> dict[str, float]:
    """The DP reference of a pendulum ID.

    Returns:
        ``one`` (the closed-loop mean return), ``se`` (its standard error) and
        ``dp_predicted`` (the DP's mean ``V_0`` at the same start states).
    """
    info = ps_envs.TASKS[env_id]
    task = PendulumTask(fixed_start=env_id == PENDULUM_FIXED)
    grid = pendulum_grid(task, cfg.theta_points, cfg.rate_points, cfg.torques)
    values = pendulum_values(task, grid, info.horizon, info.discount)
    n = 1 if info.deterministic else cfg.episodes
    seeds = list(range(cfg.first_seed, cfg.first_seed + n))
    returns, predicted = run_greedy(env_id, grid, values, seeds, info.discount)
    return {
        "one": float(returns.mean()),
        "se": float(returns.std(ddof=1) / math.sqrt(n)) if n > 1 else 0.0,
        "dp_predicted": float(predicted.mean()),
    }


# ---------------------------------------------------------------------------------------------
# Segway: LQR, then a local search over the linear policy's gain


SEGWAY_GAIN = (12.732396589502468, 2.195116456103091, 0.208548811095944)
"""The gain :func:`segway_reference` found (``python -m benchmarks.references``), whose return
is the committed segway reference; the tests check it is a local maximum."""
SEGWAY_Q = np.diag([3.0, 0.1, 0.1])
"""The segway's reward ``-x' Q x`` on the state after the step (off termination)."""


def segway_linearization(task: SegwayTask, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the env's step map about upright, by central differences of its integrator."""
    d = task.state_dim
    cols = []
    for k in range(d + 1):
        e = np.zeros(d + 1)
        e[k] = eps
        points = np.stack([e, -e])
        nxt = task.advance(points[:, :d], points[:, d])
        cols.append((nxt[0] - nxt[1]) / (2 * eps))
    jac = np.stack(cols, axis=1)
    return jac[:, :d], jac[:, d:]


def next_state_lqr(a: np.ndarray, b: np.ndarray, q: np.ndarray, gamma: float) -> np.ndarray:
    """The discounted LQR gain ``K`` (``u = -K x``) of a cost on the next state.

    It minimizes ``sum_t gamma^t x_{t+1}' Q x_{t+1}`` for ``x_{t+1} = A x_t + B u_t`` over an
    infinite horizon. The cost on the next state is the stage cost
    ``x' A'QA x + 2 x' A'QB u + u' B'QB u``; the discount enters as the system
    ``(sqrt(gamma) A, sqrt(gamma) B)``.
    """
    sa, sb = math.sqrt(gamma) * a, math.sqrt(gamma) * b
    qx, r, n = a.T @ q @ a, b.T @ q @ b, a.T @ q @ b
    p = scipy.linalg.solve_discrete_are(sa, sb, qx, r, s=n)
    return np.linalg.solve(r + sb.T @ p @ sb, sb.T @ p @ sa + n.T)


def segway_returns(thetas: np.ndarray, venv: gym.vector.VectorEnv | None = None) -> np.ndarray:
    """``(M, 2)``: discounted and undiscounted returns of the gains ``thetas`` (``(M, 3)``).

    The protocol's linear policy ``u = theta . s`` (one episode each: the task is
    deterministic, so these are its exact returns); ``venv``: a batch env of ``M`` sub-envs
    to reuse.
    """
    policy, gamma = default_policy(SEGWAY), ps_envs.TASKS[SEGWAY].discount
    thetas = np.atleast_2d(thetas)
    out = evaluate(SEGWAY if venv is None else venv, policy, thetas, gamma=gamma, seed=0)
    return np.stack([out.discounted, out.undiscounted], axis=1)


def segway_lqr_gain() -> np.ndarray:
    """The policy parameters ``-K`` of :func:`next_state_lqr` for the segway's linearization."""
    k = next_state_lqr(
        *segway_linearization(SegwayTask()), SEGWAY_Q, ps_envs.TASKS[SEGWAY].discount
    )
    return -k.ravel()


def segway_refine(theta: np.ndarray, maxiter: int, restarts: int = 2) -> np.ndarray:
    """A local maximum of the segway's discounted return near ``theta``.

    Nelder-Mead on the exact return, restarted ``restarts`` times from its result (a fresh
    simplex), then :func:`compass_polish`.
    """
    venv = make_batch_env(SEGWAY, 1)
    try:
        for _ in range(restarts + 1):
            theta = scipy.optimize.minimize(
                lambda w: -segway_returns(w, venv)[0, 0], theta, method="Nelder-Mead",
                options={"maxiter": maxiter, "xatol": 1e-7, "fatol": 1e-10},
            ).x  # fmt: skip
    finally:
        venv.close()
    return compass_polish(theta)


def compass_polish(theta: np.ndarray, step: float = 1e-3, floor: float = 1e-9) -> np.ndarray:
    """Compass search for a local maximum of the segway's discounted return from ``theta``.

    Moves to the best of ``theta +- step e_i`` while it improves the return, else halves the
    step, until the step is below ``floor``; the ``2 d`` trials run as one batch.
    """
    trials = np.concatenate([np.eye(len(theta)), -np.eye(len(theta))])
    venv = make_batch_env(SEGWAY, len(trials))
    try:
        best = segway_returns(theta)[0, 0]
        while step >= floor:
            candidates = theta + step * trials
            values = segway_returns(candidates, venv)[:, 0]
            i = int(np.argmax(values))
            if values[i] > best:
                theta, best = candidates[i], values[i]
            else:
                step /= 2
        return theta
    finally:
        venv.close()


def segway_reference(maxiter: int = 2000) -> dict[str, object]:
    """The best linear gain found from the LQR gain (:func:`segway_refine`), and its returns."""
    lqr = segway_lqr_gain()
    gain = segway_refine(lqr, maxiter)
    (one, undiscounted), (lqr_one, lqr_undiscounted) = segway_returns(np.stack([gain, lqr]))
    return {
        "one": float(one), "undiscounted": float(undiscounted), "gain": gain.tolist(),
        "lqr_gain": lqr.tolist(), "lqr_return": float(lqr_one),
        "lqr_undiscounted": float(lqr_undiscounted),
    }  # fmt: skip


# ---------------------------------------------------------------------------------------------
# Ship steering: open-loop turn programmes and the straight-line bound


def ship_straight_line_steps(task: ShipSteeringTask) -> int:
    """The fewest env steps in which any path from the start can touch the gate.

    A sub-step moves the ship by ``v dt``, so after ``n`` sub-steps it lies within ``n v dt``
    of the start; the gate is at the distance of the nearest point of its segment.
    """
    p = task.params
    start = task.start_state(np.zeros((1, 0)))[0, :2]
    (cx, cy), (dx, dy) = p.gate
    c, g = np.array([cx, cy]), np.array([dx - cx, dy - cy])
    s = np.clip((start - c) @ g / (g @ g), 0.0, 1.0)
    dist = float(np.linalg.norm(c + s * g - start))
    return math.ceil(math.ceil(dist / (p.speed * p.dt)) / p.n_substeps)


def ship_programmes(max_turn: float, horizon: int, phase: int, levels: int) -> np.ndarray:
    """Open-loop programmes ``(P, horizon)``: ``-w`` for k1 steps, ``+w`` for k2, then ``c``.

    k1, k2 in ``0..phase``, ``c`` one of ``levels`` rates from ``-w`` to ``w``; also mirrored
    (``+w`` first), so both turning directions are searched.
    """
    k1, k2, c = np.meshgrid(
        np.arange(phase + 1), np.arange(phase + 1), np.linspace(-1.0, 1.0, levels), indexing="ij"
    )
    k1, k2, c = k1.ravel()[:, None], k2.ravel()[:, None], c.ravel()[:, None]
    t = np.arange(horizon)[None]
    r = np.where(t < k1, -1.0, np.where(t < k1 + k2, 1.0, c))
    return max_turn * np.concatenate([r, -r])


def run_programmes(env_id: str, programmes: np.ndarray, gamma: float) -> np.ndarray:
    """Each open-loop programme (rates per step) run as one episode of the vector env.

    Returns:
        ``(P, 4)``: discounted return, undiscounted return, episode length, and 1 where the
        episode ended in the gate (terminated with the gate's reward), else 0.
    """
    venv = cast(ControlVectorEnv, make_batch_env(env_id, len(programmes)))
    gate_reward = cast(ShipSteeringTask, venv.task).params.reward_gate
    try:
        venv.reset(seed=0)
        out = np.zeros((len(programmes), 4))
        active, scale = np.ones(len(programmes), dtype=bool), 1.0
        for t in range(programmes.shape[1]):
            _, reward, terminated, truncated, _ = venv.step(programmes[:, t : t + 1])
            r = np.where(active, reward, 0.0)
            out[:, 0] += scale * r  # the discount as ps_solvers.evaluation applies it
            scale *= gamma
            out[:, 1] += r
            out[:, 2] += active
            out[:, 3] += active & terminated & (reward == gate_reward)
            active &= ~(terminated | truncated)
            if not active.any():
                break
        return out
    finally:
        venv.close()


def ship_reference(phase: int = 60, levels: int = 9) -> dict[str, object]:
    """The best programme of :func:`ship_programmes` and the straight-line bound."""
    info = ps_envs.TASKS[SHIP]
    task = ShipSteeringTask()
    w = float(cast(gym.spaces.Box, task.action_space).high[0])
    programmes = ship_programmes(w, info.horizon, phase, levels)
    out = run_programmes(SHIP, programmes, info.discount)
    best = int(np.argmax(np.where(out[:, 3] == 1, out[:, 0], -np.inf)))
    steps = ship_straight_line_steps(task)
    return {
        "one": float(out[best, 0]),
        "undiscounted": float(out[best, 1]),
        "steps": int(out[best, 2]),
        "programme": _runs(programmes[best] / w),
        "bound_steps": steps,
        "bound_undiscounted": -(steps - 1.0),
        "bound": discounted_sum(-np.ones(steps - 1), info.discount),
    }


def _runs(x: np.ndarray) -> list[tuple[float, int]]:
    """Run-length code of a programme (in units of the maximal rate): ``[(rate, steps), ...]``."""
    edges = np.flatnonzero(np.diff(x)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [len(x)]])
    return [(float(x[s]), int(e - s)) for s, e in zip(starts, ends, strict=True)]


# ---------------------------------------------------------------------------------------------
# Cart-pole: the supremum 0, and a policy that attains it


def cartpole_bang_bang(
    episodes: int, first_seed: int = 0, lead: float = 0.2, band: float = 0.1
) -> np.ndarray:
    """Discounted returns of a bang-bang rule, one episode per seed.

    With ``s = theta + lead * omega``: push right (action 2) if ``s > band``, left (0) if
    ``s < -band``, else not at all (1).
    """
    gamma = ps_envs.TASKS[CARTPOLE].discount
    venv = cast(ControlVectorEnv, make_batch_env(CARTPOLE, episodes))
    try:
        obs, _ = venv.reset(seed=list(range(first_seed, first_seed + episodes)))
        returns, scale = np.zeros(episodes), 1.0
        active = np.ones(episodes, dtype=bool)
        for _ in range(ps_envs.TASKS[CARTPOLE].horizon):
            s = obs[:, 0] + lead * obs[:, 1]
            obs, reward, terminated, truncated, _ = venv.step(
                np.where(s > band, 2, np.where(s < -band, 0, 1))
            )
            returns += np.where(active, scale * reward, 0.0)
            scale *= gamma
            active &= ~(terminated | truncated)
        return returns
    finally:
        venv.close()


def cartpole_reference(episodes: int) -> dict[str, float]:
    """0, the supremum, and the worst return of the bang-bang policy over ``episodes``."""
    return {"one": 0.0, "bang_bang_worst": float(cartpole_bang_bang(episodes).min())}


# ---------------------------------------------------------------------------------------------


def reference(env_id: str, cfg: Config) -> dict[str, object]:
    """The reference ``one`` of ``env_id`` and its by-products (see the module docstring)."""
    if env_id in (PENDULUM, PENDULUM_FIXED):
        return dict(pendulum_reference(env_id, cfg))
    if env_id == SEGWAY:
        return segway_reference()
    if env_id == SHIP:
        return ship_reference()
    if env_id == CARTPOLE:
        return dict(cartpole_reference(cfg.episodes))
    raise ValueError(f"no reference for {env_id!r}; known: {list(TASK_IDS)}")


def main(argv: Sequence[str] | None = None) -> dict[str, dict[str, object]]:
    """Prints (and returns) every task's zero and one, discounted, with their wall times."""
    cfg = tyro.cli(Config, args=argv)
    if cfg.coarse:
        cfg = dataclasses.replace(cfg, **COARSE)  # type: ignore[arg-type]
    out = {}
    for env_id in cfg.tasks:
        start = time.perf_counter()
        row = reference(env_id, cfg)
        mid = time.perf_counter()
        zero, zero_se = zero_return(env_id, cfg.zero_episodes)
        end = time.perf_counter()
        row.update(zero=zero, zero_se=zero_se)
        row.update(seconds=round(mid - start, 1), zero_seconds=round(end - mid, 1))
        print(f"{env_id}: {row}", flush=True)
        out[env_id] = row
    return out


if __name__ == "__main__":
    main()
