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

Policy classes beside the source's (an extension of ours, :func:`policy_for`): ``"fourier"``
is the table above; ``"rbf"`` is a linear (argmax) policy over
:class:`~ps_solvers.policies.RBFFeatures` (3 centres per dimension and a constant) and
``"mlp"`` a tanh network with 8 hidden units
(:class:`~ps_solvers.policies.MLPPolicy`), both over the task's box: the Fourier box above, for
the segway ``alpha`` in [-pi/2, pi/2] (beyond it the episode ends), ``omega_p`` in [-10, 10] and
``omega_r`` in [-20, 20] rad/s (a choice: a good linear controller stays inside), for other IDs
the observation bounds if finite.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import ps_envs
from ps_solvers.policies import (
    DiscretePolicy,
    FourierFeatures,
    IdentityFeatures,
    LinearPolicy,
    MLPPolicy,
    RBFFeatures,
)

__all__ = [
    "EPISODES_PER_ITERATION",
    "ITERATIONS_PER_EPOCH",
    "POLICIES",
    "default_discount",
    "default_policy",
    "policy_for",
]

POLICIES = ("fourier", "rbf", "mlp")
"""The policy classes :func:`policy_for` builds; ``"fourier"`` is the source's (the default)."""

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


_SEGWAY_BOX = ((-_PI / 2, -10.0, -20.0), (_PI / 2, 10.0, 20.0))


def default_discount(env_id: str) -> float:
    """The protocol's discount for ``env_id``: its :func:`ps_envs.task_info` one, else 1.0."""
    info = ps_envs.task_info(env_id)
    return 1.0 if info is None else info.discount


def _spaces(env_id: str, env: gym.Env | None) -> tuple[spaces.Box, spaces.Space]:
    """The observation and action spaces of ``env`` (made and closed if None).

    Raises:
        ValueError: an observation space that is not a 1-d ``Box``.
    """
    probe = gym.make(env_id) if env is None else env
    try:
        obs_space, act_space = probe.observation_space, probe.action_space
    finally:
        if env is None:
            probe.close()
    if not (isinstance(obs_space, spaces.Box) and len(obs_space.shape) == 1):
        raise ValueError(f"{env_id}: need a 1-d Box observation space, got {obs_space}")
    return obs_space, act_space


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
    obs_space, act_space = _spaces(env_id, env)
    identity = IdentityFeatures(obs_space.shape[0])
    if isinstance(act_space, spaces.Discrete):
        return DiscretePolicy(identity, int(act_space.n))
    if isinstance(act_space, spaces.Box) and len(act_space.shape) == 1:
        return LinearPolicy(identity, act_space.shape[0])
    raise ValueError(f"{env_id}: need a 1-d Box or Discrete action space, got {act_space}")


def _feature_box(env_id: str, obs_space: spaces.Box) -> tuple[tuple[float, ...], ...]:
    """The box the RBF and MLP policies read ``env_id``'s observations over (module docstring).

    Raises:
        ValueError: an ID outside the table whose observation bounds are not all finite.
    """
    if env_id in _FOURIER:
        features = _FOURIER[env_id][0]
        return features.low, features.high
    if env_id == "ps_envs/Segway-v0":
        return _SEGWAY_BOX
    low, high = obs_space.low.astype(float), obs_space.high.astype(float)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ValueError(
            f"{env_id}: the rbf and mlp policies need a box for the observations and its "
            f"bounds are not finite ({obs_space}); they are defined on the pendulums, "
            "cart-pole, ship steering, segway and IDs with finite bounds; pass a policy object"
        )
    return tuple(low), tuple(high)


def policy_for(env_id: str, kind: str = "fourier", env: gym.Env | None = None) -> Any:
    """The policy of class ``kind`` (one of :data:`POLICIES`) for ``env_id``.

    ``"fourier"`` is :func:`default_policy`; ``"rbf"`` and ``"mlp"`` are ours (module docstring),
    with as many outputs as the action space has dimensions (discrete: actions, by argmax).

    Raises:
        ValueError: an unknown ``kind`` (the allowed ones listed), spaces :func:`default_policy`
            refuses, or an observation box the RBF and MLP policies cannot read.
    """
    if kind not in POLICIES:
        raise ValueError(f"unknown policy {kind!r}; allowed: {', '.join(POLICIES)}")
    if kind == "fourier":
        return default_policy(env_id, env)
    obs_space, act_space = _spaces(env_id, env)
    discrete = isinstance(act_space, spaces.Discrete)
    if isinstance(act_space, spaces.Discrete):
        n_out = int(act_space.n)
    elif isinstance(act_space, spaces.Box) and len(act_space.shape) == 1:
        n_out = act_space.shape[0]
    else:
        raise ValueError(f"{env_id}: need a 1-d Box or Discrete action space, got {act_space}")
    low, high = _feature_box(env_id, obs_space)
    if kind == "mlp":
        return MLPPolicy(low, high, hidden=8, n_out=n_out, discrete=discrete)
    features = RBFFeatures(low, high, per_dim=3)
    return DiscretePolicy(features, n_out) if discrete else LinearPolicy(features, n_out)
