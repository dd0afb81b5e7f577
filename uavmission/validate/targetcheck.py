"""Targets: with ``--targets FILE``, every target must be passed within a tolerance.

The flown path here is the drawn one: straight legs between the flown chain's
waypoints (flyability.flown_chains). A target is passed when its horizontal
distance to that polyline is at most ``tolerance_m`` (default 10 m). Targets
are matched in order along the path only for reporting (which leg is
closest); the distance is to the whole path.
"""

from __future__ import annotations

import numpy as np

from ..mission import Mission
from ..targets import Targets
from .findings import Finding, error
from .flyability import flown_chains

DEFAULT_TOLERANCE_M = 10.0


def _point_polyline_distance(p: np.ndarray, poly: np.ndarray) -> tuple[float, int]:
    """Distance from point p (2,) to polyline (k, 2) and the index of the closest segment."""
    if len(poly) == 1:
        return float(np.hypot(*(p - poly[0]))), 0
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(L2 > 0, np.einsum("ij,ij->i", p - a, ab) / L2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[:, None] * ab
    d = np.hypot(*(q - p).T)
    k = int(np.argmin(d))
    return float(d[k]), k


def check_targets(mission: Mission, targets: Targets, tolerance_m: float = DEFAULT_TOLERANCE_M) -> list[Finding]:
    """One ``target-missed`` error per target farther than ``tolerance_m`` from the path."""
    from ..geo import LocalFrame
    f: list[Finding] = []
    chains = flown_chains(mission)
    items = [it for c in chains for it in c]
    if not items:
        return [error(None, "target-missed", f"the mission flies no waypoints, so none of the {len(targets)} "
                                             f"targets is passed")]
    lat = np.concatenate([[it.lat_deg for it in items], np.asarray(targets.lat_deg, dtype=float)])
    lon = np.concatenate([[it.lon_deg for it in items], np.asarray(targets.lon_deg, dtype=float)])
    frame = LocalFrame.centred_on(lat, lon)
    polys = []
    for c in chains:
        x, y = frame.to_local(np.array([it.lat_deg for it in c]), np.array([it.lon_deg for it in c]))
        polys.append((c, np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])))
    tx, ty = frame.to_local(np.asarray(targets.lat_deg, dtype=float), np.asarray(targets.lon_deg, dtype=float))
    for i, p in enumerate(np.column_stack([np.atleast_1d(tx), np.atleast_1d(ty)])):
        best = (np.inf, None)
        for c, poly in polys:
            d, k = _point_polyline_distance(p, poly)
            if d < best[0]:
                best = (d, c[min(k + 1, len(c) - 1)].seq)
        if best[0] > tolerance_m:
            name = targets.names[i] if targets.names else f"T{i + 1}"
            f.append(error(best[1], "target-missed",
                           f"target {name} ({targets.locations[i]}) is {best[0]:.1f} m from the path "
                           f"(tolerance {tolerance_m:g} m)"))
    return f


__all__ = ["check_targets", "DEFAULT_TOLERANCE_M"]
