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


@pytest.mark.parametrize("env_id", ["ps_envs/Pendulum-v0", "ps_envs/ShipSteering-v0"])
def test_fourier_features_are_the_float32_sums_in_dimension_order(env_id):
    """Feature c of a row is ``cos(((s_0 w_0c + s_1 w_1c) + ...) - offset_c)`` in float32, the
    terms added one dimension at a time (a loop over the features as the reference, on
    observations beyond the box, at its edges and signed zeros); float64 output is its cast."""
    features = default_policy(env_id).features
    low, high = np.array(features.low), np.array(features.high)
    rng = np.random.default_rng(5)
    obs = rng.uniform(low - 0.5 * (high - low), high + 0.5 * (high - low), (40, len(low)))
    obs = np.vstack([obs, low, high, -0.0 * low, np.zeros_like(low)]).astype(np.float32)
    scaled = features._scaled  # (k, F): pi c_j / span_j in float32
    offset = features._offset.reshape(-1)
    expected = np.empty((len(obs), features.n_features), dtype=np.float32)
    for c in range(features.n_features):
        angle = obs[:, 0] * scaled[0, c]
        for j in range(1, len(low)):
            angle = angle + obs[:, j] * scaled[j, c]
        expected[:, c] = np.cos(angle - offset[c])
    got = features(obs)
    assert got.dtype == np.float32 and got.flags.c_contiguous
    np.testing.assert_array_equal(got.view(np.uint32), expected.view(np.uint32))
    wide = features(obs, np.float64)
    assert wide.flags.c_contiguous
    np.testing.assert_array_equal(wide, expected.astype(np.float64))
