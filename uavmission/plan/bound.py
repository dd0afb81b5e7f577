"""A lower bound on the shortest Dubins tour through points in order (Dubins interval bound).

Split the heading circle at every point into intervals.  The interval value
between an interval at point i and one at point i+1 (``dubins.interval``) is
<= the Dubins length for *any* heading pair inside them, so the shortest path
through the layered graph (one layer per point, one node per interval, edge
weights = interval values) is <= the length of every tour -- in particular the
optimal one (Manyam & Rathinam's bound, used by the seed paper with 32 uniform
intervals).  Finer partitions give higher (tighter) bounds; ``chosen`` (the
intervals on the bound's path) tells a refiner which intervals to split.

Conventions: metres; headings radians CCW from east.  A *partition* of a
point's headings is either a 1-d array of sorted interval edges in [0, 2 pi)
(interval m = [edges[m], edges[m+1]], the last wrapping round to edges[0] + 2 pi;
one edge = the whole circle), or a float: a single fixed heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..dubins.interval import TWO_PI, layer_table
from ..errors import PlanningError


def uniform_partition(k: int, offset_rad: float = 0.0) -> np.ndarray:
    """k equal intervals of the heading circle: edges offset + 2 pi m / k (sorted into [0, 2 pi))."""
    k = int(k)
    if k < 1:
        raise PlanningError(f"the number of heading intervals must be >= 1, got {k}")
    e = np.mod(offset_rad + TWO_PI * np.arange(k) / k, TWO_PI)
    e[e >= TWO_PI] = 0.0  # np.mod can round up to exactly 2 pi
    return np.unique(e)


def _as_partition(part, index: int) -> tuple[np.ndarray, bool]:
    """(edges, fixed) for one point's partition; validates."""
    a = np.asarray(part, dtype=float)
    if a.ndim == 0:
        if not np.isfinite(a):
            raise PlanningError(f"fixed heading at point {index} is not finite: {float(a)}")
        return np.array([float(a) % TWO_PI]), True
    if a.ndim != 1 or a.size < 1:
        raise PlanningError(f"partition at point {index} must be a non-empty 1-d array of edges, "
                            f"got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise PlanningError(f"partition at point {index} has a non-finite edge")
    if np.any(a < 0) or np.any(a >= TWO_PI) or np.any(np.diff(a) <= 0):
        raise PlanningError(f"partition at point {index}: edges must be strictly increasing in "
                            f"[0, 2 pi)")
    return np.ascontiguousarray(a), False


@dataclass(frozen=True)
class IntervalBound:
    """The interval lower bound and the layered-graph data behind it.

    * ``value``: the bound, metres (<= the length of every tour through the points
      in order with the same start/closure constraints).
    * ``chosen`` (n,): index of the interval used at each point on the bound's path.
    * ``tables``: n-1 arrays, ``tables[i][a, b]`` = interval value from interval a
      at point i to interval b at point i+1 (metres).
    * ``start_table`` (k0,): from the fixed ``start_pose`` to each interval at
      point 0 (None without a start pose); ``close_table`` (k_{n-1}, k_0): from
      point n-1 back to point 0 for a closed tour (None otherwise).
    * ``partitions``: the (edges, fixed) pairs used, one per point.
    """

    value: float
    chosen: np.ndarray
    tables: tuple
    partitions: tuple
    start_table: np.ndarray | None = None
    close_table: np.ndarray | None = None
    stats: dict = field(default_factory=dict, compare=False)

    def interval(self, i: int) -> tuple[float, float]:
        """(lo, hi) headings of the chosen interval at point i (hi may exceed 2 pi)."""
        edges, fixed = self.partitions[i]
        m = int(self.chosen[i])
        if fixed:
            return float(edges[0]), float(edges[0])
        lo = float(edges[m])
        hi = float(edges[m + 1]) if m + 1 < len(edges) else float(edges[0]) + TWO_PI
        return lo, hi


def split_chosen(bound: IntervalBound, points=None) -> list:
    """New partitions with each chosen (non-fixed) interval halved -- one refinement step.

    ``points`` selects which point indices to split (default: all).
    """
    out = []
    sel = set(range(len(bound.partitions))) if points is None else set(int(i) for i in points)
    for i, (edges, fixed) in enumerate(bound.partitions):
        if fixed:
            out.append(float(edges[0]))
            continue
        if i not in sel:
            out.append(edges.copy())
            continue
        lo, hi = bound.interval(i)
        mid = (0.5 * (lo + hi)) % TWO_PI
        out.append(np.unique(np.sort(np.append(edges, mid))))
    return out


def _table(p0, part0, p1, part1, rho):
    return layer_table(float(p0[0]), float(p0[1]), part0[0], part0[1],
                       float(p1[0]), float(p1[1]), part1[0], part1[1], rho)


def _same(a, b) -> bool:
    return a[1] == b[1] and a[0].shape == b[0].shape and bool(np.array_equal(a[0], b[0]))


def interval_bound(points, rho: float, partitions, *, start_pose=None, closed: bool = False,
                   reuse: IntervalBound | None = None) -> IntervalBound:
    """Lower bound on the shortest tour through ``points`` in order, from heading partitions.

    points: (n, 2) metres. partitions: one per point (see module docstring), e.g.
    ``[uniform_partition(32)] * n``; a float fixes that point's heading.
    start_pose: (x, y, heading_rad) flown to point 0 first. closed: return to point 0
    (the same interval at point 0 at both ends). reuse: a previous bound on the
    same points/rho/start/closure; tables between unchanged partitions are reused.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise PlanningError(f"points must have shape (n, 2), got {pts.shape}")
    n = len(pts)
    if n == 0:
        raise PlanningError("at least one point is needed")
    rho = float(rho)
    if len(partitions) != n:
        raise PlanningError(f"need one partition per point: {len(partitions)} for {n} points")
    parts = tuple(_as_partition(p, i) for i, p in enumerate(partitions))
    old = reuse.partitions if reuse is not None and len(reuse.partitions) == n else None

    tables = []
    for i in range(n - 1):
        if old is not None and _same(old[i], parts[i]) and _same(old[i + 1], parts[i + 1]):
            tables.append(reuse.tables[i])
        else:
            tables.append(_table(pts[i], parts[i], pts[i + 1], parts[i + 1], rho))
    start_table = None
    if start_pose is not None:
        sp = np.asarray(start_pose, dtype=float)
        if sp.shape != (3,) or not np.all(np.isfinite(sp)):
            raise PlanningError(f"start_pose must be finite (x, y, heading_rad), got {start_pose!r}")
        if old is not None and reuse.start_table is not None and _same(old[0], parts[0]):
            start_table = reuse.start_table
        else:
            start_table = _table(sp[:2], (np.array([sp[2] % TWO_PI]), True), pts[0], parts[0], rho)[0]
    close_table = None
    if closed and n >= 2:
        if (old is not None and reuse.close_table is not None and _same(old[0], parts[0])
                and _same(old[n - 1], parts[n - 1])):
            close_table = reuse.close_table
        else:
            close_table = _table(pts[n - 1], parts[n - 1], pts[0], parts[0], rho)

    k0 = len(parts[0][0])
    init = np.zeros(k0) if start_table is None else np.asarray(start_table, dtype=float)
    if close_table is None:
        value, chosen = _layered_path(init, tables)
    else:
        # the interval at point 0 is the same at both ends: one DP per start interval
        value, chosen = math.inf, np.zeros(n, dtype=int)
        for s in range(k0):
            v0 = np.full(k0, np.inf)
            v0[s] = init[s]
            v, ch = _layered_path(v0, list(tables) + [close_table], end=s)
            if v < value:
                value, chosen = v, ch[:n]
    return IntervalBound(value=float(value), chosen=chosen, tables=tuple(tables), partitions=parts,
                         start_table=start_table, close_table=close_table,
                         stats={"intervals": [len(p[0]) for p in parts]})


def _layered_path(init: np.ndarray, tables, end: int | None = None):
    """Shortest path through layers: returns (value, node index per layer)."""
    v = init.copy()
    back = []
    for T in tables:
        tot = v[:, None] + T
        arg = np.argmin(tot, axis=0)
        back.append(arg)
        v = tot[arg, np.arange(T.shape[1])]
    last = int(np.argmin(v)) if end is None else int(end)
    value = float(v[last])
    path = [last]
    for arg in reversed(back):
        path.append(int(arg[path[-1]]))
    return value, np.array(path[::-1], dtype=int)


__all__ = ["interval_bound", "uniform_partition", "split_chosen", "IntervalBound"]
