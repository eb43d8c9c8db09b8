"""benchmarks.leaderboard: its runs, presets, report, claims, plug-ins, and the scores' 0 and 1."""
