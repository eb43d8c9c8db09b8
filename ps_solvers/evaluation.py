"""Run exactly one episode per parameter vector, all in one Gymnasium vector env."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from ps_envs.core import native_vector_class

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

    The ID's native batched env when its ``vector_entry_point`` is a
    :class:`ps_envs.core.ControlVectorEnv`, made with ``autoreset_mode="Disabled"``: finished
    sub-envs are then frozen and cost nothing. Any other ID gets a ``SyncVectorEnv`` of
    ``gymnasium.make`` (e.g. Gymnasium's own ``Pendulum-v1`` and ``CartPole-v1``), whose
    sub-envs each have their own generator and take one seed each; it keeps its default
    ``NEXT_STEP`` mode (Gymnasium's ``DISABLED`` mode refuses to step a finished sub-env), and
    :func:`evaluate` ignores the steps after an episode's end. ``autoreset_mode`` in ``kwargs``
    overrides the native env's mode.

    Raises:
        gymnasium.error.Error: if ``env_id`` is not registered.
    """
    if not _native(env_id):
        return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="sync", **kwargs)
    kwargs = {"autoreset_mode": AutoresetMode.DISABLED, **kwargs}
    return gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )


def _native(env_id: str) -> bool:
    """Whether the ``vector_entry_point`` of ``env_id`` is a :class:`ControlVectorEnv`."""
    return native_vector_class(env_id) is not None


class _Actor:
    """Actions for a batch; once fewer than half the episodes run, only for the running ones.

    (Finished sub-envs keep getting their last, valid action; their steps are ignored.)
    """

    def __init__(self, policy: Any, weights: np.ndarray):
        self.policy, self.weights = policy, weights
        self.rows: np.ndarray | None = None
        self.sub_weights: np.ndarray | None = None
        self.actions: np.ndarray | None = None

    def __call__(self, obs: np.ndarray, active: np.ndarray, n_active: int) -> np.ndarray:
        """Actions for ``obs``; ``n_active`` is the number of True entries of ``active``."""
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
    seed: int | Sequence[int] | None = None,
    max_steps: int | None = None,
) -> EpisodeReturns:
    """Runs one episode per row of ``thetas``, all in one vector env, and returns the returns.

    An episode ends at termination or truncation; a diverged one (non-finite action or return)
    ends at once with both returns ``-inf``. Details: docs/solvers.md ("The runner").

    Args:
        env: A Gymnasium ID (a batch env is made and closed here) or a vector env with
            ``num_envs == len(thetas)`` (reset here).
        policy: An object with ``weights(thetas)`` and ``act(weights, obs)``
            (:mod:`ps_solvers.policies`).
        thetas: Parameter vectors, shape ``(M, n_params)``.
        gamma: Discount factor in ``[0, 1]``.
        seed: Seed of the batch reset: an int or None (the vector env's own rule), or one
            non-negative int per row of ``thetas``, the seed of its sub-env (the env must take
            a list of seeds in ``reset``, as ``SyncVectorEnv`` does). Rows with equal seeds
            share their start state and step noise (common random numbers).
        max_steps: Optional cap on the number of batch steps.

    Returns:
        Discounted and undiscounted returns and lengths, each of shape ``(M,)``.

    Raises:
        ValueError: If the batch size does not match, ``gamma`` is outside ``[0, 1]`` or a
            list ``seed`` is not one non-negative int per row.

    Example:
        >>> import numpy as np, ps_envs
        >>> from ps_solvers.protocol import default_policy
        >>> policy = default_policy("ps_envs/LQR3-v0")
        >>> out = evaluate("ps_envs/LQR3-v0", policy, np.zeros((4, 9)), gamma=0.9, seed=0)
        >>> out.discounted.shape, out.lengths.tolist()
        ((4,), [50, 50, 50, 50])
    """
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    weights = policy.weights(thetas)
    m = len(weights)
    seeds = _check_seed(seed, m)
    venv = make_batch_env(env, m) if isinstance(env, str) else env
    try:
        if venv.num_envs != m:
            raise ValueError(f"the vector env has {venv.num_envs} sub-envs but got {m} parameters")
        return _episodes(venv, _Actor(policy, weights), gamma, seeds, max_steps)
    finally:
        if isinstance(env, str):
            venv.close()


def _check_seed(seed: Any, m: int) -> int | list[int] | None:
    """``seed`` as an int, None or a list of ``m`` non-negative ints (Python ints).

    Raises:
        ValueError: if a sequence ``seed`` is not ``m`` non-negative integers.
    """
    if seed is None or isinstance(seed, (int, np.integer)):
        return None if seed is None else int(seed)
    values = np.asarray(seed)
    if values.shape != (m,) or values.dtype.kind not in "iu" or (values < 0).any():
        raise ValueError(
            f"seed must be an int, None or {m} non-negative ints (one per parameter vector), "
            f"got {seed!r}"
        )
    return values.tolist()  # Python ints


def _reset(venv: gym.vector.VectorEnv, seed: int | list[int] | None) -> np.ndarray:
    """The batch reset of :func:`evaluate`."""
    # Gymnasium's vector envs take one seed per sub-env (VectorEnv's stub says int)
    return venv.reset(seed=seed)[0]  # type: ignore[arg-type]


def _episodes(
    venv: gym.vector.VectorEnv,
    actor: _Actor,
    gamma: float,
    seed: int | list[int] | None,
    max_steps: int | None,
) -> EpisodeReturns:
    """The batch loop of :func:`evaluate`: reset, then step until every episode has ended."""
    m = venv.num_envs
    obs = _reset(venv, seed)
    disc, undisc = np.zeros(m), np.zeros(m)
    lengths = np.zeros(m, dtype=np.int64)
    active = np.ones(m, dtype=bool)
    diverged = np.zeros(m, dtype=bool)
    n_active, scale, t = m, 1.0, 0  # counts: count_nonzero is cheaper than .any() and .all()
    with np.errstate(over="ignore", invalid="ignore"):
        while n_active and (max_steps is None or t < max_steps):
            actions = actor(obs, active, n_active)
            if np.count_nonzero(np.isfinite(actions)) < actions.size:
                # a diverged policy: its episode ends here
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
            n_active = int(np.count_nonzero(active))
            scale *= gamma
            t += 1
    diverged |= np.isnan(disc) | np.isnan(undisc)
    disc[diverged] = undisc[diverged] = -np.inf
    return EpisodeReturns(disc, undisc, lengths)
