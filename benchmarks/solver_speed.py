"""Wall time of one solver iteration (100 episodes + update) per task and solver.

Each row times ``ask`` + one batched rollout of the 100 sampled policies in the native vector
env + ``tell``, next to 100 episodes of policies drawn from the initial distribution N(0, 0.05 I)
run one at a time through ``gymnasium.make`` in a Python loop (how MushroomRL-style code runs
them; measured once per task, without any update), in the same run; the ratio is loop / batched.
Batched times are medians over ``repeats`` iterations, one core (numpy single-threaded).

    OMP_NUM_THREADS=1 python benchmarks/solver_speed.py
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

import ps_envs
from ps_solvers.evaluation import evaluate, make_batch_env
from ps_solvers.protocol import default_discount, default_policy
from ps_solvers.registry import SOLVERS, make_solver


@dataclasses.dataclass
class Config:
    """Solver-speed benchmark settings."""

    tasks: tuple[str, ...] = tuple(ps_envs.TASKS)
    """Gymnasium IDs to measure."""
    solvers: tuple[str, ...] = tuple(SOLVERS)
    """Solver names (see ``ps_solvers.registry.SOLVERS``)."""
    episodes: int = 100
    """Episodes (= samples) per iteration."""
    repeats: int = 5
    """Iterations timed per (task, solver); the median is reported."""


def _loop_episodes(env_id: str, policy, thetas: np.ndarray, gamma: float, seed: int) -> float:
    """Runs the episodes one at a time through ``gymnasium.make``; returns seconds."""
    env = gym.make(env_id)
    weights = policy.weights(thetas)
    start = time.perf_counter()
    for i, w in enumerate(weights):
        obs, _ = env.reset(seed=seed + i)
        done, ret, scale = False, 0.0, 1.0
        while not done:
            action = policy.act(w[None], obs[None])[0]
            obs, r, term, trunc, _ = env.step(action)
            ret += scale * float(r)
            scale *= gamma
            done = term or trunc
    return time.perf_counter() - start


def time_iteration(env_id: str, solver_name: str, cfg: Config) -> float:
    """Median seconds of one batched iteration (ask + 100 episodes + tell)."""
    policy = default_policy(env_id)
    gamma = default_discount(env_id)
    solver = make_solver(solver_name)
    rng = np.random.default_rng(0)
    state = solver.init(policy.n_params)
    venv = make_batch_env(env_id, cfg.episodes)
    batched = []
    for k in range(cfg.repeats + 1):
        start = time.perf_counter()
        thetas = solver.ask(state, rng, cfg.episodes)
        returns = evaluate(venv, policy, thetas, gamma=gamma, seed=k).discounted
        state = solver.tell(state, thetas, returns)
        batched.append(time.perf_counter() - start)
    venv.close()
    return float(np.median(batched[1:]))


def time_loop(env_id: str, cfg: Config) -> float:
    """Seconds for the episodes of one iteration, one at a time (thetas ~ N(0, 0.05 I))."""
    policy = default_policy(env_id)
    thetas = np.random.default_rng(0).normal(0.0, 0.05**0.5, (cfg.episodes, policy.n_params))
    return _loop_episodes(env_id, policy, thetas, default_discount(env_id), seed=0)


def main(argv: Sequence[str] | None = None) -> list[dict]:
    """Runs the benchmark and prints a markdown table; returns the rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(Config.tasks))
    parser.add_argument("--solvers", nargs="+", default=list(Config.solvers))
    parser.add_argument("--episodes", type=int, default=Config.episodes)
    parser.add_argument("--repeats", type=int, default=Config.repeats)
    a = parser.parse_args(argv)
    cfg = Config(tuple(a.tasks), tuple(a.solvers), a.episodes, a.repeats)
    print("| task | solver | iteration (ms) | loop over gymnasium.make (ms) | ratio |")
    print("|---|---|---|---|---|")
    rows = []
    for env_id in cfg.tasks:
        loop = time_loop(env_id, cfg)
        for name in cfg.solvers:
            it = time_iteration(env_id, name, cfg)
            rows.append({"task": env_id, "solver": name, "iteration_s": it, "loop_s": loop})
            print(
                f"| {env_id} | {name} | {it * 1e3:.1f} | {loop * 1e3:.0f} | {loop / it:.0f}x |",
                flush=True,
            )
    return rows


if __name__ == "__main__":
    main()
