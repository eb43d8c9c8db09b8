"""Common random numbers are repeated seeds: sub-envs (and evaluate's rows) of one seed share.

The reference of a sub-env seeded ``s`` is the single env reset with ``seed=s``.
"""

import gymnasium as gym
import numpy as np
import pytest

import ps_envs
from ps_solvers.evaluation import evaluate, make_batch_env
from ps_solvers.protocol import default_policy

IDS = list(ps_envs.TASKS)
RANDOM = [i for i, t in ps_envs.TASKS.items() if not t.deterministic]  # random start (+ noise)
CARTPOLE = "ps_envs/CartPole-v0"
SEED = 11


def _native(env_id, n, **kwargs):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def _actions(env, rng, n):
    """``n`` random actions of ``env``'s single action space (bounded to [-2, 2] for the LQR)."""
    space = env.single_action_space
    if isinstance(space, gym.spaces.Discrete):
        return rng.integers(0, space.n, n)
    low, high = np.maximum(space.low, -2.0), np.minimum(space.high, 2.0)
    return rng.uniform(low, high, (n, *space.shape)).astype(space.dtype)


def _balance(state):
    """Cart-pole actions that keep the pole up (200 of 200 random starts survive 100 noisy steps):
    push toward ``theta + 0.15 omega`` beyond a dead band of 0.05 rad."""
    x = state[:, 0] + 0.15 * state[:, 1]
    return np.where(x > 0.05, 2, np.where(x < -0.05, 0, 1))


@pytest.mark.parametrize("env_id", IDS)
def test_equal_seeds_share_start_noise_and_return_for_a_whole_episode(env_id):
    seeds = [SEED] * 3 + [SEED + 1] * 3
    groups = np.array([0, 0, 0, 1, 1, 1])
    env = _native(env_id, 6, max_episode_steps=40)
    obs, _ = env.reset(seed=seeds)
    single = gym.make(env_id)
    for i in (0, 3):  # a sub-env seeded s starts where the single env reset with s does
        np.testing.assert_array_equal(obs[i], single.reset(seed=seeds[i])[0])
    if env_id in RANDOM:
        assert np.any(obs[0] != obs[3])  # the two seeds start apart
    rng = np.random.default_rng(0)
    returns, running = np.zeros(6), np.ones(6, dtype=bool)
    while running.any():
        obs, reward, term, trunc, _ = env.step(_actions(env, rng, 2)[groups])  # one per seed
        for members in (slice(0, 3), slice(3, 6)):
            if running[members].all():  # a step of the group's episode (its last one included)
                for x in (obs, reward, term, trunc):
                    assert (x[members] == x[members][:1]).all()
        returns += np.where(running, reward, 0.0)
        running &= ~(term | trunc)
    assert np.all(returns[:3] == returns[0]) and np.all(returns[3:] == returns[3])


def test_different_seeds_split_the_cartpole_noise_of_equal_starts():
    """The check above can fail: equal starts and actions, but each seed its own force noise."""
    env = _native(CARTPOLE, 3)
    obs, _ = env.reset(seed=[SEED, SEED + 1, SEED + 2], options={"state": [0.1, 0.0]})
    assert (obs == obs[:1]).all()
    for _ in range(3):
        obs, *_ = env.step(_balance(env.unwrapped.state))
    assert len({tuple(o) for o in obs}) == 3


def _returns_by_group(r, groups):
    return [
        set(zip(r.discounted[groups == g], r.lengths[groups == g], strict=True))
        for g in np.unique(groups)
    ]


@pytest.mark.parametrize("env_id", IDS)
def test_evaluate_rows_of_equal_seeds_share_on_native_envs(env_id):
    policy = default_policy(env_id)
    seeds = [7, 1, 3, 7, 10, 1, 3, 10]
    groups = np.unique(seeds, return_inverse=True)[1]
    per_group = np.random.default_rng(2).normal(0.0, 0.3, (4, policy.n_params))
    thetas = per_group[groups]
    r = evaluate(make_batch_env(env_id, 8), policy, thetas, gamma=0.97, seed=seeds)
    assert all(len(s) == 1 for s in _returns_by_group(r, groups))  # one outcome per seed
    if env_id in RANDOM:  # one parameter vector everywhere: seeds differ, as do lone episodes
        same = np.repeat(per_group[:1], 8, 0)
        shared = evaluate(make_batch_env(env_id, 8), policy, same, gamma=0.97, seed=seeds)
        outcomes = _returns_by_group(shared, groups)
        assert all(len(s) == 1 for s in outcomes) and len(set.union(*outcomes)) > 1
        alone = evaluate(make_batch_env(env_id, 8), policy, same, gamma=0.97, seed=1)
        assert len(set(zip(alone.discounted, alone.lengths, strict=True))) > 1


def test_evaluate_seeds_each_sub_env_of_a_sync_vector_env():
    """Gymnasium's Pendulum-v1: row i's episode is that of a lone sub-env seeded with seed[i]."""
    policy = default_policy("Pendulum-v1")
    theta = np.random.default_rng(3).normal(0.0, 0.5, (1, policy.n_params))
    seeds = [4, 4, 4, 2, 2, 2]
    r = evaluate(make_batch_env("Pendulum-v1", 6), policy, np.repeat(theta, 6, 0), seed=seeds)
    assert np.all(r.undiscounted[:3] == r.undiscounted[0])
    assert np.all(r.undiscounted[3:] == r.undiscounted[3])
    assert r.undiscounted[0] != r.undiscounted[3]
    for s, i in ((2, 3), (4, 0)):
        one = evaluate(make_batch_env("Pendulum-v1", 1), policy, theta, seed=[s])
        assert one.undiscounted[0] == r.undiscounted[i]
        env = gym.make("Pendulum-v1")  # the same episode by hand
        obs, _ = env.reset(seed=s)
        total, done = 0.0, False
        while not done:
            obs, reward, term, trunc, _ = env.step(policy.act(policy.weights(theta), obs[None])[0])
            total, done = total + reward, term or trunc
        assert total == pytest.approx(r.undiscounted[i], rel=1e-12)


@pytest.mark.parametrize(
    "seed", [[0] * 5, [0.0] * 6, np.zeros((6, 1), dtype=int), [True] * 6, [0, 1, 2, 3, 4, -1]]
)
def test_evaluate_refuses_a_seed_list_that_is_not_one_int_per_row(seed):
    policy = default_policy("Pendulum-v1")
    env = make_batch_env("Pendulum-v1", 6)
    with pytest.raises(ValueError, match=r"seed must be an int, None or 6 non-negative ints"):
        evaluate(env, policy, np.zeros((6, policy.n_params)), seed=seed)


def test_shared_randomness_is_not_a_reset_option():
    """Retired: repeated seeds give common random numbers."""
    for env in (_native(CARTPOLE, 2), gym.make(CARTPOLE)):
        with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['shared_randomness'\]"):
            env.reset(options={"shared_randomness": [0, 0]})
