"""Writes rliable_reference.json: rliable 1.2.0's aggregate metrics on a fixed score matrix.

Run in an environment with rliable (it needs arch < 8, and arch 7.2 needs pandas < 3):

    python -m venv /tmp/rl && /tmp/rl/bin/pip install "rliable==1.2.0" "pandas<3" "arch<8"
    /tmp/rl/bin/python tests/data/make_rliable_reference.py

tests/leaderboard/test_aggregate.py compares benchmarks.leaderboard.analysis.aggregate with
these numbers.
"""

import json
import os

import numpy as np
from rliable import library as rly
from rliable import metrics


def matrices():
    """Two labels' (25 runs x 8 tasks) scores: skewed, with ties and an identical column."""
    rng = np.random.default_rng(2021)
    x = rng.gamma(2.0, 0.3, size=(25, 8)) - 0.2
    y = x + rng.normal(0.05, 0.2, size=(25, 8))
    x[:, 3] = np.round(x[:, 3], 1)  # ties within a task
    y[:, 3] = np.round(y[:, 3], 1)
    y[:, 5] = x[:, 5]  # an identical task: P = 0.5
    return x, y


def main():
    x, y = matrices()
    out = {"x": x.tolist(), "y": y.tolist(), "taus": np.linspace(-0.5, 2.0, 11).tolist()}
    aggregate = lambda s: np.array(  # noqa: E731
        [metrics.aggregate_iqm(s), metrics.aggregate_median(s), metrics.aggregate_mean(s)]
    )
    np.random.seed(0)  # noqa: NPY002  (rliable draws from numpy's global state)
    points, cis = rly.get_interval_estimates({"x": x}, aggregate, reps=50000)
    out["aggregates"] = {"point": points["x"].tolist(), "ci": cis["x"].tolist()}
    np.random.seed(1)  # noqa: NPY002
    poi, poi_ci = rly.get_interval_estimates(
        {"x,y": [x, y]}, metrics.probability_of_improvement, reps=2000
    )
    out["poi"] = {"point": float(poi["x,y"]), "ci": np.asarray(poi_ci["x,y"]).ravel().tolist()}
    np.random.seed(2)  # noqa: NPY002
    profiles, bands = rly.create_performance_profile({"x": x}, np.array(out["taus"]), reps=2000)
    out["profile"] = {"point": profiles["x"].tolist(), "band": bands["x"].tolist()}
    path = os.path.join(os.path.dirname(__file__), "rliable_reference.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
