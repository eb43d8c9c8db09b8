"""Env-steps per second: native vector env vs Gymnasium's SyncVectorEnv vs a Python loop.

For every task and batch size N, all three are measured in the same run on the same machine,
and the table reports the native figure and its ratio to the other two. Each measurement steps
for at least ``min_seconds`` (after one warm-up step) with zero actions.

Absolute rates swing with the machine's load, so every row also gives the ratio to a
hand-written numpy pendulum kernel (the pendulum's arithmetic on bare arrays: no validation,
no env, no observation) timed at the same N just before the row: a load-independent figure of
how close each env comes to raw numpy speed.

    python benchmarks/throughput.py                 # N = 1, 100, 1000, 10000, every task
    python benchmarks/throughput.py --sizes 1000 --tasks ps_envs/Pendulum-v0
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

import ps_envs


@dataclasses.dataclass
class Config:
    """Throughput benchmark settings."""

    sizes: tuple[int, ...] = (1, 100, 1000, 10000)
    """Batch sizes N."""
    tasks: tuple[str, ...] = tuple(ps_envs.TASKS)
    """Gymnasium IDs to measure."""
    min_seconds: float = 0.5
    """Minimum wall time per measurement."""
    baseline_max_n: int = 10000
    """Largest N for which the (slow) SyncVectorEnv and loop baselines are measured."""


def _rate(step, n: int, min_seconds: float) -> float:
    """Env-steps per second of ``step()`` advancing ``n`` envs, timed for >= min_seconds."""
    step()
    calls, start = 0, time.perf_counter()
    while True:
        step()
        calls += 1
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds:
            return calls * n / elapsed


def pendulum_kernel(n: int):
    """A step function of ``n`` pendulums in bare numpy (Gymnasium's ``Pendulum-v1`` formulas).

    The reference of the ``/ kernel`` column: what the dynamics alone cost without an env.
    """
    g, m, length, dt, max_speed = 10.0, 1.0, 1.0, 0.05, 8.0
    rng = np.random.default_rng(0)
    th, thdot = rng.uniform(-np.pi, np.pi, n), rng.uniform(-1.0, 1.0, n)
    u = np.zeros(n, dtype=np.float32)

    def step() -> np.ndarray:
        nonlocal th, thdot
        wrapped = np.mod(th + np.pi, 2 * np.pi) - np.pi
        costs = wrapped**2 + 0.1 * thdot**2 + 0.001 * (u**2)
        thdot = thdot + (3 * g / (2 * length) * np.sin(th) + 3.0 / (m * length**2) * u) * dt
        np.clip(thdot, -max_speed, max_speed, out=thdot)
        th = th + thdot * dt
        return -costs

    return step


def _zero_action(space: gym.Space) -> np.ndarray:
    return np.zeros_like(space.sample())


def measure(env_id: str, n: int, cfg: Config) -> dict[str, float]:
    """Steps/s of the native vector env, SyncVectorEnv and a Python loop for one (task, N)."""
    out = {"kernel": _rate(pendulum_kernel(n), n, cfg.min_seconds)}
    native = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    native.reset(seed=0)
    actions = np.stack([_zero_action(native.single_action_space)] * n)
    out["native"] = _rate(lambda: native.step(actions), n, cfg.min_seconds)
    native.close()
    if n > cfg.baseline_max_n:
        return out
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync")
    sync.reset(seed=0)
    out["sync"] = _rate(lambda: sync.step(actions), n, cfg.min_seconds)
    sync.close()
    envs = [gym.make(env_id) for _ in range(n)]
    for i, env in enumerate(envs):
        env.reset(seed=i)
    single = actions[0]

    def loop() -> None:
        for env in envs:
            _, _, term, trunc, _ = env.step(single)
            if term or trunc:
                env.reset()

    out["loop"] = _rate(loop, n, cfg.min_seconds)
    return out


def _row(env_id: str, n: int, r: dict[str, float]) -> str:
    def fmt(x: float | None) -> str:
        return "-" if x is None else f"{x:,.0f}"

    def ratio(x: float | None) -> str:
        return "-" if x is None else f"{r['native'] / x:,.1f}x"

    sync, loop = r.get("sync"), r.get("loop")
    return (
        f"| {env_id} | {n} | {fmt(r['native'])} | {r['native'] / r['kernel']:.2f} "
        f"| {fmt(sync)} | {fmt(loop)} | {ratio(sync)} | {ratio(loop)} |"
    )


def main(argv: Sequence[str] | None = None) -> list[dict]:
    """Runs the benchmark and prints a markdown table; returns the rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(Config.sizes))
    parser.add_argument("--tasks", nargs="+", default=list(Config.tasks))
    parser.add_argument("--min-seconds", type=float, default=Config.min_seconds)
    parser.add_argument("--baseline-max-n", type=int, default=Config.baseline_max_n)
    a = parser.parse_args(argv)
    cfg = Config(tuple(a.sizes), tuple(a.tasks), a.min_seconds, a.baseline_max_n)
    unknown = [t for t in cfg.tasks if t not in gym.registry]
    if unknown:
        parser.error(f"unknown task(s) {unknown}; known: {sorted(ps_envs.TASKS)}")
    print(
        f"# throughput on {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, numpy {np.__version__}, gymnasium {gym.__version__}\n"
    )
    print(
        "| task | N | native steps/s | native / kernel | SyncVectorEnv steps/s | loop steps/s "
        "| native / sync | native / loop |"
    )
    print("|---|---|---|---|---|---|---|---|")
    rows = []
    for env_id in cfg.tasks:
        for n in cfg.sizes:
            r = measure(env_id, n, cfg)
            rows.append({"task": env_id, "n": n, **r})
            print(_row(env_id, n, r), flush=True)
    return rows


if __name__ == "__main__":
    main()
