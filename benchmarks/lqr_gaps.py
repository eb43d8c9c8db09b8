"""Exact LQR optimality gaps of every solver's mean policy (the source's LQR hyperparameters).

    python benchmarks/lqr_gaps.py              # 100 epochs, seeds 0-2, LQR3-v0 and LQR-v0

Prints a markdown table of the gap (J* - J) / |J*| at epoch 30 and at the last epoch, per seed,
from the exact expected return of the mean policy (no sampling noise in the check).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import ps_envs  # noqa: F401  (registers the IDs)
from ps_solvers import make_solver, optimize_many

SOLVER_NAMES = ("DMD", "ADMD-1", "ADMD-2", "REPS", "PGPE", "CMA-ES")
"""Run with their registry defaults, which are the source's LQR hyperparameters (DMD eta 0.1;
ADMD eta 0.1, v 3, gamma 1, restart 30 epochs for ADMD-1 and never for ADMD-2; REPS epsilon 0.5;
PGPE eta 0.1; CMA-ES pycma defaults), see :mod:`ps_solvers.registry`."""


def main(argv: Sequence[str] | None = None) -> list[str]:
    """Runs every solver on LQR3-v0 and LQR-v0 (x0 = 10 ones); prints and returns the rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=100, help="epochs per run (>= 30)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="seeds")
    args = parser.parse_args(argv)
    if args.epochs < 30:
        parser.error("--epochs must be >= 30")
    print(
        f"| solver | LQR3-v0 @30 | LQR3-v0 @{args.epochs} | LQR-v0 @30 | LQR-v0 @{args.epochs} "
        "| wall s |"
    )
    print("|---|---|---|---|---|---|")
    rows = []
    for name in SOLVER_NAMES:
        start = time.perf_counter()
        runs = [
            optimize_many(make_solver(name), env_id, args.seeds, epochs=args.epochs)
            for env_id in ("ps_envs/LQR3-v0", "ps_envs/LQR-v0")
        ]

        def gaps(results, epoch):
            return ", ".join(f"{r.history[epoch - 1].gap:.3f}" for r in results)

        cells = [gaps(r, e) for r in runs for e in (30, args.epochs)]
        rows.append(f"| {name} | {' | '.join(cells)} | {time.perf_counter() - start:.0f} |")
        print(rows[-1], flush=True)
    return rows


if __name__ == "__main__":
    main()
