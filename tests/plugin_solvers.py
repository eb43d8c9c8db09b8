"""Plug-in solvers for the tests: written only against the public solver contract."""

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class HillParams:
    sigma: float = 0.3


class Hill:
    """Keeps the best sample seen as its mean; a fixed Gaussian step (dataclass params)."""

    name = "Hill"

    def __init__(self, params=None):
        self.params = HillParams() if params is None else params

    def init(self, dim):
        return (np.zeros(dim), -np.inf)

    def ask(self, state, rng, n):
        return state[0] + self.params.sigma * rng.standard_normal((n, len(state[0])))

    def tell(self, state, samples, returns):
        i = int(np.argmax(returns))
        return (samples[i].copy(), float(returns[i])) if returns[i] > state[1] else state

    def sample(self, state, rng, n):
        return self.ask(state, rng, n)

    def mean(self, state):
        return state[0]


def make_hill():
    """A zero-argument factory."""
    return Hill(HillParams(sigma=0.2))


class Clash(Hill):
    name = "DMD"


class NoTell:
    name = "NoTell"

    def init(self, dim):
        return None

    ask = sample = mean = init


class Settings:
    """Hyperparameters that are neither a dataclass nor a mapping."""

    sigma = 0.25

    def __repr__(self):
        return "Settings(sigma=0.25)"


class PlainHill(Hill):
    """Non-dataclass params and no diagnostics method (what a third-party solver may have)."""

    name = "PlainHill"

    def __init__(self):
        self.params = Settings()
