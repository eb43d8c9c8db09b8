"""ps_solvers: the solvers' maths, the contracts, policies, the runner and ps-solve."""
