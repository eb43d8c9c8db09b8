"""``leaderboard.md`` and its figures: the page, its across-tasks, claims and CRN sections."""
