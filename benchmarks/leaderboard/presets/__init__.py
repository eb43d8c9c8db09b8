"""The leaderboard's presets: strategy objects (:mod:`.base`), one registry (:mod:`.registry`).

This ``__init__`` imports nothing, so that importing a preset module runs no other.
"""
