"""Black-box policy search over Gaussian search distributions (all solvers maximize returns)."""
