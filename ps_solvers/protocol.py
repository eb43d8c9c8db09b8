"""The experimental protocol's default policy and discount per task.

| task | features over (box) | policy, parameters |
|---|---|---|
| Pendulum(Fixed) | Fourier order 2, [cos, sin, theta_dot] in [-1, 1]^2 x [-8, 8] | linear, 27 |
| CartPole | Fourier order 2, [theta, omega] in [-pi/2, pi/2] x [-pi, pi] | argmax of 3, 27 |
| ShipSteering | Fourier 2, [x, y, theta, dtheta] in [0, 150]^2 x [-pi, pi] x [-pi/12, pi/12] | 81 |
| Segway | identity, [alpha, omega_p, omega_r] | linear torque, 3 |
| LQR (dimension d) | identity, the state | linear ``u = W x``, d^2 |

The feature boxes are the observation bounds where those are finite; for the cart-pole, theta is
the non-terminal range and omega's box is a choice (|omega| > pi still gets features, only the
basis is no longer monotone there). For IDs outside this table, :func:`default_policy` builds a
linear policy over the raw observation (argmax over the actions for ``Discrete`` action spaces).
Discounts come from :func:`ps_envs.task_info` (1.0 for other IDs).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import ps_envs
from ps_solvers.policies import DiscretePolicy, FourierFeatures, IdentityFeatures, LinearPolicy

__all__ = ["EPISODES_PER_ITERATION", "ITERATIONS_PER_EPOCH", "default_discount", "default_policy"]

ITERATIONS_PER_EPOCH = 2
"""Solver updates per epoch in the source's protocol (the one home of this constant)."""
EPISODES_PER_ITERATION = 100
"""Episodes (= sampled parameter vectors) per update, and per evaluation, in the protocol."""

_PI = float(np.pi)
_PENDULUM = FourierFeatures((-1.0, -1.0, -8.0), (1.0, 1.0, 8.0), 2)
_FOURIER: dict[str, tuple[FourierFeatures, bool]] = {
    "ps_envs/Pendulum-v0": (_PENDULUM, False),
    "ps_envs/PendulumFixed-v0": (_PENDULUM, False),
    "ps_envs/CartPole-v0": (FourierFeatures((-_PI / 2, -_PI), (_PI / 2, _PI), 2), True),
    "ps_envs/ShipSteering-v0": (
        FourierFeatures((0.0, 0.0, -_PI, -_PI / 12), (150.0, 150.0, _PI, _PI / 12), 2),
        False,
    ),
}


def default_discount(env_id: str) -> float:
    """The protocol's discount for ``env_id``: its :func:`ps_envs.task_info` one, else 1.0."""
    info = ps_envs.task_info(env_id)
    return 1.0 if info is None else info.discount


def default_policy(env_id: str, env: gym.Env | None = None) -> LinearPolicy:
    """The protocol's policy for ``env_id`` (see the module table).

    Args:
        env_id: a registered Gymnasium ID.
        env: an instance of that env, to read its spaces (made with ``gymnasium.make`` if None).

    Raises:
        ValueError: if the observation space is not a 1-d ``Box`` or the action space is neither
            a 1-d ``Box`` nor ``Discrete``.
    """
    if env_id in _FOURIER:
        features, discrete = _FOURIER[env_id]
        return DiscretePolicy(features, 3) if discrete else LinearPolicy(features, 1)
    probe = gym.make(env_id) if env is None else env
    try:
        obs_space, act_space = probe.observation_space, probe.action_space
    finally:
        if env is None:
            probe.close()
    if not (isinstance(obs_space, spaces.Box) and len(obs_space.shape) == 1):
        raise ValueError(f"{env_id}: need a 1-d Box observation space, got {obs_space}")
    identity = IdentityFeatures(obs_space.shape[0])
    if isinstance(act_space, spaces.Discrete):
        return DiscretePolicy(identity, int(act_space.n))
    if isinstance(act_space, spaces.Box) and len(act_space.shape) == 1:
        return LinearPolicy(identity, act_space.shape[0])
    raise ValueError(f"{env_id}: need a 1-d Box or Discrete action space, got {act_space}")
