"""The ``covariance`` and ``returns`` options (issue 8, section 1), against hand computations."""

from fractions import Fraction

import numpy as np
import pytest
from scipy.special import ndtri

from ps_solvers import make_solver, registry
from ps_solvers.distributions import FLOOR_ABS, FLOOR_REL, Gaussian, GaussianMixture, weighted_fit
from ps_solvers.weights import normalized_weights, rank_scores, scores, standardized_scores

X5 = np.array([[0.2, -0.1], [-0.3, 0.25], [0.05, 0.1], [0.4, 0.3], [-0.1, -0.35]])
R5 = np.array([0.4, 1.1, 0.0, 0.8, 0.5])
X5B = np.array([[0.3, 0.1], [-0.2, 0.3], [0.1, -0.2], [0.5, 0.0], [0.0, 0.2]])
R5B = np.array([0.9, 0.2, 0.5, 1.2, 0.1])
WEIGHTED = ["DMD", "ADMD-1", "ADMD-2"]  # the solvers with a ``returns`` option


def test_diagonal_fit_is_the_weighted_per_coordinate_variances():
    x = np.array([[0.0, 1.0], [2.0, 0.0], [1.0, 1.0], [0.0, -1.0]])
    w = np.array([0.1, 0.2, 0.3, 0.4])  # n_eff = 1 / 0.3 >= d + 1: unbiased factor, no floor
    mean = np.array([0.7, 0.0])
    var = [sum(w[m] * (x[m, j] - mean[j]) ** 2 for m in range(4)) for j in range(2)]
    var = np.array(var) / (1 - np.sum(w**2))  # 0.61 and 0.8 over 0.7, by hand
    np.testing.assert_allclose(var, [0.61 / 0.7, 0.8 / 0.7], rtol=1e-14)
    g = weighted_fit(x, np.log(w) - 800.0, diagonal=True)
    np.testing.assert_allclose(g.mean, mean, atol=1e-13)
    np.testing.assert_allclose(g.cov, np.diag(var), rtol=1e-12, atol=0)
    np.testing.assert_array_equal(g.chol, np.diag(np.diag(g.chol)))  # exactly diagonal


def test_diagonal_fit_of_a_degenerate_weighting_gets_the_same_floor():
    x = np.array([[0.0, 1.0], [2.0, 0.0], [1.0, 1.0], [0.0, -1.0]])
    w = np.array([0.7, 0.1, 0.1, 0.1])  # n_eff = 1 / 0.52 < d + 1: factor (d + 1) / d + floor
    mean = w @ x
    var = np.array([sum(w[m] * (x[m, j] - mean[j]) ** 2 for m in range(4)) for j in range(2)])
    floor = FLOOR_REL * x.var(axis=0) + FLOOR_ABS
    g = weighted_fit(x, np.log(w), diagonal=True)
    np.testing.assert_allclose(g.cov, np.diag(1.5 * var + floor), rtol=1e-13, atol=0)


def test_dmd_and_reps_diagonal_keep_the_diagonal_of_the_full_update():
    for name in ("DMD", "REPS"):
        full = registry.make_solver(name)
        diag = registry.make_solver(name, covariance="diagonal")
        a = full.tell(full.init(2), X5, R5).dist
        b = diag.tell(diag.init(2), X5, R5).dist
        np.testing.assert_array_equal(a.mean, b.mean)  # the same weights
        np.testing.assert_allclose(b.cov, np.diag(np.diag(a.cov)), rtol=1e-14, atol=0)


@pytest.mark.parametrize("name", ["ADMD-1", "ADMD-2"])
def test_admd_diagonal_has_diagonal_fits_and_distributions(name):
    solver = registry.make_solver(name, covariance="diagonal", restart=1)
    state = solver.init(2)
    for x, r in [(X5, R5), (X5B, R5B)]:  # the second update restarts: z <- x moment-matched
        prev = state
        state = solver.tell(state, x, r)
    assert state.restarts == 1
    parts = state.x.components if name == "ADMD-2" else (state.x,)
    for g in (*parts, state.z):
        np.testing.assert_array_equal(g.chol, np.diag(np.diag(g.chol)))
    full = registry.make_solver(name, restart=1).tell(prev, X5B, R5B)
    matched = full.x.moment_match()  # same z, y weights: the diagonal of the full moment match
    np.testing.assert_allclose(state.z.cov, np.diag(np.diag(matched.cov)), rtol=1e-12, atol=0)
    assert isinstance(state.x, GaussianMixture if name == "ADMD-2" else Gaussian)


def _states(name, returns, options):
    """Two updates of solver ``name`` with the given ``returns`` vectors; the fitted arrays."""
    solver = registry.make_solver(name, **options)
    state = solver.init(2)
    for x, r in zip((X5, X5B), returns, strict=True):
        state = solver.tell(state, x, r)
    x = state.dist if name == "DMD" else state.x
    parts = x.components if isinstance(x, GaussianMixture) else (x,)
    z = () if name == "DMD" else (state.z,)
    return [a for g in (*parts, *z) for a in (g.mean, g.chol)]


@pytest.mark.parametrize("name", WEIGHTED)
@pytest.mark.parametrize("covariance", ["full", "diagonal"])
def test_standardized_is_exactly_invariant_to_affine_returns(name, covariance):
    rng = np.random.default_rng(3)
    r = [rng.integers(-(10**6), 10**6, 5) / 1024.0 for _ in range(2)]
    a, b = 37.0, -123456.5
    t = [a * ri + b for ri in r]
    for ri, ti in zip(r, t, strict=True):  # a r + b is exact in float64: the same affine class
        assert all(
            Fraction(u) == a * Fraction(v) + Fraction(b) for u, v in zip(ti, ri, strict=True)
        )
    opts = {"returns": "standardized", "covariance": covariance}
    for p, q in zip(_states(name, r, opts), _states(name, t, opts), strict=True):
        np.testing.assert_array_equal(p, q)


def test_standardized_scores_formula_and_constant_returns():
    r = np.array([-3.0e20, 1.5, 2.25, 7.0e19, 0.0])
    np.testing.assert_allclose(standardized_scores(r), (r - r.mean()) / r.std(), rtol=1e-14)
    np.testing.assert_array_equal(
        standardized_scores(np.array([4.0, 8.0, 6.0])), [-(1.5**0.5), 1.5**0.5, 0.0]
    )
    np.testing.assert_array_equal(standardized_scores(np.full(4, -7.5)), np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        standardized_scores(np.array([0.0, -np.inf]))


@pytest.mark.parametrize("name", WEIGHTED)
@pytest.mark.parametrize("increasing", [np.exp, lambda r: r**3, lambda r: 1e20 * r - 5.0])
def test_rank_is_exactly_invariant_to_increasing_transforms(name, increasing):
    r = [R5, R5B]
    for p, q in zip(
        _states(name, r, {"returns": "rank"}),
        _states(name, [increasing(ri) for ri in r], {"returns": "rank"}),
        strict=True,
    ):
        np.testing.assert_array_equal(p, q)


def test_rank_scores_ties_share_the_mean_rank_and_minus_inf_ranks_last():
    r = np.array([2.0, -np.inf, 5.0, 2.0, -np.inf, 9.0])  # ranks 3.5, 1.5, 5, 3.5, 1.5, 6
    expected = ndtri((np.array([3.5, 1.5, 5.0, 3.5, 1.5, 6.0]) - 0.5) / 6)
    np.testing.assert_array_equal(rank_scores(r), expected)
    assert rank_scores(r)[5] > 0 > rank_scores(r)[1]


@pytest.mark.parametrize("how", ["raw", "standardized", "rank"])
def test_all_equal_returns_give_uniform_weights(how):
    r = np.full(5, -1234.5)
    w = normalized_weights(0.1 * scores(r, how))
    np.testing.assert_array_equal(w, np.full(5, 0.2))
    for name in WEIGHTED:
        solver = registry.make_solver(name, returns=how)
        state = solver.tell(solver.init(2), X5, r)
        x = state.dist if name == "DMD" else state.x.moment_match()
        uniform = weighted_fit(X5, np.zeros(5))  # z and y: the same uniform fit, so x is too
        np.testing.assert_allclose(x.mean, uniform.mean, rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(x.cov, uniform.cov, rtol=1e-13)


def test_options_are_registry_hyperparameters():
    for name in [*WEIGHTED, "REPS"]:
        assert registry.default_hyperparameters(name)["covariance"] == "full"
        kw = registry.parse_assignments(name, ["covariance=diagonal"])
        assert registry.make_solver(name, **kw).params.covariance == "diagonal"
        with pytest.raises(ValueError, match=r"covariance must be one of \('full', 'diagonal'\)"):
            registry.make_solver(name, covariance="diag")
    for name in WEIGHTED:
        assert registry.default_hyperparameters(name)["returns"] == "raw"
        kw = registry.parse_assignments(name, ["returns=rank", "covariance=diagonal"])
        assert kw == {"returns": "rank", "covariance": "diagonal"}
        with pytest.raises(ValueError, match=r"'raw', 'standardized', 'rank'"):
            registry.make_solver(name, returns="ranks")
    with pytest.raises(TypeError, match="returns"):
        registry.make_solver("REPS", returns="rank")  # its KL bound is already scale-free
    for name in ("PGPE", "CMA-ES"):
        with pytest.raises(TypeError, match="covariance"):
            registry.make_solver(name, covariance="diagonal")


def test_hyperparameter_errors_show_numpy_numbers_as_numbers():
    with pytest.raises(ValueError, match=r"^epsilon must be a finite number > 0, got -1\.0$"):
        make_solver("REPS", epsilon=np.float64(-1.0))
