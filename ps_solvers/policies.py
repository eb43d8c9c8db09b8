"""Features and batched linear policies: M parameter vectors act on M observations at once.

A policy maps flat parameter vectors ``theta`` (rows of an ``(M, n_params)`` array) to actions.
``W = theta.reshape(n_out, n_features)``; a :class:`LinearPolicy` outputs ``W phi(s)`` and a
:class:`DiscretePolicy` outputs ``argmax_j (W phi(s))_j``. There is no bias beyond whatever
constant the features contain (Fourier features include the constant ``c = 0`` term).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

__all__ = ["DiscretePolicy", "FourierFeatures", "IdentityFeatures", "LinearPolicy"]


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


Features = IdentityFeatures | FourierFeatures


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
        thetas = np.asarray(thetas, dtype=np.float64)
        if thetas.ndim != 2 or thetas.shape[1] != self.n_params:
            raise ValueError(
                f"parameters must have shape (M, {self.n_params}) for this policy, "
                f"got {thetas.shape}"
            )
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
