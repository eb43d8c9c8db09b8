"""Result rows for the leaderboard's tests: dicts with only the fields a test sets, as rows."""

from benchmarks.leaderboard import store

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
