"""The test suite, one folder per package: envs/ (ps_envs), solvers/ (ps_solvers and ps-solve),
leaderboard/ (benchmarks.leaderboard and its scores), project/ (docs examples, the benchmark
scripts, the packages' public surface). Helpers shared by the folders live here (paths, budgets,
rowkit, plans, recorder, plugin_solvers); fixtures in conftest.py."""
