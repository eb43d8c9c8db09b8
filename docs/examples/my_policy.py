"""A complete policy for ps_solvers.optimize: u = K x + k0 on an LQR task (a gain plus a bias).

Required: n_params (an int), weights(thetas) (per row of an (M, n_params) array, any array the
policy acts with) and act(weights, obs) (M actions for M observations). Optional: gain(theta),
the matrix K of a linear state feedback u = K x, which the exact LQR gap reads; None (or no
gain method) means no exact gap, and Result.gap_note says why.
"""

import numpy as np


class AffinePolicy:
    def __init__(self, n_state, n_action):
        self.n_state, self.n_action = n_state, n_action
        self.n_params = n_action * (n_state + 1)

    def weights(self, thetas):  # (M, n_params) -> (M, n_action, n_state + 1)
        return np.asarray(thetas).reshape(len(thetas), self.n_action, self.n_state + 1)

    def act(self, weights, obs):  # row m acts on observation m
        x1 = np.hstack([obs, np.ones((len(obs), 1))])
        return np.einsum("mij,mj->mi", weights, x1)

    def gain(self, theta):  # u = K x only where the bias is zero
        w = self.weights(np.asarray(theta)[None])[0]
        return w[:, :-1] if not np.any(w[:, -1]) else None


if __name__ == "__main__":
    from ps_solvers import make_solver, optimize

    policy = AffinePolicy(n_state=3, n_action=3)
    result = optimize(make_solver("CMA-ES"), "ps_envs/LQR3-v0", policy=policy, epochs=3)
    print([round(r.eval_return, 1) for r in result.history], result.gap_note)
