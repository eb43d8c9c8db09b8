"""The one registry of presets: name -> :class:`.base.Preset` (``--preset NAME``).

Adding a preset: one module with its :class:`.base.Preset` object, and one line here.
"""

from __future__ import annotations

from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.presets.base import Preset
from benchmarks.leaderboard.presets.crn import CRN
from benchmarks.leaderboard.presets.crn_starts import CRNStarts
from benchmarks.leaderboard.presets.standard import ABLATIONS, FULL, QUICK
from benchmarks.leaderboard.presets.sweep import Sweep
from benchmarks.leaderboard.presets.tuned import Tuned

PRESETS: dict[str, Preset] = {
    p.name: p for p in (QUICK, FULL, *ABLATIONS, Tuned(), CRN(), CRNStarts())
}
"""The presets ``--preset`` names."""
SWEEP = Sweep()
"""``--sweep``: replaces the named preset (after that preset's checks)."""


def choose(cfg: Config) -> Preset:
    """The preset a configuration runs, after the named preset's option checks.

    Raises:
        ValueError: an unknown preset name (the allowed ones listed), or options it refuses.
    """
    if cfg.preset not in PRESETS:
        raise ValueError(f"unknown preset {cfg.preset!r}; allowed: {list(PRESETS)}")
    named = PRESETS[cfg.preset]
    named.check(cfg)
    if cfg.sweep and cfg.solver:
        raise ValueError("--solver and --sweep exclude each other (the sweep tunes the table)")
    return SWEEP if cfg.sweep else named
