"""The return of the W = 0 policy on every task: the 0 of the normalized score (ps_envs.TASKS).

The mean policy of every solver's initial search distribution has parameters 0 (the default
policy of ps_solvers.protocol). Its return: on the LQR tasks the exact expected discounted
return of u = 0 (the envs' expected_return); on the deterministic tasks that of one episode;
on the others the mean undiscounted return over EPISODES episodes (seeds 0..EPISODES-1) with
its standard error.

    python -m benchmarks.zero_returns [--episodes 100000]
"""

from __future__ import annotations

import argparse
from typing import Any

import gymnasium as gym
import numpy as np

import ps_envs
from ps_solvers.evaluation import evaluate
from ps_solvers.protocol import default_policy

EPISODES = 100_000


def zero_return(env_id: str, episodes: int = EPISODES) -> tuple[float, float]:
    """``(return, standard error)`` of the W = 0 policy (standard error 0: exact)."""
    info = ps_envs.TASKS[env_id]
    if info.exact_optimum:
        env: Any = gym.make(env_id).unwrapped  # an LQR env: expected_return, horizon
        policy = default_policy(env_id, env)
        k = np.zeros((env.action_space.shape[0], env.observation_space.shape[0]))
        assert policy.n_params == k.size
        return float(env.expected_return(k, env.horizon, info.discount)), 0.0
    policy = default_policy(env_id)
    n = 1 if info.deterministic else episodes
    out = evaluate(env_id, policy, np.zeros((n, policy.n_params)), seed=list(range(n)))
    returns = np.asarray(out.undiscounted, dtype=np.float64)
    return float(returns.mean()), float(returns.std(ddof=1) / np.sqrt(n)) if n > 1 else 0.0


def main(argv: list[str] | None = None) -> None:
    """Prints every task's W = 0 return."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=EPISODES)
    args = parser.parse_args(argv)
    for env_id in ps_envs.TASKS:
        value, se = zero_return(env_id, args.episodes)
        print(f"{env_id}: {value!r} (standard error {se:.3g})")


if __name__ == "__main__":
    main()
