"""Solver updates against hand computations on 3-5 samples, plus the robustness guarantees."""

import dataclasses
import warnings

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.stats import multivariate_normal as mvn

from ps_solvers import registry
from ps_solvers.admd import ADMD, ADMDParams, ADMDState
from ps_solvers.base import Solver
from ps_solvers.distributions import Gaussian, GaussianMixture
from ps_solvers.dmd import DMD, DMDParams
from ps_solvers.pgpe import PGPE, PGPEParams, PGPEState
from ps_solvers.protocol import ITERATIONS_PER_EPOCH
from ps_solvers.reps import REPS, REPSParams, solve_temperature

X4 = np.array([[0.1, -0.2], [0.3, 0.0], [-0.1, 0.2], [0.0, 0.1]])
R4 = np.array([1.0, 3.0, 2.0, 0.0])
X5 = np.array([[0.2, -0.1], [-0.3, 0.25], [0.05, 0.1], [0.4, 0.3], [-0.1, -0.35]])
R5 = np.array([0.4, 1.1, 0.0, 0.8, 0.5])
X5B = np.array([[0.3, 0.1], [-0.2, 0.3], [0.1, -0.2], [0.5, 0.0], [0.0, 0.2]])
R5B = np.array([0.9, 0.2, 0.5, 1.2, 0.1])


def fit_by_hand(x, log_w):
    """Weighted mean and unbiased weighted covariance, written out sample by sample."""
    w = np.exp(log_w - log_w.max())
    w = w / w.sum()
    assert 1 / np.sum(w**2) >= x.shape[1] + 1, "test data must not trigger the covariance floor"
    mean = sum(w[m] * x[m] for m in range(len(x)))
    cov = sum(w[m] * np.outer(x[m] - mean, x[m] - mean) for m in range(len(x)))
    return mean, cov / (1 - np.sum(w**2))


def test_dmd_hand_computed():
    solver = DMD(DMDParams(eta=0.5))
    state = solver.tell(solver.init(2), X4, R4)
    mean, cov = fit_by_hand(X4, 0.5 * R4)
    np.testing.assert_allclose(state.dist.mean, mean, rtol=1e-12)
    np.testing.assert_allclose(state.dist.cov, cov, rtol=1e-12)
    assert state.iteration == 1


def _mix_moments(lam, mz, cz, my, cy):
    mean = lam * mz + (1 - lam) * my
    cov = lam * (cz + np.outer(mz - mean, mz - mean)) + (1 - lam) * (
        cy + np.outer(my - mean, my - mean)
    )
    return mean, cov


@pytest.mark.parametrize("variant", ["gaussian", "mixture"])
def test_admd_two_steps_hand_computed(variant):
    eta, v, gamma, c = 0.7, 2.0, 1.5, 0.05
    solver = ADMD(ADMDParams(eta=eta, v=v, gamma=gamma, variant=variant, init_cov=c))
    s1 = solver.tell(solver.init(2), X5, R5)
    s2 = solver.tell(s1, X5B, R5B)
    # step k = 0: z_0 = x_0, so the importance ratio is 1
    mz1, cz1 = fit_by_hand(X5, 1 * eta / v * R5)
    my1, cy1 = fit_by_hand(X5, gamma * eta * R5)
    lam0 = v / (v + 1)
    mx1, cx1 = _mix_moments(lam0, mz1, cz1, my1, cy1)
    # step k = 1: samples from x_1, importance ratio z_1 / x_1
    if variant == "mixture":
        px1 = lam0 * mvn(mz1, cz1).pdf(X5B) + (1 - lam0) * mvn(my1, cy1).pdf(X5B)
    else:
        px1 = mvn(mx1, cx1).pdf(X5B)
    log_wz = mvn(mz1, cz1).logpdf(X5B) - np.log(px1) + 2 * eta / v * R5B
    mz2, cz2 = fit_by_hand(X5B, log_wz)
    my2, cy2 = fit_by_hand(X5B, gamma * eta * R5B)
    lam1 = v / (v + 2)
    mx2, cx2 = _mix_moments(lam1, mz2, cz2, my2, cy2)
    assert s2.k == 2 and s2.iteration == 2 and s2.restarts == 0
    np.testing.assert_allclose(s2.z.mean, mz2, rtol=1e-10)
    np.testing.assert_allclose(s2.z.cov, cz2, rtol=1e-10)
    np.testing.assert_allclose(solver.mean(s2), mx2, rtol=1e-10)
    np.testing.assert_allclose(s2.x.cov, cx2, rtol=1e-10)
    if variant == "mixture":
        assert isinstance(s2.x, GaussianMixture)
        np.testing.assert_allclose(s2.x.weights, [lam1, 1 - lam1], rtol=1e-15)
        np.testing.assert_allclose(s2.x.components[1].mean, my2, rtol=1e-10)
        np.testing.assert_allclose(s2.x.components[1].cov, cy2, rtol=1e-10)
    else:
        assert isinstance(s2.x, Gaussian)


def test_admd_lambda_schedule_and_periodic_restart():
    v = 3.0
    solver = ADMD(ADMDParams(v=v, variant="mixture", restart=2))
    rng = np.random.default_rng(0)
    state = solver.init(2)
    seen = []
    for _ in range(5):
        k = state.k
        x = solver.ask(state, rng, 20)
        state = solver.tell(state, x, -np.sum(x**2, axis=1))
        seen.append((k, state.k, state.restarts))
        np.testing.assert_allclose(state.x.weights[0], v / (v + k + 1), rtol=1e-15)
    # restart after every 2 epochs * ITERATIONS_PER_EPOCH (2) = 4 iterations: k resets after the 4th
    assert ITERATIONS_PER_EPOCH == 2
    assert seen == [(0, 1, 0), (1, 2, 0), (2, 3, 0), (3, 0, 1), (0, 1, 1)]


def test_admd_restart_counts_the_runs_epochs():
    """restart=1 after init(dim, iterations_per_epoch=3): a restart every 3 iterations."""
    solver = ADMD(ADMDParams(restart=1))
    state, rng = solver.init(2, iterations_per_epoch=3), np.random.default_rng(0)
    ks = []
    for _ in range(7):
        x = solver.ask(state, rng, 10)
        state = solver.tell(state, x, -np.sum(x**2, axis=1))
        ks.append(state.k)
    assert ks == [1, 2, 0, 1, 2, 0, 1] and state.restarts == 2
    with pytest.raises(ValueError, match="iterations_per_epoch must be an integer >= 1"):
        solver.init(2, iterations_per_epoch=0)


def test_admd_restart_counts_protocol_epochs():
    """restart=1: one restart every ITERATIONS_PER_EPOCH iterations (the default of init)."""
    solver = ADMD(ADMDParams(restart=1))
    state, rng = solver.init(2), np.random.default_rng(0)
    ks = []
    for _ in range(2 * ITERATIONS_PER_EPOCH):
        x = solver.ask(state, rng, 10)
        state = solver.tell(state, x, -np.sum(x**2, axis=1))
        ks.append(state.k)
    assert ks == [(i + 1) % ITERATIONS_PER_EPOCH for i in range(2 * ITERATIONS_PER_EPOCH)]
    assert state.restarts == 2


def test_admd_defaults_are_admd1():
    assert ADMD().params == registry.make_solver("ADMD-1").params
    assert ADMD().name == "ADMD-1" and ADMD().params.restart == 30
    assert registry.default_hyperparameters("ADMD-1") == {
        f: getattr(ADMDParams(), f) for f in registry.hyperparameter_types("ADMD-1")
    }


def test_restart_sets_z_to_moment_matched_x():
    solver = ADMD(ADMDParams(variant="mixture", restart=1))
    last_of_epoch = dataclasses.replace(solver.init(2), iteration=ITERATIONS_PER_EPOCH - 1)
    state = solver.tell(last_of_epoch, X5, R5)
    assert state.k == 0 and state.restarts == 1
    np.testing.assert_allclose(state.z.mean, state.x.mean, rtol=1e-14)
    np.testing.assert_allclose(state.z.cov, state.x.cov, rtol=1e-12)


def _far_z_state():
    """x_0 = N(0, 0.05 I), but z_0 far at +3: the momentum step moves x towards low returns."""
    x0 = Gaussian.isotropic(2, 0.05)
    return ADMDState(x0, Gaussian(np.array([3.0, 3.0]), np.sqrt(0.05) * np.eye(2)))


def test_function_restart_triggers_on_constructed_case():
    x = np.array([[0.2, 0.1], [-0.2, -0.1], [0.1, -0.1], [-0.1, 0.2], [0.05, 0.05]])
    r = -x.sum(axis=1)  # returns favour negative theta; z pulls towards +3
    params = ADMDParams(eta=0.1, adaptive_restart="function")
    new = ADMD(params).tell(_far_z_state(), x, r)
    plain = ADMD(dataclasses.replace(params, adaptive_restart=None)).tell(_far_z_state(), x, r)
    log_ratio = mvn(plain.x.mean, plain.x.cov).logpdf(x) - mvn(
        np.zeros(2), 0.05 * np.eye(2)
    ).logpdf(x)
    w = np.exp(log_ratio - log_ratio.max())
    assert (w / w.sum()) @ r - r.mean() < 0  # the estimator, by hand
    assert new.k == 0 and new.restarts == 1 and plain.k == 1
    # the same data with the sign of the returns flipped improves J: no restart
    assert ADMD(params).tell(ADMD(params).init(2), x, -r).k == 1


def test_speed_restart_compares_kl_of_consecutive_steps():
    params = ADMDParams(adaptive_restart="speed")
    solver = ADMD(params)
    first = solver.tell(solver.init(2), X5, R5)
    assert first.k == 1  # nothing to compare with yet
    x0, x1 = solver.init(2).x, first.x
    s0, s1 = x0.cov, x1.cov
    d = x0.mean - x1.mean
    kl = 0.5 * (
        np.trace(np.linalg.solve(s0, s1))
        + d @ np.linalg.solve(s0, d)
        - 2
        + np.log(np.linalg.det(s0) / np.linalg.det(s1))
    )
    assert first.last_kl == pytest.approx(kl, rel=1e-10)
    slow = dataclasses.replace(first, last_kl=1e3)  # previous step much larger: restart
    assert solver.tell(slow, X5B, R5B).restarts == 1
    fast = dataclasses.replace(first, last_kl=0.0)  # previous step zero: no restart
    assert solver.tell(fast, X5B, R5B).restarts == 0


def reps_dual_by_hand(eta, r, eps):
    return eta * eps + eta * np.log(np.mean(np.exp((r - r.max()) / eta))) + r.max()


def test_reps_hand_computed_dual_kl_and_fit():
    r, eps = R5 * 3.0, 0.3
    state = REPS(REPSParams(epsilon=eps)).tell(REPS().init(2), X5, r)
    ref = minimize_scalar(
        reps_dual_by_hand,
        bounds=(1e-3, 1e3),
        args=(r, eps),
        method="bounded",
        options={"xatol": 1e-12},
    )
    assert state.eta == pytest.approx(ref.x, rel=1e-6)
    w = np.exp((r - r.max()) / state.eta)
    w = w / w.sum()
    assert np.sum(w * np.log(5 * w)) == pytest.approx(eps, abs=1e-6)
    assert state.kl == pytest.approx(eps, abs=1e-6)
    mean, cov = fit_by_hand(X5, np.log(w))
    np.testing.assert_allclose(state.dist.mean, mean, rtol=1e-10)
    np.testing.assert_allclose(state.dist.cov, cov, rtol=1e-10)


def test_reps_inactive_bound_and_scale_equivariance():
    r = R5.copy()
    state = REPS(REPSParams(epsilon=5.0)).tell(REPS().init(2), X5, r)  # 5 > log(5): inactive
    assert state.kl < 5.0 and state.kl == pytest.approx(np.log(5), abs=1e-6)
    np.testing.assert_allclose(state.dist.mean, X5[np.argmax(r)], atol=1e-9)
    eta = solve_temperature(r, 0.4)  # g(eta; a r + b) = a g(eta / a; r) + b
    assert solve_temperature(1e24 * r - 3e24, 0.4) == pytest.approx(1e24 * eta, rel=1e-9)
    assert solve_temperature(np.full(5, 2.0), 0.4) == np.inf


def _pgpe_grad_by_hand(mu, sigma, x, r):
    g = np.array(
        [np.concatenate(((t - mu) / sigma**2, ((t - mu) ** 2 - sigma**2) / sigma**3)) for t in x]
    )
    b = np.array([np.mean(r * g[:, j] ** 2) / np.mean(g[:, j] ** 2) for j in range(g.shape[1])])
    return np.mean([g[m] * (r[m] - b) for m in range(len(x))], axis=0)


def test_pgpe_hand_computed_gradient_and_step_length():
    mu, sigma, eta = np.array([0.1, -0.2]), np.array([0.3, 0.5]), 1e-3
    state = PGPEState(mu, sigma)
    new = PGPE(PGPEParams(eta=eta)).tell(state, X4, R4)
    grad = _pgpe_grad_by_hand(mu, sigma, X4, R4)
    step = np.sqrt(eta) * grad / np.linalg.norm(grad)
    np.testing.assert_allclose(new.mu, mu + step[:2], rtol=1e-12)
    np.testing.assert_allclose(new.sigma, sigma + step[2:], rtol=1e-12)
    moved = np.concatenate((new.mu - mu, new.sigma - sigma))
    assert np.linalg.norm(moved) == pytest.approx(np.sqrt(eta), rel=1e-12)


def test_pgpe_symmetric_hand_computed():
    mu, sigma, eta = np.array([0.1, -0.2]), np.array([0.3, 0.5]), 1e-3
    eps = np.array([[0.2, -0.1], [-0.3, 0.4], [0.05, 0.6]])
    x = np.vstack((mu + eps, mu - eps))
    r = np.array([1.0, 0.2, 0.7, 0.4, 0.9, 0.1])
    rp, rm = r[:3], r[3:]
    gm = np.mean(eps / sigma**2 * ((rp - rm) / 2)[:, None], axis=0)
    gs_each = (eps**2 - sigma**2) / sigma**3
    rbar = (rp + rm) / 2
    b = np.mean(rbar[:, None] * gs_each**2, axis=0) / np.mean(gs_each**2, axis=0)
    gs = np.mean(gs_each * (rbar[:, None] - b), axis=0)
    step = np.sqrt(eta) * np.concatenate((gm, gs)) / np.linalg.norm(np.concatenate((gm, gs)))
    new = PGPE(PGPEParams(eta=eta, symmetric=True)).tell(PGPEState(mu, sigma), x, r)
    np.testing.assert_allclose(new.mu, mu + step[:2], rtol=1e-12)
    np.testing.assert_allclose(new.sigma, sigma + step[2:], rtol=1e-12)
    with pytest.raises(ValueError, match="symmetric"):
        PGPE(PGPEParams(symmetric=True)).tell(PGPEState(mu, sigma), X4, R4)
    with pytest.raises(ValueError, match="even"):
        PGPE(PGPEParams(symmetric=True)).ask(PGPEState(mu, sigma), np.random.default_rng(0), 5)


def test_pgpe_sigma_floor():
    state = PGPEState(np.zeros(2), np.array([0.01, 0.01]))
    x = np.array([[0.0, 0.0], [0.001, 0.0], [0.0, 0.001], [0.02, 0.02]])
    r = np.array([1.0, 1.0, 1.0, -5.0])  # shrinking sigma is rewarded; a huge step overshoots
    new = PGPE(PGPEParams(eta=100.0, min_sigma_ratio=0.1)).tell(state, x, r)
    assert np.all(new.sigma >= 0.1 * 0.01 - 1e-18) and np.any(new.sigma == 0.1 * 0.01)


# ---------------------------------------------------------------- every registered solver
ALL = list(registry.SOLVERS)


def sphere(x):
    return -np.sum((x - 1.0) ** 2, axis=1)  # maximized at theta = 1


def run(name, seed=0, iterations=3, n=20, dim=3, f=sphere):
    solver = registry.make_solver(name)
    rng = np.random.default_rng(seed)
    state = solver.init(dim)
    for _ in range(iterations):
        x = solver.ask(state, rng, n)
        state = solver.tell(state, x, f(x))
    return solver, state


def snapshot(obj):
    """All numbers in a state, as one flat float array (pycma: mean, sigma, C)."""
    if hasattr(obj, "es"):
        return np.concatenate((obj.es.mean, [obj.es.sigma], obj.es.sm.C.ravel()))
    if dataclasses.is_dataclass(obj):
        return np.concatenate([snapshot(getattr(obj, f.name)) for f in dataclasses.fields(obj)])
    if isinstance(obj, tuple):
        return np.concatenate([snapshot(o) for o in obj])
    if obj is None:  # a diagnostic the solver does not report
        return np.zeros(0)
    return np.atleast_1d(np.asarray(obj, dtype=np.float64)).ravel()


@pytest.mark.parametrize("name", ALL)
def test_api_shapes_and_initial_distribution(name):
    solver = registry.make_solver(name)
    state = solver.init(4)
    np.testing.assert_array_equal(solver.mean(state), np.zeros(4))
    x = solver.ask(state, np.random.default_rng(0), 4000)
    assert x.shape == (4000, 4)
    np.testing.assert_allclose(np.cov(x.T), 0.05 * np.eye(4), atol=0.01)
    assert solver.name == name


@pytest.mark.parametrize("name", ALL)
def test_protocol_and_evaluation_samples(name):
    """Every solver is a ``Solver``; ``sample`` draws what ``ask`` would, without a tell.

    (pycma's ``ask`` fixes the population to be told, so its evaluation draws are extra asks.)
    """
    solver = registry.make_solver(name)
    assert isinstance(solver, Solver)
    state = solver.init(3)
    x = solver.ask(state, np.random.default_rng(0), 6)
    state = solver.tell(state, x, sphere(x))
    drawn = solver.sample(state, np.random.default_rng(1), 4)
    assert drawn.shape == (4, 3)
    if name != "CMA-ES":
        np.testing.assert_array_equal(drawn, solver.ask(state, np.random.default_rng(1), 4))
    with pytest.raises(TypeError, match=type(solver.params).__name__):
        type(solver)(object())


@pytest.mark.parametrize("name", ALL)
def test_same_seed_gives_bit_identical_states(name):
    a = snapshot(run(name, seed=7)[1])
    b = snapshot(run(name, seed=7)[1])
    c = snapshot(run(name, seed=8)[1])
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c, equal_nan=True)


def test_no_global_numpy_random_use():
    np.random.seed(12345)  # noqa: NPY002 (the point: watch the global state)
    before = np.random.get_state()  # noqa: NPY002
    for name in ALL:
        run(name, iterations=3)
    after = np.random.get_state()  # noqa: NPY002
    assert before[0] == after[0] and np.array_equal(before[1], after[1]) and before[2:] == after[2:]


@pytest.mark.parametrize("name", ALL)
def test_sign_mean_moves_towards_maximum(name):
    solver, state = run(name, seed=1, iterations=30, n=50, dim=3)
    mean = solver.mean(state)
    assert np.linalg.norm(mean - 1.0) < np.sqrt(3) - 0.05  # started at distance sqrt(3)
    assert mean.sum() > 0.1  # moved along +(1, 1, 1); a flipped sign moves the other way


@pytest.mark.parametrize("name", ALL)
def test_huge_returns_do_not_overflow(name):
    def huge(x):  # unstable-LQR-like: returns spread over 1e24
        return -1e24 * np.sum(x**2, axis=1) - 1e22

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        solver, state = run(name, iterations=3, f=huge)
    assert np.all(np.isfinite(snapshot(state))) and np.all(np.isfinite(solver.mean(state)))


@pytest.mark.parametrize("name", ALL)
def test_bad_told_input_raises(name):
    solver = registry.make_solver(name)
    state = solver.init(2)
    x = solver.ask(state, np.random.default_rng(0), 6)
    r = sphere(x)
    r[[1, 4]] = [np.nan, np.inf]
    with pytest.raises(ValueError, match=r"indices \[1, 4\]"):
        solver.tell(state, x, r)
    with pytest.raises(ValueError, match="shape"):
        solver.tell(state, x[:, :1], sphere(x))
    with pytest.raises(ValueError, match="shape"):
        solver.tell(state, x, sphere(x)[:5])


@pytest.mark.parametrize(
    ("cls", "kwargs", "field"),
    [
        (DMDParams, {"eta": 0.0}, "eta"),
        (DMDParams, {"eta": float("nan")}, "eta"),
        (DMDParams, {"init_cov": -1.0}, "init_cov"),
        (ADMDParams, {"v": -1.0}, "v"),
        (ADMDParams, {"gamma": "1"}, "gamma"),
        (ADMDParams, {"restart": 0}, "restart"),
        (ADMDParams, {"restart": 2.5}, "restart"),
        (ADMDParams, {"variant": "both"}, "variant"),
        (ADMDParams, {"adaptive_restart": "gradient"}, "adaptive_restart"),
        (REPSParams, {"epsilon": 0.0}, "epsilon"),
        (PGPEParams, {"eta": -0.1}, "eta"),
        (PGPEParams, {"min_sigma_ratio": 1.0}, "min_sigma_ratio"),
        (PGPEParams, {"symmetric": "yes"}, "symmetric"),
    ],
)
def test_invalid_hyperparameters_raise(cls, kwargs, field):
    with pytest.raises(ValueError, match=field):
        cls(**kwargs)


def test_registry_errors_and_parsing():
    with pytest.raises(ValueError, match="allowed: DMD, ADMD-1, ADMD-2, REPS, PGPE, CMA-ES"):
        registry.make_solver("NES")
    with pytest.raises(TypeError, match="allowed: eta, init_cov"):
        registry.make_solver("DMD", step=0.1)
    with pytest.raises(TypeError, match="variant"):
        registry.make_solver("ADMD-1", variant="mixture")
    assert registry.make_solver("ADMD-1").params.restart == 30
    assert registry.make_solver("ADMD-2").params.variant == "mixture"
    types = registry.hyperparameter_types("ADMD-2")
    assert types["eta"] is float and "variant" not in types
    kw = registry.parse_assignments("ADMD-1", ["eta=0.2", "restart=none", "adaptive_restart=speed"])
    assert kw == {"eta": 0.2, "restart": None, "adaptive_restart": "speed"}
    assert registry.parse_assignments("PGPE", ["symmetric=true"]) == {"symmetric": True}
    with pytest.raises(ValueError, match="restart"):
        registry.parse_assignments("ADMD-1", ["restart=often"])
    with pytest.raises(TypeError, match="allowed"):
        registry.parse_assignments("REPS", ["eta=1"])


def test_cmaes_population_is_fixed_by_first_ask():
    solver = registry.make_solver("CMA-ES")
    state = solver.init(2)
    rng = np.random.default_rng(0)
    x = solver.ask(state, rng, 8)
    with pytest.raises(ValueError, match="population size is 8"):
        solver.ask(state, rng, 9)
    state = solver.tell(state, x, sphere(x))
    assert state.iteration == 1 and solver.ask(state, rng, 8).shape == (8, 2)


def test_cmaes_mean_and_evaluation_samples_follow_pycma():
    """The mean is pycma's ``xfavorite``; extra evaluation samples leave the run unchanged."""
    from ps_solvers import make_solver

    target = np.arange(5.0)
    scales = np.logspace(0, 6, 5)

    def run(interleave):
        solver, rng, other = (
            make_solver("CMA-ES"),
            np.random.default_rng(0),
            np.random.default_rng(1),
        )
        state = solver.init(5)
        for _ in range(60):
            x = solver.ask(state, rng, 20)
            state = solver.tell(state, x, -np.sum((x - target) ** 2 * scales, axis=1))
            if interleave:
                extra = solver.sample(state, other, 37)
        return solver, state, (extra if interleave else None)

    (solver, a, _), (_, b, extra) = run(False), run(True)
    np.testing.assert_array_equal(solver.mean(a), solver.mean(b))
    np.testing.assert_array_equal(solver.mean(a), a.strategy.es.result.xfavorite)
    assert extra.shape == (37, 5)
    spread = np.abs(extra.mean(axis=0) - solver.mean(b))
    assert np.all(spread < 5 * extra.std(axis=0) / np.sqrt(37) + 1e-12)
