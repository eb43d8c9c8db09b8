"""The experiment of a configuration's first stage, planned as the CLI plans it (for tests)."""

from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.data.model import Experiment
from benchmarks.leaderboard.data.table import Table
from benchmarks.leaderboard.presets.base import Context
from benchmarks.leaderboard.presets.registry import choose


def first_plan(cfg: Config, table: Table) -> Experiment:
    """The experiment of the first stage of ``cfg``'s preset (``ValueError`` as the CLI's)."""
    return choose(cfg).stages(cfg)[0].plan(Context(cfg, table))
