"""Native vector envs seed and draw like ``gymnasium.vector.SyncVectorEnv`` over single envs.

The reference is ``gym.make_vec(id, n, vectorization_mode="sync")``: the single envs (in
Gymnasium's TimeLimit, OrderEnforcing and env-checker wrappers) seeded ``s + i``, stepped one by
one. The native env must return the same bits.
"""

import copy
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode

import ps_envs  # noqa: F401  (registers the IDs)
from ps_envs.seeding import PCG64Batch, np_randoms
from ps_envs.streams import NOISE_BLOCK, READ_AHEAD

IDS = sorted(k for k in gym.registry if k.startswith("ps_envs/"))
MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]


def _pair(env_id, n, mode):
    native = gym.make_vec(env_id, n, autoreset_mode=mode)
    sync = gym.make_vec(
        env_id, n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}
    )
    return native, sync


def _random_actions(env, rng):
    space = env.single_action_space
    if isinstance(space, gym.spaces.Discrete):
        return rng.integers(space.start, space.start + space.n, env.num_envs)
    low, high = np.maximum(space.low, -2.0), np.minimum(space.high, 2.0)  # LQR: unbounded
    return rng.uniform(low, high, (env.num_envs, *space.shape)).astype(space.dtype)


def _assert_same(a, b):
    for x, y in zip(a[:-1], b[:-1], strict=True):
        assert x.dtype == y.dtype
        np.testing.assert_array_equal(x, y)
    info_a, info_b = a[-1], b[-1]
    assert ("_final_obs" in info_a) == ("_final_obs" in info_b)
    if "_final_obs" in info_a:
        np.testing.assert_array_equal(info_a["_final_obs"], info_b["_final_obs"])
        for i in np.flatnonzero(info_a["_final_obs"]):
            np.testing.assert_array_equal(info_a["final_obs"][i], info_b["final_obs"][i])


@pytest.mark.slow
@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.value)
@pytest.mark.parametrize("env_id", IDS)
def test_native_equals_sync_bit_for_bit(env_id, mode):
    """Random actions over several episodes, with partial resets (reset_mask) along the way.

    In DISABLED mode the finished sub-envs are reset by mask (as SyncVectorEnv requires); in the
    other modes a random mask resets some sub-envs now and then, with and without seeds.
    """
    n = 5
    native, sync = _pair(env_id, n, mode)
    rng = np.random.default_rng(0)
    _assert_same(native.reset(seed=3), sync.reset(seed=3))
    horizon = native.unwrapped.max_episode_steps
    episodes_done = 0
    for t in range(2 * horizon + 20):
        actions = _random_actions(native, rng)
        out = native.step(actions)
        _assert_same(out, sync.step(actions))
        done = out[2] | out[3]
        episodes_done += int(done.sum())
        if mode is AutoresetMode.DISABLED and done.any():
            _assert_same(
                native.reset(options={"reset_mask": done}),
                sync.reset(options={"reset_mask": done.copy()}),
            )
        elif mode is not AutoresetMode.DISABLED and t % (horizon + 13) == horizon // 2:
            mask = rng.random(n) < 0.5
            mask[0] = True
            seed = [int(s) for s in rng.integers(0, 100, n)] if t % 2 else None
            _assert_same(
                native.reset(seed=seed, options={"reset_mask": mask}),
                sync.reset(seed=seed, options={"reset_mask": mask.copy()}),
            )
    assert episodes_done >= n


def test_seed_rules_are_those_of_sync_vector_env():
    """``s`` seeds sub-env i with s + i, a list entry by entry, None keeps the streams."""
    env_id = "ps_envs/CartPole-v0"
    native, sync = _pair(env_id, 4, AutoresetMode.NEXT_STEP)
    assert [r.bit_generator.state for r in native.unwrapped.np_random] == []
    for seed in (11, [4, 4, None, 9], None, [None] * 4):
        np.testing.assert_array_equal(native.reset(seed=seed)[0], sync.reset(seed=seed)[0])
        for mine, theirs in zip(native.unwrapped.np_random, sync.np_random, strict=True):
            assert mine.bit_generator.state == theirs.bit_generator.state
    native.reset(seed=20)
    assert native.unwrapped.np_random_seed == (20, 21, 22, 23)


def test_a_sub_env_draws_its_start_state_then_noise_blocks_from_its_generator():
    """Hand reference for cart-pole: sub-env i's generator (seed 7 + i) gives one number for the
    start angle, U(-pi/8, pi/8), then NOISE_BLOCK numbers of force noise U(-10, 10) N; the next
    block is drawn when those are used up (the same numbers as one call of 1 + 2 NOISE_BLOCK)."""
    env = gym.make_vec("ps_envs/CartPole-v0", 3, autoreset_mode="Disabled")
    env.reset(seed=7, options={"state": [0.0, 0.0]})  # start numbers drawn, not used
    task = env.unwrapped.task
    u = np.array([seeding.np_random(7 + i)[0].random(1 + 2 * NOISE_BLOCK) for i in range(3)])
    env.reset(seed=7)
    np.testing.assert_array_equal(env.unwrapped.state[:, 0], -np.pi / 8 + np.pi / 4 * u[:, 0])
    env.reset(seed=7, options={"state": [0.0, 0.0]})
    ref, running = env.unwrapped.state.copy(), np.ones(3, dtype=bool)
    for t in range(NOISE_BLOCK + 5):  # into the second block
        actions = np.where(ref[:, 0] + 0.3 * ref[:, 1] > 0, 2, 0)  # keeps the pole up
        _, _, term, _, _ = env.step(actions)
        ref, _, _ = task.transition(ref, actions, -10.0 + 20.0 * u[:, 1 + t])
        np.testing.assert_array_equal(env.unwrapped.state[running], ref[running])
        running &= ~term
    assert running.any()  # some sub-env was compared into the second block


def _cartpole_episodes(env, lengths, actions):
    """Runs episodes of the given lengths (unseeded resets after the first); the states."""
    states = []
    for j, length in enumerate(lengths):
        env.reset(seed=3 if j == 0 else None)
        states.append(env.state.copy())
        for t in range(length):
            env.step(actions[t % len(actions)])
            states.append(env.state.copy())
    return states


def test_a_continuing_stream_takes_its_numbers_in_sequence():
    """Hand reference for cart-pole's stream over many unseeded resets: the numbers are one
    sequence of the generator's doubles; an episode of L steps takes 1 start number, then
    NOISE_BLOCK noise numbers per block begun (at least one), the rest of its last block skipped.
    The episodes take more numbers than the env reads ahead per call (READ_AHEAD)."""
    lengths = [5, 0, NOISE_BLOCK, NOISE_BLOCK + 1, 70, 1, 2 * NOISE_BLOCK, 40, 3, 90, 33, 64] * 3
    env = gym.make("ps_envs/CartPole-v0").unwrapped
    task, actions = env.task, [0, 2, 2, 1, 0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # stepping on after termination warns; the test does it
        states = _cartpole_episodes(env, lengths, actions)
    seq = seeding.np_random(3)[0].random(8000)
    p, ref = 0, []
    for length in lengths:
        s = np.array([[-np.pi / 8 + np.pi / 4 * seq[p], 0.0]])
        ref.append(s[0].copy())
        for t in range(length):
            s, _, _ = task.transition(
                s, np.array([actions[t % len(actions)]]), -10 + 20 * seq[p + 1 + t : p + 2 + t]
            )
            ref.append(s[0].copy())
        p += 1 + NOISE_BLOCK * max(1, -(-length // NOISE_BLOCK))
    assert p > READ_AHEAD
    np.testing.assert_array_equal(np.array(states), np.array(ref))


def test_a_replaced_generator_is_read_from_its_start():
    """Setting ``np_random`` between resets drops the numbers read ahead from the old one: the
    next unseeded reset and steps are those of a fresh env reset with the new one's seed."""
    used, fresh = (gym.make("ps_envs/CartPole-v0").unwrapped for _ in range(2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # stepping on after termination warns; the test does it
        _cartpole_episodes(used, [40, 40], [0, 2])  # its stream has read ahead
        used.np_random = seeding.np_random(3)[0]
        used.reset()
        after = _cartpole_episodes(fresh, [40], [0, 2])  # reset(seed=3), 40 steps
        mine = [used.state.copy()]
        for t in range(40):
            used.step([0, 2][t % 2])
            mine.append(used.state.copy())
    np.testing.assert_array_equal(np.array(mine), np.array(after))


def test_equal_seeds_share_start_states_and_noise():
    env = gym.make_vec("ps_envs/CartPole-v0", 5, autoreset_mode="Disabled")
    obs, _ = env.reset(seed=[1, 1, 1, 2, 2])
    for _ in range(10):
        obs, *_ = env.step(np.array([0, 0, 0, 2, 2]))
        assert np.array_equal(obs[0], obs[1]) and np.array_equal(obs[1], obs[2])
        assert np.array_equal(obs[3], obs[4]) and not np.array_equal(obs[0], obs[3])


def test_returned_arrays_belong_to_the_caller():
    """Every array a rollout with partial resets returned equals its copy taken at the time."""
    env = gym.make_vec("ps_envs/Segway-v0", 3, autoreset_mode="Disabled")
    rng = np.random.default_rng(1)
    kept, copies = [], []

    def keep(out):
        obs_or_tuple = out if isinstance(out, tuple) else (out,)
        arrays = [x for x in obs_or_tuple if isinstance(x, np.ndarray)]
        for x in obs_or_tuple:
            if isinstance(x, dict):
                arrays += [v for v in x.values() if isinstance(v, np.ndarray)]
        kept.extend(arrays)
        copies.extend(a.copy() for a in arrays)

    keep(env.reset(seed=5))
    for t in range(40):
        out = env.step(rng.uniform(-1, 1, (3, 1)).astype(np.float32))
        keep(out)
        if t == 19 or (t > 19 and (out[2] | out[3]).any()):
            mask = (out[2] | out[3]) if t > 19 else np.array([True, False, True])
            keep(env.reset(options={"reset_mask": mask}))
    for a, b in zip(kept, copies, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("seed", "message"),
    [
        ([1, 2], r"length must match num_envs=3 but got length=2\."),
        ([1, 2, 3, 4], r"length must match num_envs=3 but got length=4\."),
        (-1, r"Seed must be greater or equal to zero, actual value: -1"),
        ([0, -2, 1], r"greater or equal to zero, actual value: -2 \(seed\[1\]\)"),
        (1.5, r"seed must be None, an integer or a list"),
        ([0, 1.0, 2], r"Seed must be a python integer, actual type: <class 'float'> \(seed\[1\]\)"),
        ("7", r"seed must be None, an integer or a list"),
    ],
)
def test_bad_seeds_are_refused_before_anything_changes(seed, message):
    env = gym.make_vec("ps_envs/Pendulum-v0", 3)
    env.reset(seed=0)
    state, streams = env.unwrapped.state.copy(), [r.bit_generator.state for r in env.np_random]
    with pytest.raises(ValueError, match=message):
        env.reset(seed=seed)
    np.testing.assert_array_equal(env.unwrapped.state, state)
    assert [r.bit_generator.state for r in env.np_random] == streams


def test_numpy_integer_seeds_are_accepted():
    a, b = gym.make_vec("ps_envs/Pendulum-v0", 2), gym.make_vec("ps_envs/Pendulum-v0", 2)
    np.testing.assert_array_equal(a.reset(seed=np.int64(3))[0], b.reset(seed=[3, 4])[0])


@pytest.mark.parametrize("mask", [np.array([True, False]), np.ones((3, 1), dtype=bool)])
def test_reset_mask_of_the_wrong_shape(mask):
    env = gym.make_vec("ps_envs/Pendulum-v0", 3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"`options\['reset_mask'\]` must have shape `\(3,\)`"):
        env.reset(options={"reset_mask": mask})


_EDGE_SEEDS = [0, 1, 2, 2**32 - 1, 2**32, 2**32 + 1, 2**63 - 2, 2**64 - 1, 2**64, 2**96 + 5]
_EDGE_SEEDS += [2**128 - 1, 2**128, 2**160 + 12345, 2**300 + 7]  # more words than the pool
_EDGE_SEEDS += np.random.default_rng(2024).integers(2**63 - 1, size=50).tolist()  # 63-bit
_EDGE_SEEDS += [2**32 - 2 + i for i in range(4)] + [7 + i for i in range(20)]  # s + i batches


def _assert_same_generator(mine, theirs):
    assert mine.bit_generator.state == theirs.bit_generator.state
    assert mine.bit_generator.seed_seq.state == theirs.bit_generator.seed_seq.state
    np.testing.assert_array_equal(
        mine.bit_generator.seed_seq.pool, theirs.bit_generator.seed_seq.pool
    )
    for draw in (
        lambda g: g.random(7),
        lambda g: g.integers(0, 2**62, 7),
        lambda g: g.normal(size=7),
        lambda g: g.integers(0, 5, 3, dtype=np.int32),  # 32-bit draws (the buffered half word)
        lambda g: g.spawn(2)[1].random(3),
    ):
        np.testing.assert_array_equal(draw(mine), draw(theirs))


def test_batched_generators_are_those_of_np_random():
    """``np_randoms(seeds)`` hashes the seeds into PCG64 words in batch: each generator draws,
    and spawns, as ``seeding.np_random(s)[0]`` for seeds of 1 to 10 uint32 words."""
    generators = np_randoms(_EDGE_SEEDS)
    assert len({id(g) for g in generators}) == len(_EDGE_SEEDS)
    for s, mine in zip(_EDGE_SEEDS, generators, strict=True):
        _assert_same_generator(mine, seeding.np_random(s)[0])
    assert np_randoms([]) == []


def test_batched_generators_pickle_and_copy_as_numpy_ones():
    """A pickled or copied generator has numpy's own SeedSequence (and the same streams)."""
    mine = np_randoms([2**40 + 1])[0]
    mine.random(3)
    for copied in (pickle.loads(pickle.dumps(mine)), copy.deepcopy(mine)):
        theirs = seeding.np_random(2**40 + 1)[0]
        theirs.random(3)
        assert type(copied.bit_generator.seed_seq) is np.random.SeedSequence
        _assert_same_generator(copied, theirs)
    assert repr(mine.bit_generator.seed_seq) == repr(
        seeding.np_random(2**40 + 1)[0].bit_generator.seed_seq
    )


def test_reseeded_sub_envs_get_fresh_generators():
    """A seed list reseeds the reset sub-envs with new generator objects (as SyncVectorEnv),
    an earlier tuple of ``np_random`` keeps its streams, and ``np_random_seed`` is the seeds."""
    env = gym.make_vec("ps_envs/LQR3-v0", 4)
    env.reset(seed=[5, None, 2**64, 5])
    before = env.unwrapped.np_random
    states = [r.bit_generator.state for r in before]
    assert env.unwrapped.np_random_seed[::2] == (5, 2**64) and env.unwrapped.np_random_seed[3] == 5
    env.reset(seed=[9, 1, 2, 3], options={"reset_mask": np.array([True, False, True, False])})
    assert [r.bit_generator.state for r in before] == states
    after = env.unwrapped.np_random
    assert after[1] is before[1] and after[3] is before[3] and after[0] is not before[0]
    assert env.unwrapped.np_random_seed[::2] == (9, 2)
    for i, s in ((0, 9), (2, 2)):
        assert after[i].bit_generator.seed_seq.state == {
            "entropy": s,
            "spawn_key": (),
            "pool_size": 4,
            "n_children_spawned": 0,
        }


def test_batched_pcg64_streams_draw_as_numpy_generators():
    """``PCG64Batch`` (uint64 array arithmetic) against numpy's ``Generator(PCG64)``: the
    doubles of ``random`` calls of several sizes, on all streams and on some, then the state,
    later draws (64- and 32-bit) and spawns of the generators it makes, for the edge seeds."""
    batch = PCG64Batch(len(_EDGE_SEEDS))
    streams = np.arange(len(_EDGE_SEEDS))
    batch.seed(streams, _EDGE_SEEDS)
    refs = [seeding.np_random(s)[0] for s in _EDGE_SEEDS]
    for size, some in ((3, streams), (0, streams), (33, streams[::3]), (1, streams[1::2])):
        drawn = batch.random(some, size)
        assert drawn.shape == (len(some), size)
        for i, row in zip(some, drawn, strict=True):
            np.testing.assert_array_equal(row, refs[i].random(size))
    for i in streams:
        _assert_same_generator(batch.generator(int(i)), refs[i])


def test_batched_pcg64_reseeds_some_streams():
    """Reseeding some streams restarts them; the others continue."""
    batch = PCG64Batch(3)
    batch.seed([0, 1, 2], [4, 5, 6])
    batch.random(np.arange(3), 5)
    batch.seed([1], [2**70])
    drawn = batch.random(np.arange(3), 2)
    np.testing.assert_array_equal(drawn[1], seeding.np_random(2**70)[0].random(2))
    np.testing.assert_array_equal(drawn[2], seeding.np_random(6)[0].random(7)[5:])


def test_lazy_batched_pcg64_makes_generators_of_the_seeds():
    """With ``eager=False`` nothing is computed until a stream draws or its generator is made."""
    batch = PCG64Batch(2, eager=False)
    batch.seed([0, 1], [9, 2**64 + 3])
    assert not batch.known.any()
    _assert_same_generator(batch.generator(1), seeding.np_random(2**64 + 3)[0])
    np.testing.assert_array_equal(
        batch.random(np.array([0]), 4)[0], seeding.np_random(9)[0].random(4)
    )


@pytest.mark.parametrize("env_id", ["ps_envs/CartPole-v0", "ps_envs/LQR3-v0"])
def test_generators_made_late_are_where_the_single_envs_are(env_id):
    """A vector env makes a sub-env's generator only when ``np_random`` is read; made after a
    seeded reset and steps into a second noise block, it is in its single env's state."""
    n = 6
    env = gym.make_vec(
        env_id, n, vectorization_mode="vector_entry_point", autoreset_mode="Disabled"
    )
    singles = [gym.make(env_id).unwrapped for _ in range(n)]
    env.reset(seed=11)
    for i, single in enumerate(singles):
        single.reset(seed=11 + i)
    rng = np.random.default_rng(3)
    for _ in range(NOISE_BLOCK + 3):
        running = ~env.unwrapped.prev_done
        actions = _random_actions(env, rng)
        if "CartPole" in env_id:  # keeps the pole up, into the second block
            state = env.unwrapped.state
            actions = np.where(state[:, 0] + 0.3 * state[:, 1] > 0, 2, 0)
        env.step(actions)
        for i in np.flatnonzero(running):
            singles[i].step(actions[i])
    assert (~env.unwrapped.prev_done).any()
    for mine, single in zip(env.unwrapped.np_random, singles, strict=True):
        _assert_same_generator(mine, single.np_random)
