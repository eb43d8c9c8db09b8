"""The experiment of a configuration's first stage, planned as the CLI plans it (for tests)."""

from benchmarks.leaderboard.config import Config
from benchmarks.leaderboard.model import Experiment
from benchmarks.leaderboard.presets.base import Context
from benchmarks.leaderboard.presets.registry import choose
from benchmarks.leaderboard.table import Table


def first_plan(cfg: Config, table: Table) -> Experiment:
    """The experiment of the first stage of ``cfg``'s preset (``ValueError`` as the CLI's)."""
    return choose(cfg).stages(cfg)[0].plan(Context(cfg, table))
