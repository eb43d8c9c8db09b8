"""Fixed-step explicit Runge-Kutta integration of batched ODEs (one step = fixed sub-steps).

The tasks integrate ``y' = f(y, args)`` over one env step with ``substeps`` equal steps of an
explicit Runge-Kutta scheme, the inputs (force, torque) held constant, in vectorized numpy over a
batch of ``n`` states. The default scheme is the 8th-order, 12-stage Dormand-Prince method
(DOP853; Hairer, Norsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed., 1993,
Sec. II.10) without its error estimator, with the Butcher coefficients of SciPy's DOP853 solver.
The choice of scheme and its accuracy are in docs/envs.md (Integration).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.integrate

from ps_envs.checks import shown

__all__ = ["DOP853", "ButcherTableau", "ExplicitRK", "sin_cos"]


@dataclass(frozen=True, eq=False)
class ButcherTableau:
    """Coefficients of an explicit Runge-Kutta scheme with ``s`` stages.

    Attributes:
        name: a label.
        order: the classical order of accuracy.
        a: ``(s, s)`` strictly lower-triangular stage matrix.
        b: ``(s,)`` weights of the stage derivatives in the step.
        c: ``(s,)`` stage times as fractions of the step (row sums of ``a``).
    """

    name: str
    order: int
    a: np.ndarray = field(repr=False)
    b: np.ndarray = field(repr=False)
    c: np.ndarray = field(repr=False)

    def __post_init__(self):
        s = len(self.b)
        if self.a.shape != (s, s) or self.c.shape != (s,):
            raise ValueError(f"tableau {self.name}: a must be ({s}, {s}) and c ({s},)")
        if np.any(np.triu(self.a) != 0):
            raise ValueError(f"tableau {self.name}: a must be strictly lower triangular")

    @property
    def stages(self) -> int:
        """Number of right-hand-side evaluations per step."""
        return len(self.b)


# SciPy documents no tableau API; the public solver class holds its 12-stage table as the class
# attributes A, B, C (public names, without the dense-output stages).
_SCIPY_DOP853 = scipy.integrate.DOP853
DOP853 = ButcherTableau(
    name="DOP853",
    order=_SCIPY_DOP853.order,
    a=np.array(_SCIPY_DOP853.A, dtype=np.float64),
    b=np.array(_SCIPY_DOP853.B, dtype=np.float64),
    c=np.array(_SCIPY_DOP853.C, dtype=np.float64),
)
"""Dormand-Prince 8th order, 12 stages (coefficients from SciPy)."""

# f(z, out, *args): z is the stage state TRANSPOSED, shape (d, n), so z[i] is component i of all n
# states (a contiguous row); f writes dz/dt into out, same shape, and returns nothing.
RHS = Callable[..., None]


class ExplicitRK:
    """A fixed-step explicit Runge-Kutta integrator over batches of states.

    Args:
        tableau: the scheme (default :data:`DOP853`).
        dt: the time covered by one call (s).
        substeps: number of equal steps of size ``dt / substeps`` per call.

    Raises:
        ValueError: ``dt`` not positive and finite, or ``substeps`` not a positive integer.
    """

    def __init__(self, tableau: ButcherTableau = DOP853, dt: float = 1.0, substeps: int = 1):
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive and finite, got {shown(dt)}")
        if not isinstance(substeps, (int, np.integer)) or substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {shown(substeps)}")
        self.tableau = tableau
        self.dt = float(dt)
        self.substeps = int(substeps)
        h = self.dt / self.substeps
        # The nonzero (j, h * a[i, j]) of each stage and (j, h * b[j]), scaled once here.
        self._ha = [_nonzero(h * tableau.a[i, :i]) for i in range(tableau.stages)]
        self._hb = _nonzero(h * tableau.b)

    @property
    def evaluations(self) -> int:
        """Right-hand-side evaluations per call (stages x sub-steps)."""
        return self.tableau.stages * self.substeps

    def __call__(self, f: RHS, y: np.ndarray, *args: object) -> np.ndarray:
        """Advances a batch of states by ``dt``.

        Args:
            f: right-hand side ``f(z, out, *args)``; ``z`` has shape ``(d, n)`` (the batch
                transposed, so that ``z[i]`` is component ``i`` of every state) and ``f`` writes
                ``dz/dt`` into ``out`` (same shape). ``args`` are constant over the call.
            y: ``(n, d)`` float64 states (not modified).
            *args: extra arguments passed to ``f``, e.g. ``(n,)`` inputs.

        Returns:
            The ``(n, d)`` states after time ``dt``.
        """
        n, d = y.shape
        s = self.tableau.stages
        z = np.array(y.T, dtype=np.float64, order="C")  # (d, n), contiguous components
        k = list(np.empty((s, d, n)))  # views k[i] of the stage derivatives, (d, n) each
        stage = np.empty((d, n))
        tmp = np.empty((d, n))
        ha = self._ha
        for _ in range(self.substeps):
            f(z, k[0], *args)
            for i in range(1, s):
                _combine(z, k, ha[i], stage, tmp)
                f(stage, k[i], *args)
            _combine(z, k, self._hb, tmp, stage)
            z, tmp = tmp, z
        return z.T.copy()


def _nonzero(coef: np.ndarray) -> list[tuple[int, np.ndarray]]:
    # 0-d arrays: ufuncs take them faster than Python floats
    return [(j, np.array(c)) for j, c in enumerate(coef) if c != 0.0]


def _combine(z, k, terms, out, tmp) -> None:
    """``out = c0 k[j0] + z + c1 k[j1] + ...`` for ``terms = [(j0, c0), (j1, c1), ...]``.

    Only elementwise ufuncs, in a fixed order (no BLAS, whose rounding depends on the batch size
    and alignment), so each state in a batch gets bit-identical results whatever the batch size:
    the single env (n = 1) and the vector env agree exactly. ``out`` must not be ``z``.
    """
    mul, add = np.multiply, np.add  # positional out: faster than in-place operators
    (j, c), rest = terms[0], terms[1:]
    mul(k[j], c, out)
    add(out, z, out)
    for j, c in rest:
        mul(k[j], c, tmp)
        add(out, tmp, out)


def sin_cos(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sin x, cos x)`` via the half-angle tangent, for right-hand sides that need both.

    With ``t = tan(x/2)`` and ``r = 2 / (1 + t^2)``: ``sin x = t r`` and ``cos x = r - 1``, with
    absolute errors below 4e-16 for ``|x| <= 100``. Elementwise, so batch-size independent like
    the rest of the integration. No double is closer than about 1e-19 to an odd multiple of
    pi/2, so ``|t| < 1e19`` and ``t^2`` never overflows.

    Args:
        x: finite angles (rad), any shape.

    Returns:
        Fresh arrays ``(sin x, cos x)``.
    """
    t = np.multiply(x, _HALF)
    np.tan(t, t)
    r = np.multiply(t, t)
    np.add(r, _ONE, r)
    np.divide(_TWO, r, r)
    np.multiply(t, r, t)
    np.subtract(r, _ONE, r)
    return t, r


_HALF, _ONE, _TWO = np.array(0.5), np.array(1.0), np.array(2.0)  # 0-d: faster ufunc operands
