"""A policy's output for one row is the same in every batch (no batch-shaped rounding)."""

import gymnasium as gym
import numpy as np
import pytest

import ps_envs
from ps_solvers.protocol import default_policy


@pytest.mark.parametrize("env_id", sorted(ps_envs.TASKS))
def test_one_row_equals_the_same_row_in_batches_of_every_size(env_id):
    env = gym.make(env_id)
    policy = default_policy(env_id, env)
    rng = np.random.default_rng(3)
    env.observation_space.seed(3)
    n = 60
    weights = policy.weights(rng.normal(size=(n, policy.n_params)))
    obs = np.stack([env.observation_space.sample() for _ in range(n)])
    obs = np.clip(obs, -50.0, 50.0).astype(np.float32)  # unbounded boxes: finite samples
    alone = [policy.act(weights[i : i + 1], obs[i : i + 1])[0] for i in range(n)]
    features = [policy.features(obs[i : i + 1])[0] for i in range(n)]
    for size in (2, 3, 7, 10, 60):
        for start in range(0, n - size + 1, size):
            rows = slice(start, start + size)
            batch = policy.act(weights[rows], obs[rows])
            assert all(np.array_equal(batch[j], alone[start + j]) for j in range(size)), size
            phi = policy.features(obs[rows])
            assert all(np.array_equal(phi[j], features[start + j]) for j in range(size)), size
