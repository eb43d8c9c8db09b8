"""The paths the tests read, in one place: the repository's root and the files under it."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
"""The repository's root (the folder of ``pyproject.toml``)."""

DATA = ROOT / "tests" / "data"
"""Committed reference numbers (``rliable_reference.json``) and the script that made them."""

EXAMPLES = ROOT / "docs" / "examples"
"""The examples ``docs/extending.md`` includes (``ars.py``, ``my_solver.py``, ...)."""

PLUGINS = str(ROOT / "tests" / "plugin_solvers.py")
"""The test plug-ins' file, as ``--solver PLUGINS:NAME`` takes it."""

TABLE = str(ROOT / "benchmarks" / "hyperparameters.json")
"""The leaderboard's committed hyperparameter table."""
