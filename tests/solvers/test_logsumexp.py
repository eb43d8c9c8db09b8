"""ps_solvers.logsumexp gives scipy.special.logsumexp's bits on the inputs the solvers see."""

import numpy as np
import pytest
from scipy.special import logsumexp as scipy_logsumexp

from ps_solvers.logsumexp import logsumexp


def _same(ours, theirs) -> bool:
    ours, theirs = np.asarray(ours), np.asarray(theirs)
    if ours.shape != theirs.shape or ours.dtype != theirs.dtype:
        return False
    nan = np.isnan(theirs)
    return bool(np.array_equal(np.isnan(ours), nan) and np.array_equal(ours[~nan], theirs[~nan]))


def _inputs(rng, count):
    """Random 1-d arrays of many scales, with ties, -inf, inf, NaN and all -inf among them."""
    for trial in range(count):
        k = int(rng.integers(1, 200))
        a = rng.normal(size=k) * 10 ** rng.uniform(-3, 25)
        if trial % 5 == 0:
            a = np.round(a)  # ties, including ties at the maximum
        if trial % 3 == 0:
            a = a - a.max()  # as the solvers call it: the maximum at 0
        if trial % 7 == 0:
            a[rng.integers(k)] = -np.inf
        if trial % 11 == 0:
            a[rng.integers(k)] = np.inf
        if trial % 13 == 0:
            a[rng.integers(k)] = np.nan
        if trial % 17 == 0:
            a[:] = -np.inf
        yield a


def test_1d_bits_equal_scipy():
    rng = np.random.default_rng(0)
    with np.errstate(invalid="ignore"):
        bad = [a for a in _inputs(rng, 3000) if not _same(logsumexp(a), scipy_logsumexp(a))]
    assert not bad, f"{len(bad)} inputs differ, first {bad[0]!r}"


@pytest.mark.parametrize("axis", [None, 0, 1, (0, 1)])
def test_2d_axes_bits_equal_scipy(axis):
    rng = np.random.default_rng(1)
    with np.errstate(invalid="ignore"):
        for a in _inputs(rng, 500):
            b = np.resize(a, (3, len(a)))
            b[1] -= 1.0
            assert _same(logsumexp(b, axis=axis), scipy_logsumexp(b, axis=axis)), (b, axis)


@pytest.mark.parametrize(
    "a", [[0.0], [0.0, 0.0], [1, 2, 3], np.float64(2.5), [], [-np.inf, -np.inf], [np.float32(1.5)]]
)
def test_edge_cases_equal_scipy(a):
    assert _same(logsumexp(a), scipy_logsumexp(a))


def test_closed_forms():
    assert logsumexp([0.0, 0.0]) == np.log(2.0)
    assert logsumexp([3.0]) == 3.0
    assert logsumexp([-np.inf, 5.0]) == 5.0
    assert np.isneginf(logsumexp([-np.inf, -np.inf]))
    assert np.isclose(logsumexp([1e300, 1e300]), 1e300 + np.log(2.0))


def test_complex_is_refused():
    with pytest.raises(TypeError, match="real"):
        logsumexp(np.array([1j]))
