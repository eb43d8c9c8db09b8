"""Augmented Random Search (Mania, Guy & Recht 2018), V1-t, written to the public solver contract.

"Simple random search provides a competitive approach to reinforcement learning", Algorithm 1,
version V1-t: N antithetic directions, the top b of them by max(r+, r-), step
alpha / (b sigma_R) sum_k (r+_k - r-_k) delta_k, sigma_R the standard deviation of the 2b
returns used. ask(n) gives N = n / 2 pairs, so the protocol's 100 episodes are 50 pairs.
Not taken from the paper: the state normalization of V2 (the protocol's policies see Fourier
features of the state), its per-task hyperparameters and rollout lengths (ours: the task's),
and its parallel workers. ``sample`` (the evaluation policies) draws theta + nu N(0, I).

    python -m benchmarks.leaderboard --preset quick --out results/ars \
        --solver docs/examples/ars.py:ARS
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ARSParams:
    alpha: float = 0.02  # step size
    nu: float = 0.03  # exploration noise of the directions
    top: int = 25  # b: directions kept (of N = n / 2)


class ARS:
    name = "ARS"

    def __init__(self, params: ARSParams | None = None):
        self.params = ARSParams() if params is None else params

    def init(self, dim):
        return {"theta": np.zeros(dim), "sigma_r": None}

    def ask(self, state, rng, n):
        if n % 2:
            raise ValueError(f"ARS asks for antithetic pairs: n must be even, got {n}")
        delta = rng.standard_normal((n // 2, len(state["theta"])))
        nu_delta = self.params.nu * delta
        return np.vstack([state["theta"] + nu_delta, state["theta"] - nu_delta])

    def tell(self, state, samples, returns):
        half = len(samples) // 2
        delta = (samples[:half] - state["theta"]) / self.params.nu
        r_plus, r_minus = returns[:half], returns[half:]
        b = min(self.params.top, half)
        best = np.argsort(-np.maximum(r_plus, r_minus), kind="stable")[:b]
        sigma_r = float(np.std(np.concatenate([r_plus[best], r_minus[best]])))
        step = (r_plus[best] - r_minus[best]) @ delta[best] / (b * sigma_r) if sigma_r else 0.0
        return {"theta": state["theta"] + self.params.alpha * step, "sigma_r": sigma_r}

    def sample(self, state, rng, n):
        return state["theta"] + self.params.nu * rng.standard_normal((n, len(state["theta"])))

    def mean(self, state):
        return state["theta"]

    def diagnostics(self, state):
        return {"sigma_r": state["sigma_r"]}  # not a known field: recorded under "extra"
