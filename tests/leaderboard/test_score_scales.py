"""The fixed 0 of the normalized scores (ps_envs.TASKS[...].scale), recomputed, and the best
final returns seen in the committed runs (the 1 is tested in test_references.py)."""

import gzip
import json

import gymnasium as gym
import numpy as np
import pytest

import ps_envs
from benchmarks.score_scales import best_final_mean_returns, reached_by, zero_return
from ps_solvers.evaluation import evaluate
from ps_solvers.protocol import default_policy
from tests.paths import ROOT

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
def test_deterministic_zero_is_one_discounted_episode_of_w0(env_id):
    policy, info = default_policy(env_id), ps_envs.TASKS[env_id]
    out = evaluate(env_id, policy, np.zeros((1, policy.n_params)), gamma=info.discount, seed=0)
    assert info.scale.zero == zero_return(env_id)[0] == out.discounted[0]


def test_zero_is_the_undiscounted_one_on_the_pendulums_whose_discount_is_1():
    assert ps_envs.TASKS["ps_envs/PendulumFixed-v0"].discount == 1.0
    zero = zero_return("ps_envs/PendulumFixed-v0", discounted=False)[0]
    assert ps_envs.TASKS["ps_envs/PendulumFixed-v0"].scale.zero == zero


@pytest.mark.parametrize("env_id", ["ps_envs/Pendulum-v0", "ps_envs/CartPole-v0"])
def test_random_start_zero_agrees_with_other_episodes(env_id):
    """4000 discounted episodes on seeds the stored estimate did not use: within 4 standard
    errors (of these episodes' mean; the stored one's is smaller by a factor of 5)."""
    policy, gamma = default_policy(env_id), ps_envs.TASKS[env_id].discount
    seeds = list(range(10**6, 10**6 + 4000))
    out = evaluate(env_id, policy, np.zeros((4000, policy.n_params)), gamma=gamma, seed=seeds)
    returns = np.asarray(out.discounted)
    se = returns.std(ddof=1) / np.sqrt(len(returns))
    zero = ps_envs.TASKS[env_id].scale.zero
    assert abs(returns.mean() - zero) <= 4 * se + 1e-12


COMMITTED = ["docs/results", "docs/results/tuned", "docs/results/crn", "docs/results/ars"]
"""The committed 0.2.0 runs (their published rows)."""


@pytest.fixture(scope="module")
def best_seen():
    """best_final_mean_returns of the committed runs, and the same read from the raw rows."""
    return best_final_mean_returns([str(ROOT / d) for d in COMMITTED]), _best_from_the_json()


def _best_from_the_json():
    """Per task, the best label's seed mean of ``mean_discounted`` at its last epoch, read from
    the raw gzipped JSON lines (one line per (task, label, seed), a list per epoch)."""
    finals: dict[tuple[str, str, str], list[float]] = {}
    for d in COMMITTED:
        with gzip.open(ROOT / d / "results.jsonl.gz", "rt") as f:
            for line in f:
                row = json.loads(line)
                key = (row["task"], d, row["label"])
                finals.setdefault(key, []).append(row["mean_discounted"][-1])
    best: dict[str, float] = {}
    for (task, _, _), values in finals.items():
        best[task] = max(best.get(task, -np.inf), float(np.mean(values)))
    return best


SLACK = {"ps_envs/Pendulum-v0": 4 * 1.05, "ps_envs/Segway-v0": 1e-6}
"""How far a committed run may beat the external reference: the random-start pendulum's rows
average 100 episodes of other seeds (4 standard errors of the reference's 5,000-episode mean);
the segway's reference is a local search that stops at return differences of about 1e-7 (the
policy reads float32 observations); elsewhere rounding of the rows' means (1e-9)."""


@pytest.mark.slow
@pytest.mark.parametrize("env_id", [t for t, i in ps_envs.TASKS.items() if not i.exact_optimum])
def test_best_seen_is_the_best_final_discounted_mean_policy_return_and_stays_below_one(
    env_id, best_seen
):
    """best_final_mean_returns agrees with the raw rows; no committed run beats the external
    reference by more than :data:`SLACK`."""
    best, raw = best_seen
    value, who = best[env_id]
    assert value == pytest.approx(raw[env_id], abs=1e-9)
    assert who and all(d in [str(ROOT / c) for c in COMMITTED] for _, d in who)
    assert value <= ps_envs.TASKS[env_id].scale.one + SLACK.get(env_id, 1e-9), reached_by(who)
