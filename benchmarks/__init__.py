"""Benchmarks of this repository, run from its root with ``python -m`` (not installed).

``python -m benchmarks.leaderboard`` is the leaderboard (a package); ``throughput.py``,
``solver_speed.py`` and ``lqr_gaps.py`` are single-file scripts. Library code (``ps_envs``,
``ps_solvers``) never imports from here.
"""
