"""Every speed-up of the env side gives exactly the numbers of the path without it."""

import gymnasium as gym
import numpy as np
import pytest

import ps_envs
from ps_envs.core import ControlVectorEnv, draws_step_noise
from ps_solvers.evaluation import evaluate, make_batch_env
from ps_solvers.protocol import default_policy

IDS = list(ps_envs.TASKS)


def _actions(env, rng):
    space = env.action_space
    if isinstance(space, gym.spaces.MultiDiscrete):
        return rng.integers(0, space.nvec)
    low, high = np.maximum(space.low, -2.0), np.minimum(space.high, 2.0)  # LQR: unbounded
    return rng.uniform(low, high).astype(space.dtype)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", IDS)
def test_frozen_subenvs_do_not_change_the_running_ones(env_id):
    """DISABLED mode: each running sub-env gets the bits of its own single env, stepped alone.

    The references are single envs reset with the sub-envs' seeds (5 + i); only the running ones
    step, and a frozen sub-env's generator stays where its single env's is. Finished sub-envs
    freeze; half of them are reset now and then, so steps see few and many frozen sub-envs.
    """
    n, steps = 40, 2 * ps_envs.TASKS[env_id].horizon
    env = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode="Disabled"
    )
    rng = np.random.default_rng(0)
    env.reset(seed=5)
    singles = [gym.make(env_id).unwrapped for _ in range(n)]
    for i, single in enumerate(singles):
        single.reset(seed=5 + i)
    frozen_counts = set()
    for t in range(steps):
        before = env.unwrapped.state.copy()
        frozen = env.unwrapped.prev_done.copy()
        actions = _actions(env, rng)
        obs, reward, term, trunc, _ = env.step(actions)
        for i in np.flatnonzero(~frozen):
            _, r, _, _, _ = singles[i].step(actions[i])
            np.testing.assert_array_equal(env.unwrapped.state[i], singles[i].state)
            assert reward[i] == r
        np.testing.assert_array_equal(env.unwrapped.state[frozen], before[frozen])
        assert np.all(reward[frozen] == 0.0)
        for i, single in enumerate(singles):  # the same draws consumed, frozen or not
            assert (
                env.unwrapped.np_random[i].bit_generator.state
                == single.np_random.bit_generator.state
            )
        frozen_counts.add(int(frozen.sum()))
        if t % 7 == 6:
            mask = (term | trunc) & (rng.random(n) < 0.5)
            env.reset(options={"reset_mask": mask})
            for i in np.flatnonzero(mask):
                singles[i].reset()
    assert any(n / 8 <= k < n for k in frozen_counts)  # the steps that skip frozen dynamics


def test_frozen_subenv_returns_last_obs_zero_reward_and_its_flags():
    env = gym.make_vec(
        "ps_envs/CartPole-v0", num_envs=3, vectorization_mode="vector_entry_point",
        autoreset_mode="Disabled", noise=0.0,
    )  # fmt: skip
    # sub-env 0 falls at once (pi/2 - 1e-3, spinning down), the others stay upright
    env.reset(options={"state": np.array([[1.57, 5.0], [0.0, 0.0], [0.0, 0.0]])})
    obs1, r1, term1, trunc1, _ = env.step(np.array([1, 1, 1]))
    assert term1.tolist() == [True, False, False] and r1[0] == -1.0
    obs2, r2, term2, trunc2, _ = env.step(np.array([2, 1, 1]))
    np.testing.assert_array_equal(obs2[0], obs1[0])
    assert r2[0] == 0.0 and term2[0] and not trunc2[0]
    assert env.unwrapped.steps.tolist() == [1, 2, 2]


@pytest.mark.parametrize("env_id", IDS)
def test_evaluator_default_mode_equals_next_step_mode(env_id):
    """The evaluator's batch env (frozen finished episodes) == NEXT_STEP.

    On cart-pole, whose steps draw noise, this holds because every sub-env draws its noise from
    its own generator (a reset of one does not shift the others' noise).
    """
    policy = default_policy(env_id)
    for scale in (0.05, 3.0):
        thetas = np.random.default_rng(1).normal(0.0, scale, (120, policy.n_params))
        fast = evaluate(make_batch_env(env_id, 120), policy, thetas, gamma=0.97, seed=3)
        slow = evaluate(
            make_batch_env(env_id, 120, autoreset_mode="NextStep"),
            policy,
            thetas,
            gamma=0.97,
            seed=3,
        )
        for field in ("discounted", "undiscounted", "lengths"):
            np.testing.assert_array_equal(getattr(fast, field), getattr(slow, field))


def test_batch_env_is_disabled_on_native_ids_and_sync_otherwise():
    for env_id in IDS:  # cart-pole too, whose steps draw noise
        env = make_batch_env(env_id, 2)
        assert isinstance(env, ControlVectorEnv)
        assert env.autoreset_mode is gym.vector.AutoresetMode.DISABLED
    chosen = make_batch_env("ps_envs/CartPole-v0", 2, autoreset_mode="NextStep")
    assert chosen.autoreset_mode is gym.vector.AutoresetMode.NEXT_STEP
    for env_id in ("Pendulum-v1", "CartPole-v1"):  # CartPole-v1 has a vector entry point
        env = make_batch_env(env_id, 2)
        assert isinstance(env, gym.vector.SyncVectorEnv)
        assert env.autoreset_mode is gym.vector.AutoresetMode.NEXT_STEP


def test_step_noise_is_known_without_building_the_env():
    assert draws_step_noise("ps_envs/CartPole-v0") is True
    assert draws_step_noise("ps_envs/CartPole-v0", noise=0.0, num_envs=3) is False
    assert draws_step_noise("ps_envs/LQR-v0", dim=4) is False
    assert draws_step_noise("CartPole-v1") is None  # Gymnasium's own vector env
    assert draws_step_noise("Pendulum-v1") is None  # no vector entry point
    with pytest.raises(ValueError, match="noise must be a finite number"):
        draws_step_noise("ps_envs/CartPole-v0", noise=-1.0)


@pytest.mark.parametrize("env_id", [k for k, t in ps_envs.TASKS.items() if t.deterministic])
def test_deterministic_tasks_give_one_return_per_policy(env_id):
    """TASKS' ``deterministic``: any seeds, the same parameters -> the same episode."""
    policy = default_policy(env_id)
    theta = np.random.default_rng(2).normal(0.0, 0.3, (1, policy.n_params))
    results = [
        evaluate(make_batch_env(env_id, 5), policy, np.repeat(theta, 5, 0), seed=s) for s in (0, 1)
    ]
    returns = np.concatenate([r.undiscounted for r in results])
    assert np.all(returns == returns[0])


@pytest.mark.parametrize("env_id", [k for k, t in ps_envs.TASKS.items() if not t.deterministic])
def test_nondeterministic_tasks_differ_between_seeds(env_id):
    """The flag is False where the start or the steps are random: episodes differ."""
    policy = default_policy(env_id)
    theta = np.random.default_rng(2).normal(0.0, 0.3, (1, policy.n_params))
    r = evaluate(make_batch_env(env_id, 20), policy, np.repeat(theta, 20, 0), seed=0)
    assert len(np.unique(r.lengths)) > 1 or len(np.unique(r.discounted)) > 1


def test_wrap_angle_fast_path_equals_the_formula_on_every_entry():
    from ps_envs.task import _wrap_all, wrap_angle

    special = [np.pi, -np.pi, np.nextafter(np.pi, 4), np.nextafter(-np.pi, -4), 0.0, -0.0, 9.5]
    x = np.concatenate([np.random.default_rng(0).uniform(-20, 20, 10_000), special])
    fast, full = wrap_angle(x), _wrap_all(x)
    np.testing.assert_array_equal(fast, full)
    np.testing.assert_array_equal(np.signbit(fast), np.signbit(full))
    assert wrap_angle(x[:3].reshape(3, 1)).shape == (3, 1)


def _ship_reference(task, state, action):
    """The ship's sub-step loop written plainly on columns (the code before the speed-up)."""
    from ps_envs.ship_steering import segments_intersect

    p = task.params
    vdt, k = p.speed * p.dt, p.dt / p.time_constant
    x, y, th, w = state.T
    r = action[:, 0].astype(np.float64)
    reward, done = np.full(len(state), p.reward_step), np.zeros(len(state), dtype=bool)
    for _ in range(p.n_substeps):
        nx, ny = x + vdt * np.cos(th), y + vdt * np.sin(th)
        nth, nw = ps_envs.task.wrap_angle(th + w * p.dt), w + (r - w) * k
        nx, ny, nth, nw = (np.where(done, a, b) for a, b in ((x, nx), (y, ny), (th, nth), (w, nw)))
        out = ((np.minimum(nx, ny) < 0.0) | (np.maximum(nx, ny) > p.field)) & ~done
        hit = segments_intersect((x, y), (nx, ny), *p.gate) & ~done & ~out
        nx, ny = (
            np.where(out, np.clip(nx, 0, p.field), nx),
            np.where(out, np.clip(ny, 0, p.field), ny),
        )
        reward = np.where(out, p.reward_exit, np.where(hit, p.reward_gate, reward))
        done |= out | hit
        x, y, th, w = nx, ny, nth, nw
    return np.stack((x, y, th, w), axis=1), reward, done


@pytest.mark.parametrize("small", [True, False])
def test_ship_transition_equals_the_plain_sub_step_loop(small):
    from ps_envs.ship_steering import ShipSteeringTask

    task, rng = ShipSteeringTask(small=small), np.random.default_rng(1)
    f = task.params.field
    (cx, cy), (dx, dy) = task.params.gate
    for trial in range(30):
        n = 2000
        near = trial % 2 == 0  # half the batches around the gate, so that ships pass it
        lo = (min(cx, dx) - 3, min(cy, dy) - 3) if near else (-1.0, -1.0)
        hi = (max(cx, dx) + 3, max(cy, dy) + 3) if near else (f + 1, f + 1)
        state = np.column_stack(
            [rng.uniform(lo[0], hi[0], n), rng.uniform(lo[1], hi[1], n),
             rng.uniform(-np.pi, np.pi, n), rng.uniform(-0.26, 0.26, n)]
        )  # fmt: skip
        state[:3, 2] = [np.pi, np.nextafter(np.pi, 0), -3.14159]
        action = rng.uniform(-0.27, 0.27, (n, 1)).astype(np.float32)
        got, want = task.transition(state, action, None), _ship_reference(task, state, action)
        for a, b in zip(got, want, strict=True):
            np.testing.assert_array_equal(a, b)
    assert want[2].any() and (want[1] == task.params.reward_gate).any() or not small


@pytest.mark.parametrize(
    "env_id", [k for k in IDS if isinstance(gym.spec(k).make().action_space, gym.spaces.Box)]
)
def test_action_validation_equals_clip_then_cast(env_id):
    """Box actions (float64, float32, integers; inside, at and beyond the bounds, signed zeros)
    come out as ``np.clip`` with the space's bound arrays, then the cast, gives them."""
    env = gym.make_vec(env_id, 7, vectorization_mode="vector_entry_point")
    task, space = env.unwrapped.task, env.single_action_space
    low, high = np.maximum(space.low, -1e6), np.minimum(space.high, 1e6)
    rng = np.random.default_rng(4)
    a = rng.uniform(2 * low - 1, 2 * high + 1, (7, *space.shape))
    a[0], a[1], a[2], a[3] = low, high, -0.0, 0.0
    a[4] = 1e30
    for given in (a, a.astype(np.float32), np.round(a[:, :]).clip(-1e9, 1e9).astype(np.int64)):
        expected = np.clip(given, space.low, space.high).astype(space.dtype)
        got = task.validate_action(given, 7)
        assert got.dtype == expected.dtype
        np.testing.assert_array_equal(got.view(np.uint8), expected.view(np.uint8))
