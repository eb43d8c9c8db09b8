"""Policies, batched evaluation, the runner and the CLI, including LQR convergence."""

import dataclasses
import json

import gymnasium as gym
import numpy as np
import pytest

import ps_envs
from ps_envs import lqr_math
from ps_envs.lqr import default_system
from ps_solvers import (
    SOLVERS,
    Diagnostics,
    EpochRecord,
    make_solver,
    optimize,
    optimize_many,
    runner,
)
from ps_solvers.cli import main as cli_main
from ps_solvers.evaluation import evaluate, make_batch_env
from ps_solvers.policies import DiscretePolicy, FourierFeatures, IdentityFeatures, LinearPolicy
from ps_solvers.protocol import default_discount, default_policy
from ps_solvers.registry import default_hyperparameters

# Hyperparameters of the LQR tests: the registry defaults are the source's LQR hyperparameters.
LQR_HYPER = {n: default_hyperparameters(n) for n in ("DMD", "ADMD-1", "ADMD-2", "REPS", "CMA-ES")}
DETERMINISTIC = sorted(t for t, info in ps_envs.TASKS.items() if info.deterministic)


def test_fourier_features_by_hand():
    f = FourierFeatures((0.0, -1.0), (2.0, 1.0), 1)
    assert f.n_features == 4  # c in {(0,0), (0,1), (1,0), (1,1)}
    s = np.array([[0.5, 0.0]])  # normalized (0.25, 0.5)
    expected = np.cos(np.pi * np.array([0.0, 0.5, 0.25, 0.75]))
    np.testing.assert_allclose(f(s)[0], expected, atol=1e-6)  # float32 features
    assert FourierFeatures((-1.0,) * 3, (1.0,) * 3, 2).n_features == 27
    with pytest.raises(ValueError, match="high > low"):
        FourierFeatures((0.0,), (0.0,), 2)
    with pytest.raises(ValueError, match="order must be a non-negative integer, got -1"):
        FourierFeatures((0.0,), (1.0,), -1)


def test_linear_and_discrete_policies_by_hand():
    lin = LinearPolicy(IdentityFeatures(2), n_out=2)
    thetas = np.array([[1.0, 2.0, 3.0, 4.0], [0.0, 1.0, -1.0, 0.0]])
    obs = np.array([[1.0, 1.0], [2.0, 3.0]])
    w = lin.weights(thetas)
    np.testing.assert_array_equal(lin.act(w, obs), [[3.0, 7.0], [3.0, -2.0]])
    disc = DiscretePolicy(IdentityFeatures(2), n_out=2)
    np.testing.assert_array_equal(disc.act(disc.weights(thetas), obs), [1, 0])
    with pytest.raises(ValueError, match=r"shape \(M, 4\)"):
        lin.weights(np.zeros((2, 3)))


def test_protocol_policies():
    sizes = {
        "ps_envs/Pendulum-v0": 27,
        "ps_envs/PendulumFixed-v0": 27,
        "ps_envs/CartPole-v0": 27,
        "ps_envs/ShipSteering-v0": 81,
        "ps_envs/Segway-v0": 3,
        "ps_envs/LQR3-v0": 9,
        "ps_envs/LQR5-v0": 25,
        "ps_envs/LQR7-v0": 49,
    }
    assert set(sizes) == set(ps_envs.TASKS)
    for env_id, n in sizes.items():
        assert default_policy(env_id).n_params == n
        assert default_discount(env_id) == ps_envs.TASKS[env_id].discount
    assert default_discount("Pendulum-v1") == 1.0


def test_evaluate_matches_a_python_loop_on_gymnasium_pendulum():
    """Third-party ID (SyncVectorEnv path): same returns as one-at-a-time episodes."""
    policy = default_policy("Pendulum-v1")  # linear over [cos, sin, theta_dot]
    thetas = np.random.default_rng(0).normal(size=(4, policy.n_params))
    out = evaluate("Pendulum-v1", policy, thetas, gamma=0.9, seed=10)
    for i, w in enumerate(policy.weights(thetas)):
        env = gym.make("Pendulum-v1")
        obs, _ = env.reset(seed=10 + i)  # SyncVectorEnv seeds sub-env i with seed + i
        disc, total, t, done = 0.0, 0.0, 0, False
        while not done:
            obs, r, term, trunc, _ = env.step(policy.act(w[None], obs[None])[0])
            disc += 0.9**t * r
            total += r
            t += 1
            done = term or trunc
        assert out.lengths[i] == t == 200
        assert out.undiscounted[i] == pytest.approx(total, rel=1e-12)
        assert out.discounted[i] == pytest.approx(disc, rel=1e-12)


def test_evaluate_stops_each_episode_at_termination():
    policy = default_policy("ps_envs/CartPole-v0")
    thetas = np.zeros((3, policy.n_params))  # argmax ties -> action 0 (push left) always
    out = evaluate("ps_envs/CartPole-v0", policy, thetas, gamma=0.95, seed=0)
    assert np.all(out.lengths < 300)  # always pushing one way, the pole falls
    np.testing.assert_array_equal(out.undiscounted, -1.0)  # one -1 at the failure step
    np.testing.assert_allclose(out.discounted, -(0.95 ** (out.lengths - 1)))
    venv = make_batch_env("ps_envs/CartPole-v0", 2)
    with pytest.raises(ValueError, match="the vector env has 2 sub-envs but got 3 parameters"):
        evaluate(venv, policy, thetas)
    with pytest.raises(ValueError, match=r"gamma must be in \[0, 1\], got 1.5"):
        evaluate(venv, policy, thetas[:2], gamma=1.5)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(LQR_HYPER))
def test_lqr3_gap_shrinks_fourfold(name):
    """Exact expected return of the mean policy (no sampling noise in the check)."""
    results = optimize_many(
        make_solver(name, **LQR_HYPER[name]), "ps_envs/LQR3-v0", [0, 1, 2], epochs=30
    )
    env = gym.make("ps_envs/LQR3-v0").unwrapped
    j_star = env.optimal_return()
    initial_gap = (j_star - env.expected_return(np.zeros((3, 3)))) / abs(j_star)
    for r in results:
        assert r.optimal_return == pytest.approx(j_star)
        assert r.history[-1].gap <= initial_gap / 4, (r.seed, r.history[-1].gap)


def test_reps_reaches_five_percent_on_fixed_start_lqr():
    """REPS (eps 0.5) on LQR-v0 (dim 3, x0 = 10 ones): median final gap over seeds 0-4 < 5%.

    (Per seed the final gaps spread widely, 0.4%-10%, see docs/solvers.md; every seed shrinks
    the initial gap, that of the zero gain (~5.7), by more than 50-fold.)
    """
    env = gym.make("ps_envs/LQR-v0").unwrapped
    j_star = env.optimal_return()
    initial_gap = (j_star - env.expected_return(np.zeros_like(env.optimal_gain()))) / abs(j_star)
    assert 5 < initial_gap < 6  # the mean policy starts at theta = 0, the zero gain
    results = [
        optimize(make_solver("REPS", epsilon=0.5), "ps_envs/LQR-v0", seed=s, epochs=30)
        for s in range(5)
    ]
    assert results[0].history[0].gap < initial_gap
    gaps = [r.history[-1].gap for r in results]
    assert np.median(gaps) < 0.05, gaps
    assert max(gaps) < initial_gap / 50, gaps


@pytest.mark.parametrize("env_id", sorted(ps_envs.TASKS))
@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_smoke_every_task_and_solver(env_id, name):
    r = optimize(make_solver(name), env_id, epochs=1, episodes=8, eval_episodes=8, seed=1)
    (rec,) = r.history
    assert r.stop == "epochs" and r.episodes == 16 and rec.episodes == 16
    assert np.isfinite([rec.eval_return, rec.mean_return, rec.train_return]).all()
    assert r.mean.shape == (default_policy(env_id).n_params,)
    assert (rec.gap is not None) == ps_envs.TASKS[env_id].exact_optimum


def test_same_seed_bit_identical_and_global_rng_untouched():
    np.random.seed(1234)  # noqa: NPY002  (the guard: it must stay untouched)
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    runs = [
        optimize(
            make_solver("ADMD-2"),
            "ps_envs/CartPole-v0",
            seed=3,
            epochs=2,
            episodes=20,
            eval_episodes=20,
        )
        for _ in range(2)
    ]
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002
    a, b = ([dataclasses.replace(h, wall_time=0.0) for h in r.history] for r in runs)
    assert a == b
    np.testing.assert_array_equal(runs[0].mean, runs[1].mean)


def test_target_stop_and_bad_budgets():
    kwargs = {"epochs": 4, "episodes": 10, "eval_episodes": 10, "seed": 2}
    full = optimize(make_solver("CMA-ES"), "ps_envs/LQR3-v0", **kwargs)
    curve = [h.eval_return for h in full.history]
    target = curve[2]
    first = next(i for i, x in enumerate(curve) if x >= target)  # same seed: same curve
    r = optimize(make_solver("CMA-ES"), "ps_envs/LQR3-v0", target=target, **kwargs)
    assert full.stop == "epochs" and r.stop == "target" and len(r.history) == first + 1
    with pytest.raises(ValueError, match="epochs must be a positive integer, got 0"):
        optimize(make_solver("DMD"), "ps_envs/LQR3-v0", epochs=0)


def test_cli_writes_json_and_rejects_bad_input(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert (
        cli_main(
            [
                "ps_envs/LQR3-v0",
                "--solver",
                "REPS",
                "--set",
                "epsilon=0.5",
                "--epochs",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
    assert data["solver"] == "REPS" and len(data["history"]) == 2
    assert data["hyperparameters"]["epsilon"] == 0.5
    header = capsys.readouterr().out.splitlines()[0].split()
    assert header[4:7] == ["log_std", "ess", "kl_step"] and header[-1] == "gap"
    # the columns are named as the JSON record's fields
    record = data["history"][0]
    named = [c for c in header if c not in ("log_std", "ess", "kl_step")]
    assert all(c in record for c in named), named
    assert data["history"][0]["ess_z"] is None and data["history"][0]["ess"] > 1  # REPS: no z
    assert cli_main(["ps_envs/LQR3-v0", "--solver", "REPS", "--set", "eps=1"]) == 2
    assert "unknown hyperparameter 'eps'" in capsys.readouterr().err
    assert cli_main(["ps_envs/LQR3-v0", "--solver", "DMD", "--set", "eta=abc"]) == 2
    assert cli_main(["ps_envs/Nope-v0", "--solver", "DMD"]) == 2
    assert cli_main(["ps_envs/LQR3-v0", "--solver", "DMD", "--set", "eta"]) == 2
    assert cli_main(["ps_envs/LQR3-v0", "--solver", "SGD"]) == 2
    assert "invalid choice: 'SGD'" in capsys.readouterr().err


def test_record_to_dict_is_flat_with_every_diagnostics_field():
    """A record's mapping (JSON history entry, leaderboard row) inlines its diagnostics."""
    r = optimize(make_solver("DMD"), "ps_envs/LQR3-v0", epochs=1, episodes=4, eval_episodes=2)
    (rec,) = r.history
    d = rec.to_dict()
    names = [
        f.name for f in dataclasses.fields(EpochRecord) if f.name not in ("diagnostics", "extra")
    ]
    assert list(d) == names + [f.name for f in dataclasses.fields(Diagnostics)]
    assert d["gap"] == rec.gap and d["ess"] == rec.diagnostics.ess > 1 and d["ess_z"] is None
    assert r.to_dict()["history"] == [d]


@pytest.mark.parametrize("env_id", ["ps_envs/LQR-v0", "ps_envs/Segway-v0", "Pendulum-v1"])
def test_gap_exactly_where_the_task_has_an_exact_optimum(env_id):
    """ps_envs.task_info decides: LQR-v0 (configurable) yes; Segway (linear policy) and a
    Gymnasium ID (no task info) no."""
    kwargs = {"env_kwargs": {"dim": 2}} if env_id == "ps_envs/LQR-v0" else {}
    r = optimize(make_solver("DMD"), env_id, epochs=1, episodes=4, eval_episodes=2, **kwargs)
    info = ps_envs.task_info(env_id)
    exact = info is not None and info.exact_optimum
    assert (r.optimal_return is not None) == (r.history[0].gap is not None) == exact
    assert exact == (env_id == "ps_envs/LQR-v0")
    assert r.gap_note == (None if exact else "no gap: the task has no exact optimum")


def test_diverged_episodes_end_with_minus_inf():
    """An unstable LQR gain overflows float64: that episode ends with -inf, the others run on."""
    policy = default_policy("ps_envs/LQR3-v0")
    thetas = np.zeros((3, 9))
    thetas[1] = 1e3 * np.eye(3).ravel()  # x' = (I + W) x = 1001 x: overflow within 50 steps
    out = evaluate("ps_envs/LQR3-v0", policy, thetas, gamma=0.9, seed=0)
    assert out.discounted[1] == -np.inf and out.undiscounted[1] == -np.inf
    assert out.lengths[1] < 50
    assert np.isfinite(out.discounted[[0, 2]]).all() and (out.lengths[[0, 2]] == 50).all()


def test_nonfinite_option():
    from ps_solvers.runner import _worst_for_nonfinite

    np.testing.assert_array_equal(
        _worst_for_nonfinite(np.array([-1.0, -np.inf, -3.0, np.nan])), [-1.0, -3.0, -3.0, -3.0]
    )
    with pytest.raises(
        ValueError, match=r"every return of the batch is non-finite \(all episodes diverged\)"
    ):
        _worst_for_nonfinite(np.array([np.nan, -np.inf]))
    with pytest.raises(ValueError, match="nonfinite must be 'raise' or 'worst', got 'ignore'"):
        optimize(make_solver("DMD"), "ps_envs/LQR3-v0", epochs=1, nonfinite="ignore")


def _hand_rollout(env_id, theta):
    """Undiscounted and discounted return of one episode of ``theta``, one step at a time."""
    policy, gamma = default_policy(env_id), default_discount(env_id)
    weights = policy.weights(theta[None])
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    total = disc = 0.0
    t, done = 0, False
    while not done:
        obs, r, term, trunc, _ = env.step(policy.act(weights, obs[None])[0])
        total += r
        disc += gamma**t * r
        t, done = t + 1, term or trunc
    env.close()
    return total, disc


@pytest.mark.parametrize("one_episode", [True, False])
def test_mean_policy_return_is_that_of_the_mean(monkeypatch, one_episode):
    """mean_return is the return of solver.mean (not of a sampled vector), on a fixed-start task."""
    env_id = "ps_envs/PendulumFixed-v0"
    assert ps_envs.TASKS[env_id].deterministic  # one episode is the exact return
    if not one_episode:
        monkeypatch.setattr(runner, "_one_mean_episode", lambda env_id, kwargs: False)
    for name in ("DMD", "CMA-ES"):
        r = optimize(make_solver(name), env_id, seed=0, epochs=1, episodes=10, eval_episodes=10)
        total, disc = _hand_rollout(env_id, r.mean)
        assert r.history[0].mean_return == pytest.approx(total, rel=1e-12), name
        assert r.history[0].mean_discounted == pytest.approx(disc, rel=1e-12), name


@pytest.mark.slow
@pytest.mark.parametrize("env_id", DETERMINISTIC)
def test_one_mean_episode_equals_the_full_mean_evaluation(monkeypatch, env_id):
    """The deterministic-task lever gives the numbers of eval_episodes mean-policy episodes."""
    assert runner._one_mean_episode(env_id, {})
    assert not runner._one_mean_episode(env_id, {"random_start": True})

    def run(name, eval_episodes):
        hp = {"restart": 1} if name == "ADMD-1" else {}
        results = optimize_many(
            make_solver(name, **hp),
            env_id,
            [0, 1, 2],
            epochs=2,
            episodes=6,
            eval_episodes=eval_episodes,
        )
        return [[dataclasses.replace(h, wall_time=0.0) for h in r.history] for r in results]

    cases = [(name, n) for name in ("ADMD-1", "CMA-ES") for n in (6, 9)]
    fast = [run(*case) for case in cases]
    monkeypatch.setattr(runner, "_one_mean_episode", lambda env_id, kwargs: False)
    full = [run(*case) for case in cases]
    assert fast == full  # every field, bit for bit (dataclass equality of floats)


def test_envs_and_bar_are_closed_when_a_run_fails(monkeypatch):
    """The probe env, the batch envs and the progress bar are closed even if a solver raises."""
    opened, closed = [], []

    def tracked(make):
        def make_tracked(*args, **kwargs):
            obj = make(*args, **kwargs)
            close = obj.close
            obj.close = lambda: (closed.append(obj), close())
            opened.append(obj)
            return obj

        return make_tracked

    class Failing:
        name, params = "failing", None

        def __init__(self):
            self.inner = make_solver("DMD")

        def __getattr__(self, attr):
            return getattr(self.inner, attr)

        def tell(self, state, samples, returns):
            raise RuntimeError("solver failed")

    monkeypatch.setattr(gym, "make", tracked(gym.make))
    monkeypatch.setattr(runner, "make_batch_env", tracked(runner.make_batch_env))
    monkeypatch.setattr(runner, "tqdm", tracked(runner.tqdm))
    with pytest.raises(RuntimeError, match="solver failed"):
        optimize_many(Failing(), "ps_envs/Segway-v0", [0, 1], epochs=1, episodes=4, eval_episodes=2)
    # probe, train, evaluation (2 * 2 sampled + one mean-policy episode per run: Segway is
    # deterministic), bar
    assert len(opened) == 4
    assert sorted(map(id, closed)) == sorted(map(id, opened))


def _one_epoch(env_id="ps_envs/LQR3-v0", **kwargs):
    return optimize(make_solver("DMD"), env_id, epochs=1, episodes=4, eval_episodes=2, **kwargs)


def _mean_gain(result):
    return -default_policy(result.env_id).weights(result.mean[None])[0]  # u = W x = -K x


@pytest.mark.parametrize(
    ("kwargs", "horizon", "gamma"),
    [
        pytest.param({"env_kwargs": {"max_episode_steps": 5}}, 5, 0.9, id="max_episode_steps"),
        pytest.param({"gamma": 0.5}, 50, 0.5, id="gamma"),
    ],
)
def test_exact_returns_use_the_episodes_horizon_and_the_runs_discount(kwargs, horizon, gamma):
    """J* and the mean policy's exact return are those of the problem run, not the defaults."""
    r = _one_epoch(**kwargs)
    system, start = default_system(3), {"Sigma0": 3 * np.eye(3)}  # LQR3-v0: U(-3, 3)^3
    assert r.optimal_return == lqr_math.optimal_return(system, gamma, horizon, **start)
    expected = lqr_math.expected_return(_mean_gain(r), system, gamma, horizon, **start)
    assert r.history[-1].expected_return == expected
    assert r.history[-1].gap == (r.optimal_return - expected) / abs(r.optimal_return)
    assert r.gap_note is None


def test_no_gap_where_max_action_clips_the_optimal_gain():
    """LQR-v0 starts at x0 = 10 ones: u_0 = -K* x0 exceeds 5, so J* is not the env's optimum."""
    r = _one_epoch("ps_envs/LQR-v0", env_kwargs={"max_action": 5.0})
    assert r.optimal_return is None and r.history[-1].gap is None
    u0 = np.abs(gym.make("ps_envs/LQR-v0").unwrapped.optimal_gain() @ np.full(3, 10.0)).max()
    assert u0 > 5.0
    assert r.gap_note.endswith(
        "; J* is unknown: for the optimal gain, max_action=5.0 clips the actions of u = -K x "
        f"(|u| reaches {u0:.4g} at step 0)"
    )


def test_no_gap_note_gives_both_reasons_where_both_apply():
    """max_action = 0.001 clips the mean policy and K* alike: the note names both."""
    r = _one_epoch("ps_envs/LQR3-v0", env_kwargs={"max_action": 1e-3})
    rec = r.history[-1]
    assert rec.expected_return is None and rec.gap is None and r.optimal_return is None
    mean_policy, j_star = r.gap_note.split("; ")
    assert mean_policy.startswith(
        "no gap: the mean policy's return is not exact: max_action=0.001 clips the actions"
    )
    assert j_star.startswith("J* is unknown: for the optimal gain, max_action=0.001 clips")


def test_gaps_stay_where_max_action_never_acts():
    """max_action = 1000 acts neither on K* nor on the mean policy (its check says so)."""
    r = _one_epoch(env_kwargs={"max_action": 1000.0})
    lqr = gym.make("ps_envs/LQR3-v0", max_action=1000.0).unwrapped
    assert lqr.acting_bound(_mean_gain(r)) is None
    assert r.optimal_return == _one_epoch().optimal_return
    expected = lqr.expected_return(_mean_gain(r))
    assert r.history[-1].gap == (r.optimal_return - expected) / abs(r.optimal_return)
    assert r.gap_note is None


def test_a_mean_policy_that_reaches_max_action_has_no_gap():
    """After one DMD epoch the mean gain is unstable: from a corner of [-3, 3]^3 its action
    passes 10 within 50 steps, so max_action = 10 (SB3's bound) clips it."""
    r = _one_epoch(env_kwargs={"max_action": 10.0})
    why = gym.make("ps_envs/LQR3-v0", max_action=10.0).unwrapped.acting_bound(_mean_gain(r))
    assert why is not None and r.history[-1].gap is None
    assert r.optimal_return == _one_epoch().optimal_return  # K*: |u| <= 2.7 from |x0| <= 3
    assert r.gap_note == f"no gap: the mean policy's return is not exact: {why}"


def test_no_gap_for_a_policy_that_is_not_linear_in_the_state():
    policy = LinearPolicy(FourierFeatures((-3.0,) * 3, (3.0,) * 3, 1), 3)
    r = _one_epoch(policy=policy)
    assert r.optimal_return is None and r.history[-1].gap is None
    assert r.gap_note == "no gap: the policy is not linear in the state"


def test_gap_note_lists_the_epochs_without_a_gap():
    assert runner._gap_note({}, 3) is None
    assert runner._gap_note({1: "a", 2: "a"}, 2) == "no gap: a"
    assert runner._gap_note({1: "a", 2: "b", 3: "a", 7: "c"}, 9) == (
        "no gap in epochs 1-3, 7 (epoch 1: a)"
    )
    assert runner._gap_note({4: "a"}, 5) == "no gap in epochs 4 (epoch 4: a)"


def test_an_error_in_a_later_epoch_keeps_the_finished_epochs():
    """optimize raises the solver's error; the exception's .partial holds epoch 1 of the run."""
    from ps_solvers.registry import make_solver
    from ps_solvers.runner import PARTIAL

    class FailsInEpochTwo:
        def __init__(self):
            self.inner, self.tells = make_solver("DMD"), 0
            self.name = "fails"

        def init(self, dim):
            return self.inner.init(dim)

        def ask(self, state, rng, n):
            return self.inner.ask(state, rng, n)

        def tell(self, state, samples, returns):
            self.tells += 1
            if self.tells == 3:  # the first tell of epoch 2 (2 iterations per epoch)
                raise RuntimeError("boom")
            return self.inner.tell(state, samples, returns)

        def sample(self, state, rng, n):
            return self.inner.sample(state, rng, n)

        def mean(self, state):
            return self.inner.mean(state)

    kwargs = {"epochs": 3, "episodes": 6, "eval_episodes": 2}
    with pytest.raises(RuntimeError, match="boom") as info:
        optimize(FailsInEpochTwo(), "ps_envs/LQR3-v0", seed=4, **kwargs)
    (partial,) = getattr(info.value, PARTIAL)
    assert [r.epoch for r in partial.history] == [1]
    assert partial.stop == "error: boom" and partial.seed == 4 and partial.episodes == 12
    full = optimize(make_solver("DMD"), "ps_envs/LQR3-v0", seed=4, **kwargs)
    assert partial.history[0].eval_return == full.history[0].eval_return  # the same epoch


def test_an_error_in_the_first_epoch_has_no_partial_runs():
    from ps_solvers.registry import make_solver
    from ps_solvers.runner import PARTIAL

    class Fails:
        name = "fails"

        def __init__(self):
            self.inner = make_solver("DMD")

        def init(self, dim):
            return self.inner.init(dim)

        def ask(self, state, rng, n):
            return self.inner.ask(state, rng, n)

        def tell(self, state, samples, returns):
            raise RuntimeError("at once")

        def sample(self, state, rng, n):
            return self.inner.sample(state, rng, n)

        def mean(self, state):
            return self.inner.mean(state)

    with pytest.raises(RuntimeError, match="at once") as info:
        optimize(Fails(), "ps_envs/LQR3-v0", epochs=2, episodes=6, eval_episodes=2)
    assert getattr(info.value, PARTIAL) == []
