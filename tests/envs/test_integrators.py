"""The fixed-step Runge-Kutta integrator: tableau consistency, convergence order, batching."""

import numpy as np
import pytest

from ps_envs.integrators import DOP853, ButcherTableau, ExplicitRK, sin_cos

Y0 = np.array([[1.0, 0.0], [0.3, -0.7], [-1.2, 0.5]])
M = np.array([[-0.5, 2.0], [-2.0, -0.5]])  # damped rotation, eigenvalues -0.5 +- 2i
T_END = 2.0


def linear_rhs(z, out):
    np.copyto(out, M @ z)


def linear_exact(t):
    """y(t) = expm(M t) y0 = exp(-t/2) [[cos 2t, sin 2t], [-sin 2t, cos 2t]] y0."""
    c, s = np.cos(2 * t), np.sin(2 * t)
    return Y0 @ (np.exp(-0.5 * t) * np.array([[c, s], [-s, c]])).T


def spiral_rhs(z, out):
    """x' = -y r^2, y' = x r^2: r is constant, so the point turns at angular speed r^2."""
    r2 = z[0] ** 2 + z[1] ** 2
    out[0] = -z[1] * r2
    out[1] = z[0] * r2


def spiral_exact(t):
    ang = (Y0**2).sum(axis=1) * t
    c, s = np.cos(ang), np.sin(ang)
    return np.column_stack([c * Y0[:, 0] - s * Y0[:, 1], s * Y0[:, 0] + c * Y0[:, 1]])


def test_dop853_tableau_is_consistent():
    t = DOP853
    assert (t.stages, t.order) == (12, 8)
    np.testing.assert_allclose(t.a.sum(axis=1), t.c, atol=1e-14)
    assert t.b.sum() == pytest.approx(1.0, abs=1e-14)
    assert np.all(np.triu(t.a) == 0)
    # the quadrature order conditions of an 8th-order method: sum b c^(k-1) = 1/k, k <= 8
    for k in range(1, 9):
        assert t.b @ t.c ** (k - 1) == pytest.approx(1.0 / k, abs=1e-13)


@pytest.mark.parametrize(("rhs", "exact"), [(linear_rhs, linear_exact), (spiral_rhs, spiral_exact)])
def test_dop853_has_order_8(rhs, exact):
    """Halving the step divides the global error by about 2^8."""
    errors = [
        np.abs(ExplicitRK(DOP853, T_END, n)(rhs, Y0) - exact(T_END)).max() for n in (4, 8, 16)
    ]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-10
    assert np.all((rates > 7.5) & (rates < 8.7)), rates


def test_one_step_of_a_constant_rate_is_exact():
    """y' = c: every consistent scheme gives y0 + c dt."""

    def const(z, out, rate):
        out[:] = rate[:, None]

    rate = np.array([2.0, -3.0])
    y = ExplicitRK(DOP853, 0.5, 3)(const, Y0, rate)
    np.testing.assert_allclose(y, Y0 + 0.5 * rate, rtol=0, atol=1e-15)


def test_batch_rows_are_bit_identical_to_single_rows():
    rng = np.random.default_rng(3)
    y = rng.normal(size=(257, 2))
    rk = ExplicitRK(DOP853, 0.3, 2)
    batch = rk(spiral_rhs, y)
    single = np.concatenate([rk(spiral_rhs, y[i : i + 1]) for i in range(len(y))])
    assert np.array_equal(batch, single)


def test_input_not_modified_and_output_layout():
    y = Y0.copy()
    out = ExplicitRK(DOP853, 0.1)(linear_rhs, y)
    assert np.array_equal(y, Y0)
    assert out.shape == Y0.shape and out.dtype == np.float64 and out.flags.c_contiguous
    assert ExplicitRK(DOP853, 0.1, 4).evaluations == 48


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": -1.0}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"dt": 1.0, "substeps": 0}, "substeps"),
        ({"dt": 1.0, "substeps": 1.5}, "substeps"),
    ],
)
def test_bad_integrator_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ExplicitRK(DOP853, **kwargs)


def test_bad_tableaus():
    with pytest.raises(ValueError, match="lower triangular"):
        ButcherTableau("implicit", 1, np.array([[1.0]]), np.array([1.0]), np.array([1.0]))
    with pytest.raises(ValueError, match="must be"):
        ButcherTableau("bad", 1, np.zeros((2, 2)), np.array([1.0]), np.array([0.0]))


def test_sin_cos_matches_numpy():
    x = np.concatenate(
        [np.linspace(-20.0, 20.0, 100_001), [0.0, np.pi, -np.pi, np.pi / 2, -np.pi / 2, 1e8]]
    )
    s, c = sin_cos(x)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=4e-16)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=4e-16)
    assert sin_cos(np.zeros(1)) == (0.0, 1.0)
