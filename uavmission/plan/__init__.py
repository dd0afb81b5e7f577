"""Planning: the shortest curvature-bounded path through points in a fixed order.

``plan_tour`` is the one entry point; ``approx`` is the seed paper's
1+pi/3 algorithm (Rathinam & Khargonekar), ``optimal`` the certified
near-optimal planner (heading-grid DP + refinement + adaptive interval bound).
"""

from __future__ import annotations

from ..errors import PlanningError
from ._checks import checked_instance
from .tour import Tour

METHODS = ("approx", "optimal")


def plan_tour(points, rho: float, method: str = "approx", *, lower_bound: bool = True,
              intervals: int = 32, epsilon: float = 1e-4, gap: float = 1e-3,
              time_budget_s: float = 10.0, start_pose=None, start_heading: float | None = None,
              end_heading: float | None = None, closed: bool = False, progress=None) -> Tour:
    """Plan a path through ``points`` ((n, 2) metres, x east / y north) in order.

    rho: minimum turn radius, metres (> 0).
    method: "approx" (the paper; needs adjacent points >= 2 rho apart) or "optimal".
    lower_bound: also compute a lower bound (Dubins interval bound, ``intervals``
        per point for approx; refined adaptively to ``gap`` for optimal).
    epsilon: approx's three-point length tolerance (1 + epsilon).
    gap: optimal's target certified gap, length / lower_bound - 1.
    time_budget_s: optimal's wall-clock budget for certifying.
    start_pose: (x, y, heading_rad) the aircraft starts from, joined to point 0.
    start_heading / end_heading: fixed heading (radians CCW from east) at the
        first / last point; None leaves it free.
    closed: return to point 0 at the end (heading continuous there).
    progress: optional callable(fraction_done: float, message: str).
    """
    pts, rho = checked_instance(points, rho)
    kwargs = dict(lower_bound=lower_bound, intervals=intervals, start_pose=start_pose,
                  start_heading=start_heading, end_heading=end_heading, closed=closed,
                  progress=progress)
    if method == "approx":
        from .approx import plan_approx
        return plan_approx(pts, rho, epsilon=epsilon, **kwargs)
    if method == "optimal":
        from .optimal import plan_optimal
        return plan_optimal(pts, rho, gap=gap, time_budget_s=time_budget_s, **kwargs)
    raise PlanningError(f"unknown planning method {method!r}; expected one of {', '.join(METHODS)}")


__all__ = ["plan_tour", "Tour", "PlanningError", "METHODS"]
