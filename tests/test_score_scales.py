"""The fixed 0 and 1 of the normalized scores (ps_envs.TASKS[...].scale), recomputed."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import ps_envs
from benchmarks.score_scales import best_final_mean_returns, reached_by, zero_return
from ps_solvers.evaluation import evaluate
from ps_solvers.protocol import default_policy

LQRS = [t for t, info in ps_envs.TASKS.items() if info.exact_optimum]


def test_every_task_has_a_scale_naming_its_sources():
    for info in ps_envs.TASKS.values():
        assert (
            info.scale is not None and "zero:" in info.scale.source and "one:" in info.scale.source
        )


@pytest.mark.parametrize("env_id", LQRS)
def test_lqr_zero_and_one_are_the_exact_returns_of_u0_and_the_optimum(env_id):
    env = gym.make(env_id).unwrapped
    m, d = env.action_space.shape[0], env.observation_space.shape[0]
    info = ps_envs.TASKS[env_id]
    assert info.scale.zero == env.expected_return(np.zeros((m, d)), env.horizon, info.discount)
    assert info.scale.one == env.optimal_return(env.horizon, info.discount)


@pytest.mark.parametrize("env_id", [t for t, i in ps_envs.TASKS.items() if i.deterministic])
def test_deterministic_zero_is_one_episode_of_w0(env_id):
    assert ps_envs.TASKS[env_id].scale.zero == zero_return(env_id)[0]


@pytest.mark.parametrize("env_id", ["ps_envs/Pendulum-v0", "ps_envs/CartPole-v0"])
def test_random_start_zero_agrees_with_other_episodes(env_id):
    """4000 episodes on seeds the stored estimate did not use: within 4 standard errors."""
    policy = default_policy(env_id)
    seeds = list(range(10**6, 10**6 + 4000))
    out = evaluate(env_id, policy, np.zeros((4000, policy.n_params)), seed=seeds)
    returns = np.asarray(out.undiscounted)
    se = returns.std(ddof=1) / np.sqrt(len(returns))
    zero = ps_envs.TASKS[env_id].scale.zero
    assert abs(returns.mean() - zero) <= 4 * se + 1e-12


ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ["docs/results", "docs/results/tuned", "docs/results/crn", "docs/results/ars"]
"""The committed 0.2.0 runs the reference returns are taken from (their published rows)."""


def test_reference_returns_are_the_best_final_mean_policy_returns_of_the_committed_runs():
    """One: the best seed-mean final mean_return of any label in those runs, each label named."""
    best = best_final_mean_returns([str(ROOT / d) for d in COMMITTED])
    for env_id, info in ps_envs.TASKS.items():
        if info.exact_optimum:
            continue
        value, who = best[env_id]
        assert info.scale.one == value, env_id
        named = [(label, str(Path(d).relative_to(ROOT))) for label, d in who]
        assert info.scale.source.endswith(reached_by(named)), env_id
