"""The 0 of every task's normalized score (``ps_envs.TASKS[id].scale``), and the best seen.

0: the discounted return (the task's protocol discount) of the W = 0 policy, the mean policy of
every solver's initial search distribution (the default policy of ps_solvers.protocol with
parameters 0): on the LQR tasks the exact expected discounted return of u = 0 (the envs'
expected_return); on the deterministic tasks that of one episode; on the others the mean over
EPISODES episodes (seeds 0..EPISODES-1) with its standard error.

Best seen, on the tasks without an exact optimum: the best final discounted mean-policy return
(the seed mean of a label's ``mean_discounted`` at its last epoch) over the published rows of the
directories given. It is reported, not the score's 1: that is an external reference,
``benchmarks/references.py``.

    python -m benchmarks.score_scales [--episodes 100000] [DIR ...]
"""

from __future__ import annotations

import argparse
from typing import Any

import gymnasium as gym
import numpy as np

import ps_envs
from benchmarks.leaderboard.analysis.stats import final_stats
from benchmarks.leaderboard.data import store
from ps_solvers.evaluation import evaluate
from ps_solvers.protocol import default_policy

EPISODES = 100_000


def zero_return(
    env_id: str, episodes: int = EPISODES, discounted: bool = True
) -> tuple[float, float]:
    """``(return, standard error)`` of the W = 0 policy (standard error 0: exact).

    Args:
        env_id: a task of ``ps_envs.TASKS``.
        episodes: episodes of the mean on a random-start task (seeds ``0 .. episodes - 1``).
        discounted: the return discounted with the task's protocol discount (the score's),
            else undiscounted (not for the LQR tasks, whose zero is the exact discounted one).
    """
    info = ps_envs.TASKS[env_id]
    if info.exact_optimum:
        env: Any = gym.make(env_id).unwrapped  # an LQR env: expected_return, horizon
        policy = default_policy(env_id, env)
        k = np.zeros((env.action_space.shape[0], env.observation_space.shape[0]))
        assert policy.n_params == k.size
        return float(env.expected_return(k, env.horizon, info.discount)), 0.0
    policy = default_policy(env_id)
    n = 1 if info.deterministic else episodes
    thetas = np.zeros((n, policy.n_params))
    out = evaluate(env_id, policy, thetas, gamma=info.discount, seed=list(range(n)))
    returns = np.asarray(out.discounted if discounted else out.undiscounted, dtype=np.float64)
    return float(returns.mean()), float(returns.std(ddof=1) / np.sqrt(n)) if n > 1 else 0.0


def best_final_mean_returns(dirs: list[str]) -> dict[str, tuple[float, list[tuple[str, str]]]]:
    """Per task: the best seed-mean final ``mean_discounted`` of a label and who reached it.

    The discounted counterpart of the tables' "mean-policy return" column
    (:func:`benchmarks.leaderboard.analysis.stats.final_stats`, its ``mean_discounted``); every
    ``(label, directory)`` with exactly the best value, in the order of ``dirs``.
    """
    best: dict[str, tuple[float, list[tuple[str, str]]]] = {}
    for directory in dirs:
        for (task, label), st in final_stats(store.read_rows(store.rows_path(directory))).items():
            assert st.mean_discounted is not None
            value = float(np.mean(st.mean_discounted))
            if task not in best or value > best[task][0]:
                best[task] = (value, [])
            if value == best[task][0]:
                best[task][1].append((str(label), directory))
    return best


def reached_by(who: list[tuple[str, str]]) -> str:
    """``"A in d1, B in d2"``: the labels that reached a reference return, and their runs."""
    return ", ".join(f"{label} in {directory}" for label, directory in who)


def main(argv: list[str] | None = None) -> None:
    """Prints every task's discounted W = 0 return and, given directories, the best seen."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=EPISODES)
    parser.add_argument("dirs", nargs="*", help="leaderboard directories (published rows)")
    args = parser.parse_args(argv)
    for env_id in ps_envs.TASKS:
        value, se = zero_return(env_id, args.episodes)
        print(f"{env_id}: zero {value!r} (standard error {se:.3g})")
    for task, (value, who) in best_final_mean_returns(args.dirs).items():
        if not ps_envs.TASKS[task].exact_optimum:
            print(f"{task}: best seen {value!r} ({reached_by(who)})")


if __name__ == "__main__":
    main()
