"""A test solver that records what it is told (shared by the seeding and CRN tests)."""

import numpy as np

from ps_solvers import make_solver


class Recorder:
    """A solver's ask/sample/mean, with ``tell`` recording the returns and leaving the state.

    With ``same``, every asked population is ``n`` copies of the mean: its members differ
    only in their episodes' randomness.
    """

    def __init__(self, name="REPS", same=False):
        self.inner = make_solver(name)
        self.name, self.params, self.same = self.inner.name, self.inner.params, same
        self.told: list[np.ndarray] = []

    def init(self, dim):
        return self.inner.init(dim)

    def ask(self, state, rng, n):
        x = self.inner.ask(state, rng, n)
        return np.repeat(self.inner.mean(state)[None], n, 0) if self.same else x

    def tell(self, state, samples, returns):
        self.told.append(np.array(returns))
        return state

    def sample(self, state, rng, n):
        return self.inner.sample(state, rng, n)

    def mean(self, state):
        return self.inner.mean(state)

    def diagnostics(self, state):
        return self.inner.diagnostics(state)
