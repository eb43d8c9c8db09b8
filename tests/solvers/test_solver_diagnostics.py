"""Search diagnostics: ESS, log_std and kl_step against closed forms."""

import dataclasses
import json

import numpy as np
import pytest

from ps_solvers import SOLVERS, Diagnostics, make_solver, optimize
from ps_solvers.cli import main as ps_solve
from ps_solvers.distributions import Gaussian
from ps_solvers.pgpe import PGPEState
from ps_solvers.weights import log_weights_ess

X5 = np.array([[0.2, -0.1], [-0.3, 0.25], [0.05, 0.1], [0.4, 0.3], [-0.1, -0.35]])
R5 = np.array([0.4, 1.1, 0.0, 0.8, 0.5])
WITH_WEIGHTS = ["DMD", "ADMD-1", "ADMD-2", "REPS"]
ADMD = ["ADMD-1", "ADMD-2"]


def kl_closed_form(m1, s1, m0, s0):
    """KL(N(m1, s1) || N(m0, s0)) written out with inverses and determinants."""
    d = m0 - m1
    inv = np.linalg.inv(s0)
    logdet = np.linalg.slogdet(s0)[1] - np.linalg.slogdet(s1)[1]
    return 0.5 * (np.trace(inv @ s1) + d @ inv @ d - len(m1) + logdet)


def test_ess_of_uniform_weights_is_n_and_of_one_hot_is_1():
    for n in (1, 5, 100):
        assert log_weights_ess(np.full(n, -3.7)) == pytest.approx(n, rel=1e-13)
    assert log_weights_ess(np.array([0.0, -1e24, -1e24, -1e24])) == 1.0
    assert log_weights_ess(np.log([1.0, 2.0, 3.0, 4.0])) == pytest.approx(100 / 30, rel=1e-13)


def test_log_std_of_c_times_identity_and_of_a_full_covariance():
    for c in (0.05, 1.0, 7.5):
        assert Gaussian.isotropic(4, c).log_std == pytest.approx(np.log(c) / 2, rel=1e-14)
    cov = np.array([[0.5, 0.1, -0.2], [0.1, 0.3, 0.05], [-0.2, 0.05, 0.8]])
    logdet = np.linalg.slogdet(cov)[1]
    assert Gaussian.from_cov(np.zeros(3), cov).log_std == pytest.approx(logdet / 6, rel=1e-13)


def _first_step(name, **hyper):
    solver = make_solver(name, **hyper)
    start = solver.init(2)
    return solver, start, solver.tell(start, X5, R5)


@pytest.mark.parametrize("name", WITH_WEIGHTS)
def test_kl_step_and_log_std_of_the_first_update_match_the_closed_form(name):
    solver, _, state = _first_step(name)
    x = state.dist if name in ("DMD", "REPS") else state.x
    m1, s1 = x.mean, x.cov  # ADMD-2: the mixture's exact moments
    kl = kl_closed_form(m1, s1, np.zeros(2), 0.05 * np.eye(2))
    got = solver.diagnostics(state)
    assert got.kl_step == pytest.approx(kl, rel=1e-10)
    assert got.log_std == pytest.approx(np.linalg.slogdet(s1)[1] / 4, rel=1e-12)


def test_ess_is_that_of_the_update_weights():
    eta = 3.0  # DMD: w proportional to exp(eta r)
    solver, _, state = _first_step("DMD", eta=eta)
    w = np.exp(eta * R5)
    assert solver.diagnostics(state).ess == pytest.approx(w.sum() ** 2 / np.sum(w**2), 1e-13)
    eta, v, gamma = 2.0, 4.0, 1.5  # ADMD at k = 0: z_0 = x_0, so w^z = exp(eta r / v)
    for name in ADMD:
        solver, _, state = _first_step(name, eta=eta, v=v, gamma=gamma)
        got = solver.diagnostics(state)
        wz, wy = np.exp(eta / v * R5), np.exp(gamma * eta * R5)
        assert got.ess_z == pytest.approx(wz.sum() ** 2 / np.sum(wz**2), rel=1e-13)
        assert got.ess_y == pytest.approx(wy.sum() ** 2 / np.sum(wy**2), rel=1e-13)
        assert got.ess == got.ess_y


def test_admd_kl_step_is_reported_across_a_restart():
    solver = make_solver("ADMD-2", restart=1)
    start = solver.init(2)
    last_of_epoch = dataclasses.replace(start, iteration=1)  # the epoch's last update
    state = solver.tell(last_of_epoch, X5, R5)
    assert state.restarts == 1 and np.isnan(state.last_kl)  # the next step is not compared
    kl = kl_closed_form(state.x.mean, state.x.cov, np.zeros(2), 0.05 * np.eye(2))
    assert solver.diagnostics(state).kl_step == pytest.approx(kl, rel=1e-10)


def test_pgpe_kl_step_against_the_diagonal_closed_form():
    mu, sigma = np.array([0.1, -0.2]), np.array([0.3, 0.5])
    solver = make_solver("PGPE", eta=1e-3)
    new = solver.tell(PGPEState(mu, sigma), X5, R5)
    kl = 0.5 * np.sum(
        new.sigma**2 / sigma**2 + (new.mu - mu) ** 2 / sigma**2 - 1 + 2 * np.log(sigma / new.sigma)
    )
    got = solver.diagnostics(new)
    assert got.log_std == pytest.approx(np.mean(np.log(new.sigma)))
    assert got.kl_step == pytest.approx(kl, rel=1e-10)
    assert (got.ess, got.ess_z, got.ess_y) == (None, None, None)


def _cmaes_steps(options, steps=4):
    """CMA-ES on a shifted sphere: diagnostics, pycma's object, its (mean, sigma, C) before.

    Each state has its own pycma object: the last step's is the last-but-one state's.
    """
    solver = make_solver("CMA-ES", options=options)
    state, rng = solver.init(3), np.random.default_rng(0)
    for _ in range(steps):
        x = solver.ask(state, rng, 10)
        es = state.strategy.es
        before = es.mean.copy(), es.sigma, np.copy(es.sm.covariance_matrix)
        state = solver.tell(state, x, -np.sum((x - 1.0) ** 2, axis=1))
    return solver.diagnostics(state), state.strategy.es, before


def test_cmaes_log_std_is_that_of_sigma2_c_and_kl_step_the_closed_form():
    got, es, (mean0, sigma0, c0) = _cmaes_steps({})
    cov = es.sigma**2 * es.sm.covariance_matrix
    assert got.log_std == pytest.approx(np.linalg.slogdet(cov)[1] / 6, rel=1e-12)
    kl = kl_closed_form(es.mean, cov, mean0, sigma0**2 * c0)
    assert got.kl_step == pytest.approx(kl, rel=1e-9)
    assert (got.ess, got.ess_z, got.ess_y) == (None, None, None)


def test_cmaes_diagonal_log_std_is_the_mean_log_of_pycmas_stds():
    got, es, _ = _cmaes_steps({"CMA_diagonal": True})  # the scaling is in pycma's sigma_vec
    assert got.log_std == pytest.approx(np.mean(np.log(es.stds)), rel=1e-12)


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_diagnostics_are_all_none_before_the_first_update(name):
    solver = make_solver(name)
    assert solver.diagnostics(solver.init(2)) == Diagnostics()


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_every_record_and_the_json_carry_the_diagnostics(name, tmp_path):
    r = optimize(make_solver(name), "ps_envs/LQR3-v0", epochs=2, episodes=20, eval_episodes=4)
    for rec in r.history:
        d = rec.diagnostics
        assert np.isfinite(d.log_std) and d.kl_step >= 0.0
        if name in WITH_WEIGHTS:
            assert 1.0 <= d.ess <= 20.0
        else:
            assert d.ess is None
        if name in ADMD:
            assert d.ess == d.ess_y and 1.0 <= d.ess_z <= 20.0
        else:
            assert d.ess_z is None and d.ess_y is None
    out = tmp_path / "r.json"
    argv = ["ps_envs/LQR3-v0", "--solver", name, "--epochs", "1", "--episodes", "20"]
    assert ps_solve([*argv, "--out", str(out)]) == 0
    (row,) = json.loads(out.read_text())["history"]
    assert {f.name for f in dataclasses.fields(Diagnostics)} <= set(row)  # null if not reported
    assert np.isfinite(row["log_std"]) and row["kl_step"] >= 0.0
    assert (row["ess"] is None) == (name not in WITH_WEIGHTS)
    assert (row["ess_z"] is None) == (row["ess_y"] is None) == (name not in ADMD)
