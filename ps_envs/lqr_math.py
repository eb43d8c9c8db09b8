"""Exact optimality maths of the discounted linear-quadratic regulator (no sampling).

System ``x' = A x + B u`` with the linear policy ``u = -K x`` and reward
``r_t = -(x_t' Q x_t + u_t' R u_t)`` on the state before the transition; the return is
``sum_{t < horizon} gamma^t r_t``. Discounting by ``gamma`` is the undiscounted problem for
``(sqrt(gamma) A, sqrt(gamma) B)``, so the infinite-horizon optimum comes from the discrete
algebraic Riccati equation (DARE) of the scaled system. Every function takes the system as one
validated :class:`LQRSystem`.

Example:
    >>> import numpy as np
    >>> from ps_envs import lqr_math
    >>> one = lqr_math.LQRSystem(A=np.eye(1), B=np.eye(1), Q=np.eye(1), R=np.eye(1))
    >>> round(float(lqr_math.riccati(one, 1.0)[0, 0]), 10)  # the golden ratio
    1.6180339887
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
import scipy.linalg

from ps_envs.checks import shown

__all__ = [
    "LQRSystem",
    "expected_return",
    "optimal_gain",
    "optimal_return",
    "peak_magnitudes",
    "riccati",
]

_LOG_MAX = math.log(np.finfo(np.float64).max)  # largest finite exponent of float64


def _matrix(name: str, value: object, shape: tuple[int, int]) -> np.ndarray:
    m = np.array(value, dtype=np.float64)
    if m.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name} must be finite, got {m.tolist()}")
    return m


def _symmetric(name: str, m: np.ndarray, positive: bool) -> np.ndarray:
    scale = max(1.0, float(np.max(np.abs(m))))
    if not np.allclose(m, m.T, rtol=0.0, atol=1e-12 * scale):
        raise ValueError(f"{name} must be symmetric, got {m.tolist()}")
    m = 0.5 * (m + m.T)
    low = float(np.linalg.eigvalsh(m)[0])
    if positive and low <= 0.0:
        raise ValueError(f"{name} must be positive definite, its smallest eigenvalue is {low:g}")
    if not positive and low < -1e-12 * scale:
        raise ValueError(f"{name} must be positive semidefinite, smallest eigenvalue {low:g}")
    return m


@dataclass(frozen=True, eq=False)
class LQRSystem:
    """A validated LQR system ``x' = A x + B u`` with reward ``-(x'Qx + u'Ru)``.

    The fields are read-only float64 copies of the arguments, Q and R exactly symmetrized.

    Args:
        A: ``(d, d)`` dynamics matrix.
        B: ``(d, m)`` input matrix.
        Q: ``(d, d)`` symmetric positive semidefinite state cost.
        R: ``(m, m)`` symmetric positive definite action cost.

    Raises:
        ValueError: wrong shapes, non-finite entries, asymmetric or indefinite Q or R.
    """

    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray

    def __post_init__(self) -> None:
        a = np.asarray(self.A)
        if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] < 1:
            raise ValueError(f"A must be a square (d, d) matrix with d >= 1, got shape {a.shape}")
        d = a.shape[0]
        b = np.asarray(self.B)
        if b.ndim != 2 or b.shape[0] != d or b.shape[1] < 1:
            raise ValueError(f"B must have shape ({d}, m) with m >= 1 to match A, got {b.shape}")
        m = b.shape[1]
        fields = {
            "A": _matrix("A", self.A, (d, d)),
            "B": _matrix("B", self.B, (d, m)),
            "Q": _symmetric("Q", _matrix("Q", self.Q, (d, d)), positive=False),
            "R": _symmetric("R", _matrix("R", self.R, (m, m)), positive=True),
        }
        for name, value in fields.items():
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def state_dim(self) -> int:
        """d, the length of x."""
        return int(self.B.shape[0])

    @property
    def action_dim(self) -> int:
        """m, the length of u."""
        return int(self.B.shape[1])


def _check_system(system: LQRSystem) -> LQRSystem:
    if not isinstance(system, LQRSystem):
        raise TypeError(
            f"system must be an LQRSystem (LQRSystem(A, B, Q, R)), got {type(system).__name__}"
        )
    return system


def _check_gamma(gamma: float) -> float:
    if not (isinstance(gamma, (int, float, np.number)) and 0.0 < gamma <= 1.0):
        raise ValueError(f"gamma (the discount) must be a number in (0, 1], got {shown(gamma)}")
    return float(gamma)


def riccati(system: LQRSystem, gamma: float) -> np.ndarray:
    """Solves the discounted DARE ``P = Q + g A'PA - g^2 A'PB (R + g B'PB)^-1 B'PA``, g = gamma.

    This is the standard DARE of ``(sqrt(gamma) A, sqrt(gamma) B, Q, R)``, solved with
    :func:`scipy.linalg.solve_discrete_are`. ``-x' P x`` is the optimal infinite-horizon
    discounted return from ``x``.

    Args:
        system: the :class:`LQRSystem`.
        gamma: discount in (0, 1].

    Returns:
        The stabilizing solution ``P``, ``(d, d)`` symmetric positive semidefinite.

    Raises:
        TypeError: ``system`` is not an :class:`LQRSystem`.
        ValueError: invalid gamma, or no stabilizing solution exists (the scaled system must
            be stabilizable and have no unobservable modes on the unit circle).
    """
    system = _check_system(system)
    s = math.sqrt(_check_gamma(gamma))
    try:
        P = scipy.linalg.solve_discrete_are(s * system.A, s * system.B, system.Q, system.R)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise ValueError(
            f"the discounted Riccati equation has no stabilizing solution for gamma={gamma}: "
            f"(sqrt(gamma) A, sqrt(gamma) B) must be stabilizable ({e})"
        ) from None
    return 0.5 * (P + P.T)


def optimal_gain(system: LQRSystem, gamma: float) -> np.ndarray:
    """The optimal infinite-horizon discounted gain ``K* = (R + g B'PB)^-1 g B'PA``, u = -K* x.

    Equal to ``control.dlqr(sqrt(gamma) A, sqrt(gamma) B, Q, R)[0]``.

    Args:
        system: the :class:`LQRSystem`.
        gamma: discount in (0, 1].

    Returns:
        ``K*`` of shape ``(m, d)``.

    Raises:
        TypeError: ``system`` is not an :class:`LQRSystem`.
        ValueError: as :func:`riccati`.
    """
    P = riccati(system, gamma)
    A, B, R = system.A, system.B, system.R
    g = float(gamma)
    return np.linalg.solve(R + g * B.T @ P @ B, g * B.T @ P @ A)


def _normalized(m: np.ndarray) -> tuple[np.ndarray, float]:
    """Splits ``m = exp(log_scale) * n`` with ``max |n| = 1`` (``log_scale = -inf`` for 0)."""
    peak = float(np.max(np.abs(m)))
    if peak == 0.0:
        return m, -math.inf
    return m / peak, math.log(peak)


def _listed(value: object) -> str:
    """An array-like for a message: nested Python lists (``[1.0, 2.0]``, not ``array(...)``)."""
    return shown(value.tolist() if isinstance(value, np.ndarray) else value)


def _start_moment(d: int, x0: object, Sigma0: object) -> np.ndarray:
    if (x0 is None) == (Sigma0 is None):
        raise ValueError("give exactly one of x0 (a fixed start state) or Sigma0 (= E[x0 x0'])")
    if x0 is not None:
        x = np.array(x0, dtype=np.float64)
        if x.shape != (d,) or not np.all(np.isfinite(x)):
            raise ValueError(f"x0 must be a finite vector of shape ({d},), got {_listed(x0)}")
        return np.outer(x, x)
    return _symmetric("Sigma0", _matrix("Sigma0", Sigma0, (d, d)), positive=False)


def expected_return(
    K: np.ndarray,
    system: LQRSystem,
    gamma: float,
    horizon: int,
    x0: np.ndarray | None = None,
    Sigma0: np.ndarray | None = None,
) -> float:
    """Exact expected discounted return ``E[sum_{t < horizon} gamma^t r_t]`` of ``u = -K x``.

    With ``M = Q + K'RK`` and ``F = A - BK`` the return from ``x0`` is ``-x0' P_0 x0`` where
    ``P_horizon = 0`` and ``P_t = M + gamma F' P_{t+1} F`` (a finite-horizon Lyapunov
    recursion), so the expectation over start states only needs ``Sigma0 = E[x0 x0']``:
    ``-trace(P_0 Sigma0)`` (``x0 ~ U(-3, 3)^d`` gives ``Sigma0 = 3 I``). No sampling.

    The value is exact for the unconstrained system. It is NOT the env's return where the env
    clips actions (finite ``max_action``), clips states or terminates (finite ``max_pos``) on
    the trajectories; there it is only the return of the linear system without those rules.

    Unstable gains are fine and never warn: returns like ``-1e24`` are computed directly, and
    if the plain recursion overflows it is redone in log scale, so ``-inf`` is returned only
    when the return itself exceeds the float64 range (about ``-1.8e308``).

    Args:
        K: ``(m, d)`` gain of the policy ``u = -K x``.
        system: the :class:`LQRSystem`.
        gamma: discount in (0, 1].
        horizon: number of rewards summed, a positive integer.
        x0: fixed start state ``(d,)``; give this or ``Sigma0``.
        Sigma0: ``(d, d)`` second moment ``E[x0 x0']`` of a random start state.

    Returns:
        The expected return (``<= 0``), a float.

    Raises:
        TypeError: ``system`` is not an :class:`LQRSystem`.
        ValueError: invalid gain shape, gamma, horizon, or start distribution.
    """
    system = _check_system(system)
    A, B, Q, R = system.A, system.B, system.Q, system.R
    d, m = B.shape
    K = _matrix("K", K, (m, d))
    gamma = _check_gamma(gamma)
    _check_horizon(horizon)
    S = _start_moment(d, x0, Sigma0)
    with np.errstate(all="ignore"):  # overflow is detected below, never warned about
        F = A - B @ K
        P = np.zeros((d, d))  # P_horizon = 0
        M = Q + K.T @ R @ K
        for _ in range(int(horizon)):
            P = M + gamma * (F.T @ P @ F)
        value = float(np.sum(P * S))  # trace(P S) >= 0 as both are PSD and symmetric
    if np.all(np.isfinite(P)) and math.isfinite(value):  # inf and nan are sticky: no overflow
        return -value if value > 0.0 else 0.0
    return _log_scale_return(K, F, Q, R, gamma, int(horizon), S)


def _log_scale_return(
    K: np.ndarray, F: np.ndarray, Q: np.ndarray, R: np.ndarray, gamma: float, horizon: int, S
) -> float:
    """:func:`expected_return`'s recursion carried as ``P_t = exp(log_p) Pn`` with max |Pn| = 1."""
    if not np.all(np.isfinite(F)):  # A - BK overflows only for |K| ~ 1e308
        return -math.inf
    Kn, log_k = _normalized(K)  # K'RK = exp(2 log_k) Kn'R Kn cannot overflow
    Mk, log_mk = _normalized(Kn.T @ R @ Kn)
    terms = [_normalized(Q), (Mk, log_mk + 2.0 * log_k)]
    Fn, log_f = _normalized(F)
    Pn, log_p = np.zeros_like(Q), -math.inf  # P_horizon = 0
    for _ in range(horizon):
        # P_t = exp(log_q) Mq + exp(log_mk) Mk + exp(log_g) Fn' Pn Fn, in a common scale.
        G, log_g = _normalized(Fn.T @ Pn @ Fn)
        log_g += math.log(gamma) + 2.0 * log_f + log_p
        parts = [*terms, (G, log_g)]
        top = max(s for _, s in parts)
        if top == -math.inf:  # everything is zero
            continue
        Pn = cast(np.ndarray, sum(mat * math.exp(s - top) for mat, s in parts if s > -math.inf))
        Pn, log_p = _normalized(Pn)
        log_p += top
    value = float(np.sum(Pn * S))
    if log_p == -math.inf or value <= 0.0:  # a zero return (value < 0 only by roundoff)
        return 0.0
    log_value = log_p + math.log(value)
    return -math.inf if log_value > _LOG_MAX else -math.exp(log_value)


def optimal_return(
    system: LQRSystem,
    gamma: float,
    horizon: int,
    x0: np.ndarray | None = None,
    Sigma0: np.ndarray | None = None,
) -> float:
    """:func:`expected_return` of the optimal gain ``K* = optimal_gain(system, gamma)``.

    ``K*`` is optimal for the infinite horizon; over a finite horizon the optimal policy is
    time-varying, and ``K*`` is best among stationary gains up to tail terms that vanish
    geometrically in the horizon.

    Args:
        system: the :class:`LQRSystem`.
        gamma: discount in (0, 1].
        horizon: number of rewards summed, a positive integer.
        x0: fixed start state ``(d,)``; give this or ``Sigma0``.
        Sigma0: ``(d, d)`` second moment ``E[x0 x0']`` of a random start state.

    Returns:
        The expected return of ``u = -K* x``.

    Raises:
        TypeError: ``system`` is not an :class:`LQRSystem`.
        ValueError: as :func:`riccati` and :func:`expected_return`.
    """
    K = optimal_gain(system, gamma)
    return expected_return(K, system, gamma, horizon, x0=x0, Sigma0=Sigma0)


def _check_horizon(horizon: object) -> None:
    if not isinstance(horizon, (int, np.integer)) or isinstance(horizon, bool) or horizon < 1:
        raise ValueError(f"horizon must be a positive integer, got {shown(horizon)}")


def peak_magnitudes(
    K: np.ndarray,
    system: LQRSystem,
    horizon: int,
    x0: np.ndarray | None = None,
    half_width: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The largest action and state components of ``u = -K x`` at each step, over all starts.

    Along ``x_{t+1} = (A - BK) x_t`` from a fixed ``x0`` or from every ``x0`` in the box
    ``[-w, w]^d`` (``half_width`` w; over a box the largest ``|c'x0|`` is ``w ||c||_1``, at a
    vertex). The env's bounds act on an episode exactly where these reach them: ``max_action``
    on ``u_peak``, ``max_pos`` on ``x_peak[1:]`` (up to round-off).

    Args:
        K: ``(m, d)`` gain of the policy ``u = -K x``.
        system: the :class:`LQRSystem`.
        horizon: number of steps, a positive integer.
        x0: fixed start state ``(d,)``; give this or ``half_width``.
        half_width: w > 0 of a start distribution supported on ``[-w, w]^d``.

    Returns:
        ``(u_peak, x_peak)``: ``u_peak[t] = max |(K x_t)_i|`` for ``t < horizon`` and
        ``x_peak[t] = max |(x_t)_i|`` for ``t <= horizon``, the maxima over ``i`` and the starts;
        inf where they overflow.

    Raises:
        TypeError: ``system`` is not an :class:`LQRSystem`.
        ValueError: invalid gain shape, horizon or start.
    """
    system = _check_system(system)
    d, m = system.B.shape
    K = _matrix("K", K, (m, d))
    _check_horizon(horizon)
    if (x0 is None) == (half_width is None):
        raise ValueError("give exactly one of x0 (a fixed start state) or half_width (a box)")
    if x0 is not None:
        _start_moment(d, x0, None)  # validates x0
        X = np.array(x0, dtype=np.float64).reshape(d, 1)  # the state itself
        w = 1.0
    else:
        assert half_width is not None
        w = float(half_width)
        if not (math.isfinite(w) and w > 0):
            raise ValueError(f"half_width must be a finite number > 0, got {shown(half_width)}")
        X = np.eye(d)  # x_t = X x0: the rows' 1-norms bound |x_t| over the box
    F = system.A - system.B @ K
    u_peak, x_peak = np.empty(int(horizon)), np.empty(int(horizon) + 1)
    with np.errstate(all="ignore"):  # unstable gains overflow: inf (nan from inf - inf)
        for t in range(int(horizon) + 1):
            x_peak[t] = w * np.abs(X).sum(axis=1).max()
            if t < horizon:
                u_peak[t] = w * np.abs(K @ X).sum(axis=1).max()
                X = F @ X
    return np.nan_to_num(u_peak, nan=np.inf), np.nan_to_num(x_peak, nan=np.inf)
