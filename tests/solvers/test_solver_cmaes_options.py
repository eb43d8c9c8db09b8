"""CMA-ES for pycma users: sigma0, any pycma option by name, the population = episodes (issue 9)."""

import dataclasses
import json

import numpy as np
import pytest

from ps_solvers import SOLVERS, CMAESParams, make_solver, optimize
from ps_solvers.cli import main as ps_solve
from ps_solvers.registry import default_hyperparameters, parse_assignments

LQR = "ps_envs/LQR3-v0"


def first_ask(solver, dim=3, n=10, seed=0):
    """The state after one ask, and the samples; the pycma object is ``state.strategy.es``."""
    state = solver.init(dim)
    return state, solver.ask(state, np.random.default_rng(seed), n)


def test_sigma0_is_pycmas_sigma_and_sets_the_start_covariance():
    state, _ = first_ask(make_solver("CMA-ES", sigma0=0.3))
    assert state.strategy.es.sigma0 == 0.3 and state.strategy.es.sigma == 0.3
    assert make_solver("CMA-ES", sigma0=0.3).params.init_cov == pytest.approx(0.09)
    default, _ = first_ask(make_solver("CMA-ES"))
    assert default.strategy.es.sigma0 == np.sqrt(0.05)  # init_cov 0.05 as before
    # sigma0 = 0.5 is init_cov = 0.25 (sqrt(0.25) == 0.5 exactly): the same samples
    _, a = first_ask(make_solver("CMA-ES", sigma0=0.5))
    _, b = first_ask(make_solver("CMA-ES", init_cov=0.25))
    np.testing.assert_array_equal(a, b)


def test_sigma0_with_the_default_init_cov_is_not_both():
    """Callers that fill in every default (the leaderboard) pass init_cov=0.05 with sigma0."""
    hp = {**default_hyperparameters("CMA-ES"), "sigma0": 0.2}
    assert hp["init_cov"] == 0.05 and hp["sigma0"] == 0.2
    params = make_solver("CMA-ES", **hp).params
    assert params.sigma0 == 0.2 and params.init_cov == pytest.approx(0.04)
    # the recorded hyperparameters rebuild the same Params (init_cov == sigma0**2 agrees)
    assert CMAESParams(**dataclasses.asdict(params)) == params


def test_sigma0_and_init_cov_both_given_is_an_error():
    with pytest.raises(ValueError, match="give sigma0 or init_cov, not both"):
        make_solver("CMA-ES", sigma0=0.3, init_cov=0.5)
    with pytest.raises(ValueError, match="sigma0"):
        make_solver("CMA-ES", sigma0=-1.0)


def test_an_option_reaches_pycma():
    default, _ = first_ask(make_solver("CMA-ES"))
    assert default.strategy.es.opts["CMA_diagonal"] == 0  # pycma's default, evaluated
    state, _ = first_ask(make_solver("CMA-ES", options={"CMA_diagonal": True}))
    assert state.strategy.es.opts["CMA_diagonal"] is True
    # a string is pycma's to evaluate, with N (the dimension) known
    state, _ = first_ask(make_solver("CMA-ES", options={"maxiter": "3 * N"}), dim=4)
    assert state.strategy.es.opts["maxiter"] == 12


def test_unknown_option_names_raise_type_error_with_close_matches():
    with pytest.raises(TypeError, match="unknown pycma option 'CMA_diagnal'.*'CMA_diagonal'"):
        make_solver("CMA-ES", options={"CMA_diagnal": True})
    with pytest.raises(TypeError, match="'CMA_diagonal'"):  # pycma's spelling is required
        make_solver("CMA-ES", options={"cma_diagonal": True})
    with pytest.raises(TypeError, match="'popsize'"):
        CMAESParams(options={"popsiz": 10})


@pytest.mark.parametrize(
    ("options", "error", "match"),
    [
        ({"seed": 1}, TypeError, "global RNG"),  # pycma would call np.random.seed
        ({"randn": "np.random.randn"}, TypeError, "Generator"),
        ({"CMA_diagonal": object()}, TypeError, "not a JSON value"),
        ({"CMA_diagonal": "Ture"}, ValueError, "pycma evaluates option strings"),
        ({"CMA_diagonal": "np.random.randn(1)[0] > 0"}, ValueError, "global RNG"),
        ([("CMA_diagonal", True)], TypeError, "dict of pycma options"),
    ],
)
def test_refused_options(options, error, match):
    with pytest.raises(error, match=match):
        make_solver("CMA-ES", options=options)


def test_options_are_json_in_the_result(tmp_path):
    solver = make_solver("CMA-ES", options={"bounds": (None, 5.0), "tolx": np.float64(1e-12)})
    assert solver.params.options == {"bounds": [None, 5.0], "tolx": 1e-12}
    r = optimize(solver, LQR, epochs=1, episodes=10, eval_episodes=10)
    path = tmp_path / "r.json"
    r.to_json(str(path))
    hyper = json.loads(path.read_text())["hyperparameters"]
    assert hyper == {"init_cov": 0.05, "sigma0": None, "options": solver.params.options}
    assert make_solver("CMA-ES", **hyper).params == solver.params


def test_cli_sets_pycma_options_and_episodes(tmp_path, capsys):
    kw = parse_assignments("CMA-ES", ["cma.CMA_diagonal=True", "cma.maxiter=3 * N", "sigma0=0.2"])
    assert kw == {"options": {"CMA_diagonal": True, "maxiter": "3 * N"}, "sigma0": 0.2}
    out = tmp_path / "r.json"
    argv = [LQR, "--solver", "CMA-ES", "--set", "cma.CMA_diagonal=True", "--epochs", "1"]
    assert ps_solve([*argv, "--episodes", "10", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["hyperparameters"]["options"] == {"CMA_diagonal": True}
    assert data["history"][0]["episodes"] == 2 * 10
    capsys.readouterr()
    assert ps_solve([LQR, "--solver", "CMA-ES", "--set", "cma.CMA_diagnal=True"]) == 2
    assert "close matches: ['CMA_diagonal'" in capsys.readouterr().err
    assert ps_solve([LQR, "--solver", "DMD", "--set", "cma.CMA_diagonal=True"]) == 2
    assert "DMD takes no NAME.OPTION" in capsys.readouterr().err
    assert ps_solve([LQR, "--solver", "CMA-ES", "--set", "options={}"]) == 2
    assert "cma.NAME=VALUE" in capsys.readouterr().err
    conflict = ["--set", "cma.popsize=7", "--episodes", "10"]
    assert ps_solve([LQR, "--solver", "CMA-ES", *conflict, "--epochs", "1"]) == 2
    assert "the population is the episodes per iteration" in capsys.readouterr().err


class _PopulationSpy:
    """A solver that records the population size of every ask (delegates everything else)."""

    def __init__(self, solver):
        self.inner, self.name, self.params, self.sizes = solver, solver.name, solver.params, []

    def __getattr__(self, attr):
        return getattr(self.inner, attr)

    def ask(self, state, rng, n):
        samples = self.inner.ask(state, rng, n)
        self.sizes.append(len(samples))
        return samples


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_episodes_is_the_population_of_every_solver(name):
    spy = _PopulationSpy(make_solver(name))
    r = optimize(spy, LQR, epochs=2, episodes=12, eval_episodes=8)
    assert spy.sizes == [12] * 4 and [h.episodes for h in r.history] == [24, 48]


def test_cmaes_popsize_follows_episodes_and_a_conflicting_popsize_is_refused():
    state, x = first_ask(make_solver("CMA-ES"), n=14)
    assert state.strategy.es.popsize == 14 and x.shape == (14, 3)
    state, _ = first_ask(make_solver("CMA-ES", options={"popsize": 14}), n=14)  # agrees
    assert state.strategy.es.popsize == 14
    with pytest.raises(ValueError, match=r"population is 7 \(options \{'popsize': 7\}\)"):
        first_ask(make_solver("CMA-ES", options={"popsize": 7}), n=14)
    with pytest.raises(ValueError, match="popsize_factor"):
        first_ask(make_solver("CMA-ES", options={"popsize_factor": 2}), n=14)


def test_options_keep_runs_reproducible_and_the_global_rng_untouched():
    np.random.seed(1234)  # noqa: NPY002  (the guard: it must stay untouched)
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    hp = {"sigma0": 0.3, "options": {"CMA_diagonal": True, "CMA_mirrors": True}}
    runs = [optimize(make_solver("CMA-ES", **hp), LQR, seed=5, epochs=2, episodes=10) for _ in "ab"]
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002
    a, b = ([dataclasses.replace(h, wall_time=0.0) for h in r.history] for r in runs)
    assert a == b
    np.testing.assert_array_equal(runs[0].mean, runs[1].mean)
