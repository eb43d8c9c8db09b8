"""Plug-in solvers for the tests: written only against the public solver contract."""

import dataclasses
import os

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


class Bracketed(Hill):
    name = "Hill[v2]"


@dataclasses.dataclass(frozen=True)
class TypedParams:
    sigma: float = 0.3
    steps: int = 2
    mode: str = "plain"
    restart: int | None = None
    shape: tuple[int, ...] = (1,)


class Typed(Hill):
    """Params with several field types, for --set's type check."""

    name = "Typed"

    def __init__(self):
        self.params = TypedParams()


class TellBug(Hill):
    """Raises in tell at epoch 2 on LQR3 only, unless TELLBUG_FIXED is set (the bug fixed).

    On LQR3-v0 the default policy has 9 parameters (27 on PendulumFixed-v0); with 2 iterations
    per epoch, the third tell of a run is the first of epoch 2.
    """

    name = "TellBug"

    def init(self, dim):
        return (np.zeros(dim), -np.inf, 0)

    def tell(self, state, samples, returns):
        if len(state[0]) == 9 and state[2] == 2 and not os.environ.get("TELLBUG_FIXED"):
            raise RuntimeError("a bug in tell")
        mean, best = Hill.tell(self, state[:2], samples, returns)
        return (mean, best, state[2] + 1)


class ScalarBug(Hill):
    """A TypeError in tell, as a plug-in bug shows it: one anonymous line without --traceback."""

    name = "ScalarBug"

    def tell(self, state, samples, returns):
        return (state[0], float(returns))


class Diverger(Hill):
    """Asks for a huge gain only: on an LQR every episode of every batch diverges."""

    name = "Diverger"

    def ask(self, state, rng, n):
        return np.full((n, len(state[0])), 1e3)
