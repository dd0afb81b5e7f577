"""Random test instances for the planners (shared by ``bench paper`` and ``bench optimal``).

Two families, both seeded and reproducible (``numpy.random.default_rng(seed)``):

* **paper** -- the seed paper's set-up (Rathinam & Khargonekar, section 5):
  turn radius rho = 100 m, points uniform in a 1000 m x 1000 m square
  ``[0, side]^2``, every *adjacent* pair at least ``2 rho`` apart.  Exact
  generator: the first point is uniform in the square; each next point is drawn
  uniform in the square and redrawn (rejection) until it is >= ``min_sep_factor
  * rho`` from the previous point.  Non-adjacent points may be close.
* **close** -- a close-spaced family the paper's guarantee does not cover:
  adjacent distances uniform in ``[0.5 rho, 3 rho]``.  Exact generator: the
  first point is the origin; each next point is the previous one plus a distance
  drawn uniform in ``[dmin_factor rho, dmax_factor rho]`` along a direction drawn
  uniform in ``[0, 2 pi)`` (a random walk, no bounding box).
"""

from __future__ import annotations

import numpy as np

PAPER_RHO_M = 100.0
PAPER_SIDE_M = 1000.0
PAPER_SIZES = (12, 15, 18, 21, 24, 27, 30)


def _rng(rng) -> np.random.Generator:
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def paper_instance(n: int, rng=None, *, rho_m: float = PAPER_RHO_M, side_m: float = PAPER_SIDE_M,
                   min_sep_factor: float = 2.0) -> np.ndarray:
    """(n, 2) points uniform in ``[0, side_m]^2`` with adjacent pairs >= ``min_sep_factor*rho_m``.

    rng: a ``numpy.random.Generator`` or a seed (int / None).
    """
    g = _rng(rng)
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    sep = float(min_sep_factor) * float(rho_m)
    if sep >= side_m * np.sqrt(2.0):
        raise ValueError(f"separation {sep} m cannot be met inside a {side_m} m square")
    pts = np.empty((n, 2))
    for i in range(n):
        while True:
            p = g.uniform(0.0, side_m, size=2)
            if i == 0 or np.hypot(*(p - pts[i - 1])) >= sep:
                break
        pts[i] = p
    return pts


def close_instance(n: int, rng=None, *, rho_m: float = PAPER_RHO_M, dmin_factor: float = 0.5,
                   dmax_factor: float = 3.0) -> np.ndarray:
    """(n, 2) random-walk points with adjacent distances uniform in [dmin, dmax] * rho_m."""
    g = _rng(rng)
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    if not 0 < dmin_factor <= dmax_factor:
        raise ValueError(f"need 0 < dmin_factor <= dmax_factor, got {dmin_factor}, {dmax_factor}")
    pts = np.zeros((n, 2))
    for i in range(1, n):
        d = g.uniform(dmin_factor, dmax_factor) * rho_m
        a = g.uniform(0.0, 2.0 * np.pi)
        pts[i] = pts[i - 1] + d * np.array([np.cos(a), np.sin(a)])
    return pts


def instances(family: str, n: int, count: int, seed: int = 0, **kwargs) -> list[np.ndarray]:
    """``count`` instances of ``family`` ("paper" | "close") with n points, from one seed.

    Instance j of (family, n, count, seed) is the same whatever ``count`` is:
    each is drawn from its own generator seeded by ``(seed, n, j)``.
    """
    make = {"paper": paper_instance, "close": close_instance}.get(family)
    if make is None:
        raise ValueError(f"unknown instance family {family!r}; expected 'paper' or 'close'")
    return [make(n, np.random.default_rng([seed, n, j]), **kwargs) for j in range(count)]


__all__ = ["paper_instance", "close_instance", "instances", "PAPER_RHO_M", "PAPER_SIDE_M",
           "PAPER_SIZES"]
