"""Cost per episode of the solver protocol against a plain Gymnasium loop, per task and solver.

Both are measured in the same run, interleaved: after every epoch of an ``optimize`` run (in its
callback) a plain loop runs, ``repeats`` runs per (task, solver); the medians over the epochs and
the loops are reported, on one core (numpy single-threaded):

* protocol: ``optimize(make_solver(solver), task, epochs=epochs + 1)``; each of epochs
  2..epochs+1 (the first holds the env set-up) over the episodes it rolls out: 2 x ``episodes``
  training episodes, ``episodes`` of sampled policies and ``episodes`` of the mean policy, of
  which one per run on a deterministic task (``ps_envs.TASKS[task].deterministic``: every
  mean-policy episode is the same).
* plain loop: ``gymnasium.make(task)`` and a Python loop over the steps of ``loop_episodes``
  episodes, one at a time, with the same policy (parameters drawn from the solver's initial
  distribution), as MushroomRL-style code runs them.

The ratio is loop / protocol. On tasks whose episodes end early (cart-pole, segway) both costs
also depend on the episode lengths of the policies each one runs.

    OMP_NUM_THREADS=1 python benchmarks/solver_speed.py
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

import ps_envs
from ps_solvers.protocol import ITERATIONS_PER_EPOCH, default_discount, default_policy
from ps_solvers.registry import SOLVERS, make_solver
from ps_solvers.runner import EpochRecord, optimize


@dataclasses.dataclass
class Config:
    """Solver-speed benchmark settings."""

    tasks: tuple[str, ...] = tuple(ps_envs.TASKS)
    """Gymnasium IDs to measure."""
    solvers: tuple[str, ...] = tuple(SOLVERS)
    """Solver names (see ``ps_solvers.registry.SOLVERS``)."""
    episodes: int = 100
    """Episodes per iteration and per evaluation of the protocol."""
    epochs: int = 5
    """Timed epochs per protocol run (one more, the first, is not timed)."""
    loop_episodes: int = 5
    """Episodes of the plain loop run after every epoch."""
    repeats: int = 3
    """``optimize`` runs per (task, solver)."""


def loop_episode_seconds(env_id: str, solver_name: str, cfg: Config, seed: int) -> float:
    """Seconds per episode of the plain loop: ``gymnasium.make`` and one step at a time."""
    policy = default_policy(env_id)
    gamma = default_discount(env_id)
    solver = make_solver(solver_name)
    rng = np.random.default_rng(seed)
    thetas = solver.sample(solver.init(policy.n_params), rng, cfg.loop_episodes)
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
    seconds = time.perf_counter() - start
    env.close()
    return seconds / cfg.loop_episodes


def measure(env_id: str, solver_name: str, cfg: Config) -> dict:
    """Medians of the protocol's and the loop's seconds per episode, measured interleaved.

    A plain loop runs after every epoch of each ``optimize`` run (in its callback); an epoch's
    protocol time is the time between two records less the loop run in between.
    """
    n = cfg.episodes
    info = ps_envs.TASKS.get(env_id)
    mean_episodes = 1 if info is not None and info.deterministic else n
    per_epoch = ITERATIONS_PER_EPOCH * n + n + mean_episodes  # episodes rolled out per epoch
    loop, protocol = [], []
    for k in range(cfg.repeats):
        marks: list[tuple[float, float]] = []  # (record's wall time, seconds of the loop after it)

        def after_epoch(_run: int, record: EpochRecord, k: int = k, marks: list = marks) -> None:
            start = time.perf_counter()
            loop.append(loop_episode_seconds(env_id, solver_name, cfg, 100 * k + record.epoch))
            marks.append((record.wall_time, time.perf_counter() - start))

        solver = make_solver(solver_name)
        optimize(
            solver,
            env_id,
            seed=k,
            epochs=cfg.epochs + 1,
            episodes=n,
            eval_episodes=n,
            callback=after_epoch,
        )
        for (t0, in_loop), (t1, _) in itertools.pairwise(marks):  # epochs 2..epochs+1
            protocol.append((t1 - t0 - in_loop) / per_epoch)
    episode_s, loop_episode_s = float(np.median(protocol)), float(np.median(loop))
    return {
        "task": env_id,
        "solver": solver_name,
        "episode_s": episode_s,
        "loop_episode_s": loop_episode_s,
        "ratio": loop_episode_s / episode_s,
    }


def main(argv: Sequence[str] | None = None) -> list[dict]:
    """Runs the benchmark and prints a markdown table; returns the rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(Config.tasks))
    parser.add_argument("--solvers", nargs="+", default=list(Config.solvers))
    parser.add_argument("--episodes", type=int, default=Config.episodes)
    parser.add_argument("--epochs", type=int, default=Config.epochs)
    parser.add_argument("--loop-episodes", type=int, default=Config.loop_episodes)
    parser.add_argument("--repeats", type=int, default=Config.repeats)
    a = parser.parse_args(argv)
    cfg = Config(tuple(a.tasks), tuple(a.solvers), a.episodes, a.epochs, a.loop_episodes, a.repeats)
    print("| task | solver | protocol (ms/episode) | plain loop (ms/episode) | ratio |")
    print("|---|---|---|---|---|")
    rows = []
    for env_id in cfg.tasks:
        for name in cfg.solvers:
            row = measure(env_id, name, cfg)
            rows.append(row)
            print(
                f"| {env_id} | {name} | {row['episode_s'] * 1e3:.3f} "
                f"| {row['loop_episode_s'] * 1e3:.2f} | {row['ratio']:.0f}x |",
                flush=True,
            )
    return rows


if __name__ == "__main__":
    main()
