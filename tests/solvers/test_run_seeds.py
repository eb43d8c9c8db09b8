"""A run's numbers depend on its own seed only: batched, alone, ``ps-solve`` and the leaderboard.

The rule (docs/solvers.md, "The runner"): run ``s`` draws its solver's random numbers from
``np.random.default_rng(s)`` and its episodes' seeds from
``np.random.default_rng(np.random.SeedSequence(s).spawn(1)[0])``, per epoch ``episodes`` per
iteration, then ``eval_episodes`` for the sampled and ``eval_episodes`` for the mean policies;
every sub-env of a batch is reset with its episode's seed. Checked on Gymnasium's own IDs
(through ``SyncVectorEnv``) and on the native ``ps_envs`` IDs with a random start or step noise.
"""

import dataclasses
import json
import os

import numpy as np
import pytest

from benchmarks.leaderboard.data import store
from benchmarks.leaderboard.run.cli import main as leaderboard
from ps_solvers import make_solver, optimize, optimize_many
from ps_solvers.cli import main as ps_solve
from ps_solvers.evaluation import evaluate
from ps_solvers.protocol import default_discount, default_policy
from tests.recorder import Recorder

TINY = {"epochs": 2, "episodes": 6, "eval_episodes": 4}
INDEPENDENT = ["Pendulum-v1", "CartPole-v1"]
"""Gymnasium's own IDs, through ``SyncVectorEnv``."""
NATIVE = ["ps_envs/LQR3-v0", "ps_envs/Pendulum-v0", "ps_envs/CartPole-v0"]
"""Native IDs with a random start (cart-pole: and step noise)."""


def _records(result):
    """The history without wall times (every other field compared bit for bit)."""
    return [dataclasses.replace(r, wall_time=0.0) for r in result.history]


@pytest.mark.slow
@pytest.mark.parametrize("crn", [False, True])
@pytest.mark.parametrize("name", ["CMA-ES", "DMD"])
@pytest.mark.parametrize("env_id", INDEPENDENT + NATIVE)
def test_a_batched_run_equals_the_run_alone(env_id, name, crn):
    batched = optimize_many(make_solver(name), env_id, [0, 1, 2], crn=crn, **TINY)[1]
    alone = optimize(make_solver(name), env_id, seed=1, crn=crn, **TINY)
    assert _records(batched) == _records(alone)
    assert np.array_equal(batched.mean, alone.mean)


@pytest.mark.parametrize("env_id", INDEPENDENT)
def test_the_first_iteration_uses_the_documented_episode_seeds(env_id):
    """Run 5's first population, re-evaluated with the seeds the rule gives, by hand."""
    solver, n = Recorder(), 6
    optimize(solver, env_id, seed=5, epochs=1, episodes=n, eval_episodes=2)
    rng = np.random.default_rng(5)  # the solver's generator, as the runner makes it
    thetas = solver.ask(solver.init(default_policy(env_id).n_params), rng, n)
    seeds = np.random.default_rng(np.random.SeedSequence(5).spawn(1)[0]).integers(2**63 - 1, size=n)
    out = evaluate(
        env_id, default_policy(env_id), thetas, gamma=default_discount(env_id), seed=seeds
    )
    np.testing.assert_array_equal(solver.told[0], out.discounted)


def test_crn_repeats_one_seed_per_population_and_draws_evaluations_as_without():
    """Equal parameters within a population: one return per iteration; evaluations unchanged.

    On Gymnasium's Pendulum-v1 through SyncVectorEnv (returns that differ for every start).
    """
    env_id = "Pendulum-v1"
    on, off = Recorder(same=True), Recorder(same=True)
    kw = {"epochs": 2, "episodes": 5, "eval_episodes": 3}
    with_crn = optimize(on, env_id, seed=2, crn=True, **kw)
    without = optimize(off, env_id, seed=2, **kw)
    assert all(np.all(t == t[0]) for t in on.told)
    assert len({t[0] for t in on.told}) == len(on.told)  # a fresh seed every iteration
    assert any(len(np.unique(t)) > 1 for t in off.told)
    keys = ("eval_return", "eval_discounted", "mean_return", "mean_discounted")
    for a, b in zip(with_crn.history, without.history, strict=True):
        assert [getattr(a, k) for k in keys] == [getattr(b, k) for k in keys]


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "ps_envs/LQR3-v0"])
def test_ps_solve_seed_equals_optimize(tmp_path, env_id):
    """Both are one run alone."""
    out = tmp_path / "r.json"
    argv = [env_id, "--solver", "CMA-ES", "--seed", "1", "--epochs", "2", "--episodes", "4"]
    assert ps_solve([*argv, "--out", str(out)]) == 0
    history = json.loads(out.read_text())["history"]
    alone = optimize(make_solver("CMA-ES"), env_id, seed=1, epochs=2, episodes=4)
    expected = [r.to_dict() for r in _records(alone)]
    assert [h | {"wall_time": 0.0} for h in history] == expected


BOARD = ["--tasks", "LQR3", "PendulumFixed", "--solvers", "CMA-ES", "DMD", "--seeds", "3"]
BOARD += ["--epochs", "2", "--episodes", "6", "--eval-episodes", "4", "--jobs", "1", "--quiet"]


@pytest.fixture(scope="module")
def boards(tmp_path_factory):
    """The leaderboard's rows and hyperparameters with 1 and with 3 seeds per job."""
    out = {}
    for per_job in ("1", "3"):
        folder = str(tmp_path_factory.mktemp(f"board{per_job}"))
        assert leaderboard(["--out", folder, *BOARD, "--seeds-per-job", per_job]) == 0
        run = json.loads(open(os.path.join(folder, store.RUN)).read())
        hp = {(r["task"], r["label"]): r["hp"] for r in run["experiment"]["runs"]}
        out[per_job] = (store.read_rows(os.path.join(folder, store.RESULTS)), hp)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("per_job", ["1", "3"])
@pytest.mark.parametrize("task", ["ps_envs/PendulumFixed-v0", "ps_envs/LQR3-v0"])
def test_leaderboard_seed_rows_equal_optimize(boards, task, per_job):
    """Seed 1's rows, whatever --seeds-per-job.

    LQR3 (random start) with 3 seeds per job; with one seed per job it is a run alone.
    PendulumFixed has a fixed start and no noise.
    """
    rows, hp = boards[per_job]
    for name in ("CMA-ES", "DMD"):
        mine = sorted(
            (r for r in rows if r.task == task and r.solver == name and r.seed == 1),
            key=lambda r: r.record.epoch,
        )
        solver = make_solver(name, **hp[(task, str(mine[0].label))])
        alone = optimize(solver, task, seed=1, nonfinite="worst", **TINY)
        assert [dataclasses.replace(r.record, wall_time=0.0) for r in mine] == _records(alone)
