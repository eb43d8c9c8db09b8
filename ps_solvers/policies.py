"""Features and batched linear policies: M parameter vectors act on M observations at once.

A policy maps flat parameter vectors ``theta`` (rows of an ``(M, n_params)`` array) to actions.
``W = theta.reshape(n_out, n_features)``; a :class:`LinearPolicy` outputs ``W phi(s)`` and a
:class:`DiscretePolicy` outputs ``argmax_j (W phi(s))_j``. There is no bias beyond whatever
constant the features contain (Fourier features include the constant ``c = 0`` term, RBF
features a constant 1).

Beside the source's Fourier features (the protocol's default), two policy classes of ours (an
extension, chosen with ``policy="rbf"`` / ``"mlp"``, :func:`ps_solvers.protocol.policy_for`):
:class:`RBFFeatures` (Gaussian radial basis functions on a grid, under a linear or argmax
policy) and :class:`MLPPolicy` (a one-hidden-layer tanh network whose parameters are offsets
from a fixed, seeded random network). Every row's actions are computed elementwise or by one
matrix-vector product per row, so they do not depend on the batch the row is in.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "DiscretePolicy",
    "FourierFeatures",
    "IdentityFeatures",
    "LinearPolicy",
    "MLPPolicy",
    "RBFFeatures",
]


@dataclass(frozen=True)
class IdentityFeatures:
    """``phi(s) = s`` for an observation of length ``dim``."""

    dim: int

    @property
    def n_features(self) -> int:
        """Number of features (= ``dim``)."""
        return self.dim

    def __call__(self, obs: np.ndarray, dtype: type = np.float64) -> np.ndarray:
        """Features of a batch of observations ``(M, dim)`` -> ``(M, dim)`` float64 (a copy)."""
        return np.array(obs, dtype=dtype)


@dataclass(frozen=True)
class FourierFeatures:
    """Coupled Fourier basis (Konidaris et al. 2011) over a box ``[low, high]``.

    All ``(order + 1)^k`` frequency vectors ``c in {0..order}^k``; feature
    ``cos(pi c . (s - low) / (high - low))``; ``c = 0`` gives the constant feature.

    Args:
        low: lower corner of the box, length k.
        high: upper corner, length k, ``high > low`` componentwise.
        order: highest frequency per dimension, >= 0.
    """

    low: tuple[float, ...]
    high: tuple[float, ...]
    order: int
    _scaled: np.ndarray = field(init=False, repr=False, compare=False)
    _offset: np.ndarray = field(init=False, repr=False, compare=False)
    _levels: tuple[np.ndarray, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        low = np.asarray(self.low, dtype=np.float64)
        high = np.asarray(self.high, dtype=np.float64)
        if low.ndim != 1 or low.shape != high.shape:
            raise ValueError(f"low and high must be 1-d of equal length, got {low} and {high}")
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high > low)):
            raise ValueError(f"need finite bounds with high > low, got low={low}, high={high}")
        if not isinstance(self.order, (int, np.integer)) or self.order < 0:
            raise ValueError(f"order must be a non-negative integer, got {self.order!r}")
        freqs = np.array(list(itertools.product(range(self.order + 1), repeat=len(low))), float)
        # pi c . (s - low) / (high - low) = s @ (pi c / span).T - pi c . (low / span)
        span = high - low
        scaled = np.pi * freqs / span  # (F, k)
        object.__setattr__(self, "_scaled", np.ascontiguousarray(scaled.T, dtype=np.float32))
        object.__setattr__(self, "_offset", (scaled @ low).astype(np.float32)[:, None])
        # dimension j's factors pi c_j / span_j, c_j = 0..order (feature c's is that of c_j)
        k, levels = len(low), np.arange(self.order + 1)
        stride = [(self.order + 1) ** (k - 1 - j) for j in range(k)]  # product order: c_0 first
        factors = tuple(self._scaled[j, levels * stride[j]][:, None] for j in range(k))
        object.__setattr__(self, "_levels", factors)

    @property
    def n_features(self) -> int:
        """Number of features, ``(order + 1)^k``."""
        return self._scaled.shape[1]

    def __call__(self, obs: np.ndarray, dtype: type = np.float32) -> np.ndarray:
        """Features of a batch of observations ``(M, k)`` -> ``(M, n_features)``, C order.

        Computed in float32, the observations' own precision, elementwise in a fixed order
        (``((s_0 f_0 + s_1 f_1) + ...) - offset``, then ``cos``), so that a row's features do
        not depend on the batch it is in; returned as ``dtype`` (float32, or float64 exactly).
        Each product ``s_j f_j`` takes only ``order + 1`` values per row: they are computed once
        and summed by broadcasting, features along the rows (long inner loops).
        """
        obs = np.asarray(obs, dtype=np.float32)
        n = len(obs)
        angles = self._levels[0] * obs[:, 0]  # (order + 1, M)
        for j in range(1, obs.shape[1]):
            angles = (angles[:, None, :] + self._levels[j] * obs[:, j]).reshape(-1, n)
        angles -= self._offset
        np.cos(angles, out=angles)
        return angles.T.astype(dtype, order="C")


def _box(low: tuple[float, ...], high: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``low`` and ``high`` as float64 arrays, checked: 1-d, equal length, finite, high > low."""
    lo = np.asarray(low, dtype=np.float64)
    hi = np.asarray(high, dtype=np.float64)
    if lo.ndim != 1 or lo.shape != hi.shape or len(lo) == 0:
        raise ValueError(f"low and high must be 1-d of equal length, got {lo} and {hi}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        raise ValueError(f"need finite bounds with high > low, got low={lo}, high={hi}")
    return lo, hi


@dataclass(frozen=True)
class RBFFeatures:
    """Gaussian radial basis functions on a regular grid over a box, and a constant 1.

    ``per_dim`` centres per dimension, evenly spaced from ``low`` to ``high`` (all
    ``per_dim^k`` grid points); feature ``i`` is ``exp(-|(s - c_i) / w|^2 / 2)`` with
    ``w = width * (high - low) / (per_dim - 1)`` per dimension (``width`` grid spacings). The
    last feature is the constant 1 (the policy's bias). With ``per_dim = 3`` a 3-dimensional
    box has 28 features, one more than Fourier order 2.

    Args:
        low: lower corner of the box, length k.
        high: upper corner, length k, ``high > low`` componentwise.
        per_dim: centres per dimension, >= 2.
        width: the Gaussians' scale in grid spacings, > 0.
    """

    low: tuple[float, ...]
    high: tuple[float, ...]
    per_dim: int = 3
    width: float = 1.0
    _centres: tuple[np.ndarray, ...] = field(init=False, repr=False, compare=False)
    _inv_w: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lo, hi = _box(self.low, self.high)
        if isinstance(self.per_dim, bool) or not isinstance(self.per_dim, (int, np.integer)):
            raise ValueError(f"per_dim must be an integer >= 2, got {self.per_dim!r}")
        if self.per_dim < 2:
            raise ValueError(f"per_dim must be an integer >= 2, got {self.per_dim!r}")
        if not (np.isfinite(self.width) and self.width > 0):
            raise ValueError(f"width must be a finite number > 0, got {self.width!r}")
        k, n = len(lo), int(self.per_dim)
        grid = np.linspace(lo, hi, n)  # (n, k)
        # centre i's coordinate j, for i over the product grid (dimension 0 slowest), as (F, 1)
        idx = np.array(list(itertools.product(range(n), repeat=k)), dtype=np.intp)
        centres = tuple(np.ascontiguousarray(grid[idx[:, j], j][:, None]) for j in range(k))
        object.__setattr__(self, "_centres", centres)
        object.__setattr__(self, "_inv_w", (n - 1) / (self.width * (hi - lo)))

    @property
    def n_features(self) -> int:
        """Number of features, ``per_dim^k + 1``."""
        return len(self._centres[0]) + 1

    def __call__(self, obs: np.ndarray, dtype: type = np.float64) -> np.ndarray:
        """Features of a batch of observations ``(M, k)`` -> ``(M, n_features)``, C order.

        Computed in float64 elementwise in a fixed order (the squared scaled distances summed
        over dimensions 0, 1, ...), so a row's features do not depend on its batch.
        """
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != len(self._centres):
            raise ValueError(f"observations must be (M, {len(self._centres)}), got {obs.shape}")
        dist = np.zeros((len(self._centres[0]), len(obs)))
        for j, centre in enumerate(self._centres):
            z = (obs[:, j] - centre) * self._inv_w[j]
            dist += z * z
        out: np.ndarray = np.empty((len(obs), self.n_features), dtype=dtype)
        out[:, :-1] = np.exp(-0.5 * dist).T
        out[:, -1] = 1.0
        return out


Features = IdentityFeatures | FourierFeatures | RBFFeatures


def _checked(thetas: np.ndarray, n_params: int) -> np.ndarray:
    """``thetas`` as a float64 ``(M, n_params)`` array; ValueError naming the shape otherwise."""
    thetas = np.asarray(thetas, dtype=np.float64)
    if thetas.ndim != 2 or thetas.shape[1] != n_params:
        raise ValueError(
            f"parameters must have shape (M, {n_params}) for this policy, got {thetas.shape}"
        )
    return thetas


@dataclass(frozen=True)
class LinearPolicy:
    """Continuous policy ``a = W phi(s)`` with ``W = theta.reshape(n_out, n_features)``."""

    features: Features
    n_out: int = 1

    @property
    def n_params(self) -> int:
        """Length of a parameter vector, ``n_out * n_features``."""
        return self.n_out * self.features.n_features

    def weights(self, thetas: np.ndarray) -> np.ndarray:
        """Reshapes ``(M, n_params)`` parameter vectors into ``(M, n_out, n_features)`` matrices.

        Raises:
            ValueError: if ``thetas`` is not ``(M, n_params)``.
        """
        thetas = _checked(thetas, self.n_params)
        return thetas.reshape(len(thetas), self.n_out, self.features.n_features)

    def scores(self, weights: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """``W phi(s)`` for each of the M rows: ``(M, n_out)`` float64.

        One matrix-vector product per row (``matmul`` over the stack), so a row's result does
        not depend on the batch it is in.
        """
        phi = self.features(obs, np.float64)
        return np.matmul(weights, phi[:, :, None])[:, :, 0]

    def act(self, weights: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Actions ``(M, n_out)`` float64 for observations ``(M, k)`` (the env casts them)."""
        return self.scores(weights, obs)

    def gain(self, theta: np.ndarray) -> np.ndarray | None:
        """The ``(n_out, dim)`` matrix ``K`` of ``u = K s`` at ``theta``, or None.

        None unless the features are the state itself (:class:`IdentityFeatures`): the policy
        is then not linear in the state.
        """
        if not isinstance(self.features, IdentityFeatures):
            return None
        return self.weights(np.asarray(theta)[None])[0]


@dataclass(frozen=True)
class DiscretePolicy(LinearPolicy):
    """Discrete policy ``a = argmax_j (W phi(s))_j`` over ``n_out`` actions (ties: lowest j)."""

    def act(self, weights: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Action indices ``(M,)`` int64."""
        return np.argmax(self.scores(weights, obs), axis=1)

    def gain(self, theta: np.ndarray) -> None:
        """None: an argmax policy is not linear state feedback."""
        return None


@dataclass(frozen=True)
class MLPPolicy:
    """A one-hidden-layer tanh network, ``a = W2 tanh(W1 x + b1) + b2`` (argmax if discrete).

    ``x`` is the observation scaled to ``[-1, 1]`` over the box ``[low, high]``. The parameters
    ``theta`` are **offsets** from a fixed random network (weights ``W = W0 + theta``), drawn once
    from ``seed``: ``W1 ~ N(0, 1/k)``, ``b1 ~ U(-1, 1)``, ``W2 ~ N(0, 1/hidden)``, ``b2 = 0``. At
    ``theta = 0``, where every solver starts, an all-zero tanh network would give no first-order
    signal (every output 0 whatever the input); the random network does. Theta is laid out as
    ``W1`` (hidden x k, row-major), ``b1``, ``W2`` (n_out x hidden), ``b2``.

    Args:
        low: lower corner of the input box, length k.
        high: upper corner, length k, ``high > low``.
        hidden: hidden units, >= 1.
        n_out: outputs (actions of a continuous policy; the number of discrete actions).
        discrete: act by ``argmax`` over the outputs (ties: lowest index).
        seed: seed of the fixed random network.
    """

    low: tuple[float, ...]
    high: tuple[float, ...]
    hidden: int = 8
    n_out: int = 1
    discrete: bool = False
    seed: int = 0
    _base: np.ndarray = field(init=False, repr=False, compare=False)
    _mid: np.ndarray = field(init=False, repr=False, compare=False)
    _inv_half: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lo, hi = _box(self.low, self.high)
        for name in ("hidden", "n_out"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        k, h, m = len(lo), int(self.hidden), int(self.n_out)
        rng = np.random.default_rng(self.seed)
        w1 = rng.standard_normal((h, k)) / np.sqrt(k)
        b1 = rng.uniform(-1.0, 1.0, h)
        w2 = rng.standard_normal((m, h)) / np.sqrt(h)
        base = np.concatenate([w1.ravel(), b1, w2.ravel(), np.zeros(m)])
        object.__setattr__(self, "_base", base)
        object.__setattr__(self, "_mid", (lo + hi) / 2)
        object.__setattr__(self, "_inv_half", 2 / (hi - lo))

    @property
    def n_params(self) -> int:
        """``hidden * (k + 1) + n_out * (hidden + 1)``."""
        return len(self._base)

    def weights(self, thetas: np.ndarray) -> np.ndarray:
        """The networks' flat weights ``W0 + theta``, ``(M, n_params)`` float64.

        Raises:
            ValueError: if ``thetas`` is not ``(M, n_params)``.
        """
        thetas = _checked(thetas, self.n_params)
        return thetas + self._base

    def scores(self, weights: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """The networks' outputs ``(M, n_out)``; one matrix-vector product per row and layer."""
        k, h, m = len(self._mid), int(self.hidden), int(self.n_out)
        n = len(weights)
        x = (np.asarray(obs, dtype=np.float64) - self._mid) * self._inv_half
        w1 = weights[:, : h * k].reshape(n, h, k)
        b1 = weights[:, h * k : h * (k + 1)]
        w2 = weights[:, h * (k + 1) : h * (k + 1) + m * h].reshape(n, m, h)
        b2 = weights[:, h * (k + 1) + m * h :]
        hid = np.tanh(np.matmul(w1, x[:, :, None])[:, :, 0] + b1)
        return np.matmul(w2, hid[:, :, None])[:, :, 0] + b2

    def act(self, weights: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Actions: ``(M, n_out)`` float64, or ``(M,)`` int64 indices if ``discrete``."""
        out = self.scores(weights, obs)
        return np.argmax(out, axis=1) if self.discrete else out

    def gain(self, theta: np.ndarray) -> None:
        """None: a tanh network is not linear state feedback."""
        return None
