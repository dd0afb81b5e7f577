"""Naive vs Dubins: the same targets as one waypoint per target and as the planned mission.

The naive mission is what a user gets by clicking the targets into a ground
station: the planned mission's own skeleton (home, take-off, speed, and the
same end: RTL, loiter or landing) with, in between, one NAV_WAYPOINT per target
and default parameters -- straight legs, no lead-in, no turn hints. Both are
validated with the same vehicle (``uavmission.validate.validate_mission``);
their planned lengths are measured between the first and the last target
(Dubins: the tour; naive: the straight legs, which no fixed wing can fly
through a turn, which is the point); when flown, their scores sit side by side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..mavlink import mavlink
from ..mission import Mission
from .score import FlightScore, PlannedPath, polyline_length

#: targets and mission items closer than this (m) are the same point
SAME_POINT_M = 0.5


@dataclass(frozen=True, eq=False)
class Variant:
    """One mission for the scenario's targets, with what is known about it."""

    name: str                        # "dubins" | "naive" | "mission" (a file flown as it is)
    mission: Mission
    planned_length_m: float          # first -> last target along the path it draws
    planned_path: PlannedPath        # the path the aircraft should fly (for scoring)
    target_seqs: tuple[int, ...]     # the mission item of each target
    report: object = None            # uavmission.validate Report
    score: FlightScore | None = None
    upload: dict | None = None       # the link's upload summary (duration, verified)

    @property
    def findings(self) -> dict:
        if self.report is None:
            return {}
        out = {"errors": len(self.report.errors), "warnings": len(self.report.warnings)}
        out["codes"] = sorted(self.report.codes())
        return out


def _dist_m(lat1, lon1, lat2, lon2) -> float:
    """Great-circle distance (m), enough to decide whether two points are the same."""
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians((lon2 - lon1 + 180.0) % 360.0 - 180.0)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * 6371008.8 * math.asin(min(1.0, math.sqrt(a)))


def target_item_seqs(mission: Mission, lat_deg, lon_deg, source: str = "mission") -> tuple[int, ...]:
    """The seq of the NAV_WAYPOINT at each target, in order (each after the previous one)."""
    from ..errors import PlanningError
    seqs = []
    start = 0
    items = mission.items
    for i, (la, lo) in enumerate(zip(lat_deg, lon_deg)):
        for k in range(start, len(items)):
            it = items[k]
            if (it.command == mavlink.MAV_CMD_NAV_WAYPOINT and (it.x or it.y)
                    and not (mission.firmware == "ardupilot" and k == 0)
                    and _dist_m(it.lat_deg, it.lon_deg, la, lo) <= SAME_POINT_M):
                seqs.append(k)
                start = k + 1
                break
        else:
            raise PlanningError(f"{source}: target {i + 1} ({la:.7f}, {lo:.7f}) is not a waypoint of the mission")
    return tuple(seqs)


def naive_mission(mission: Mission, target_seqs, closed: bool = False) -> Mission:
    """One NAV_WAYPOINT per target (default params) inside the planned mission's skeleton.

    The planned mission's own waypoints before the first target (lead-in) and
    after the last one (a closed tour's return leg) are left out; ``closed``
    flies back to the first target in a straight line instead."""
    first, last = target_seqs[0], target_seqs[-1]
    head = [it for k, it in enumerate(mission.items[:first])
            if it.command != mavlink.MAV_CMD_NAV_WAYPOINT or (mission.firmware == "ardupilot" and k == 0)]
    seqs = list(target_seqs) + ([target_seqs[0]] if closed else [])
    body = [replace(mission.items[s], param1=0.0, param2=0.0, param3=0.0, param4=0.0) for s in seqs]
    tail = [it for it in mission.items[last + 1:] if it.command != mavlink.MAV_CMD_NAV_WAYPOINT]
    items = tuple(replace(it, seq=k) for k, it in enumerate(head + body + tail))
    meta = dict(mission.meta)
    meta.update(method="naive", note="one waypoint per target, straight legs")
    return replace(mission, items=items, meta=meta)


def tour_path(tour, frame, source: str = "planned Dubins path") -> PlannedPath:
    """The tour's legs sampled densely enough that chords stay within 5 cm of the arcs."""
    step = max(0.5, min(5.0, math.sqrt(8.0 * float(tour.rho) * 0.05)))
    parts = [leg.sample(step)[:, :2] for leg in tour.legs if leg.length > 0]
    if not parts:
        xy = np.asarray(tour.points, dtype=float)
    else:
        xy = np.vstack([parts[0]] + [p[1:] for p in parts[1:]])
    lat, lon = frame.to_geodetic(xy[:, 0], xy[:, 1])
    return PlannedPath(np.atleast_1d(lat), np.atleast_1d(lon), source)


def straight_path(lat_deg, lon_deg, source: str = "straight legs through the targets") -> PlannedPath:
    return PlannedPath(np.asarray(lat_deg, dtype=float), np.asarray(lon_deg, dtype=float), source)


def straight_length_m(frame, lat_deg, lon_deg) -> float:
    x, y = frame.to_local(np.asarray(lat_deg, dtype=float), np.asarray(lon_deg, dtype=float))
    return polyline_length(np.column_stack([np.atleast_1d(x), np.atleast_1d(y)]))


def format_comparison(variants) -> str:
    """Side by side: planned length, validate's findings, and (when flown) the misses."""
    names = [v.name for v in variants]
    w = max(14, *(len(n) + 2 for n in names))
    rows = [("planned length m", [f"{v.planned_length_m:.0f}" for v in variants]),
            ("mission items", [str(len(v.mission.items)) for v in variants]),
            ("validate errors", [str(v.findings.get("errors", "-")) for v in variants]),
            ("validate warnings", [str(v.findings.get("warnings", "-")) for v in variants])]
    rows.append(("unflyable turns", [str(sum(1 for t in v.report.turns if not t.ok)) if v.report is not None
                                     and v.report.radius_m is not None else "-" for v in variants]))
    rows.append(("upload s", [f"{v.upload['duration_s']:.1f}" if v.upload else "-" for v in variants]))
    rows.append(("miss mean m", [f"{v.score.miss_mean_m:.1f}" if v.score else "-" for v in variants]))
    rows.append(("miss max m", [f"{v.score.miss_max_m:.1f}" if v.score else "-" for v in variants]))
    rows.append(("flown/planned", [f"{v.score.length_ratio:.3f}" if v.score else "-" for v in variants]))
    out = [f"  {'':<20}" + "".join(f"{n:>{w}}" for n in names)]
    for label, vals in rows:
        out.append(f"  {label:<20}" + "".join(f"{x:>{w}}" for x in vals))
    codes = []
    for v in variants:
        if v.report is not None and v.report.findings:
            worst = [f for f in v.report.findings if f.severity in ("error", "warning")][:4]
            for f in worst:
                codes.append(f"  {v.name}: {f.severity} item {f.seq if f.seq is not None else '-'} "
                             f"{f.code}: {f.message}")
    return "\n".join(out + ([""] + codes if codes else []))


__all__ = ["Variant", "naive_mission", "target_item_seqs", "tour_path", "straight_path", "format_comparison"]
