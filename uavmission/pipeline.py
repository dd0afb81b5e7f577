"""One call from targets to a flyable mission: project, plan, sample, build.

``plan_mission`` is what ``uavmission plan``, ``upload`` and ``sitl`` use when they
are given a targets file to plan on the fly; ``mission_from_tour`` is its second half
(sample + build) for a tour planned some other way::

    from uavmission.pipeline import plan_mission
    from uavmission.vehicle import VehicleModel
    pm = plan_mission("survey.csv", VehicleModel.from_options("ardupilot", airspeed_mps=22))
    pm.mission.items        # MAVLink mission items, ready for formats.* or link.*
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import InputError, PlanningError
from .mission import Mission, MissionOptions, build, overhead_items
from .plan.options import PlannerOptions
from .sample import Waypoints, min_waypoints, sample_tour
from .targets import Targets
from .vehicle import VehicleModel

#: consecutive targets closer than this (m) are the same place
DUPLICATE_M = 0.01
_MISSION = MissionOptions()
_PLANNER = PlannerOptions()


@dataclass(frozen=True, eq=False)
class PlannedMission:
    """Everything one planning run produced, stage by stage.

    ``targets`` and ``points`` are in flying order: with ``order="optimize"`` that is the
    order chosen, and ``tour.order[k]`` is the index in the input of the k-th target flown.
    """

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
        """Plain numbers (for ``--json`` and reports); headings in compass degrees (true
        north at each target)."""
        t = self.tour
        return {
            "source": self.targets.source, "targets": len(self.targets),
            "method": t.method, "turn_radius_m": self.rho,
            "length_m": t.length, "lower_bound_m": t.lower_bound, "gap": t.gap,
            "headings_deg": [float(v) for v in np.atleast_1d(self.frame.compass_from_heading(
                t.headings, self.points[:, 0], self.points[:, 1]))],
            "waypoints": len(self.waypoints), "items": len(self.mission.items),
            "max_deviation_m": self.waypoints.max_deviation_m,
            "tolerance_m": self.waypoints.tolerance_m,
            "firmware": self.mission.firmware, "end": self.mission.meta.get("end"),
            "vehicle": self.vehicle.summary(), "warnings": list(self.warnings),
            "stopped": t.stats.get("stopped"), "rounds": t.stats.get("iterations"),
            "placement": self.mission.meta.get("placement"),
            "radius_search": self.mission.meta.get("radius_search"),
            **self._takeoff_summary(),
            **self._order_summary(),
        }

    def _takeoff_summary(self) -> dict:
        """The climb-out heading (compass degrees at home) when the mission takes off from a home."""
        meta, home = self.mission.meta, self.mission.home
        h = meta.get("takeoff_heading_rad")
        if h is None or home is None:
            return {}
        hx, hy = self.frame.to_local(home.lat_deg, home.lon_deg)
        deg = float(np.atleast_1d(self.frame.compass_from_heading(h, float(hx), float(hy)))[0])
        return {"takeoff_heading_deg": deg, "takeoff_heading_given": bool(meta.get("takeoff_heading_given"))}

    def _order_summary(self) -> dict:
        t = self.tour
        if t.order is None:
            return {"order": "keep"}
        s = t.stats
        return {"order": "optimize", "visiting_order": list(self.targets.names),
                "visiting_order_index": [int(i) + 1 for i in t.order],
                "given_order_length_m": s.get("given_order_length_m"),
                "euclidean_order_length_m": s.get("euclidean_order_length_m")}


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


def local_frame(targets: Targets):
    """The :class:`uavmission.geo.LocalFrame` :func:`plan_mission` plans ``targets`` in
    (centred on their geodesic centroid): convert compass headings with it
    (``frame.heading_from_compass(deg, lat, lon)``) at the point they apply to."""
    from .geo import LocalFrame
    return LocalFrame.centred_on(targets.lat_deg, targets.lon_deg)


def _targets(targets) -> Targets:
    if isinstance(targets, Targets):
        return targets
    if isinstance(targets, (str, os.PathLike)):
        from .formats.targets import read_targets
        return read_targets(os.fspath(targets))
    raise InputError(f"expected Targets or a targets file path, got {type(targets).__name__}")


def plan_mission(targets, vehicle: VehicleModel, mission: MissionOptions = _MISSION,
                 planner: PlannerOptions = _PLANNER, *, progress=None) -> PlannedMission:
    """Plan a mission through ``targets`` (in order, or in an order chosen for the turn radius
    with ``planner.order="optimize"``): project, plan the tour, sample, build.

    targets: :class:`uavmission.targets.Targets` or the path of a targets file (CSV,
        GeoJSON, KML, .plan, .waypoints; read with :func:`uavmission.formats.read_targets`).
    vehicle: :class:`uavmission.vehicle.VehicleModel` (firmware, turn radius, airspeed), e.g.
        ``VehicleModel.from_options("ardupilot", airspeed_mps=22)``.
    mission: :class:`uavmission.mission.MissionOptions` -- altitude (m above home; per-target
        altitudes from the input win), take-off, lead-in, end, home, sampling tolerance and
        item limit.
    planner: :class:`uavmission.plan.PlannerOptions` -- method (default "optimal"), gap,
        work budget, start / end heading (radians CCW from east), closed, order ("keep" or
        "optimize") with ``start_at`` / ``end_at`` (a 0-based index or a target's name).
        With "optimize" the result's targets, points, mission and reports are in the order
        flown and ``result.tour.order`` maps them back to the input.
    progress: optional callable(fraction_done, message) for long runs.

    ArduPilot with the waypoint placement (``mission.placement="predict"``): when the flight
    model still predicts a target missed by more than ``WIDEN_GOAL_M``, or the track off the
    planned path by more than ``WIDEN_GOAL_DEVIATION_M`` (``WIDEN_GOAL_DEVIATION_WIND_M`` with a
    wind planned for), the mission is planned again with
    the turn radius times each of ``WIDEN_FACTORS`` in turn; the first that meets both goals is
    kept (else the one nearest them); the mission's meta ``radius_search`` says what was tried.
    ``mission.widen_radius=False`` keeps the radius.
    """
    targets = _targets(targets)
    first = _plan_mission(targets, vehicle, mission, planner, progress=progress)
    return _widen_for_flight(first, targets, vehicle, mission, planner, progress=progress)


#: the flight-model radius search: factors on the turn radius tried in turn
WIDEN_FACTORS = (1.25, 1.5, 1.75, 2.0)
#: the largest target miss and deviation from the planned path the flight model may predict
#: before the radius is widened (m): issue #13's goals for what ArduPlane flies, in calm air and
#: in a wind planned for -- except the miss in wind, where the goal is 4 m but the model has
#: been measured up to 2.1 m off SITL (steep downwind turns), so the search asks it for 2 m there
#: too
WIDEN_GOAL_M = 2.0
WIDEN_GOAL_DEVIATION_M = 8.0
WIDEN_GOAL_DEVIATION_WIND_M = 15.0


def _predicted(result: PlannedMission) -> tuple[float, float] | None:
    """The flight model's worst target miss and deviation from the path (m) for the mission
    written (None: not predicted)."""
    pl = result.mission.meta.get("placement")
    if not pl:
        return None
    when = "after" if pl.get("used") else "before"
    return float(pl[f"{when}_miss_max_m"]), float(pl[f"{when}_deviation_max_m"])


def _widen_for_flight(first: PlannedMission, targets, vehicle, mission, planner, *, progress=None):
    """``first``, or the mission planned with a wider radius where the flight model flies the
    targets and the path within the goals (see :func:`plan_mission`)."""
    got = _predicted(first)
    goal = (WIDEN_GOAL_M, WIDEN_GOAL_DEVIATION_WIND_M if vehicle.wind_mps > 0 else WIDEN_GOAL_DEVIATION_M)

    def excess(miss_dev):
        """How far over its goals a prediction is (<= 1: both met)."""
        return max(miss_dev[0] / goal[0], miss_dev[1] / goal[1])

    if not mission.widen_radius or got is None or excess(got) <= 1.0:
        return first
    tried = [(first.vehicle.turn_radius_m, got)]
    best, best_got = first, got
    for factor in WIDEN_FACTORS:
        try:
            again = _plan_mission(targets, replace(vehicle, widened=factor), mission, planner, progress=progress)
        except (InputError, PlanningError):    # e.g. no longer within the item limit: the search ends
            break
        got = _predicted(again)
        if got is None:
            break
        tried.append((again.vehicle.turn_radius_m, got))
        if excess(got) < excess(best_got):
            best, best_got = again, got
        if excess(got) <= 1.0:
            break
    search = {"goal_m": goal[0], "deviation_goal_m": goal[1], "turn_radius_m": best.vehicle.turn_radius_m,
              "tried": [{"turn_radius_m": r, "predicted_miss_max_m": m, "predicted_deviation_max_m": d}
                        for r, (m, d) in tried]}
    return replace(best, mission=replace(best.mission, meta=dict(best.mission.meta, radius_search=search)))


def radius_search_text(search: dict) -> str:
    """One line on what the radius search did (a mission's meta ``radius_search``)."""
    def said(t):
        return f"{t['predicted_miss_max_m']:.1f} m / {t['predicted_deviation_max_m']:.1f} m"

    first, *wider = search["tried"]
    tried = ", ".join(f"{t['turn_radius_m']:g} m: {said(t)}" for t in wider)
    rho, rho0 = search["turn_radius_m"], first["turn_radius_m"]
    head = (f"turn radius widened {rho0:g} -> {rho:g} m" if rho != rho0
            else f"turn radius kept at {rho:g} m (no wider one came nearer the goals)")
    return (f"{head}: at {rho0:g} m the flight model predicts a target missed by / the path left by "
            f"{said(first)} (goals {search['goal_m']:g} / {search['deviation_goal_m']:g} m; tried {tried}); "
            f"--keep-radius plans at {rho0:g} m")


def _plan_mission(targets: Targets, vehicle: VehicleModel, mission: MissionOptions, planner: PlannerOptions,
                  *, progress=None) -> PlannedMission:
    """:func:`plan_mission` at the vehicle's turn radius."""
    from .plan import plan_tour

    if not isinstance(vehicle, VehicleModel):
        raise InputError(f"vehicle must be a VehicleModel (VehicleModel.from_options(...)), "
                         f"got {type(vehicle).__name__}")
    if not isinstance(mission, MissionOptions) or not isinstance(planner, PlannerOptions):
        raise InputError("mission must be a MissionOptions and planner a PlannerOptions")
    _check_targets(targets)
    rho = vehicle.turn_radius_m
    alt = np.asarray(targets.alt_m, dtype=float)
    if np.any(np.isinf(alt)):
        i = int(np.flatnonzero(np.isinf(alt))[0])
        raise InputError(f"{targets.source}: {targets.locations[i]}: altitude is not finite")

    frame = local_frame(targets)
    x, y = frame.to_local(targets.lat_deg, targets.lon_deg)
    points = np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])
    closed = planner.closed
    if planner.optimizes_order:
        planner = replace(planner, start_at=target_ref(targets, planner.start_at, "start_at"),
                          end_at=target_ref(targets, planner.end_at, "end_at"))
        d = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
        d[np.tril_indices(len(points))] = np.inf
        if np.any(d < DUPLICATE_M):
            i, j = (int(v) for v in np.argwhere(d < DUPLICATE_M)[0])
            raise InputError(f"{targets.source}: {targets.locations[j]} is the same place as "
                             f"{targets.locations[i]}; with a free visiting order every target must be "
                             "a distinct place")
    else:
        d = np.hypot(*np.diff(points, axis=0).T)
        if np.any(d < DUPLICATE_M):
            i = int(np.flatnonzero(d < DUPLICATE_M)[0])
            raise InputError(f"{targets.source}: {targets.locations[i + 1]} is the same place as "
                             f"{targets.locations[i]} (consecutive duplicate target)")
        if closed and float(np.hypot(*(points[-1] - points[0]))) < DUPLICATE_M:
            raise InputError(f"{targets.source}: with --closed the last target must not repeat the first "
                             f"({targets.locations[-1]}); the tour returns to it by itself")
    # the smallest mission must fit before any planning work is done
    _item_budget(targets.source, vehicle, mission, len(targets))

    def stage(planner_options, options, order=None):
        """Plan the tour (through the targets in ``order``, if given), sample it and build
        the mission."""
        try:
            tour = plan_tour(points if order is None else points[list(order)], rho, planner_options,
                             progress=progress)
        except PlanningError as exc:
            raise PlanningError(f"{targets.source}: {exc}") from None
        order = tour.order if order is None else order
        pts = points if order is None else points[list(order)]
        # a Dubins tour is never shorter than the straight lines through its points
        chord = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
        if closed:
            chord += float(np.hypot(*(pts[-1] - pts[0])))
        if not (math.isfinite(tour.length) and tour.length >= chord * (1.0 - 1e-9) - 1e-6):
            raise PlanningError(f"{targets.source}: the {tour.method} planner returned a tour of "
                                f"{tour.length:g} m, shorter than the {chord:.1f} m of straight lines "
                                f"through the targets (turn radius {rho:g} m); not writing it")
        placing = places_for_flight(vehicle, options)
        clear = 0.0
        if placing:  # (the flight model's import is kept off the other paths)
            from .flight.place import NEAR_TARGET_M as clear
        waypoints, built = mission_from_tour(tour, frame, vehicle, options,
                                             target_alt_m=alt if order is None else alt[list(order)],
                                             meta={"source": targets.source},
                                             approach_m=PLACEMENT_APPROACH_RHO * rho if placing else 0.0,
                                             clear_of_targets_m=clear)
        return tour, waypoints, built

    tour, waypoints, built = stage(planner, mission)
    chosen = tour if tour.order is not None else None
    if mission.end_for(vehicle.firmware) == "land" and planner.end_heading is None and not closed \
            and planner.method == "optimal" and not vehicle.profile.last_target_run_out:
        # the landing orbit is placed from home, after the tour: when the last target points
        # away from it (a near U-turn into the orbit), plan the tour to end heading for it.
        # Not with a run-out after the last target (PX4): a fixed end heading makes the tour end
        # on an arc into the last target, which PX4 flies wide (quick_px4: 8 m outside at the
        # end of a 94 deg arc of rho 23 m), while the free end heading ends on a straight, and
        # the turn into the orbit follows the run-out
        entry = _landing_entry(built, frame, waypoints)
        if entry is not None and entry[1] > LAND_ENTRY_TURN_RAD:
            # the same final approach (it defaults to the take-off heading, which the new tour's
            # start could move), so the orbit aimed at stays where it is
            heading = (mission.land_heading_rad if mission.land_heading_rad is not None
                       else built.meta["takeoff_heading_rad"])
            land_mission = replace(mission, land_heading_rad=heading)
            if chosen is None:
                again = stage(replace(planner, end_heading=entry[0]), land_mission)
            else:
                # the order stays the one chosen (headings re-planned for the orbit); the bound
                # over all orders with a free end heading still bounds this more constrained tour
                again = stage(PlannerOptions(gap=planner.gap, time_limit_s=planner.time_limit_s,
                                             lower_bound=False, start_heading=planner.start_heading,
                                             end_heading=entry[0]), land_mission, order=chosen.order)
                lb = None if chosen.lower_bound is None else min(chosen.lower_bound, again[0].length)
                again = (replace(again[0], order=chosen.order, lower_bound=lb,
                                 stats={**chosen.stats, **again[0].stats, "stopped": chosen.stats.get("stopped"),
                                        "iterations": chosen.stats.get("iterations")}),) + again[1:]
            turn2 = _landing_entry(again[2], frame, again[1])
            if turn2 is not None and turn2[1] < entry[1]:
                tour, waypoints, built = again
    if tour.order is not None:
        targets = reorder_targets(targets, tour.order)
        points = points[list(tour.order)]
    built = place_for_flight(built, waypoints, tour, frame, vehicle, mission, progress=progress)
    return PlannedMission(targets=targets, frame=frame, points=points, tour=tour, waypoints=waypoints,
                          mission=built, vehicle=vehicle, warnings=mission_warnings(waypoints, built))


#: how far from each turn (turn radii) the straights get waypoints when they are placed for the flight
#: model: measured in the model on the bench flight matrix's calm cells (2026-12-24), 1.5 rho cut the
#: largest predicted deviation from 6-16 m to 2-5 m and the worst target miss from 2-4 m to 0.6-2.5 m
PLACEMENT_APPROACH_RHO = 1.5


def places_for_flight(vehicle: VehicleModel, options: MissionOptions) -> bool:
    """Are the waypoints placed for the flight model (ArduPilot, a known airspeed, placement
    "predict")?"""
    return (options.placement == "predict" and vehicle.firmware == "ardupilot"
            and (vehicle.airspeed_mps is not None or vehicle.param("AIRSPEED_CRUISE") is not None))


def place_for_flight(mission: Mission, waypoints, tour, frame, vehicle: VehicleModel,
                     options: MissionOptions, *, progress=None) -> Mission:
    """ArduPilot with a known airspeed and ``options.placement == "predict"``: the path
    waypoints moved so the flight model flies the plan (:func:`uavmission.flight.place_waypoints`);
    otherwise ``mission`` as built."""
    if not places_for_flight(vehicle, options) or "first_waypoint_seq" not in mission.meta:
        return mission
    from .flight.place import place_waypoints

    home_alt = options.home.alt_amsl_m if options.home is not None else 0.0
    if progress is not None:
        progress(0.95, "placing waypoints for the flight model")
    # the placed waypoints must stay a mission the validator passes for this vehicle (its tightest
    # turn) wherever the plain one does, and must fly the targets better in the model: else plain
    from .flight.place import badness
    from .validate.flyability import check_flyability
    rho_min = vehicle.min_turn_radius_m

    def errors(m):
        return [f.seq for f in check_flyability(m, rho_min)[0] if f.severity == "error"]
    plain_errors = len(errors(mission))

    def refused(m):
        bad = errors(m)
        return bad if len(bad) > plain_errors else []
    placed, rep = place_waypoints(mission, waypoints, tour, frame, vehicle,
                                  altitude_amsl_m=float(home_alt) + float(options.altitude_m),
                                  refused=refused)
    if placed is mission or badness(rep.after_miss_max_m, rep.after_deviation_max_m) \
            >= badness(rep.before_miss_max_m, rep.before_deviation_max_m):
        why = "it would not validate" if placed is mission else "it would not fly better"
        return replace(mission, meta=dict(mission.meta, placement={**rep.to_dict(), "used": False, "why": why}))
    return replace(placed, meta=dict(placed.meta, placement={**rep.to_dict(), "used": True}))


def target_ref(targets: Targets, key, name: str = "start_at") -> int | None:
    """``key`` -> the 0-based index of a target: an integer is an index (0..n-1), a string
    a target's name (unique); None passes. InputError naming ``name`` otherwise."""
    if key is None:
        return None
    n = len(targets)
    if isinstance(key, str):
        hits = [i for i, nm in enumerate(targets.names) if nm == key.strip()]
        if len(hits) == 1:
            return hits[0]
        if hits:
            raise InputError(f"{targets.source}: {name} {key!r}: {len(hits)} targets have that name")
        raise InputError(f"{targets.source}: {name} {key!r}: no target has that name")
    if isinstance(key, bool) or not isinstance(key, (int, np.integer)) or not 0 <= int(key) < n:
        raise InputError(f"{targets.source}: {name} {key!r}: expected a target index 0..{n - 1} or a name")
    return int(key)


def reorder_targets(targets: Targets, order) -> Targets:
    """``targets`` in the order ``order`` (indices into them): names, altitudes and
    locations move with their targets."""
    p = list(order)
    return Targets(np.asarray(targets.lat_deg)[p], np.asarray(targets.lon_deg)[p], np.asarray(targets.alt_m)[p],
                   tuple(targets.names[i] for i in p), targets.source, tuple(targets.locations[i] for i in p))


def _item_budget(source: str, vehicle: VehicleModel, options: MissionOptions, n_targets: int,
                 n_actions: int = 0) -> tuple[int, int]:
    """(item limit, items besides the sampled waypoints); PlanningError when the targets
    alone cannot fit."""
    limit = vehicle.profile.max_items if options.max_items is None else int(options.max_items)
    over = overhead_items(vehicle.profile.name, options, vehicle.airspeed_mps is not None) + n_actions
    if limit - over < n_targets:
        raise PlanningError(f"{source}: the mission needs at least {n_targets + over} items ({n_targets} "
                            f"targets + {over} for home/take-off/end{_actions_note(n_actions)}) but max items "
                            f"is {limit}")
    return limit, over


def _actions_note(n_actions: int) -> str:
    return f"/{n_actions} actions" if n_actions else ""


def mission_from_tour(tour, frame, vehicle: VehicleModel, mission_options: MissionOptions = _MISSION,
                      target_alt_m=None, meta: dict | None = None, *,
                      actions: dict | None = None, approach_m: float = 0.0,
                      clear_of_targets_m: float = 0.0) -> tuple[Waypoints, Mission]:
    """Sample ``tour`` into waypoints and build the mission around them.

    tour: a :class:`uavmission.plan.Tour` in ``frame`` (a :class:`uavmission.geo.LocalFrame`),
        from :func:`uavmission.plan.plan_tour` or any planner that makes one.
    vehicle, mission_options: as for :func:`plan_mission`; the sampling uses
        ``mission_options.tolerance_m`` and fits the mission into ``max_items`` (coarser
        arcs first, then the targets alone; PlanningError when even they do not fit).
    target_alt_m: per-target altitudes, metres above home (NaN: the mission altitude).
    meta: extra notes for ``Mission.meta`` (``source`` names the input in errors).
    actions: {tour point index: (:class:`uavmission.mission.Action`, ...)} -- commands written
        right after that point's waypoint (e.g. the survey's camera triggering); they count
        against ``max_items``.
    approach_m: waypoints also on every straight within this distance (m) of a turn
        (:func:`uavmission.sample.approach_stations`); :func:`plan_mission` asks for
        ``PLACEMENT_APPROACH_RHO`` turn radii when it places the waypoints for the flight model.
    clear_of_targets_m: no path waypoints this close to a target (m;
        :func:`uavmission.sample.sample_tour`): :func:`plan_mission` asks for the placement's
        ``NEAR_TARGET_M``, so that the item budget is spent on waypoints the placed mission keeps.

    Returns ``(waypoints, mission)``.
    """
    meta = dict(meta or {})
    source = meta.get("source", "mission")
    prof = vehicle.profile
    n_actions = sum(len(a) for a in (actions or {}).values())
    limit, over = _item_budget(source, vehicle, mission_options, min_waypoints(tour), n_actions)
    budget = limit - over
    step_cap = math.radians(prof.max_arc_step_deg) if prof.max_arc_step_deg else None
    tol = mission_options.tolerance_m
    waypoints = sample_tour(tour, tolerance_m=tol, max_items=budget, max_step_rad=step_cap, approach_m=approach_m,
                            clear_of_targets_m=clear_of_targets_m)
    meta = {"method": tour.method, "length_m": tour.length, "lower_bound_m": tour.lower_bound,
            "gap": tour.gap, "tolerance_m": float(tol), "max_deviation_m": waypoints.max_deviation_m,
            **meta}
    built = build(waypoints, frame, vehicle, mission_options, target_alt_m=target_alt_m, meta=meta,
                  actions=actions)
    # items beyond the overhead's count -- the climb-out transition (mission.climb_out_transition),
    # the lead-in's approach waypoints -- come out of the waypoints' budget until the mission fits
    # (each sampling may use less than its budget, so the cut is from what it used)
    for _ in range(8):
        extra = len(built.items) - limit
        if extra <= 0:
            break
        cut = len(waypoints) - extra
        if cut < min_waypoints(tour):
            raise PlanningError(
                f"{source}: the mission needs at least {min_waypoints(tour) + over + extra} items "
                f"({min_waypoints(tour)} targets + {over} for home/take-off/end{_actions_note(n_actions)} + "
                f"{extra} to turn from the climb-out onto the lead-in) but max items is {limit}")
        waypoints = sample_tour(tour, tolerance_m=tol, max_items=cut, max_step_rad=step_cap,
                                approach_m=approach_m, clear_of_targets_m=clear_of_targets_m)
        meta["max_deviation_m"] = waypoints.max_deviation_m
        built = build(waypoints, frame, vehicle, mission_options, target_alt_m=target_alt_m, meta=meta,
                      actions=actions)
    else:
        raise PlanningError(f"{source}: the mission does not fit max items {limit} ({len(built.items)} items)")
    return waypoints, built


def mission_warnings(waypoints: Waypoints, mission: Mission) -> tuple[str, ...]:
    """What a planning run warns about: the sampling's warnings, then the vehicle parameters
    the mission needs to be armed (:func:`uavmission.params.mission_needs`)."""
    from .params import mission_needs
    needs = tuple(f"{n.sentence()} (plan --params FILE writes it)" for n in mission_needs(mission))
    return tuple(waypoints.warnings) + needs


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


__all__ = ["plan_mission", "radius_search_text", "mission_from_tour", "mission_warnings", "local_frame",
           "PlannedMission", "json_plain", "target_ref", "reorder_targets"]
