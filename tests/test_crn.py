"""Common random numbers: the vector envs' ``shared_randomness`` option, evaluate's equal seeds.

References are hand rollouts of ``task.initial_state`` / ``task.transition`` on a generator
seeded like the env's (``gymnasium.utils.seeding.np_random``), following the documented draws:
one start state per group, and per step ``task.draw_noise(rng, k)`` for the ``k`` slots (groups
sharing noise, or single sub-envs), row ``i`` for the slot with the ``i``-th lowest sub-env.
"""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding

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
def test_groups_share_start_noise_and_return_for_a_whole_episode(env_id):
    groups = np.array([0, 0, 0, 1, 1, 1])
    env = _native(env_id, 6, max_episode_steps=40)
    obs, _ = env.reset(seed=SEED, options={"shared_randomness": groups})
    task = env.unwrapped.task
    start = task.initial_state(seeding.np_random(SEED)[0], 2)[groups]
    np.testing.assert_array_equal(obs, task.observe(start))
    if env_id in RANDOM:
        assert np.any(obs[0] != obs[3])  # the two groups start apart
    rng = np.random.default_rng(0)
    returns, running = np.zeros(6), np.ones(6, dtype=bool)
    while running.any():
        obs, reward, term, trunc, _ = env.step(_actions(env, rng, 2)[groups])  # one per group
        for members in (slice(0, 3), slice(3, 6)):
            if running[members].all():  # a step of the group's episode (its last one included)
                for x in (obs, reward, term, trunc):
                    assert (x[members] == x[members][:1]).all()
        returns += np.where(running, reward, 0.0)
        running &= ~(term | trunc)
    assert np.all(returns[:3] == returns[0]) and np.all(returns[3:] == returns[3])


def test_without_groups_the_cartpole_noise_splits_equal_starts():
    """The check above can fail: equal starts and actions, but independent force noise."""
    env = _native(CARTPOLE, 3)
    env.reset(seed=SEED, options={"state": [0.1, 0.0]})
    obs = env.step(np.array([1, 1, 1]))[0]
    assert len(np.unique(obs[:, 1])) == 3


@pytest.mark.parametrize("env_id", IDS)
def test_no_option_draws_as_the_hand_reference(env_id):
    """Never sharing: ``initial_state(rng, n)``, then ``task.step(state, a, rng)`` (all rows)."""
    n, horizon = 5, 15
    env = _native(env_id, n, max_episode_steps=horizon)
    task, rng = env.unwrapped.task, seeding.np_random(SEED)[0]
    ref = task.initial_state(rng, n)
    np.testing.assert_array_equal(env.reset(seed=SEED)[0], task.observe(ref))
    steps, prev_done = np.zeros(n, dtype=int), np.zeros(n, dtype=bool)
    acts = np.random.default_rng(1)
    for _ in range(40):
        a = _actions(env, acts, n)
        obs, reward, term, trunc, _ = env.step(a)
        ref, r, t = task.step(ref, task.validate_action(a, n), rng)
        steps += 1
        tr = steps >= horizon
        if prev_done.any():  # NEXT_STEP: the finished sub-envs restart, reward 0
            ref[prev_done] = task.initial_state(rng, int(prev_done.sum()))
            r[prev_done], t[prev_done], tr[prev_done], steps[prev_done] = 0.0, False, False, 0
        for x, y in ((obs, task.observe(ref)), (reward, r), (term, t), (trunc, tr)):
            np.testing.assert_array_equal(x, y)
        prev_done = t | tr


def test_a_full_reset_without_the_option_forgets_the_groups():
    def run(env):
        out = [env.reset(seed=3)[0]]
        for a in np.random.default_rng(2).integers(0, 3, (30, 4)):
            out.append(env.step(a)[0])
        return out

    fresh, used = _native(CARTPOLE, 4), _native(CARTPOLE, 4)
    used.reset(seed=1, options={"shared_randomness": np.array([0, 0, 0, 0])})
    for _ in range(5):
        used.step(np.array([1, 1, 1, 1]))
    for x, y in zip(run(fresh), run(used), strict=True):
        np.testing.assert_array_equal(x, y)


def test_groups_of_distinct_ids_in_index_order_are_the_no_option_numbers():
    """``groups = arange``: every sub-env is a slot of its own, row i for sub-env i."""

    def run(options):
        env = _native(CARTPOLE, 4, max_episode_steps=10)
        out = [env.reset(seed=3, options=options)[0]]
        for a in np.random.default_rng(2).integers(0, 3, (30, 4)):
            out.append(env.step(a)[0])
        return out

    with_ids = run({"shared_randomness": np.array([-5, 0, 2, 9])})
    for x, y in zip(run(None), with_ids, strict=True):
        np.testing.assert_array_equal(x, y)


def test_disabled_mode_frozen_members_keep_their_group_noise():
    """Members act differently, so they fall at different steps and freeze; the running ones
    still see ``draw_noise(rng, 3)[slot]`` (groups ordered by their lowest sub-env: 7, 1, 4),
    both while one sub-env is frozen (its dynamics computed and discarded) and while more are
    (their dynamics skipped)."""
    groups = np.array([7, 1, 4] * 4)
    env = _native(CARTPOLE, 12, autoreset_mode="Disabled")
    env.reset(seed=4, options={"shared_randomness": groups})
    task, rng = env.unwrapped.task, seeding.np_random(4)[0]
    ref = task.initial_state(rng, 3)[np.arange(12) % 3]
    running, one, mixed = np.ones(12, dtype=bool), 0, 0
    for a in np.random.default_rng(2).integers(0, 3, (60, 12)):
        obs, _, term, trunc, _ = env.step(a)
        ref, _, ref_term = task.transition(ref, a, task.draw_noise(rng, 3)[np.arange(12) % 3])
        np.testing.assert_array_equal(obs[running], task.observe(ref)[running])
        np.testing.assert_array_equal(term[running], ref_term[running])
        one += (~running).sum() == 1  # frozen this step: one sub-env, below 1/8 of 12
        mixed += 2 <= (~running).sum() < 12  # enough frozen for the skip path (1/8 of 12)
        running &= ~(term | trunc)
    assert one >= 1 and mixed >= 2


def test_an_autoreset_member_leaves_its_group():
    """NEXT_STEP: sub-env 0 falls at step 1; at step 2 its transition is discarded (the group's
    noise is drawn, then its new start state); from step 3 on it is a slot of its own (row 0)
    and the two others keep sharing row 1."""
    env = _native(CARTPOLE, 3)
    state = np.array([[1.57, 5.0], [0.0, 0.0], [0.0, 0.0]])
    env.reset(seed=9, options={"state": state, "shared_randomness": np.array([0, 0, 0])})
    task, rng = env.unwrapped.task, seeding.np_random(9)[0]
    ref = state.copy()
    for t in range(1, 21):
        a = _balance(ref)
        slots = [0, 0, 0] if t <= 2 else [0, 1, 1]
        ref, _, ref_term = task.transition(ref, a, task.draw_noise(rng, max(slots) + 1)[slots])
        if t == 2:
            ref[0] = task.initial_state(rng, 1)[0]
            ref_term[0] = False
        obs, _, term, _, _ = env.step(a)
        np.testing.assert_array_equal(obs, task.observe(ref))
        assert term.tolist() == [t == 1, False, False]
    assert np.all(obs[1] == obs[2]) and np.all(obs[0] != obs[1])


def test_reset_mask_groups_are_local_and_an_unmasked_reset_leaves():
    env = _native(CARTPOLE, 4, autoreset_mode="Disabled")
    env.reset(seed=2, options={"shared_randomness": np.array([0, 0, 1, 1])})
    task, rng = env.unwrapped.task, seeding.np_random(2)[0]
    ref = task.initial_state(rng, 2)[[0, 0, 1, 1]]

    def steps(slots, k=3):
        nonlocal ref
        for _ in range(k):
            a = _balance(ref)
            ref = task.transition(ref, a, task.draw_noise(rng, max(slots) + 1)[slots])[0]
            np.testing.assert_array_equal(env.step(a)[0], task.observe(ref))

    steps([0, 0, 1, 1])
    # ids 1, 1 for sub-envs 0, 1 do not join sub-envs 2, 3 (group 1 of the first reset);
    # the unmasked entries (0, 5) are ignored
    mask = np.array([True, True, False, False])
    env.reset(options={"reset_mask": mask, "shared_randomness": np.array([1, 1, 0, 5])})
    ref[mask] = task.initial_state(rng, 1)[0]
    steps([0, 0, 1, 1])
    env.reset(options={"reset_mask": np.array([False, False, False, True])})  # leaves its group
    ref[3] = task.initial_state(rng, 1)[0]
    steps([0, 0, 1, 2])


def test_given_states_with_groups_share_only_the_noise():
    env = _native(CARTPOLE, 4)
    state = np.array([[0.1, 0.0], [0.2, 0.0], [0.1, 0.0], [0.2, 0.0]])
    env.reset(seed=5, options={"state": state, "shared_randomness": np.array([3, 8, 3, 8])})
    task, rng = env.unwrapped.task, seeding.np_random(5)[0]  # no start-state draws
    ref = state.copy()
    for _ in range(5):
        a = _balance(ref)
        ref = task.transition(ref, a, task.draw_noise(rng, 2)[[0, 1, 0, 1]])[0]
        obs = env.step(a)[0]
        np.testing.assert_array_equal(obs, task.observe(ref))
    assert np.all(obs[0] == obs[2]) and np.all(obs[1] == obs[3]) and np.all(obs[0] != obs[1])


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
    "groups", [np.zeros(5, dtype=int), np.zeros(6), np.zeros((6, 1), dtype=int), [True] * 6]
)
def test_bad_groups_are_refused(groups):
    env = _native(CARTPOLE, 6)
    with pytest.raises(ValueError, match=r"options\['shared_randomness'\] must be an integer"):
        env.reset(options={"shared_randomness": groups})


@pytest.mark.parametrize(
    "seed", [[0] * 5, [0.0] * 6, np.zeros((6, 1), dtype=int), [True] * 6, [0, 1, 2, 3, 4, -1]]
)
def test_evaluate_refuses_a_seed_list_that_is_not_one_int_per_row(seed):
    policy = default_policy("Pendulum-v1")
    env = make_batch_env("Pendulum-v1", 6)
    with pytest.raises(ValueError, match=r"seed must be an int, None or 6 non-negative ints"):
        evaluate(env, policy, np.zeros((6, policy.n_params)), seed=seed)


def test_unknown_option_error_lists_shared_randomness_and_single_env_refuses_it():
    with pytest.raises(ValueError, match="shared_randomness"):
        _native(CARTPOLE, 2).reset(options={"share": [0, 0]})
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['shared_randomness'\]"):
        gym.make(CARTPOLE).reset(options={"shared_randomness": [0]})


def test_a_grouped_reset_draws_one_start_state_per_group():
    """The generator after the reset is the seeded one advanced by ``initial_state(rng, k)``."""
    env = _native("ps_envs/Pendulum-v0", 4)
    env.reset(seed=6, options={"shared_randomness": np.array([0, 1, 0, 1])})
    rng = seeding.np_random(6)[0]
    env.unwrapped.task.initial_state(rng, 2)
    assert env.unwrapped.np_random.random() == rng.random()
