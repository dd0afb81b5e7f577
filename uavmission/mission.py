"""Mission: the list of MAVLink mission items that every writer and the link share.

Conventions (kept everywhere):

* ``Mission.items`` is exactly what goes on the wire as MISSION_ITEM_INT, seq
  0..N-1. For ``firmware="ardupilot"`` item 0 is the home position (ArduPilot
  expects home at 0 and replaces it with its own); for ``px4``/``generic`` item 0
  is the first real item.
* ``Mission.home`` is the planned home (lat/lon degrees, alt metres AMSL) kept
  apart as well, for QGC's ``plannedHomePosition``.
* ``fence`` and ``rally`` are the MAV_MISSION_TYPE_FENCE / _RALLY item lists
  (their own seq 0..), as uploaded.
* x/y are latitude/longitude × 1e7 as int32 for global frames (MISSION_ITEM_INT),
  z is metres in the item's frame.

All MAVLink numbers come from pymavlink's definitions (``uavmission.mavlink``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from .mavlink import mavlink

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY

FIRMWARES = ("ardupilot", "px4", "generic")


@dataclass(frozen=True)
class MissionItem:
    """One MISSION_ITEM_INT, field for field (lat/lon as 1e7-scaled ints in x/y)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = MISSION

    @property
    def lat_deg(self) -> float:
        return self.x / 1e7

    @property
    def lon_deg(self) -> float:
        return self.y / 1e7

    @property
    def params(self) -> tuple[float, float, float, float]:
        return (self.param1, self.param2, self.param3, self.param4)

    @classmethod
    def at(cls, seq: int, command: int, lat_deg: float, lon_deg: float, alt_m: float,
           frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, params=(0.0, 0.0, 0.0, 0.0),
           mission_type: int = MISSION, current: int = 0, autocontinue: int = 1) -> "MissionItem":
        """Build an item from degrees; lat/lon are rounded to the 1e-7° wire resolution."""
        return cls(seq=seq, frame=frame, command=command, current=current, autocontinue=autocontinue,
                   param1=float(params[0]), param2=float(params[1]), param3=float(params[2]),
                   param4=float(params[3]), x=degrees_to_int(lat_deg), y=degrees_to_int(lon_deg),
                   z=float(alt_m), mission_type=mission_type)

    def to_message(self, target_system: int = 1, target_component: int = 1):
        """This item as a pymavlink MISSION_ITEM_INT message."""
        return mavlink.MAVLink_mission_item_int_message(
            target_system, target_component, self.seq, self.frame, self.command, self.current,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4,
            self.x, self.y, self.z, self.mission_type)

    @classmethod
    def from_message(cls, msg) -> "MissionItem":
        """From a MISSION_ITEM_INT, or a legacy MISSION_ITEM (float degrees)."""
        if msg.get_type() == "MISSION_ITEM":
            x, y = degrees_to_int(msg.x), degrees_to_int(msg.y)
        else:
            x, y = int(msg.x), int(msg.y)
        return cls(seq=msg.seq, frame=msg.frame, command=msg.command, current=msg.current,
                   autocontinue=msg.autocontinue, param1=msg.param1, param2=msg.param2,
                   param3=msg.param3, param4=msg.param4, x=x, y=y, z=msg.z,
                   mission_type=getattr(msg, "mission_type", MISSION))


def degrees_to_int(value_deg: float) -> int:
    """Degrees to the MISSION_ITEM_INT 1e7 integer (0 for NaN, as autopilots do)."""
    if value_deg is None or not math.isfinite(value_deg):
        return 0
    return int(round(value_deg * 1e7))


@dataclass(frozen=True)
class Home:
    """Planned home: WGS84 degrees and metres above mean sea level."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float = 0.0


@dataclass(frozen=True)
class Mission:
    """A complete mission: items (wire order), fence, rally, and file metadata."""

    items: tuple[MissionItem, ...]
    firmware: str = "ardupilot"
    home: Home | None = None
    fence: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()
    vehicle_type: int = mavlink.MAV_TYPE_FIXED_WING
    cruise_speed_mps: float | None = None
    hover_speed_mps: float | None = None
    #: free-form notes about how the mission was made (method, rho, lengths)
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if self.firmware not in FIRMWARES:
            raise ValueError(f"unknown firmware {self.firmware!r}; expected one of {', '.join(FIRMWARES)}")

    def renumbered(self) -> "Mission":
        """The same mission with seq 0..N-1 in each list (and current=1 on item 0 only for ArduPilot home)."""
        def renum(items, mtype):
            return tuple(replace(it, seq=i, mission_type=mtype) for i, it in enumerate(items))
        return replace(self, items=renum(self.items, MISSION), fence=renum(self.fence, FENCE),
                       rally=renum(self.rally, RALLY))

    def of_type(self, mission_type: int) -> tuple[MissionItem, ...]:
        return {MISSION: self.items, FENCE: self.fence, RALLY: self.rally}[mission_type]

    @property
    def firmware_autopilot(self) -> int:
        """MAV_AUTOPILOT number for this mission's firmware (QGC ``firmwareType``)."""
        return {"ardupilot": mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                "px4": mavlink.MAV_AUTOPILOT_PX4,
                "generic": mavlink.MAV_AUTOPILOT_GENERIC}[self.firmware]


# --- building a mission from sampled waypoints ----------------------------------------

import numpy as np  # noqa: E402

ENDS = ("rtl", "loiter", "land")
PLACEMENTS = ("predict", "plain")

#: default final-approach glide slope (deg): below PX4's FW_LND_ANG default of 5 deg (its
#: feasibility check rejects a steeper approach) with room for position rounding; ArduPlane
#: has no such limit and flies it as a gentle TECS descent
LAND_GLIDE_SLOPE_DEG = 4.0


@dataclass(frozen=True)
class MissionOptions:
    """How the mission around the sampled path looks (metres, radians CCW from east).

    * ``altitude_m``: waypoint altitude relative to home (per-target altitudes win;
      between targets the altitude is interpolated along the path).
    * ``takeoff_alt_m`` (None: min(60, altitude)), ``takeoff_pitch_deg``;
      ``takeoff_heading_rad`` (None: from home towards the first waypoint, for
      PX4/generic turned where that would double back: :func:`climb_out_heading`) -- the
      climb-out direction; PX4/generic get the climb-out point as NAV_TAKEOFF's
      position, ArduPlane ignores NAV_TAKEOFF's position (written as 0, 0).
    * ``lead_in_m``: a straight lead-in ending at the first target on its planned
      heading (None: 5 rho; 0: none), as in the recorded SITL flights; when the waypoints
      carry approach waypoints on their straights (``Waypoints.approach_m``) the lead-in
      gets them too.
    * ``end``: None (the firmware's: "land" for PX4 when a ``home`` is given -- PX4 refuses
      to arm a fixed-wing mission without a landing, MIS_TKO_LAND_REQ 2 --, else "rtl"),
      "rtl", "loiter" (NAV_LOITER_UNLIM, radius rho, entered
      tangentially at the last target, turning as the last turn did unless
      ``loiter_clockwise`` says) or "land" (DO_LAND_START, NAV_LOITER_TO_ALT of
      radius rho tangent to the final approach -- ``land_approach_m`` long, None:
      a ``LAND_GLIDE_SLOPE_DEG`` (4 deg) descent from ``land_approach_alt_m`` --, NAV_LAND at
      home on ``land_heading_rad`` (None: the take-off heading)).
    * ``home``: planned home, a :class:`Home` or (lat_deg, lon_deg[, alt_amsl_m]) (None:
      the first target, 0 m AMSL; ArduPilot replaces item 0 with its own home anyway).
      "land" needs a real home.
    * ``tolerance_m``: how far the waypoint polyline may leave the planned path (>= 0.01 m:
      items store positions to 1e-7 deg, about 1 cm); ``max_items``: the mission's item
      limit (None: the firmware's, e.g. ArduPilot 700). Used by the sampling stage.

    Values out of range raise ``InputError`` naming the option.
    """

    altitude_m: float = 100.0
    takeoff_alt_m: float | None = None
    takeoff_pitch_deg: float = 15.0
    takeoff_heading_rad: float | None = None
    lead_in_m: float | None = None
    end: str | None = None
    land_heading_rad: float | None = None
    land_approach_alt_m: float = 40.0
    land_approach_m: float | None = None
    loiter_clockwise: bool | None = None
    home: Home | None = None
    tolerance_m: float = 1.0
    max_items: int | None = None
    #: "predict": ArduPilot path waypoints placed so that the flight model
    #: (:mod:`uavmission.flight`) flies the plan (needs the airspeed); "plain": on the path
    placement: str = "predict"
    #: with the placement: when the flight model still predicts a target missed by more than
    #: the goal, plan again with a wider turn radius (:func:`uavmission.pipeline.plan_mission`);
    #: False: keep the radius
    widen_radius: bool = True

    def __post_init__(self) -> None:
        from .errors import InputError

        if self.end is not None and self.end not in ENDS:
            raise InputError(f"unknown mission end {self.end!r}; expected one of {', '.join(ENDS)}")
        if self.placement not in PLACEMENTS:
            raise InputError(f"unknown waypoint placement {self.placement!r}; expected one of "
                             f"{', '.join(PLACEMENTS)}")
        for name in ("altitude_m", "takeoff_pitch_deg", "land_approach_alt_m", "tolerance_m"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"{name.replace('_', ' ')} must be a finite number > 0, got {v}")
        if self.takeoff_pitch_deg >= 90:
            raise InputError(f"take-off pitch must be below 90 degrees, got {self.takeoff_pitch_deg}")
        if self.tolerance_m < MIN_TOLERANCE_M:
            raise InputError(f"tolerance must be at least {MIN_TOLERANCE_M:g} m (mission items store positions "
                             f"to 1e-7 deg, about 1 cm), got {self.tolerance_m:g}")
        for name, allow_zero in (("takeoff_alt_m", False), ("lead_in_m", True), ("land_approach_m", False)):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v)
                                      and (v >= 0 if allow_zero else v > 0)):
                raise InputError(f"{name.replace('_', ' ')} must be a finite number "
                                 f"{'>= 0' if allow_zero else '> 0'}, got {v}")
        for name in ("takeoff_heading_rad", "land_heading_rad"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise InputError(f"{name.replace('_', ' ')} must be a finite number (radians), got {v}")
        if self.max_items is not None and (isinstance(self.max_items, bool) or int(self.max_items) != self.max_items
                                           or self.max_items < 1):
            raise InputError(f"max items must be a whole number >= 1, got {self.max_items}")
        if self.home is not None and not isinstance(self.home, Home):
            vals = tuple(self.home)
            if len(vals) not in (2, 3):
                raise InputError(f"home must be (lat, lon[, alt_amsl]), got {self.home!r}")
            object.__setattr__(self, "home", Home(*(float(v) for v in vals)))

    def end_for(self, firmware: str) -> str:
        """The end this mission gets on ``firmware``: ``end``, or the firmware's default."""
        if self.end is not None:
            return self.end
        return "land" if firmware == "px4" and self.home is not None else "rtl"


#: the finest path tolerance (m): mission items hold positions to 1e-7 deg (~1.1 cm)
MIN_TOLERANCE_M = 0.01


@dataclass(frozen=True)
class Action:
    """A command without a position (a DO_ item, frame MAV_FRAME_MISSION) that the mission
    runs once the waypoint it follows is reached, e.g. MAV_CMD_DO_SET_CAM_TRIGG_DIST."""

    command: int
    params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)


#: ArduPilot param2 (m) of a waypoint followed by actions: they run at the waypoint
ACTION_ACCEPTANCE_M = 1.0
#: no lead-in approach waypoint closer than this to the first target (m): a shorter leg into a
#: target's waypoint is below anything L1 resolves (the placement leaves such waypoints out too)
LEAD_POINT_CLEARANCE_M = 15.0


def overhead_items(firmware: str, options: MissionOptions, airspeed: bool = True) -> int:
    """Mission items besides the sampled waypoints (home, take-off, speed, lead-in, the last
    target's run-out, end)."""
    from .vehicle import profile

    n = (1 if firmware == "ardupilot" else 0) + 1 + (1 if airspeed else 0)
    n += 0 if options.lead_in_m == 0 else 1
    n += 1 if profile(firmware).last_target_run_out else 0
    n += {"rtl": 1, "loiter": 1, "land": 3}[options.end_for(firmware)]
    return n


# --- PX4: where its fixed-wing navigator completes a NAV_WAYPOINT -------------------------
#
# Navigator (mission_block.cpp) counts a fixed-wing waypoint reached when the horizontal distance
# to it is within the acceptance radius, or once the aircraft is past it (beyond the line through
# it square to the leg from the previous item), and the altitude is within NAV_FW_ALT_RAD. The
# item's own acceptance radius (param2) is used for multicopters only. The fixed-wing acceptance
# radius is max(NAV_ACC_RAD, the controller's switch distance) where the position controller
# reports one: PX4 releases that publish fixed_wing_lateral_guidance_status.switch_distance
# report NPFG's, min(500 m, NPFG_SW_DST_MLT * track-error bound), the track-error bound being
# ground speed * NPFG period * damping on a straight. PX4 02e73e3b6f (the SITL the scenarios fly)
# reports none: its waypoints complete at NAV_ACC_RAD (measured 7.7..10.2 m before each one).
# Once an item is complete the controller follows the line from it to the next item, so a turn
# there starts up to that distance before it.

#: PX4 fixed-wing defaults: NAV_ACC_RAD (rc.fw_defaults), NPFG_PERIOD, NPFG_DAMPING and
#: NPFG_SW_DST_MLT (fw_mode_manager_params.yaml)
PX4_NAV_ACC_RAD_M = 10.0
PX4_NPFG_PERIOD_S = 10.0
PX4_NPFG_DAMPING = 0.7
PX4_NPFG_SW_DST_MLT = 0.32
#: the wp_radius argument PX4's controller caps its switch distance with (m)
PX4_NPFG_SWITCH_CAP_M = 500.0


def px4_switch_distance_m(ground_speed_mps: float, nav_acc_rad_m: float = PX4_NAV_ACC_RAD_M,
                          period_s: float = PX4_NPFG_PERIOD_S, damping: float = PX4_NPFG_DAMPING,
                          multiplier: float = PX4_NPFG_SW_DST_MLT) -> float:
    """How far before a NAV_WAYPOINT (m) PX4's fixed-wing navigator may count it reached and
    steer for the next item: max(NAV_ACC_RAD, min(500, NPFG_SW_DST_MLT * V_ground * period *
    damping)) -- the larger of what releases with and without the NPFG switch distance do."""
    npfg = min(PX4_NPFG_SWITCH_CAP_M, float(multiplier) * float(ground_speed_mps) * float(period_s)
               * float(damping))
    return max(float(nav_acc_rad_m), npfg)


def last_target_run_out_m(vehicle, rho_m: float) -> float:
    """Length (m) of the straight after the last target on its course (PX4): the switch distance
    at the fastest ground speed planned for (airspeed + wind; without an airspeed, the speed
    that turns on rho at the bank limit) plus rho, so the last target is completed on that
    straight and the turn to the mission's end begins at least rho past the target."""
    from .vehicle import G

    def param(name: str, default: float) -> float:
        v = vehicle.param(name)
        return float(v) if v is not None and math.isfinite(v) and v > 0 else default

    if vehicle.airspeed_mps is not None:
        ground_speed = float(vehicle.airspeed_mps) + float(vehicle.wind_mps)
    else:
        bank = vehicle.bank_deg if vehicle.bank_deg is not None else vehicle.profile.bank_deg
        ground_speed = math.sqrt(G * float(rho_m) * math.tan(math.radians(float(bank))))
    switch = px4_switch_distance_m(ground_speed, param("NAV_ACC_RAD", PX4_NAV_ACC_RAD_M),
                                   param("NPFG_PERIOD", PX4_NPFG_PERIOD_S), param("NPFG_DAMPING", PX4_NPFG_DAMPING),
                                   param("NPFG_SW_DST_MLT", PX4_NPFG_SW_DST_MLT))
    return switch + float(rho_m)


def _u(h: float) -> np.ndarray:
    return np.array([math.cos(h), math.sin(h)])


def _left(h: float) -> np.ndarray:
    return np.array([-math.sin(h), math.cos(h)])


def _turn_tan(delta: float) -> float:
    """tan(|delta|/2), inf for a hairpin (179 deg or more: no fly-by turn exists)."""
    a = abs(delta)
    return math.inf if a >= math.radians(179.0) else math.tan(a / 2.0)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def orbit_tangent_point(centre_xy, r_m: float, ccw: float, p_xy, entering: bool, on_circle_m: float = 0.25):
    """Where a straight leg from (``entering``) or to (leaving) point ``p`` meets the orbit of
    radius ``r_m`` round ``centre`` tangentially, flown counter-clockwise (``ccw`` = +1) or
    clockwise (-1). For ``p`` on the circle (within ``on_circle_m``) the leg is the orbit's own
    tangent at ``p``, r long; inside the circle there is no tangent: None."""
    centre = np.asarray(centre_xy, dtype=float)
    p = np.asarray(p_xy, dtype=float)
    rel = p - centre
    d = float(np.hypot(*rel))

    def vel(q):  # direction of travel on the orbit at q
        v = q - centre
        return ccw * np.array([-v[1], v[0]]) / r_m

    if abs(d - r_m) <= on_circle_m:
        return p + (r_m if entering else -r_m) * vel(p)
    if d < r_m:
        return None
    alpha = math.acos(r_m / d)
    base = math.atan2(rel[1], rel[0])
    for a in (base + alpha, base - alpha):
        t = centre + r_m * np.array([math.cos(a), math.sin(a)])
        leg = (t - p) if entering else (p - t)
        if float(np.dot(leg, vel(t))) > 0:
            return t
    return None  # pragma: no cover - one of the two tangents always matches


def _straight_entry_cost(home, h: float, entry, entry_heading_rad: float, climb_m: float, rho_m: float,
                         after_m: float) -> float | None:
    """Total turning (rad) of climbing out on ``h`` to C = home + climb_m, flying straight to
    ``entry`` and turning there onto ``entry_heading_rad``; None when a fly-by turn of radius
    rho does not fit its legs (rho*tan(delta/2) of each leg it joins)."""
    c = home + climb_m * _u(h)
    v = entry - c
    dist = float(np.hypot(*v))
    if dist <= 0.0:
        return None
    hv = math.atan2(v[1], v[0])
    dc, de = _wrap(hv - h), _wrap(entry_heading_rad - hv)
    tc, te = _turn_tan(dc), _turn_tan(de)
    if rho_m * (tc + te) <= dist and rho_m * tc <= climb_m and rho_m * te <= after_m:
        return abs(dc) + abs(de)
    return None


def climb_out_heading(home_xy, entry_xy, entry_heading_rad: float, after_m: float, climb_m: float,
                      rho_m: float, direct_rad: float) -> float:
    """Take-off heading (rad) for a climb-out point C = home + climb_m on it (PX4/generic).

    The aircraft climbs straight to C, flies to ``entry_xy`` and turns there onto
    ``entry_heading_rad`` (the lead-in), then has ``after_m`` of straight. Fly-by turns of
    radius rho need rho*tan(delta/2) of each leg they join, so a heading works when

        rho (tau_C + tau_E) <= |E - C|,  rho tau_C <= climb_m,  rho tau_E <= after_m.

    ``direct_rad`` (towards the entry point) is kept when it works; otherwise the heading
    (5 deg steps) with the least total turning that works with 20% to spare on rho (so the
    turns still fit when flown a little wide), else with rho itself; ``direct_rad`` if none does
    (then :func:`climb_out_transition` joins them).
    """
    home = np.asarray(home_xy, dtype=float)
    entry = np.asarray(entry_xy, dtype=float)
    if _straight_entry_cost(home, direct_rad, entry, entry_heading_rad, climb_m, rho_m, after_m) is not None:
        return float(direct_rad)
    for rho in (1.2 * rho_m, rho_m):
        best, best_cost = None, math.inf
        for h in np.radians(np.arange(0.0, 360.0, 5.0)):
            c = _straight_entry_cost(home, float(h), entry, entry_heading_rad, climb_m, rho, after_m)
            if c is not None and c < best_cost - 1e-9:
                best, best_cost = float(_wrap(float(h))), c
        if best is not None:
            return best
    return float(direct_rad)


def climb_out_transition(home_xy, takeoff_heading_rad: float, climb_m: float, entry_xy,
                         entry_heading_rad: float, rho_m: float, after_m: float, step_rad: float) -> np.ndarray:
    """Waypoints (k, 4: x, y, heading, signed turn radius + clockwise) joining the climb-out
    pose (C = home + climb_m on the take-off heading) to the lead-in start on its heading when
    the straight leg between them cannot be flown (see :func:`climb_out_heading`): the
    shortest Dubins path between the two poses, arcs cut into chords of at most ``step_rad``,
    without its two ends. Empty when the straight leg works."""
    home = np.asarray(home_xy, dtype=float)
    entry = np.asarray(entry_xy, dtype=float)
    if _straight_entry_cost(home, takeoff_heading_rad, entry, entry_heading_rad, climb_m, rho_m,
                            after_m) is not None:
        return np.zeros((0, 4))
    c = home + climb_m * _u(takeoff_heading_rad)
    return dubins_waypoints((c[0], c[1], takeoff_heading_rad), (entry[0], entry[1], entry_heading_rad),
                            rho_m, step_rad)


def dubins_waypoints(q0, q1, rho_m: float, step_rad: float) -> np.ndarray:
    """The shortest Dubins path from pose q0 to pose q1 (x, y, heading) as waypoints (k, 4:
    x, y, heading, signed turn radius + clockwise): straights by their end, arcs cut into equal
    chords of at most ``step_rad``; neither end (nor points within 1 m of q1) included."""
    from .dubins import shortest_path

    entry = np.asarray(q1, dtype=float)[:2]
    path = shortest_path(np.asarray(q0, dtype=float), np.asarray(q1, dtype=float), rho_m)
    rows = []
    for seg in path.segments:
        if seg.length_m < 1e-6:
            continue
        if seg.kind == "S":
            e = seg.end
            rows.append((e[0], e[1], e[2], 0.0))
            continue
        k = max(1, int(math.ceil(seg.length_m / seg.rho / step_rad - 1e-9)))
        signed = seg.rho if seg.kind == "R" else -seg.rho
        for j in range(1, k + 1):
            q = seg.pose_at(seg.length_m * j / k)
            rows.append((q[0], q[1], q[2], signed))
    out = [r for r in rows if math.hypot(r[0] - entry[0], r[1] - entry[1]) >= 1.0]
    return np.array(out, dtype=float).reshape(-1, 4)


def waypoint_altitudes(waypoints, altitude_m: float, target_alt_m=None) -> np.ndarray:
    """Altitude of each waypoint: its target's (if given and finite), else interpolated
    along the path between the neighbouring targets' altitudes (``altitude_m`` default),
    rounded to 0.01 m."""
    m = len(waypoints)
    tidx = np.asarray(waypoints.target_index)
    alt_t = np.full(m, np.nan)
    for i in np.flatnonzero(tidx >= 0):
        a = np.nan if target_alt_m is None else float(np.asarray(target_alt_m, dtype=float)[tidx[i]])
        alt_t[i] = a if math.isfinite(a) else float(altitude_m)
    known = np.flatnonzero(np.isfinite(alt_t))
    if known.size == 0:
        return np.full(m, float(altitude_m))
    # to the centimetre: the altitude profile is a plan, not a measurement
    return np.round(np.interp(np.asarray(waypoints.s, dtype=float), np.asarray(waypoints.s)[known],
                              alt_t[known]), 2)


def build(waypoints, frame, vehicle, options: MissionOptions | None = None, *,
          target_alt_m=None, meta: dict | None = None, actions: dict | None = None) -> Mission:
    """The mission for ``waypoints`` (from :func:`uavmission.sample.sample_tour`).

    frame: the :class:`uavmission.geo.LocalFrame` the waypoints are in.
    vehicle: a :class:`uavmission.vehicle.VehicleModel` (firmware, radius, airspeed).
    target_alt_m: per-target altitudes relative to home (NaN: ``options.altitude_m``).
    actions: {target index: (:class:`Action`, ...)} -- items written right after that
    target's NAV_WAYPOINT (the autopilot runs them once it is reached; for ArduPilot that
    waypoint's param2 is ``ACTION_ACCEPTANCE_M``, so it is reached at the waypoint).

    Items (all simple items, MAVLink numbers from pymavlink): [home (ArduPilot)],
    NAV_TAKEOFF, [DO_CHANGE_SPEED], [a Dubins transition from the climb-out: ArduPilot
    with a home always, others where a straight leg to the lead-in cannot be flown],
    [lead-in], the sampled NAV_WAYPOINTs with the firmware's hints, [PX4: the last target's run-out, a NAV_WAYPOINT
    :func:`last_target_run_out_m` further on its course], then the end ("rtl" / "loiter" /
    "land", from the run-out's end where there is one).
    """
    from .errors import InputError

    opts = options or MissionOptions()
    if len(waypoints) < 1:
        raise InputError("no waypoints to build a mission from")
    prof = vehicle.profile
    fw = prof.name
    rho = float(waypoints.rho)
    GRA = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    MIS = mavlink.MAV_FRAME_MISSION
    C = mavlink

    xy = waypoints.xy
    alts = waypoint_altitudes(waypoints, opts.altitude_m, target_alt_m)
    lat, lon = frame.to_geodetic(xy[:, 0], xy[:, 1])
    lat = np.atleast_1d(lat)
    lon = np.atleast_1d(lon)

    end = opts.end_for(fw)
    if opts.land_heading_rad is not None and end != "land":
        raise InputError(f"a landing heading (--land-heading) applies only to a mission that ends in a landing "
                         f"(--end land); this one ends in {end}")
    if opts.home is not None:
        home = opts.home
        hx, hy = (float(v) for v in frame.to_local(home.lat_deg, home.lon_deg))
    else:
        if end == "land":
            raise InputError("--end land needs the landing site: give --home LAT,LON[,ALT]")
        home = Home(float(lat[0]), float(lon[0]), 0.0)
        hx, hy = float(xy[0, 0]), float(xy[0, 1])

    items: list[MissionItem] = []

    def add(command, lat_deg=0.0, lon_deg=0.0, alt=0.0, frame_=GRA, params=(0.0, 0.0, 0.0, 0.0)):
        # current = 1 on item 0: for ArduPilot its home, as Mission Planner and ArduPilot's
        # own mission files have it (QGC WPL line 0 "0 1 0 16 ...")
        current = int(not items)
        items.append(MissionItem.at(len(items), command, lat_deg, lon_deg, alt, frame=frame_,
                                    params=params, current=current))

    if fw == "ardupilot":
        add(C.MAV_CMD_NAV_WAYPOINT, home.lat_deg, home.lon_deg, home.alt_amsl_m,
            frame_=mavlink.MAV_FRAME_GLOBAL)

    # lead-in: straight, ending at the first waypoint on its heading
    h0 = float(waypoints.heading[0])
    lead = 5.0 * rho if opts.lead_in_m is None else float(opts.lead_in_m)
    if not math.isfinite(lead) or lead < 0:
        raise InputError(f"lead-in must be a finite number >= 0 m, got {opts.lead_in_m}")
    first_xy = xy[0] - lead * _u(h0) if lead > 0 else xy[0]

    tk_alt = min(60.0, float(opts.altitude_m)) if opts.takeoff_alt_m is None else float(opts.takeoff_alt_m)
    if not (math.isfinite(tk_alt) and tk_alt > 0):
        raise InputError(f"take-off altitude must be a finite number > 0 m, got {opts.takeoff_alt_m}")
    climb = tk_alt / math.tan(math.radians(opts.takeoff_pitch_deg))
    if opts.takeoff_heading_rad is not None:
        h_tk = float(opts.takeoff_heading_rad)
    else:
        d = first_xy - np.array([hx, hy])
        h_tk = math.atan2(d[1], d[0]) if float(np.hypot(*d)) > 1.0 else h0
        if fw != "ardupilot":  # the climb-out point is ours to place: never make the path double back
            after = lead if lead > 0 else (float(np.hypot(*(xy[1] - xy[0]))) if len(xy) > 1 else rho)
            h_tk = climb_out_heading(np.array([hx, hy]), first_xy, h0, after, climb, rho, h_tk)
    if fw == "ardupilot":
        add(C.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, tk_alt, params=(opts.takeoff_pitch_deg, 0, 0, 0))
    else:
        cx, cy = np.array([hx, hy]) + climb * _u(h_tk)
        clat, clon = frame.to_geodetic(cx, cy)
        # PX4 keeps no NAV_TAKEOFF pitch (its parser stores only param4, yaw; the climb pitch is
        # FW_TKO_PITCH_MIN / RWTO_PSP): sending one would only come back as 0
        pitch = 0.0 if fw == "px4" else opts.takeoff_pitch_deg
        add(C.MAV_CMD_NAV_TAKEOFF, float(clat), float(clon), tk_alt, params=(pitch, 0, 0, 0))

    if vehicle.airspeed_mps is not None:
        add(C.MAV_CMD_DO_CHANGE_SPEED, frame_=MIS, params=(0.0, float(vehicle.airspeed_mps), -1.0, 0.0))

    # ArduPilot's look-ahead: min(rho, L1) for the vehicle's radius (rho of these waypoints)
    look = min(rho, vehicle.l1_distance_m) if vehicle.l1_distance_m is not None else rho
    # from the climb-out to the lead-in start: a Dubins transition (PX4/generic: where a
    # straight leg would need a turn that does not fit; they fly to NAV_TAKEOFF's position,
    # placed from the home, given or the default). ArduPlane climbs on its launch heading from
    # its own home: with a given home, from the climb's end on the take-off heading
    from .sample import arc_step_rad
    cap = math.radians(prof.max_arc_step_deg) if prof.max_arc_step_deg else None
    step = waypoints.step_rad or arc_step_rad(rho, waypoints.tolerance_m, cap)  # arcs of transitions
    transition = np.zeros((0, 4))
    if fw == "ardupilot" and opts.home is not None:
        # ArduPlane flies a fly-by corner on its own, tighter than rho at up to its bank limit
        # (quick_arduplane: a 131 deg corner at the lead-in start flown at 57 deg of bank, 6.6 m
        # off at the first target 200 m on), so the turn from the climb-out (on the take-off
        # heading, given or the one chosen above: the mission's launch heading) onto the lead-in
        # is flown as the shortest Dubins path, its arcs sampled like the tour's
        c = np.array([hx, hy]) + climb * _u(h_tk)
        transition = dubins_waypoints((c[0], c[1], h_tk), (first_xy[0], first_xy[1], h0), rho, step)
    elif fw != "ardupilot":
        after = lead if lead > 0 else (float(np.hypot(*(xy[1] - xy[0]))) if len(xy) > 1 else rho)
        transition = climb_out_transition(np.array([hx, hy]), h_tk, climb, first_xy, h0, rho, after, step)
    for x_, y_, _, r_ in transition:
        tlat, tlon = frame.to_geodetic(x_, y_)
        add(C.MAV_CMD_NAV_WAYPOINT, float(tlat), float(tlon), float(alts[0]),
            params=prof.waypoint_params(float(r_), rho, lookahead=look))

    lead_points = 0
    if lead > 0:
        llat, llon = frame.to_geodetic(first_xy[0], first_xy[1])
        add(C.MAV_CMD_NAV_WAYPOINT, float(llat), float(llon), float(alts[0]),
            params=prof.waypoint_params(0.0, rho, on_path=False) if not len(transition)
            else prof.waypoint_params(0.0, rho, lookahead=look))
        # the lead-in is a straight like any other: with the sampling's approach waypoints on
        # the straights, it gets them too (the placement moves them)
        from .sample import approach_stations
        for d in approach_stations(lead, waypoints.approach_m, rho):
            if lead - d < LEAD_POINT_CLEARANCE_M:
                continue
            q = first_xy + d * _u(h0)
            qlat, qlon = frame.to_geodetic(q[0], q[1])
            add(C.MAV_CMD_NAV_WAYPOINT, float(qlat), float(qlon), float(alts[0]),
                params=prof.waypoint_params(0.0, rho, lookahead=look))
            lead_points += 1
    done: set[int] = set()
    first_waypoint_seq = len(items)
    for i in range(len(waypoints)):
        wp = prof.waypoint_params(float(waypoints.turn_radius[i]), rho, lookahead=look)
        if prof.target_acceptance_m is not None and waypoints.is_target[i]:
            wp = (wp[0], float(prof.target_acceptance_m), wp[2], wp[3])
        t = int(waypoints.target_index[i])
        acts = actions.get(t) if actions and t not in done else None
        if acts and prof.hint == "param2_lookahead":
            # Plane runs the items after a waypoint once it counts as reached -- up to param2
            # before it (measured: a camera stopped 87 m before the end of a survey line): a
            # waypoint with actions is reached at itself (1 m, else when passed)
            wp = (wp[0], ACTION_ACCEPTANCE_M, wp[2], wp[3])
        add(C.MAV_CMD_NAV_WAYPOINT, float(lat[i]), float(lon[i]), float(alts[i]), params=wp)
        if acts:
            done.add(t)
            for act in acts:
                add(int(act.command), frame_=MIS, params=tuple(float(v) for v in act.params))

    last_xy, last_h, last_alt = xy[-1], float(waypoints.heading[-1]), float(alts[-1])
    # the straight the end's first turn may use: the last leg of the path
    room = float(np.hypot(*(xy[-1] - xy[-2]))) if len(xy) > 1 else 0.0
    run_out = 0.0
    if prof.last_target_run_out:
        # PX4 counts the last target reached up to its switch distance before it and then steers
        # for the next item: that item is a run-out on the target's course, so the target is
        # passed on the line through it and the turn to the end starts past it
        run_out = last_target_run_out_m(vehicle, rho)
        last_xy = last_xy + run_out * _u(last_h)
        rlat, rlon = frame.to_geodetic(last_xy[0], last_xy[1])
        add(C.MAV_CMD_NAV_WAYPOINT, float(rlat), float(rlon), last_alt,
            params=prof.waypoint_params(0.0, rho, lookahead=look))
        room = run_out
    if end == "rtl":
        add(C.MAV_CMD_NAV_RETURN_TO_LAUNCH, frame_=MIS)
    elif end == "loiter":
        cw = opts.loiter_clockwise
        if cw is None:
            turns = np.asarray(waypoints.turn_radius)[np.asarray(waypoints.turn_radius) != 0]
            cw = bool(turns[-1] > 0) if turns.size else True
        centre = last_xy + (-rho if cw else rho) * _left(last_h)
        clat, clon = frame.to_geodetic(centre[0], centre[1])
        add(C.MAV_CMD_NAV_LOITER_UNLIM, float(clat), float(clon), last_alt,
            params=(0.0, 0.0, prof.loiter_radius(rho, cw), 0.0))
    else:  # land at home on the approach heading
        h_land = h_tk if opts.land_heading_rad is None else float(opts.land_heading_rad)
        app_alt = float(opts.land_approach_alt_m)
        app = (app_alt / math.tan(math.radians(LAND_GLIDE_SLOPE_DEG)) if opts.land_approach_m is None
               else float(opts.land_approach_m))
        if not (math.isfinite(app) and app > 0):
            raise InputError(f"landing approach must be a finite number > 0 m, got {opts.land_approach_m}")
        touch = np.array([hx, hy])
        a = touch - app * _u(h_land)
        cw = opts.loiter_clockwise
        if cw is None:  # the orbit (either side of the approach) the last waypoint turns least into
            def entry_turn(clockwise: bool) -> float:
                c = a + (-rho if clockwise else rho) * _left(h_land)
                t = orbit_tangent_point(c, rho, -1.0 if clockwise else 1.0, last_xy, True)
                if t is None:  # the last waypoint is inside this orbit
                    return math.inf
                return abs(_wrap(math.atan2(t[1] - last_xy[1], t[0] - last_xy[0]) - last_h))
            rel = last_xy - a
            u = _u(h_land)
            side = float(u[0] * rel[1] - u[1] * rel[0]) < 0.0  # the side the vehicle comes from
            cw = min((side, not side), key=entry_turn)
        centre = a + (-rho if cw else rho) * _left(h_land)
        # the last waypoint turns onto the leg to the orbit; where that turn cannot be flown
        # (the last target heading away: a closed tour, a fixed end heading), a Dubins path
        # to the approach start on its heading -- a point of the orbit, on its tangent
        t = orbit_tangent_point(centre, rho, -1.0 if cw else 1.0, last_xy, True)
        turn = math.pi if t is None else _wrap(math.atan2(t[1] - last_xy[1], t[0] - last_xy[0]) - last_h)
        # a fly-by turn passes rho (sec(delta/2) - 1) from its waypoint: with the firmware's
        # acceptance hint (PX4: param2 = rho) exceeded, the end flies a Dubins path instead
        acc = prof.waypoint_params(float(waypoints.turn_radius[-1]), rho, lookahead=look)[1] \
            if prof.hint == "param2_acceptance" else 0.0
        missed = acc > 0 and abs(turn) < math.pi and rho * (1.0 / math.cos(turn / 2.0) - 1.0) > acc
        if t is None or missed or rho * _turn_tan(turn) > min(room, float(np.hypot(*(t - last_xy)))):
            for x_, y_, _, r_ in dubins_waypoints((last_xy[0], last_xy[1], last_h), (a[0], a[1], h_land), rho,
                                                  step):
                tlat, tlon = frame.to_geodetic(x_, y_)
                add(C.MAV_CMD_NAV_WAYPOINT, float(tlat), float(tlon), last_alt,
                    params=prof.waypoint_params(float(r_), rho, lookahead=look))
        alat, alon = frame.to_geodetic(a[0], a[1])
        clat, clon = frame.to_geodetic(centre[0], centre[1])
        if fw == "px4":  # PX4 parses DO_LAND_START only in MAV_FRAME_MISSION (else MAV_MISSION_UNSUPPORTED)
            add(C.MAV_CMD_DO_LAND_START, frame_=MIS)
        else:
            add(C.MAV_CMD_DO_LAND_START, float(alat), float(alon), 0.0)
        add(C.MAV_CMD_NAV_LOITER_TO_ALT, float(clat), float(clon), app_alt,
            params=(1.0, prof.loiter_radius(rho, cw), 0.0, 0.0))
        add(C.MAV_CMD_NAV_LAND, home.lat_deg, home.lon_deg, 0.0)

    info = {"rho_m": rho, "firmware": fw, "waypoints": len(waypoints),
            "targets": int(np.count_nonzero(waypoints.is_target)), "lead_in_m": lead, "lead_in_points": lead_points,
            "transition_waypoints": int(len(transition)),
            "takeoff_heading_rad": h_tk, "takeoff_heading_given": opts.takeoff_heading_rad is not None,
            "end": end, "first_waypoint_seq": first_waypoint_seq}
    if run_out:
        info["run_out_m"] = run_out
    if prof.hint == "param2_lookahead":
        info["lookahead_m"] = prof.waypoint_params(0.0, rho, lookahead=look)[1]
    if meta:
        info.update(meta)
    return Mission(items=tuple(items), firmware=fw, home=home,
                   cruise_speed_mps=vehicle.airspeed_mps, meta=info)
