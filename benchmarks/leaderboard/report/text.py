"""Number formatting shared by the report's sections."""

from __future__ import annotations

import math


def num(x: float | None, lo: float | None = None, hi: float | None = None) -> str:
    """``x`` (4 digits), with its interval ``[lo, hi]`` when both edges are finite numbers."""
    if x is None or x != x:
        return "-"
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return f"{x:.4g}"
    return f"{x:.4g} [{lo:.3g}, {hi:.3g}]"
