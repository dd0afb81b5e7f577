"""``sitl run``: plan, validate, upload (verify) and optionally fly a scenario.

For a scenario (.toml) the targets are planned with
:func:`uavmission.pipeline.plan_mission` (the Dubins mission) and the naive
mission (one waypoint per target) is built beside it; both are validated with
the scenario's vehicle. The Dubins mission (or, with ``variant="naive"``, the
naive one) goes up with verify; with ``fly`` it is flown
(:mod:`uavmission.sitl.fly`) and scored (:mod:`uavmission.sitl.score`). A
mission file (.plan / .waypoints) is flown as it is: its waypoints are the
targets and the path it draws is the plan.

A mission with validation *errors* is not uploaded (the run fails with the
findings); expectations that were not measured (nothing flown) are reported as
such, never as passed.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError, LinkError
from ..mavlink import mavlink
from ..pipeline import json_plain
from .compare import (Variant, format_comparison, naive_mission, straight_length_m, straight_path,
                      target_item_seqs, tour_path)
from .scenario import Expectations, Scenario, load_scenario

MISSION_SUFFIXES = (".plan", ".waypoints", ".txt", ".wpl")
#: refuse to fly when the vehicle is farther than this from the first target
MAX_START_DISTANCE_M = 20_000.0


@dataclass(frozen=True)
class Check:
    """One expectation: its limit, what was measured (None: not measured) and the verdict."""

    name: str
    limit: float
    value: float | None
    unit: str = ""

    @property
    def ok(self) -> bool | None:
        return None if self.value is None else bool(self.value <= self.limit)


@dataclass
class Prepared:
    """A scenario planned and validated, ready to go up."""

    name: str
    source: str
    firmware: str
    targets: object                       # Targets
    variants: list                        # [Variant ...]; [0] is the one uploaded by default
    expect: Expectations = Expectations()
    fly_timeout_s: float | None = None
    cruise_mps: float | None = None
    rho_m: float | None = None
    notes: list = field(default_factory=list)
    home: tuple = (47.397742, 8.545594, 488.0)   # lat, lon deg, alt m AMSL: where a simulator starts
    params: dict = field(default_factory=dict)     # the scenario's [params]: the vehicle it is flown with
    #: compass heading a simulator's aircraft stands on at home (ArduPlane takes off on it):
    #: the mission's planned take-off heading
    yaw_deg: float = 0.0
    param_files: tuple = ()                        # more parameter files a simulator starts with

    def variant(self, name: str) -> Variant:
        for v in self.variants:
            if v.name == name:
                return v
        raise InputError(f"{self.source}: no {name!r} mission in this run "
                         f"(have: {', '.join(v.name for v in self.variants)})")


def _validate(mission, scenario: Scenario | None, targets, radius_m=None, airspeed_mps=None, vehicle_params=None):
    """Validate a scenario's mission against ``radius_m`` (the tightest turn of the vehicle it
    was planned for), or its [vehicle] table's radius / airspeed and bank, or a mission file's
    ``radius_m`` / ``airspeed_mps``."""
    from ..validate import validate_mission
    kw = {"vehicle_params": vehicle_params or None}
    if scenario is not None and radius_m is None:
        v = scenario.vehicle
        if "radius_m" in v:
            kw["radius_m"] = v["radius_m"]
        else:
            kw.update(airspeed_mps=v.get("airspeed_mps"), bank_deg=v.get("bank_deg"), wind_mps=v.get("wind_mps", 0.0))
    else:
        kw.update(radius_m=radius_m, airspeed_mps=airspeed_mps)
    return validate_mission(mission, targets=targets, source=str(getattr(targets, "source", "mission")), **kw)


def prepare(path: str | Path, *, naive: bool = True, radius_m: float | None = None,
            airspeed_mps: float | None = None, firmware: str | None = None,
            placement: str | None = None) -> Prepared:
    """Plan and validate a scenario, or read and validate a mission file.

    placement: a scenario's waypoint placement (``"predict"``, the default, or ``"plain"``:
    the waypoints on the planned path, not moved for the flight model)."""
    p = Path(path)
    if p.suffix.lower() in MISSION_SUFFIXES:
        if placement is not None:
            raise InputError("--placement applies to a scenario; a mission file is flown as it is")
        from ..formats import read_mission, read_targets
        from .inputs import mission_polyline
        mission = read_mission(p, firmware=firmware)
        if firmware:
            mission = replace(mission, firmware=firmware)
        targets = read_targets(p)
        seqs = target_item_seqs(mission, targets.lat_deg, targets.lon_deg, str(p))
        path_ = mission_polyline(mission, str(p))
        from .score import centre_of, local_frame
        frame = local_frame(*centre_of(targets.lat_deg, targets.lon_deg))
        v = Variant("mission", mission, straight_length_m(frame, targets.lat_deg, targets.lon_deg), path_, seqs)
        v = replace(v, report=_validate(mission, None, targets, radius_m, airspeed_mps))
        home = mission.home if mission.home is not None and (mission.home.lat_deg or mission.home.lon_deg) else None
        return Prepared(name=p.stem, source=str(p), firmware=mission.firmware, targets=targets, variants=[v],
                        cruise_mps=mission.cruise_speed_mps or airspeed_mps, rho_m=radius_m,
                        home=(home.lat_deg, home.lon_deg, home.alt_amsl_m) if home is not None
                        else (float(targets.lat_deg[0]), float(targets.lon_deg[0]), 0.0))
    if p.suffix.lower() != ".toml":
        raise InputError(f"{p}: expected a scenario (.toml) or a mission file ({', '.join(MISSION_SUFFIXES)})")
    sc = load_scenario(p)
    from ..pipeline import plan_mission
    options = sc.planning_options()
    if placement is not None:
        options = options._replace(mission=replace(options.mission, placement=placement))
    from ..kernels import ensure_compiled
    ensure_compiled("order" if options.planner.optimizes_order else options.planner.method)
    ensure_compiled("score")
    pm = plan_mission(sc.targets, *options)
    targets = pm.targets        # in flying order ([plan] order = "optimize" may have changed it)
    seqs = target_item_seqs(pm.mission, targets.lat_deg, targets.lon_deg, str(p))
    dub = Variant("dubins", pm.mission, float(sum(leg.length for leg in _target_legs(pm.tour))),
                  tour_path(pm.tour, pm.frame), seqs)
    # the turns are checked against the tightest turn of the aircraft the mission was planned
    # for (the simulator's parameters under the scenario's own), as the placement checked them
    rho_min = options.vehicle.min_turn_radius_m
    dub = replace(dub, report=_validate(pm.mission, sc, targets, radius_m=rho_min, vehicle_params=sc.params))
    variants = [dub]
    if naive:
        nm = naive_mission(pm.mission, seqs, closed=bool(pm.tour.closed))
        nseqs = target_item_seqs(nm, targets.lat_deg, targets.lon_deg, str(p))
        lat, lon = targets.lat_deg, targets.lon_deg
        if pm.tour.closed:  # the naive mission closes the loop too: back to the first target
            lat, lon = np.append(lat, lat[0]), np.append(lon, lon[0])
        nv = Variant("naive", nm, straight_length_m(pm.frame, lat, lon), straight_path(lat, lon), nseqs)
        variants.append(replace(nv, report=_validate(nm, sc, targets, radius_m=rho_min, vehicle_params=sc.params)))
    from ..params import mission_needs
    met = [n.sentence() for n in mission_needs(pm.mission) if n.name in sc.params and n.ok(sc.params[n.name])]
    notes = [w for w in pm.warnings if not any(w.startswith(m) for m in met)]
    if pm.mission.meta.get("radius_search"):
        from ..pipeline import radius_search_text
        notes.append(radius_search_text(pm.mission.meta["radius_search"]))
    home = pm.mission.home
    return Prepared(name=sc.name, source=str(p), firmware=sc.firmware, targets=targets, variants=variants,
                    expect=sc.expect, fly_timeout_s=sc.fly_timeout_s,
                    cruise_mps=sc.vehicle.get("airspeed_mps"), rho_m=pm.rho, notes=notes,
                    home=(home.lat_deg, home.lon_deg, home.alt_amsl_m), params=dict(sc.params),
                    yaw_deg=takeoff_compass_deg(pm), param_files=tuple(sc.param_files))


def takeoff_compass_deg(planned) -> float:
    """The planned take-off heading at home, compass degrees (0 when the mission has none)."""
    h = planned.mission.meta.get("takeoff_heading_rad")
    home = planned.mission.home
    if h is None or home is None:
        return 0.0
    x, y = planned.frame.to_local(home.lat_deg, home.lon_deg)
    return float(planned.frame.compass_from_heading(h, float(x), float(y))) % 360.0


def _target_legs(tour):
    """The legs between the first and the last target (a closed tour's return leg included)."""
    legs = list(tour.legs)
    if tour.start_pose is not None and legs:
        legs = legs[1:]
    return legs


@dataclass
class RunResult:
    prepared: Prepared
    uploaded: str | None = None
    flown: str | None = None
    end_reason: str | None = None
    checks: list = field(default_factory=list)
    vehicle: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    tlog: str | None = None
    track: tuple | None = None            # (lat_deg, lon_deg) arrays of the flight
    flight_error: str | None = None       # why a --fly flight failed (what was flown is still scored)
    end: object = None                    # the FlightEnd of a completed flight
    flight: dict = field(default_factory=dict)   # milestones, link gaps, last messages
    sitl: dict | None = None              # the simulator run started (no --connect)

    @property
    def ok(self) -> bool:
        up = self.prepared.variant(self.uploaded) if self.uploaded else None
        if up is None or (up.report is not None and not up.report.ok) or self.flight_error:
            return False
        return all(c.ok is not False for c in self.checks)

    def to_dict(self) -> dict:
        def variant(v: Variant) -> dict:
            d = {"name": v.name, "items": len(v.mission.items), "planned_length_m": v.planned_length_m,
                 "target_items": list(v.target_seqs), "upload": v.upload,
                 "validate": v.report.to_dict() if v.report is not None else None,
                 "score": v.score.to_dict() if v.score is not None else None}
            return d
        pr = self.prepared
        return {"scenario": pr.name, "source": pr.source, "firmware": pr.firmware, "targets": len(pr.targets),
                "turn_radius_m": pr.rho_m, "uploaded": self.uploaded, "flown": self.flown,
                "end_reason": self.end_reason, "flight_error": self.flight_error, "ok": self.ok,
                "end": None if self.end is None else {"kind": self.end.kind, "reason": self.end.reason,
                                                      "item": self.end.seq, "t_s": self.end.t_s},
                "flight": self.flight or None, "sitl": self.sitl,
                "vehicle": self.vehicle, "tlog": self.tlog,
                "checks": [{"name": c.name, "limit": c.limit, "value": c.value, "unit": c.unit, "ok": c.ok}
                           for c in self.checks],
                "variants": [variant(v) for v in pr.variants], "notes": pr.notes + self.notes}


def default_timeout_s(prepared: Prepared, variant: Variant) -> float:
    """Twice the flight time of the mission's positioned items at cruise speed, plus 5 min."""
    from .score import centre_of, local_frame, polyline_length, to_xy
    items = [it for it in variant.mission.items if (it.x or it.y)]
    if len(items) < 2:
        return 1800.0
    lat = np.array([it.lat_deg for it in items])
    lon = np.array([it.lon_deg for it in items])
    frame = local_frame(*centre_of(lat, lon))
    length = polyline_length(to_xy(frame, lat, lon)) + variant.planned_length_m
    return 2.0 * length / (prepared.cruise_mps or 15.0) + 300.0


def _distance_m(lat1, lon1, lat2, lon2) -> float:
    from pyproj import Geod
    return float(Geod(ellps="WGS84").inv(lon1, lat1, lon2, lat2)[2])


@dataclass(frozen=True)
class SitlOptions:
    """How ``run`` starts its own simulator when it is given no ``connect`` URL.

    * ``speedup``: simulated seconds per wall second (ArduPlane ``--speedup``, PX4
      ``PX4_SIM_SPEED_FACTOR``);
    * ``params``: parameters the simulator starts with, after the scenario's ``[params]``;
    * ``instance``: None takes the first free one (see :mod:`uavmission.sitl.launch`).
    """

    speedup: float = 10.0
    params: dict = field(default_factory=dict)
    instance: int | None = None


def start_sitl(prepared: "Prepared", options: SitlOptions = SitlOptions()):
    """Start the simulator of ``prepared``'s firmware (UAVMISSION_ARDUPLANE / UAVMISSION_PX4) at
    its home with its parameters; the :class:`~uavmission.sitl.launch.RunningSitl` (stop it)."""
    from . import launch

    if prepared.firmware not in ("ardupilot", "px4"):
        raise InputError(f"{prepared.source}: firmware {prepared.firmware}: there is no simulator to start for it; "
                         f"give --connect URL")
    if not launch.available(prepared.firmware):
        env = launch.ENV_ARDUPLANE if prepared.firmware == "ardupilot" else launch.ENV_PX4
        what = "an ArduPlane SITL binary" if prepared.firmware == "ardupilot" else "a PX4 SITL build"
        raise InputError(f"no --connect URL, and {env} does not name {what} to start (docs/sitl.md); "
                         f"give --connect URL or set {env}")
    lat, lon, alt = prepared.home
    params = {**prepared.params, **options.params}
    spec = launch.SitlSpec(prepared.firmware, home=(lat, lon, alt, float(prepared.yaw_deg) % 360.0),
                           speedup=options.speedup, params=params,
                           param_files=tuple(prepared.param_files) if prepared.firmware == "ardupilot" else ())
    return launch.start(spec, instance=options.instance)


def run(path: str | Path, connect: str | None = None, *, fly: bool = False, tlog: str | None = None,
        timeout_s: float | None = None, naive: bool = True, variant: str | None = None,
        heartbeat_timeout_s: float = 20.0, transfer_options=None, fly_options=None, progress=None,
        prepared: Prepared | None = None, also_fly_other: bool = False,
        set_params: dict | None = None, sitl: SitlOptions | None = None) -> RunResult:
    """Prepare (see :func:`prepare`), upload with verify, and with ``fly`` fly and score.

    ``connect`` None: start the scenario's simulator (:func:`start_sitl`, ``sitl``
    options) for the run and stop it after. ``set_params`` (NAME -> value) are set on
    the vehicle first; the parameters the mission needs to be armed
    (:func:`uavmission.params.mission_needs`) and the scenario's ``[params]`` are then
    read back, and a flight is not started while one is wrong.
    ``also_fly_other`` (with ``fly``): after the flight, upload the other mission
    (naive after Dubins) and fly it from the air -- the current item set to its
    first target, AUTO again -- so both are scored side by side in one run.
    ``timeout_s``: the flight's limit in the vehicle's seconds (default: the
    scenario's, else :func:`default_timeout_s`).
    """
    say = progress or (lambda text: None)
    pr = prepared or prepare(path, naive=naive)
    chosen = pr.variant(variant or pr.variants[0].name)
    res = RunResult(prepared=pr)
    if chosen.report is not None and not chosen.report.ok:
        label = "mission" if chosen.name == "mission" else f"{chosen.name} mission"
        res.notes.append(f"not uploaded: the {label} has {len(chosen.report.errors)} validation "
                         f"error(s): " + "; ".join(f"item {f.seq}: {f.code}" for f in chosen.report.errors[:5]))
        return res
    own = None
    if connect is None:
        own = start_sitl(pr, sitl or SitlOptions())
        connect = own.connect
        res.sitl = {"firmware": pr.firmware, "instance": own.instance, "connect": connect,
                    "speedup": own.spec.speedup, "home": list(own.spec.home), "params": dict(own.spec.params)}
        say(f"started {pr.firmware} SITL instance {own.instance} at {pr.home[0]:.6f}, {pr.home[1]:.6f} "
            f"(speed-up {own.spec.speedup:g}): {connect}")
    try:
        _run_on(res, pr, chosen, connect, fly=fly, tlog=tlog, timeout_s=timeout_s,
                heartbeat_timeout_s=heartbeat_timeout_s, transfer_options=transfer_options,
                fly_options=fly_options, say=say, also_fly_other=also_fly_other, set_params=set_params)
    finally:
        if own is not None:
            own.stop()
    _check_expectations(res, pr.variant(chosen.name))
    return res


def _run_on(res: RunResult, pr: Prepared, chosen: Variant, connect: str, *, fly, tlog, timeout_s,
            heartbeat_timeout_s, transfer_options, fly_options, say, also_fly_other, set_params) -> None:
    from ..link.connection import Link
    from ..link.params import check_mission_params, read_param
    from ..link.protocol import MissionClient, TransferOptions, upload_mission

    writer = None
    if tlog:
        from ..formats.tlog import TlogWriter
        writer = TlogWriter(tlog)
        res.tlog = str(tlog)
    with Link(connect, tlog=writer) as link:
        ts, tc = link.wait_vehicle(heartbeat_timeout_s)
        autopilot = getattr(link, "autopilot", None)
        res.vehicle = {"system": ts, "component": tc, "autopilot": autopilot,
                       "autopilot_name": mavlink.enums["MAV_AUTOPILOT"][autopilot].name
                       if autopilot in mavlink.enums["MAV_AUTOPILOT"] else None}
        expected = {"ardupilot": mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": mavlink.MAV_AUTOPILOT_PX4}
        if chosen.mission.firmware in expected and autopilot is not None and autopilot != expected[
                chosen.mission.firmware]:
            res.notes.append(f"the vehicle reports {res.vehicle['autopilot_name']}, the mission is for "
                             f"{chosen.mission.firmware}")
        # parameters: the ones asked for set, then what the mission and the scenario need read back
        problems = check_mission_params(link, ts, tc, chosen.mission, set_params, say)
        for name, want in pr.params.items():
            have = read_param(link, ts, tc, name)
            if have is None or not math.isclose(have, want, rel_tol=1e-6, abs_tol=1e-6):
                problems.append(f"the scenario is flown with {name} = {want:g}, the vehicle has "
                                + ("no such parameter" if have is None else f"{have:g}"))
        if problems:
            hint = "; set them on the vehicle, or run with --set-param NAME=VALUE"
            if fly:
                res.flight_error = "not flown: " + "; ".join(problems) + hint
                res.notes.append("the mission was not uploaded: the vehicle would refuse to arm with it")
                return
            res.notes.extend(f"the vehicle will refuse to arm with this mission: {p}" for p in problems)
        say(f"vehicle {ts}/{tc}: uploading {len(chosen.mission.items)} items ({chosen.name}) with verify")
        client = MissionClient(link, ts, tc, transfer_options or TransferOptions(), firmware=chosen.mission.firmware)
        t0 = time.monotonic()
        summary = upload_mission(client, chosen.mission, verify=True)
        summary["duration_s"] = round(time.monotonic() - t0, 3)
        chosen = _replace_variant(pr, chosen, upload=summary)
        res.uploaded = chosen.name
        say(f"uploaded and verified in {summary['duration_s']:.1f} s")
        if not fly:
            return
        from .fly import Flight, FlyOptions
        opt = fly_options or FlyOptions()
        opt = replace(opt, timeout_s=timeout_s or pr.fly_timeout_s or default_timeout_s(pr, chosen))
        fl = Flight(link, ts, tc, chosen.mission.firmware, opt, say)
        live = _LiveMisses(fl, pr, chosen, say)
        first = (float(pr.targets.lat_deg[0]), float(pr.targets.lon_deg[0]))
        try:
            fl.start(chosen.mission, near=first, max_distance_m=MAX_START_DISTANCE_M)
            end = fl.follow(chosen.mission, chosen.target_seqs[-1], on_item=live)
            res.end_reason, res.end = end.reason, end
            live.finish()
        except LinkError as exc:  # the report still shows what was flown; the run fails
            res.flight_error = str(exc)
        res.flight = _flight_summary(fl, chosen.mission, res.end)
        chosen = _score_flight(res, fl, chosen, tlog)
        other = next((v for v in pr.variants if v is not chosen), None) \
            if also_fly_other and res.flight_error is None else None
        if other is not None and not fl.armed:
            res.notes.append(f"the {other.name} mission was not flown: the vehicle is down and disarmed "
                             f"after the {chosen.name} flight (fly it on its own with --variant {other.name})")
            other = None
        if other is not None:
            # the comparison flight: the other mission, flown from the air after the first one
            say(f"uploading the {other.name} mission ({len(other.mission.items)} items) for the comparison")
            t0 = time.monotonic()
            summary = upload_mission(client, other.mission, verify=True)
            summary["duration_s"] = round(time.monotonic() - t0, 3)
            other = _replace_variant(pr, other, upload=summary)
            opt2 = replace(opt, timeout_s=timeout_s or pr.fly_timeout_s or default_timeout_s(pr, other))
            fl2 = Flight(link, ts, tc, other.mission.firmware, opt2, say, vehicle_type=fl.vehicle_type)
            try:
                fl2.resume(other.mission, other.target_seqs[0])
                live2 = _LiveMisses(fl2, pr, other, say)
                res.notes.append(f"{other.name} flown after {chosen.name}: "
                                 + fl2.follow(other.mission, other.target_seqs[-1], on_item=live2).reason)
                live2.finish()
            except LinkError as exc:
                res.flight_error = f"{other.name} flight: {exc}"
            other = _score_flight(res, fl2, other, tlog, primary=False)


def _check_expectations(res: RunResult, chosen: Variant) -> None:
    """The scenario's [expect] against what was measured (None: not measured)."""
    ex = res.prepared.expect
    if ex.max_upload_s is not None:
        res.checks.append(Check("upload + verify time", ex.max_upload_s,
                                chosen.upload["duration_s"] if chosen.upload else None, "s"))
    sc = chosen.score
    if ex.max_miss_m is not None:
        res.checks.append(Check("max target miss", ex.max_miss_m, sc.miss_max_m if sc else None, "m"))
    if ex.max_length_excess is not None:
        res.checks.append(Check("path length excess (flown/planned - 1)", ex.max_length_excess,
                                sc.length_ratio - 1.0 if sc else None))


def _flight_summary(fl, mission, end) -> dict:
    """What the flight did besides its track: milestones, link gaps, the last messages, and after a
    landing where the vehicle came to rest (for --json and the report)."""
    rec = fl.rec
    t = [g[1] for g in rec.gpi]
    out = {"events": [{"what": w, "t_s": None if v is None else round(v, 2)} for w, v, _ in fl.events],
           "link_gaps": [{"seconds": round(sec, 2), "at_item": item} for _w, sec, item in fl.gaps],
           "vehicle_time_s": round((t[-1] - t[0]) / 1000.0, 2) if len(t) > 1 else 0.0,
           "positions": len(t), "messages": [text for _w, text in rec.texts[-20:]]}
    land = next((it for it in reversed(mission.items) if it.command == mavlink.MAV_CMD_NAV_LAND), None)
    if end is not None and end.kind == "landed" and land is not None and rec.gpi and (land.x or land.y):
        out["landing"] = landing_summary(np.array(rec.gpi, dtype=float)[:, 1:], land.lat_deg, land.lon_deg)
    return out


def landing_summary(track: np.ndarray, land_lat_deg: float, land_lon_deg: float) -> dict:
    """Where a landed vehicle came to rest against the NAV_LAND point.

    ``track``: rows of GLOBAL_POSITION_INT (time_boot_ms, lat e7, lon e7, relative_alt mm,
    vx, vy cm/s). The approach direction is the ground track of the last 10 s above 2 m;
    ``along_m`` is + past the point along it, ``cross_m`` + to its right."""
    from ..geo import LocalFrame
    fr = LocalFrame(land_lat_deg, land_lon_deg)
    x, y = (np.atleast_1d(v) for v in fr.to_local(track[:, 1] / 1e7, track[:, 2] / 1e7))
    t, alt = track[:, 0] / 1000.0, track[:, 3] / 1000.0
    out = {"distance_to_land_point_m": round(float(math.hypot(x[-1], y[-1])), 2),
           "ground_speed_mps": round(float(math.hypot(track[-1, 4], track[-1, 5])) / 100.0, 2),
           "rel_alt_m": round(float(alt[-1]), 2)}
    air = np.flatnonzero(alt > 2.0)
    if air.size:
        k = int(air[-1])
        piece = np.flatnonzero((t >= t[k] - 10.0) & (t <= t[k]))
        d = np.array([x[k] - x[piece[0]], y[k] - y[piece[0]]])
        if piece.size >= 2 and math.hypot(*d) > 1.0:
            u = d / math.hypot(*d)
            out["along_m"] = round(float(x[-1] * u[0] + y[-1] * u[1]), 2)
            out["cross_m"] = round(float(x[-1] * u[1] - y[-1] * u[0]), 2)
    return out


class _LiveMisses:
    """An ``on_item`` hook for :meth:`Flight.follow`: once the autopilot is past the *next*
    target's item (the closest approach to a target can come after its own item is done --
    Plane turns early), report the target's closest approach, interpolated along the track
    recorded since the previous report; ``finish()`` reports the rest at the end."""

    def __init__(self, fl, pr: Prepared, variant: Variant, say):
        from .score import centre_of, local_frame
        self.fl, self.say, self.t = fl, say, pr.targets
        self.frame = local_frame(*centre_of(self.t.lat_deg, self.t.lon_deg))
        self.seqs = list(variant.target_seqs)
        self.next = 0            # index of the next target to report
        self.start = 0           # first track row to search

    def _report(self, i: int) -> None:
        from .score import distance_to_polyline, to_xy
        rows = self.fl.rec.gpi[self.start:]
        if len(rows) >= 2:
            arr = np.array(rows, dtype=float)
            track = to_xy(self.frame, arr[:, 2] / 1e7, arr[:, 3] / 1e7)
            tgt = to_xy(self.frame, [self.t.lat_deg[i]], [self.t.lon_deg[i]])
            d = float(distance_to_polyline(tgt, track)[0])
            self.say(f"{self.t.names[i]} (item {self.seqs[i]}) passed: closest approach {d:.1f} m")
            # the next target's approach starts near this one's closest sample
            dist = np.hypot(*(track - tgt[0]).T)
            self.start += int(np.argmin(dist))

    def __call__(self, current: int) -> None:
        while self.next + 1 < len(self.seqs) and current > self.seqs[self.next + 1]:
            self._report(self.next)
            self.next += 1

    def finish(self) -> None:
        while self.next < len(self.seqs):
            self._report(self.next)
            self.next += 1


def _replace_variant(pr: Prepared, variant: Variant, **changes) -> Variant:
    for i, v in enumerate(pr.variants):
        if v is variant:
            pr.variants[i] = new = replace(v, **changes)
            return new
    raise KeyError(variant.name)


def _score_flight(res: RunResult, fl, variant: Variant, tlog, primary: bool = True) -> Variant:
    """Score what ``fl`` recorded (also after a failed flight: the part flown) into ``variant``."""
    try:
        log = fl.rec.flight_log(variant.mission, str(tlog or f"{res.prepared.name} (live)"))
    except LinkError:
        return variant
    if len(log) < 2:
        return variant
    from .score import score_log
    t = res.prepared.targets
    sc = score_log(log, t.lat_deg, t.lon_deg, t.names, plan=variant.planned_path)
    variant = _replace_variant(res.prepared, variant, score=sc)
    if primary:
        res.flown = variant.name
        res.track = (log.lat_deg, log.lon_deg)
    return variant


# ----------------------------------------------------------------------------- the command
def format_run(res: RunResult) -> str:
    pr = res.prepared
    lines = [f"scenario {pr.name} ({pr.source}): {len(pr.targets)} targets, firmware {pr.firmware}"
             + (f", turn radius {pr.rho_m:.1f} m" if pr.rho_m else "")]
    if res.vehicle:
        lines.append(f"  vehicle: system {res.vehicle['system']}, {res.vehicle.get('autopilot_name')}")
    lines.append("")
    lines.append(format_comparison(pr.variants))
    if res.flight_error:
        lines.append("")
        lines.append(f"  flight FAILED: {res.flight_error}" + (f" (recording: {res.tlog})" if res.tlog else ""))
    if res.flown:
        from .report import format_score
        v = pr.variant(res.flown)
        lines.append("")
        what = res.end_reason or "flight not completed: the part flown"
        lines.append(format_score(v.score, title=f"flown: {v.name} mission ({what})"))
        landing = (res.flight or {}).get("landing")
        if landing:
            where = (f": {landing['along_m']:+.1f} m along the approach, {landing['cross_m']:+.1f} m to its right"
                     if "along_m" in landing else "")
            lines.append(f"  came to rest {landing['distance_to_land_point_m']:.1f} m from the NAV_LAND point{where} "
                         f"({landing['ground_speed_mps']:.2f} m/s)")
        gaps = (res.flight or {}).get("link_gaps")
        if gaps:
            lines.append("  link gaps: " + ", ".join(f"{g['seconds']:.1f} s at item {g['at_item']}" for g in gaps))
    if res.checks:
        lines.append("")
        lines.append("  expectations:")
        for c in res.checks:
            verdict = {True: "ok", False: "FAILED", None: "not measured (not flown)"}[c.ok]
            val = "-" if c.value is None else f"{c.value:.3f}"
            unit = f" {c.unit}" if c.unit else ""
            lines.append(f"    {c.name}: {val}{unit} (limit {c.limit:g}{unit}) {verdict}")
    for n in pr.notes + res.notes:
        lines.append(f"  note: {n}")
    lines.append("OK" if res.ok else "FAILED")
    return "\n".join(lines)


def run_cli(args) -> int:
    if args.plot and not args.fly:
        raise InputError("--plot draws the flown track: it needs --fly")
    if args.plot:
        from .._extras import require_extra
        require_extra("plot", "--plot")
    if getattr(args, "fly_naive", False) and not args.fly:
        raise InputError("--fly-naive needs --fly")

    def say(text):
        if not args.json:
            print(f"  .. {text}", file=sys.stderr)
    prepared = None
    if args.radius is not None or args.airspeed is not None:
        if Path(args.scenario).suffix.lower() not in MISSION_SUFFIXES:
            raise InputError("--radius / --airspeed apply to a mission file; a scenario has its own [vehicle]")
        prepared = prepare(args.scenario, radius_m=args.radius, airspeed_mps=args.airspeed, placement=args.placement)
    elif args.placement is not None:
        prepared = prepare(args.scenario, naive=not args.no_naive, placement=args.placement)
    from ..link.params import parse_assignments
    set_params = parse_assignments(args.set_param)
    if args.connect is not None and args.speedup != 10.0:
        raise InputError("--speedup sets the simulator sitl run starts; with --connect the simulator is yours")
    import signal
    # a SIGTERM stops the run like Ctrl-C: the simulator it started is stopped, not left behind
    previous = signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    try:
        res = run(args.scenario, args.connect, fly=args.fly, tlog=args.tlog, timeout_s=args.timeout,
                  prepared=prepared, naive=not args.no_naive, variant=getattr(args, "variant", None),
                  progress=say, also_fly_other=getattr(args, "fly_naive", False), set_params=set_params,
                  sitl=SitlOptions(speedup=args.speedup))
    finally:
        signal.signal(signal.SIGTERM, previous)
    if args.plot and res.flown:
        from .plot import plot_flight
        v = res.prepared.variant(res.flown)
        plot_flight(args.plot, *res.track, v.score, v.planned_path)
    if args.json:
        json.dump(json_plain(res.to_dict()), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(format_run(res))
    return 0 if res.ok else 1


__all__ = ["Prepared", "RunResult", "Check", "SitlOptions", "prepare", "run", "start_sitl", "format_run", "run_cli"]
