"""A complete solver for ps_solvers.optimize and the leaderboard: a (1, lambda) evolution strategy.

Required: name, init, ask, tell, sample, mean. Optional: params (any object; a dataclass makes
--set work), diagnostics (a mapping; keys other than log_std, ess, kl_step, ess_z, ess_y are
recorded under "extra").
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OnePlusParams:
    sigma: float = 0.2  # fixed step size


class OneCommaLambda:
    name = "1,lambda-ES"

    def __init__(self, params=OnePlusParams()):
        self.params = params

    def init(self, dim):  # any state object: here a dict
        return {"mean": np.zeros(dim), "best": None}

    def ask(self, state, rng, n):  # n parameter vectors, shape (n, dim)
        return state["mean"] + self.params.sigma * rng.standard_normal((n, len(state["mean"])))

    def tell(self, state, samples, returns):  # returns are maximized; give the new state
        i = int(np.argmax(returns))
        return {"mean": samples[i].copy(), "best": float(returns[i])}

    def sample(self, state, rng, n):  # the evaluation's samples of the search distribution
        return self.ask(state, rng, n)

    def mean(self, state):
        return state["mean"]

    def diagnostics(self, state):
        return {"log_std": float(np.log(self.params.sigma)), "best_sample": state["best"]}


if __name__ == "__main__":
    from ps_solvers import optimize

    result = optimize(OneCommaLambda(), "ps_envs/LQR3-v0", seed=0, epochs=3)
    print(result.hyperparameters, [round(r.gap, 3) for r in result.history])
    print(result.history[-1].diagnostics.log_std, result.history[-1].extra)
