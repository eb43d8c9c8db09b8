"""Result rows for the leaderboard's tests: dicts with only the fields a test sets, as rows."""

import os

import ps_envs
from benchmarks.leaderboard.data import store

DEFAULTS = {
    "episodes": 0,
    "train_return": 0.0,
    "eval_return": 0.0,
    "eval_discounted": 0.0,
    "mean_return": 0.0,
    "mean_discounted": 0.0,
    "expected_return": None,
    "gap": None,
    "wall_time": 0.0,
    "job_wall_time": 0.0,
}


def as_rows(dicts):
    """Each dict (task, label, seed, epoch and any record fields) as a row, defaults filled."""
    return [
        store.row_from_json({**DEFAULTS, **d, "solver": d["label"].split("[")[0].split("+")[0]})
        for d in dicts
    ]


def read_dicts(path):
    """The rows of a results file as the JSON objects the file holds."""
    return [store.row_json(r) for r in store.read_rows(str(path))]


def scored_rows(scores, log_gaps=None, epochs=2):
    """Rows with a first epoch at score 0 and a last at ``scores[(task, solver)]`` (per seed).

    The score becomes the discounted mean-policy return through the task's scale; on the LQR
    tasks the exact return, and the gap from ``log_gaps`` (per seed) when given, else from it.
    """
    out = []
    for (task, solver), final in scores.items():
        scale = ps_envs.TASKS[task].scale
        for seed, x in enumerate(final):
            for epoch in range(1, epochs + 1):
                s = 0.0 if epoch < epochs else float(x)
                j = scale.zero + s * (scale.one - scale.zero)
                row = {"task": task, "label": solver, "seed": seed, "epoch": epoch}
                row |= {"mean_discounted": j, "eval_return": j}
                if ps_envs.TASKS[task].exact_optimum:
                    if log_gaps is not None and epoch == epochs:
                        gap = 10.0 ** float(log_gaps[(task, solver)][seed])
                        j = scale.one - gap * abs(scale.one)
                    row |= {"expected_return": j, "gap": (scale.one - j) / abs(scale.one)}
                out.append(row)
    return as_rows(out)


TIMINGS = ("wall_time", "job_wall_time")
"""The row fields that differ between two runs of the same numbers."""


def stored_dicts(out):
    """The rows a leaderboard directory ``out`` stores (its results.jsonl), as JSON objects."""
    return read_dicts(os.path.join(out, store.RESULTS))


def untimed_rows(out):
    """:func:`stored_dicts` without :data:`TIMINGS`, sorted by (task, label, seed, epoch).

    Raises on a torn line (``json.JSONDecodeError``).
    """
    rows = [{k: v for k, v in r.items() if k not in TIMINGS} for r in stored_dicts(out)]
    return sorted(rows, key=lambda r: (r["task"], r["label"], r["seed"], r["epoch"]))
