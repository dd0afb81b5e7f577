"""One call from targets to a flyable mission: project, plan, sample, build.

``plan_mission`` is what ``uavmission plan``, ``upload``, ``validate`` and ``sitl``
use when they are given a targets file to plan on the fly::

    from uavmission.formats import read_targets
    from uavmission.pipeline import plan_mission
    pm = plan_mission(read_targets("survey.csv"), airspeed_mps=22, firmware="ardupilot")
    pm.mission.items        # MAVLink mission items, ready for formats.* or link.*
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import InputError, PlanningError
from .mission import ENDS, Home, Mission, MissionOptions, build, overhead_items
from .sample import Waypoints, min_waypoints, sample_tour
from .targets import Targets
from .vehicle import VehicleModel

#: consecutive targets closer than this (m) are the same place
DUPLICATE_M = 0.01
#: the finest path tolerance (m): mission items hold positions to 1e-7 deg (~1.1 cm)
MIN_TOLERANCE_M = 0.01


@dataclass(frozen=True, eq=False)
class PlannedMission:
    """Everything one planning run produced, stage by stage."""

    targets: Targets
    frame: object            # uavmission.geo.LocalFrame
    points: np.ndarray       # (n, 2) metres, x east / y north
    tour: object             # uavmission.plan.Tour
    waypoints: Waypoints
    mission: Mission
    vehicle: VehicleModel
    warnings: tuple[str, ...] = field(default=())

    @property
    def rho(self) -> float:
        return float(self.tour.rho)

    def summary(self) -> dict:
        """Plain numbers (for ``--json`` and reports); headings in compass degrees."""
        from .geo import heading_rad_to_compass_deg

        t = self.tour
        return {
            "source": self.targets.source, "targets": len(self.targets),
            "method": t.method, "turn_radius_m": self.rho,
            "length_m": t.length, "lower_bound_m": t.lower_bound, "gap": t.gap,
            "headings_deg": [float(v) for v in np.atleast_1d(heading_rad_to_compass_deg(t.headings))],
            "waypoints": len(self.waypoints), "items": len(self.mission.items),
            "max_deviation_m": self.waypoints.max_deviation_m,
            "tolerance_m": self.waypoints.tolerance_m,
            "firmware": self.mission.firmware, "end": self.mission.meta.get("end"),
            "vehicle": self.vehicle.summary(), "warnings": list(self.warnings),
        }


def _check_targets(targets: Targets) -> None:
    n = len(targets)
    src = targets.source
    if n < 2:
        raise InputError(f"{src}: {n} target{'s' if n != 1 else ''}; a mission needs at least 2")
    lat = np.asarray(targets.lat_deg, dtype=float)
    lon = np.asarray(targets.lon_deg, dtype=float)
    for i in range(n):
        where = f"{src}: {targets.locations[i]}"
        if not (math.isfinite(lat[i]) and math.isfinite(lon[i])):
            raise InputError(f"{where}: latitude/longitude is not a finite number")
        if abs(lat[i]) > 90:
            raise InputError(f"{where}: latitude {lat[i]} outside [-90, 90]")
        if abs(lon[i]) > 180:
            raise InputError(f"{where}: longitude {lon[i]} outside [-180, 180]")


def _home(home) -> Home | None:
    if home is None or isinstance(home, Home):
        return home
    vals = tuple(home)
    if len(vals) not in (2, 3):
        raise InputError(f"home must be (lat, lon[, alt_amsl]), got {home!r}")
    return Home(*(float(v) for v in vals))


#: a turn (rad) at the last target into the landing orbit beyond which the tour is planned
#: again to end heading for the orbit (the last target often ends an arc: little room to turn)
LAND_ENTRY_TURN_RAD = math.radians(10.0)


def _landing_entry(mission: Mission, frame, waypoints) -> tuple[float, float] | None:
    """(heading from the last waypoint to where it joins the landing orbit, |turn| there), rad."""
    from .mavlink import mavlink
    from .mission import orbit_tangent_point

    loiter = next((it for it in mission.items if it.command == mavlink.MAV_CMD_NAV_LOITER_TO_ALT), None)
    if loiter is None or not math.isfinite(loiter.param2) or loiter.param2 == 0:
        return None
    centre = np.array([float(v) for v in frame.to_local(loiter.lat_deg, loiter.lon_deg)])
    last = np.asarray(waypoints.xy[-1], dtype=float)
    t = orbit_tangent_point(centre, abs(loiter.param2), -1.0 if loiter.param2 > 0 else 1.0, last, True)
    if t is None:
        return None
    h = math.atan2(t[1] - last[1], t[0] - last[0])
    turn = abs((h - float(waypoints.heading[-1]) + math.pi) % (2 * math.pi) - math.pi)
    return h, turn


def plan_mission(targets: Targets, *, radius_m: float | None = None, airspeed_mps: float | None = None,
                 bank_deg: float | None = None, wind_mps: float = 0.0, l1_period_s: float | None = None,
                 l1_damping: float | None = None, firmware: str = "ardupilot", method: str = "optimal",
                 altitude_m: float = 100.0, tolerance_m: float = 1.0, max_items: int | None = None,
                 takeoff_alt_m: float | None = None, takeoff_pitch_deg: float = 15.0,
                 takeoff_heading_rad: float | None = None, end: str = "rtl",
                 land_heading_rad: float | None = None, land_approach_alt_m: float = 40.0,
                 lead_in_m: float | None = None, loiter_clockwise: bool | None = None,
                 home=None, start_heading_rad: float | None = None, end_heading_rad: float | None = None,
                 closed: bool = False, time_budget_s: float = 10.0, gap: float = 1e-3,
                 progress=None) -> PlannedMission:
    """Plan a mission through ``targets`` in order.

    Vehicle: ``radius_m`` (used exactly) or ``airspeed_mps`` [``bank_deg``,
    ``wind_mps``, ``l1_period_s``, ``l1_damping``] (see :mod:`uavmission.vehicle`).
    ``firmware``: "ardupilot" | "px4" | "generic"; ``method``: "optimal" | "approx".
    Altitudes are metres relative to home (per-target altitudes from the input win).
    ``tolerance_m``: how far the waypoint polyline may leave the planned path;
    ``max_items``: mission size limit (None: the firmware's default).
    Headings are radians CCW from east (the CLI converts from compass degrees).
    """
    from .geo import LocalFrame
    from .plan import plan_tour

    if not isinstance(targets, Targets):
        raise InputError(f"expected Targets, got {type(targets).__name__}")
    _check_targets(targets)
    if end not in ENDS:
        raise InputError(f"unknown mission end {end!r}; expected one of {', '.join(ENDS)}")
    vehicle = VehicleModel.from_options(firmware, radius_m=radius_m, airspeed_mps=airspeed_mps,
                                        bank_deg=bank_deg, wind_mps=wind_mps, l1_period_s=l1_period_s,
                                        l1_damping=l1_damping)
    prof = vehicle.profile
    rho = vehicle.turn_radius_m
    for name, v in (("altitude", altitude_m), ("tolerance", tolerance_m)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a finite number > 0 m, got {v}")
    if tolerance_m < MIN_TOLERANCE_M:
        raise InputError(f"tolerance must be at least {MIN_TOLERANCE_M:g} m (mission items store positions "
                         f"to 1e-7 deg, about 1 cm), got {tolerance_m:g}")
    alt = np.asarray(targets.alt_m, dtype=float)
    if np.any(np.isinf(alt)):
        i = int(np.flatnonzero(np.isinf(alt))[0])
        raise InputError(f"{targets.source}: {targets.locations[i]}: altitude is not finite")

    frame = LocalFrame.centred_on(targets.lat_deg, targets.lon_deg)
    x, y = frame.to_local(targets.lat_deg, targets.lon_deg)
    points = np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])
    d = np.hypot(*np.diff(points, axis=0).T)
    if np.any(d < DUPLICATE_M):
        i = int(np.flatnonzero(d < DUPLICATE_M)[0])
        raise InputError(f"{targets.source}: {targets.locations[i + 1]} is the same place as "
                         f"{targets.locations[i]} (consecutive duplicate target)")
    if closed and float(np.hypot(*(points[-1] - points[0]))) < DUPLICATE_M:
        raise InputError(f"{targets.source}: with --closed the last target must not repeat the first "
                         f"({targets.locations[-1]}); the tour returns to it by itself")

    options = MissionOptions(altitude_m=float(altitude_m), takeoff_alt_m=takeoff_alt_m,
                             takeoff_pitch_deg=float(takeoff_pitch_deg), takeoff_heading_rad=takeoff_heading_rad,
                             lead_in_m=lead_in_m, end=end, land_heading_rad=land_heading_rad,
                             land_approach_alt_m=float(land_approach_alt_m),
                             loiter_clockwise=loiter_clockwise, home=_home(home))
    limit = prof.max_items if max_items is None else max_items
    if int(limit) != limit or limit < 1:
        raise InputError(f"max items must be a whole number >= 1, got {max_items}")
    over = overhead_items(prof.name, options, vehicle.airspeed_mps is not None)
    budget = int(limit) - over
    step_cap = math.radians(prof.max_arc_step_deg) if prof.max_arc_step_deg else None

    def stage(end_heading, options=options):
        """Plan the tour (ending on ``end_heading``), sample it and build the mission."""
        try:
            tour = plan_tour(points, rho, method=method, start_heading=start_heading_rad,
                             end_heading=end_heading, closed=closed, time_budget_s=time_budget_s,
                             gap=gap, progress=progress)
        except PlanningError as exc:
            raise PlanningError(f"{targets.source}: {exc}") from None
        # a Dubins tour is never shorter than the straight lines through its points
        chord = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
        if closed:
            chord += float(np.hypot(*(points[-1] - points[0])))
        if not (math.isfinite(tour.length) and tour.length >= chord * (1.0 - 1e-9) - 1e-6):
            raise PlanningError(f"{targets.source}: the {method} planner returned a tour of {tour.length:g} m, "
                                f"shorter than the {chord:.1f} m of straight lines through the targets "
                                f"(turn radius {rho:g} m); not writing it")
        if budget < min_waypoints(tour):
            raise PlanningError(
                f"{targets.source}: the mission needs at least {min_waypoints(tour) + over} items "
                f"({min_waypoints(tour)} targets + {over} for home/take-off/end) but max items is {int(limit)}")
        waypoints = sample_tour(tour, tolerance_m=tolerance_m, max_items=budget, max_step_rad=step_cap)
        meta = {"method": tour.method, "length_m": tour.length, "lower_bound_m": tour.lower_bound,
                "gap": tour.gap, "tolerance_m": float(tolerance_m),
                "max_deviation_m": waypoints.max_deviation_m, "source": targets.source}
        mission = build(waypoints, frame, vehicle, options, target_alt_m=alt, meta=meta)
        extra = len(mission.items) - int(limit)  # a climb-out transition (mission.climb_out_transition)
        if extra > 0:
            if budget - extra < min_waypoints(tour):
                raise PlanningError(
                    f"{targets.source}: the mission needs at least {min_waypoints(tour) + over + extra} items "
                    f"({min_waypoints(tour)} targets + {over} for home/take-off/end + {extra} to turn from "
                    f"the climb-out onto the lead-in) but max items is {int(limit)}")
            waypoints = sample_tour(tour, tolerance_m=tolerance_m, max_items=budget - extra, max_step_rad=step_cap)
            meta["max_deviation_m"] = waypoints.max_deviation_m
            mission = build(waypoints, frame, vehicle, options, target_alt_m=alt, meta=meta)
        return tour, waypoints, mission

    tour, waypoints, mission = stage(end_heading_rad)
    if end == "land" and end_heading_rad is None and not closed:
        # the landing orbit is placed from home, after the tour: when the last target points
        # away from it (a near U-turn into the orbit), plan the tour to end heading for it
        entry = _landing_entry(mission, frame, waypoints)
        if entry is not None and entry[1] > LAND_ENTRY_TURN_RAD:
            # the same final approach (it defaults to the take-off heading, which the new tour's
            # start could move), so the orbit aimed at stays where it is
            try:
                again = stage(entry[0], replace(options, land_heading_rad=mission.meta["takeoff_heading_rad"]))
            except PlanningError:  # e.g. approx, which plans free end headings only: keep the first
                again = None
            turn2 = None if again is None else _landing_entry(again[2], frame, again[1])
            if turn2 is not None and turn2[1] < entry[1]:
                tour, waypoints, mission = again
    return PlannedMission(targets=targets, frame=frame, points=points, tour=tour, waypoints=waypoints,
                          mission=mission, vehicle=vehicle, warnings=tuple(waypoints.warnings))


def json_plain(obj):
    """``obj`` with numpy values as Python ones and NaN/inf as None, recursively: what the
    ``--json`` outputs print (JSON has no NaN)."""
    if isinstance(obj, dict):
        return {k: json_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [json_plain(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


__all__ = ["plan_mission", "PlannedMission", "json_plain"]
