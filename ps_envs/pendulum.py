"""Pendulum swing-up with Gymnasium ``Pendulum-v1`` dynamics, random or hanging start."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ps_envs.checks import check_bool
from ps_envs.core import ControlEnv, ControlVectorEnv
from ps_envs.task import Task, uniform


@dataclass(frozen=True)
class PendulumParams:
    """Physical constants of Gymnasium's ``Pendulum-v1``."""

    g: float = 10.0  # m/s^2
    m: float = 1.0  # kg
    l: float = 1.0  # m  # noqa: E741
    dt: float = 0.05  # s
    max_torque: float = 2.0  # N m
    max_speed: float = 8.0  # rad/s


_START_HIGH = np.array([np.pi, 1.0])  # rad, rad/s: half-widths of the random start


class PendulumTask(Task):
    """Batched pendulum dynamics; state ``[theta, theta_dot]`` (theta not wrapped, 0 = upright)."""

    state_dim = 2
    angle_indices = (0,)
    render_fps = 30

    def __init__(self, fixed_start: bool = False, params: PendulumParams = PendulumParams()):
        self.fixed_start = check_bool("fixed_start", fixed_start)
        self.params = params
        high = np.array([1.0, 1.0, params.max_speed], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.action_space = spaces.Box(
            -params.max_torque, params.max_torque, shape=(1,), dtype=np.float32
        )

    @property
    def start_draws(self) -> int:
        """2 (theta, theta_dot), or 0 with ``fixed_start``."""
        return 0 if self.fixed_start else 2

    def start_state(self, u: np.ndarray) -> np.ndarray:
        """Hanging start ``[pi, 0]``, or ``uniform([-pi, -1], [pi, 1])`` as Gymnasium draws it."""
        if self.fixed_start:
            return np.tile([np.pi, 0.0], (len(u), 1))
        return uniform(u, -_START_HIGH, _START_HIGH)

    def transition(self, state, action, noise):
        """Gymnasium's ``Pendulum-v1`` step, batched (torque terms in the action's float32)."""
        p = self.params
        th, thdot = state[:, 0], state[:, 1]
        u = action[:, 0]  # float32, already clipped
        wrapped = np.mod(th + np.pi, 2 * np.pi) - np.pi  # Gymnasium's angle_normalize
        costs = wrapped**2 + 0.1 * thdot**2 + 0.001 * (u**2)
        newthdot = thdot + (3 * p.g / (2 * p.l) * np.sin(th) + 3.0 / (p.m * p.l**2) * u) * p.dt
        # np.clip's values (nonzero bounds) without its Python wrapper: a hot line
        np.minimum(np.maximum(newthdot, -p.max_speed, out=newthdot), p.max_speed, out=newthdot)
        new = np.empty_like(state)
        new[:, 0] = th + newthdot * p.dt
        new[:, 1] = newthdot
        return new, -costs, np.zeros(len(state), dtype=bool)

    def observe(self, state):
        """``[cos theta, sin theta, theta_dot]`` as float32 (computed in float64, then cast)."""
        th = state[:, 0]
        obs = np.empty((len(state), 3), dtype=np.float32)
        obs[:, 0] = np.cos(th)
        obs[:, 1] = np.sin(th)
        obs[:, 2] = state[:, 1]
        return obs

    def draw(self, state, size):
        """A rod from the pivot, pointing up at theta = 0."""
        from ps_envs.rendering import draw_pendulum

        return draw_pendulum(state, size)


class PendulumEnv(ControlEnv):
    """Pendulum swing-up (``ps_envs/Pendulum-v0``; ``ps_envs/PendulumFixed-v0`` hanging start).

    ## Description
    The inverted pendulum swing-up of Gymnasium's ``Pendulum-v1`` (same constants, dynamics,
    reward, observation and bounds). The pendulum must be swung up and held upright
    (theta = 0) with a limited torque.

    ## Action Space
    | Num | Action | Min | Max |
    |-----|--------|-----|-----|
    | 0   | torque u (N m), clipped to the bounds | -2.0 | 2.0 |

    ## Observation Space
    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0   | cos(theta)  | -1  | 1   | -    |
    | 1   | sin(theta)  | -1  | 1   | -    |
    | 2   | theta_dot   | -8  | 8   | rad/s |

    ## Rewards
    ``-(wrap(theta)^2 + 0.1 theta_dot^2 + 0.001 u^2)`` on the state before the step, in
    ``[-16.2736044, 0]``. Dynamics: ``theta_dot' = clip(theta_dot + (3 g / (2 l) sin(theta)
    + 3 / (m l^2) u) dt, -8, 8)``, ``theta' = theta + theta_dot' dt`` with g = 10, m = l = 1,
    dt = 0.05. As in Gymnasium the internal theta is not wrapped; the torque terms are computed
    in float32, the action's dtype.

    ## Starting State
    Random start (default): theta ~ U(-pi, pi), theta_dot ~ U(-1, 1), drawn as Gymnasium does
    (one ``uniform([-pi, -1], [pi, 1])`` call). ``fixed_start=True``: theta = pi, theta_dot = 0.
    ``reset(options={"state": [theta, theta_dot]})`` sets an exact state (theta wrapped).
    Sub-envs of a vector env reset with equal seeds share their start state.

    ## Episode End
    Never terminates; truncated after 200 steps by the registry's time limit.

    ## Arguments
    | Argument | Default | Meaning |
    |---|---|---|
    | ``render_mode`` | None | ``"human"`` or ``"rgb_array"`` (needs pygame-ce) |
    | ``fixed_start`` | False | start hanging down at rest instead of at random |

    ## Source
    Gymnasium ``Pendulum-v1``; a policy-search benchmark of the accelerated mirror descent study.

    ## Version History
    * v0: initial version.

    Example:
        >>> import gymnasium as gym, ps_envs
        >>> env = gym.make("ps_envs/PendulumFixed-v0")
        >>> env.reset(seed=0)[0]
        array([-1.0000000e+00,  1.2246469e-16,  0.0000000e+00], dtype=float32)
    """

    task_class = PendulumTask


class PendulumVectorEnv(ControlVectorEnv):
    """Native batched :class:`PendulumEnv` (``fixed_start=True`` for the hanging start)."""

    task_class = PendulumTask
