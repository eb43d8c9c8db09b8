"""Run exactly one episode per parameter vector, all in one Gymnasium vector env."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from ps_envs.core import ControlVectorEnv, draws_step_noise, group_ids

__all__ = ["EpisodeReturns", "evaluate", "make_batch_env"]


@dataclass(frozen=True)
class EpisodeReturns:
    """Outcome of one episode per parameter vector (arrays of shape ``(M,)``)."""

    discounted: np.ndarray
    """``sum_t gamma^t r_t`` (float64)."""
    undiscounted: np.ndarray
    """``sum_t r_t`` (float64)."""
    lengths: np.ndarray
    """Number of steps until termination or truncation (int64)."""


def make_batch_env(env_id: str, num_envs: int, **kwargs: Any) -> gym.vector.VectorEnv:
    """A vector env of ``num_envs`` copies of ``env_id``, for one episode per sub-env.

    The ID's native batched env when it registers a ``vector_entry_point``, otherwise a
    ``SyncVectorEnv`` of ``gymnasium.make`` (e.g. Gymnasium's own ``Pendulum-v1``). A native env
    whose steps draw no noise is made with ``autoreset_mode="Disabled"``: finished sub-envs are
    then frozen and cost nothing (:class:`ps_envs.core.ControlVectorEnv`). With step noise (the
    cart-pole's force) the default ``NEXT_STEP`` mode is kept: its resets draw from the same
    generator as the noise, so freezing would change the noise of the running episodes.
    ``autoreset_mode`` in ``kwargs`` overrides the choice.

    Raises:
        gymnasium.error.Error: if ``env_id`` is not registered.
    """
    spec = gym.spec(env_id)
    if spec.vector_entry_point is None:
        return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="sync", **kwargs)
    if "autoreset_mode" not in kwargs and draws_step_noise(env_id, **kwargs) is False:
        kwargs = {**kwargs, "autoreset_mode": AutoresetMode.DISABLED}
    return gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )


class _Actor:
    """Actions for a batch; once fewer than half the episodes run, only for the running ones.

    (Finished sub-envs keep getting their last, valid action; their steps are ignored.)
    """

    def __init__(self, policy: Any, weights: np.ndarray):
        self.policy, self.weights = policy, weights
        self.rows: np.ndarray | None = None
        self.sub_weights: np.ndarray | None = None
        self.actions: np.ndarray | None = None

    def __call__(self, obs: np.ndarray, active: np.ndarray) -> np.ndarray:
        n_active = int(np.count_nonzero(active))
        if self.actions is None or 2 * n_active >= len(active):
            self.actions = self.policy.act(self.weights, obs)
            return self.actions
        if self.rows is None or len(self.rows) != n_active:
            self.rows = np.flatnonzero(active)
            self.sub_weights = self.weights[self.rows]
        self.actions[self.rows] = self.policy.act(self.sub_weights, obs[self.rows])
        return self.actions


def evaluate(
    env: str | gym.vector.VectorEnv,
    policy: Any,
    thetas: np.ndarray,
    *,
    gamma: float = 1.0,
    seed: int | None = None,
    max_steps: int | None = None,
    shared_randomness: np.ndarray | None = None,
) -> EpisodeReturns:
    """Runs one episode per row of ``thetas`` in a single batch and returns the returns.

    Episodes end at termination or truncation; steps after a sub-env's episode ended (autoresets)
    are ignored. Works with any autoreset mode. A diverged episode (its policy outputs a
    non-finite action, e.g. from an overflowing unstable LQR state, or its return becomes NaN)
    ends at once with both returns ``-inf``; the env gets a zero action in its place.

    Args:
        env: a Gymnasium ID (a batch env is made and closed here) or a vector env with
            ``num_envs == len(thetas)`` (reused; it is reset here).
        policy: an object with ``weights(thetas)`` and ``act(weights, obs)``
            (see :mod:`ps_solvers.policies`).
        thetas: ``(M, n_params)`` parameter vectors.
        gamma: discount factor in ``[0, 1]``.
        seed: seed for the batch reset (sub-env ``i`` of a ``SyncVectorEnv`` gets ``seed + i``,
            unless ``shared_randomness`` is given).
        max_steps: optional safety cap on the number of batch steps (for envs with no time limit).
        shared_randomness: common random numbers: an integer array of shape ``(M,)``, a group
            id per row of ``thetas`` (any integers). Episodes of one group get the same start
            state and step noise; groups draw independently. A native env
            (:class:`ps_envs.core.ControlVectorEnv`, also inside wrappers) is reset with
            ``options={"shared_randomness": groups}`` (see its docstring); any other vector env
            with a list of seeds, one per group drawn by ``np.random.default_rng(seed)
            .integers(2**31 - 1, size=k)`` for the ``k`` ids in increasing order and repeated
            for its members (it must accept a list of seeds, as ``SyncVectorEnv`` and
            ``AsyncVectorEnv`` do; its sub-envs must draw only from their own seeded
            generators). None (default): every episode draws on its own, as without the
            argument.

    Returns:
        Discounted and undiscounted returns and lengths, each of shape ``(M,)``.

    Raises:
        ValueError: if the batch size does not match, ``gamma`` is outside ``[0, 1]`` or
            ``shared_randomness`` is not an integer array of shape ``(M,)``.
    """
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    weights = policy.weights(thetas)
    m = len(weights)
    groups = (
        None
        if shared_randomness is None
        else group_ids(shared_randomness, m, "shared_randomness", "parameter vector")
    )
    venv = make_batch_env(env, m) if isinstance(env, str) else env
    try:
        if venv.num_envs != m:
            raise ValueError(f"the vector env has {venv.num_envs} sub-envs but got {m} parameters")
        return _episodes(venv, _Actor(policy, weights), gamma, seed, max_steps, groups)
    finally:
        if isinstance(env, str):
            venv.close()


def _reset(venv: gym.vector.VectorEnv, seed: int | None, groups: np.ndarray | None) -> np.ndarray:
    """The batch reset of :func:`evaluate`, sharing randomness within ``groups`` if given."""
    if groups is None:
        return venv.reset(seed=seed)[0]
    if isinstance(venv.unwrapped, ControlVectorEnv):
        return venv.reset(seed=seed, options={"shared_randomness": groups})[0]
    _, inverse = np.unique(groups, return_inverse=True)
    group_seeds = np.random.default_rng(seed).integers(2**31 - 1, size=int(inverse.max()) + 1)
    seeds = [int(s) for s in group_seeds[inverse.reshape(-1)]]
    # SyncVectorEnv and AsyncVectorEnv take one seed per sub-env (VectorEnv's stub says int)
    return venv.reset(seed=seeds)[0]  # type: ignore[arg-type]


def _episodes(
    venv: gym.vector.VectorEnv,
    actor: _Actor,
    gamma: float,
    seed: int | None,
    max_steps: int | None,
    groups: np.ndarray | None = None,
) -> EpisodeReturns:
    """The batch loop of :func:`evaluate`: reset, then step until every episode has ended."""
    m = venv.num_envs
    obs = _reset(venv, seed, groups)
    disc, undisc = np.zeros(m), np.zeros(m)
    lengths = np.zeros(m, dtype=np.int64)
    active = np.ones(m, dtype=bool)
    diverged = np.zeros(m, dtype=bool)
    scale, t = 1.0, 0
    with np.errstate(over="ignore", invalid="ignore"):
        while active.any() and (max_steps is None or t < max_steps):
            actions = actor(obs, active)
            if not np.isfinite(actions).all():  # a diverged policy: its episode ends here
                bad = ~np.isfinite(actions.reshape(m, -1)).all(axis=1)
                diverged |= bad & active
                active &= ~bad
                actions[bad] = 0
            obs, reward, terminated, truncated, _ = venv.step(actions)
            r = np.where(active, reward, 0.0)
            undisc += r
            disc += scale * r
            lengths += active
            active &= ~(np.asarray(terminated) | np.asarray(truncated))
            scale *= gamma
            t += 1
    diverged |= np.isnan(disc) | np.isnan(undisc)
    disc[diverged] = undisc[diverged] = -np.inf
    return EpisodeReturns(disc, undisc, lengths)
