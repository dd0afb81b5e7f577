"""Input checks shared by every planning entry point."""

from __future__ import annotations

import math

import numpy as np

from ..errors import PlanningError


def checked_instance(points, rho) -> tuple[np.ndarray, float]:
    """``points`` as an (n >= 1, 2) finite float array and ``rho`` as a finite float > 0.

    Raises PlanningError naming the first offending point or the radius.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 1:
        raise PlanningError(f"points must have shape (n, 2) with n >= 1, got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(pts), axis=1))[0])
        raise PlanningError(f"point {bad} is not finite: {pts[bad].tolist()}")
    try:
        rho = float(rho)
    except (TypeError, ValueError):
        raise PlanningError(f"turn radius must be a number, got {rho!r}") from None
    if not (math.isfinite(rho) and rho > 0):
        raise PlanningError(f"turn radius must be a finite number > 0, got {rho}")
    return pts, rho
