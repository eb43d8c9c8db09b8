"""docs/examples/ars.py: ARS V1-t against a hand computation, and ranked on a quick run."""

import importlib.util
import os
import re

import numpy as np
import pytest

from benchmarks.leaderboard.data import store
from benchmarks.leaderboard.run.cli import main
from ps_solvers.contracts import check_solver
from tests.paths import EXAMPLES
from tests.rowkit import read_dicts

PATH = str(EXAMPLES / "ars.py")


def _ars():
    spec = importlib.util.spec_from_file_location("ars_example", PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_one_update_by_hand():
    """theta = 0, nu = 0.5, alpha = 0.1, three pairs, b = 2: directions d1 = (1, 0), d2 = (0, 2),
    d3 = (1, 1) with returns r+ = (3, 1, 0), r- = (1, 4, 0). max(r+, r-) = (3, 4, 0): the top
    two are d2, d1. sigma_R = std(1, 4, 3, 1) = 1.299...; step = (0.1 / (2 sigma_R)) *
    ((1 - 4) d2 + (3 - 1) d1) = (0.1 / (2 sigma_R)) (2, -6)."""
    ars = _ars()
    solver = ars.ARS(ars.ARSParams(alpha=0.1, nu=0.5, top=2))
    check_solver(solver)
    state = solver.init(2)
    d = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    samples = np.vstack([0.5 * d, -0.5 * d])
    new = solver.tell(state, samples, np.array([3.0, 1.0, 0.0, 1.0, 4.0, 0.0]))
    sigma = np.std([1.0, 4.0, 3.0, 1.0])
    np.testing.assert_allclose(new["theta"], 0.1 / (2 * sigma) * np.array([2.0, -6.0]), rtol=1e-15)
    assert solver.diagnostics(new) == {"sigma_r": pytest.approx(sigma, rel=1e-15)}


def test_ask_gives_antithetic_pairs_and_refuses_odd_n():
    ars = _ars()
    solver = ars.ARS()
    state = {"theta": np.array([1.0, -2.0, 0.5]), "sigma_r": None}
    x = solver.ask(state, np.random.default_rng(0), 8)
    pair_sums = x[:4] + x[4:]
    np.testing.assert_allclose(pair_sums, np.tile(2 * state["theta"], (4, 1)), rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="n must be even, got 7"):
        solver.ask(state, np.random.default_rng(0), 7)


@pytest.mark.slow
def test_ars_is_ranked_with_the_builtins_on_a_two_task_quick_run(tmp_path):
    out = tmp_path / "quick"
    argv = ["--preset", "quick", "--tasks", "LQR3", "PendulumFixed", "--out", str(out)]
    assert main([*argv, "--solver", f"{PATH}:ARS", "--jobs", "2", "--quiet"]) == 0
    rows = read_dicts(os.path.join(out, store.RESULTS))
    ars = [r for r in rows if r["label"] == "ARS"]
    assert len(ars) == 2 * 3 * 10  # two tasks, the preset's 3 seeds x 10 epochs
    assert all(isinstance(r["extra"]["sigma_r"], float) for r in ars)
    report = (out / "leaderboard.md").read_text()
    for task in ("LQR3-v0", "PendulumFixed-v0"):
        table = report.split(f"## ps_envs/{task}")[1].split("## ")[0]
        ranked = [
            line.split("|")[2].strip()
            for line in table.splitlines()
            if re.match(r"\| \d+ \|", line)
        ]
        assert "ARS" in ranked and len(ranked) == 7  # six built-ins and ARS, one ranking
