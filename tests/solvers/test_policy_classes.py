"""The RBF and tanh-MLP policy classes: their formulas by hand, batch independence, selection."""

import json

import numpy as np
import pytest

import ps_envs  # noqa: F401  (registers the IDs)
from benchmarks.leaderboard.data import store
from benchmarks.leaderboard.run.cli import main as leaderboard
from ps_solvers import make_solver, optimize
from ps_solvers.cli import main as ps_solve
from ps_solvers.policies import DiscretePolicy, LinearPolicy, MLPPolicy, RBFFeatures
from ps_solvers.protocol import POLICIES, default_policy, policy_for

TASKS = ["Pendulum", "PendulumFixed", "CartPole", "Segway", "ShipSteering"]


def test_rbf_features_by_hand():
    f = RBFFeatures((0.0, -2.0), (4.0, 2.0), per_dim=3)
    assert f.n_features == 3 * 3 + 1
    # centres x in {0, 2, 4}, y in {-2, 0, 2}, dimension 0 slowest; widths one spacing (2, 2)
    obs = np.array([[2.0, 0.0], [3.0, 1.0]])
    phi = f(obs)
    centres = [(x, y) for x in (0.0, 2.0, 4.0) for y in (-2.0, 0.0, 2.0)]
    for m, (sx, sy) in enumerate(obs):
        expected = [
            np.exp(-0.5 * (((sx - cx) / 2) ** 2 + ((sy - cy) / 2) ** 2)) for cx, cy in centres
        ]
        np.testing.assert_allclose(phi[m, :-1], expected, rtol=1e-15)
    assert phi[0, 4] == 1.0 and np.all(phi[:, -1] == 1.0)  # at a centre; the constant
    wide = RBFFeatures((0.0, -2.0), (4.0, 2.0), per_dim=3, width=2.0)(obs)
    assert wide[0, 3] == pytest.approx(np.exp(-0.5 * 0.25))  # one spacing = half a width


def test_mlp_forward_pass_by_hand_and_theta_offsets_from_a_seeded_network():
    p = MLPPolicy((-1.0, -1.0, -8.0), (1.0, 1.0, 8.0), hidden=4, n_out=2)
    assert p.n_params == 4 * 3 + 4 + 2 * 4 + 2
    rng = np.random.default_rng(5)
    theta = rng.standard_normal((1, p.n_params))
    obs = np.array([[0.5, -0.25, 4.0]])
    w = p.weights(theta)[0]
    base = p.weights(np.zeros((1, p.n_params)))[0]
    np.testing.assert_array_equal(w, base + theta[0])
    w1, b1 = w[:12].reshape(4, 3), w[12:16]
    w2, b2 = w[16:24].reshape(2, 4), w[24:]
    x = np.array([0.5, -0.25, 0.5])  # scaled to [-1, 1] over the box
    expected = w2 @ np.tanh(w1 @ x + b1) + b2
    np.testing.assert_allclose(p.act(p.weights(theta), obs)[0], expected, rtol=1e-13)
    # at theta = 0 the seeded network's outputs depend on the input (a first-order signal)
    zero = p.weights(np.zeros((2, p.n_params)))
    out = p.act(zero, np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 3.0]]))
    assert not np.allclose(out[0], out[1])
    # the base network is fixed by its seed
    again = MLPPolicy((-1.0, -1.0, -8.0), (1.0, 1.0, 8.0), hidden=4, n_out=2)
    other = MLPPolicy((-1.0, -1.0, -8.0), (1.0, 1.0, 8.0), hidden=4, n_out=2, seed=1)
    np.testing.assert_array_equal(again.weights(theta), p.weights(theta))
    assert not np.array_equal(other.weights(theta), p.weights(theta))
    assert (
        np.argmax(expected)
        == MLPPolicy(p.low, p.high, 4, 2, discrete=True).act(p.weights(theta), obs)[0]
    )


@pytest.mark.parametrize("kind", ["rbf", "mlp"])
@pytest.mark.parametrize("task", TASKS)
def test_a_rows_actions_do_not_depend_on_its_batch(kind, task):
    policy = policy_for(f"ps_envs/{task}-v0", kind)
    rng = np.random.default_rng(0)
    low, high = (
        (policy.features.low, policy.features.high)
        if kind == "rbf"
        else (
            policy.low,
            policy.high,
        )
    )
    obs = rng.uniform(low, high, (37, len(low))).astype(np.float32)
    w = policy.weights(rng.standard_normal((37, policy.n_params)))
    batch = policy.act(w, obs)
    for m in (0, 17, 36):
        np.testing.assert_array_equal(policy.act(w[m : m + 1], obs[m : m + 1])[0], batch[m])


@pytest.mark.parametrize("kind", POLICIES)
@pytest.mark.parametrize("task", ["Pendulum", "PendulumFixed", "CartPole", "Segway"])
def test_each_policy_class_runs_through_optimize(kind, task):
    env_id = f"ps_envs/{task}-v0"
    kw = dict(seed=1, epochs=2, episodes=6, eval_episodes=3)
    result = optimize(make_solver("CMA-ES"), env_id, policy=kind, **kw)
    policy = policy_for(env_id, kind)
    assert len(result.mean) == policy.n_params and len(result.history) == 2
    same = optimize(make_solver("CMA-ES"), env_id, policy=policy, **kw)  # the object: same
    assert [r.mean_return for r in same.history] == [r.mean_return for r in result.history]


def test_fourier_is_the_default_policy_bit_for_bit():
    kw = dict(seed=2, epochs=2, episodes=6, eval_episodes=3)
    a = optimize(make_solver("PGPE"), "ps_envs/Pendulum-v0", **kw)
    b = optimize(make_solver("PGPE"), "ps_envs/Pendulum-v0", policy="fourier", **kw)
    assert [r.eval_return for r in a.history] == [r.eval_return for r in b.history]
    assert policy_for("ps_envs/Pendulum-v0") == default_policy("ps_envs/Pendulum-v0")


def test_policy_shapes_per_task():
    cart = policy_for("ps_envs/CartPole-v0", "rbf")
    assert isinstance(cart, DiscretePolicy) and cart.n_params == 3 * (9 + 1)
    pend = policy_for("ps_envs/Pendulum-v0", "rbf")
    assert type(pend) is LinearPolicy and pend.n_params == 28
    mlp = policy_for("ps_envs/CartPole-v0", "mlp")
    assert mlp.discrete and mlp.n_params == 8 * 3 + 3 * 9
    assert policy_for("ps_envs/Segway-v0", "mlp").n_params == 8 * 4 + 9


def test_bad_policy_names_and_boxes_are_refused():
    with pytest.raises(ValueError, match="unknown policy 'tanh'; allowed: fourier, rbf, mlp"):
        optimize(make_solver("DMD"), "ps_envs/LQR3-v0", policy="tanh", epochs=1)
    with pytest.raises(ValueError, match="LQR3-v0: the rbf and mlp policies need a box"):
        policy_for("ps_envs/LQR3-v0", "rbf")
    with pytest.raises(ValueError, match="per_dim must be an integer >= 2"):
        RBFFeatures((0.0,), (1.0,), per_dim=1)
    with pytest.raises(ValueError, match="hidden must be a positive integer"):
        MLPPolicy((0.0,), (1.0,), hidden=0)


def test_ps_solve_policy_option(tmp_path, capsys):
    out = tmp_path / "r.json"
    argv = ["ps_envs/CartPole-v0", "--solver", "CMA-ES", "--epochs", "1", "--episodes", "6"]
    assert ps_solve([*argv, "--policy", "rbf", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["policy"] == "rbf" and len(doc["mean"]) == 30
    with pytest.raises(SystemExit):
        ps_solve([*argv, "--policy", "tanh"])
    assert "invalid choice: 'tanh'" in capsys.readouterr().err


def test_leaderboard_policy_is_recorded_and_part_of_the_run(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["--out", str(out), "--tasks", "Pendulum", "--solvers", "CMA-ES", "--seeds", "2"]
    argv += ["--epochs", "1", "--episodes", "6", "--eval-episodes", "3", "--quiet", "--jobs", "1"]
    assert leaderboard([*argv, "--policy", "mlp"]) == 0
    assert json.loads((out / store.RUN).read_text())["experiment"]["policy"] == "mlp"
    assert "policy class: mlp (ours" in (out / "leaderboard.md").read_text()
    assert leaderboard([*argv, "--resume"]) == 2  # the source's policy: another configuration
    assert "differs in ['policy']" in capsys.readouterr().err
    mine = optimize(
        make_solver("CMA-ES"),
        "ps_envs/Pendulum-v0",
        seed=1,
        epochs=1,
        episodes=6,
        eval_episodes=3,
        policy="mlp",
    )
    rows = [r for r in store.read_rows(store.rows_path(str(out))) if r.seed == 1]
    assert [r.record.mean_return for r in rows] == [h.mean_return for h in mine.history]
