"""optimize() takes any object meeting the solver and policy contracts (ps_solvers.contracts)."""

import dataclasses

import numpy as np
import pytest

import ps_envs  # noqa: F401  (registers the IDs)
from ps_solvers import Diagnostics, optimize
from ps_solvers.contracts import check_policy, check_solver, hyperparameters_of

TINY = {"epochs": 2, "episodes": 6, "eval_episodes": 3}


class Settings:
    """Hyperparameters that are not a dataclass (nor a mapping)."""

    def __init__(self, sigma):
        self.sigma = sigma

    def __repr__(self):
        return f"Settings(sigma={self.sigma})"


class HillClimber:
    """A third-party solver: keeps the best sample as the mean, fixed sigma; no diagnostics."""

    name = "hill"

    def __init__(self, params=None):
        self.params = Settings(0.3) if params is None else params

    def init(self, dim):
        return {"mean": np.zeros(dim), "best": -np.inf}

    def ask(self, state, rng, n):
        return state["mean"] + 0.3 * rng.standard_normal((n, len(state["mean"])))

    def tell(self, state, samples, returns):
        i = int(np.argmax(returns))
        if returns[i] > state["best"]:
            return {"mean": samples[i].copy(), "best": float(returns[i])}
        return state

    def sample(self, state, rng, n):
        return self.ask(state, rng, n)

    def mean(self, state):
        return state["mean"]


def test_a_solver_with_plain_params_and_no_diagnostics_runs():
    result = optimize(HillClimber(), "ps_envs/LQR3-v0", seed=3, **TINY)
    assert result.solver == "hill"
    assert result.hyperparameters == {"repr": "Settings(sigma=0.3)"}
    assert all(rec.diagnostics == Diagnostics() and rec.extra == {} for rec in result.history)
    assert all(rec.gap is not None for rec in result.history)  # default policy: u = K x
    again = optimize(HillClimber(), "ps_envs/LQR3-v0", seed=3, **TINY)
    assert [r.gap for r in again.history] == [r.gap for r in result.history]


@pytest.mark.parametrize(
    "params, recorded",
    [
        ({"sigma": 0.3, "note": "x"}, {"sigma": 0.3, "note": "x"}),  # a mapping as it is
        (None, {}),
    ],
)
def test_params_are_recorded_by_kind(params, recorded):
    solver = HillClimber()
    solver.params = params
    assert hyperparameters_of(solver) == recorded


def test_dataclass_params_are_recorded_as_their_fields():
    @dataclasses.dataclass(frozen=True)
    class P:
        sigma: float = 0.3

    solver = HillClimber(P())
    assert hyperparameters_of(solver) == {"sigma": 0.3}
    del solver.params
    assert hyperparameters_of(solver) == {}


class WithDiagnostics(HillClimber):
    name = "hill+diag"

    def diagnostics(self, state):
        return {"log_std": np.float32(-1.5), "best": np.float64(state["best"]), "tag": [1, 2]}


def test_extra_diagnostics_go_to_extra():
    result = optimize(WithDiagnostics(), "ps_envs/PendulumFixed-v0", seed=0, **TINY)
    rec = result.history[-1]
    assert rec.diagnostics == Diagnostics(log_std=-1.5)
    assert set(rec.extra) == {"best", "tag"} and rec.extra["tag"] == [1, 2]
    assert isinstance(rec.extra["best"], float)
    assert rec.to_dict()["extra"] == rec.extra and rec.to_dict()["log_std"] == -1.5


def test_a_bad_known_diagnostic_is_refused():
    class Bad(HillClimber):
        def diagnostics(self, state):
            return {"ess": "many"}

    with pytest.raises(TypeError, match="diagnostic 'ess' must be a real number or None"):
        optimize(Bad(), "ps_envs/LQR3-v0", **TINY)


@pytest.mark.parametrize("gone", ["init", "ask", "tell", "sample", "mean"])
def test_a_missing_method_is_named(gone):
    methods = {m: getattr(HillClimber, m) for m in ("init", "ask", "tell", "sample", "mean")}
    del methods[gone]
    partial = type("Partial", (), {"name": "p", **methods})()
    with pytest.raises(TypeError, match=rf"Partial object is not a solver: it lacks {gone};"):
        optimize(partial, "ps_envs/LQR3-v0", **TINY)


def test_a_solver_needs_a_name_string():
    solver = HillClimber()
    solver.name = 3
    with pytest.raises(TypeError, match=r"lacks name \(a non-empty str, got 3\)"):
        check_solver(solver)
    del HillClimber.name  # class attribute: put it back afterwards
    try:
        with pytest.raises(TypeError, match="lacks name; a solver needs name, init"):
            check_solver(HillClimber())
    finally:
        HillClimber.name = "hill"


class BarePolicy:
    """Only what evaluate() documents: n_params, weights, act (no features, no gain)."""

    n_params = 9  # LQR3: 3 inputs, 3 states

    def weights(self, thetas):
        return np.asarray(thetas).reshape(len(thetas), 3, 3)

    def act(self, weights, obs):
        return np.einsum("mij,mj->mi", weights, obs)


class BiasPolicy(BarePolicy):
    """u = W [x, 1] on LQR3: linear plus a bias, so no gain of shape (3, 3)."""

    n_params = 12

    def weights(self, thetas):
        return np.asarray(thetas).reshape(len(thetas), 3, 4)

    def act(self, weights, obs):
        return np.einsum("mij,mj->mi", weights, np.hstack([obs, np.ones((len(obs), 1))]))

    def gain(self, theta):
        return np.asarray(theta).reshape(3, 4)  # what a careless user might return


def test_a_policy_without_gain_has_no_gap_and_says_why():
    result = optimize(HillClimber(), "ps_envs/LQR3-v0", policy=BarePolicy(), **TINY)
    assert all(rec.gap is None and rec.expected_return is None for rec in result.history)
    assert result.gap_note == (
        "no gap: the policy has no gain() (linear state feedback u = K x to read off)"
    )


def test_a_gain_of_the_wrong_shape_has_no_gap_and_says_why():
    result = optimize(HillClimber(), "ps_envs/LQR3-v0", policy=BiasPolicy(), **TINY)
    assert all(rec.gap is None for rec in result.history)
    assert result.gap_note == "no gap: the policy's gain has shape (3, 4); the LQR needs (3, 3)"


def test_a_gain_policy_gets_the_exact_gap_of_its_k():
    """BarePolicy plus gain() = its W: the gap equals the LQR env's own of u = -(-W) x."""
    import gymnasium as gym

    class GainPolicy(BarePolicy):
        def gain(self, theta):
            return np.asarray(theta).reshape(3, 3)

    result = optimize(HillClimber(), "ps_envs/LQR3-v0", policy=GainPolicy(), seed=1, **TINY)
    env = gym.make("ps_envs/LQR3-v0").unwrapped
    k = -result.mean.reshape(3, 3)
    j_star = result.optimal_return
    expected = env.expected_return(k, env.horizon, env.discount)
    assert result.history[-1].gap == pytest.approx((j_star - expected) / abs(j_star), rel=1e-12)


@pytest.mark.parametrize(
    "policy, message",
    [
        (object(), "lacks n_params, weights, act"),
        (type("P", (BarePolicy,), {"n_params": 0})(), r"lacks n_params \(a positive int, got 0\)"),
        (type("P", (BarePolicy,), {"act": 5})(), r"lacks act \(not callable\)"),
    ],
)
def test_a_policy_lacking_a_required_part_is_named(policy, message):
    with pytest.raises(TypeError, match=message):
        check_policy(policy)
    with pytest.raises(TypeError, match=message):
        optimize(HillClimber(), "ps_envs/LQR3-v0", policy=policy, **TINY)


class Budgeted(HillClimber):
    """An init that asks for its population and total budget; it counts ask's n too."""

    name = "budgeted"

    def __init__(self):
        super().__init__()
        self.seen = []

    def init(self, dim, *, population, budget=None):
        self.seen.append(("init", population, budget))
        return super().init(dim)

    def ask(self, state, rng, n):
        self.seen.append(("ask", n))
        return super().ask(state, rng, n)

    def sample(self, state, rng, n):
        return HillClimber.ask(self, state, rng, n)


def test_init_gets_the_population_and_budget_its_signature_names():
    solver = Budgeted()
    result = optimize(solver, "ps_envs/LQR3-v0", seed=0, iterations_per_epoch=3, **TINY)
    inits = [s for s in solver.seen if s[0] == "init"]
    assert inits == [("init", 6, 2 * 3 * 6)]  # episodes; epochs x iterations x episodes
    assert result.episodes == 2 * 3 * 6
    assert {s for s in solver.seen if s[0] == "ask"} == {("ask", 6)}  # n is constant


def test_init_gets_only_the_keywords_it_names():
    class OnlyPopulation(HillClimber):
        def init(self, dim, population=0, **kwargs):  # **kwargs is not taken to want them
            assert population == 6 and kwargs == {}
            return super().init(dim)

    assert optimize(OnlyPopulation(), "ps_envs/LQR3-v0", **TINY).episodes == 2 * 2 * 6


def test_init_gets_iterations_per_epoch_when_it_names_it():
    seen = []

    class Counting(HillClimber):
        def init(self, dim, iterations_per_epoch):
            seen.append(iterations_per_epoch)
            return super().init(dim)

    optimize(Counting(), "ps_envs/LQR3-v0", iterations_per_epoch=3, **TINY)
    assert seen == [3]
