"""Predict how ArduPlane flies a mission: the track, when and where each item completes, and
(given the targets and the planned path) the per-target misses and deviations.

``predict(mission, model)`` flies the mission's navigation items through the flight model
(:mod:`uavmission.flight.kernel`) from the end of the take-off: ArduPlane climbs straight
on its launch heading after NAV_TAKEOFF, and levels off ``alt / (1.13 tan(pitch))`` from
home (measured on ArduPlane SITL: 194-212 m for 60 m at 15 deg), then flies the first
waypoint straight at it (no cross-track), as Plane does. A mission without NAV_TAKEOFF is
flown from home (or ``start``) as from the air.

Item semantics (ArduPlane's AP_Mission packing): NAV_WAYPOINT param2 is the acceptance
radius and param3 the pass-by distance, each a whole number of metres 0-255 (a fraction is
cut off); LOITER_UNLIM / LOITER_TIME / LOITER_TO_ALT loiter (radius param3, LOITER_TO_ALT
param2, < 0 counter-clockwise, 0: WP_LOITER_RAD), LOITER_TURNS for param1 turns, RTL flies
home and loiters there, NAV_LAND is flown to as a waypoint; DO_CHANGE_SPEED (param2 > 0)
sets the airspeed. Other navigation commands end the prediction where they start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..mavlink import mavlink
from . import kernel as K
from .model import TAKEOFF_GRADIENT_FACTOR, FlightModel

C = mavlink
_KIND = {C.MAV_CMD_NAV_WAYPOINT: K.WAYPOINT, C.MAV_CMD_NAV_LOITER_UNLIM: K.LOITER_UNLIM,
         C.MAV_CMD_NAV_LOITER_TIME: K.LOITER_UNLIM, C.MAV_CMD_NAV_LOITER_TO_ALT: K.LOITER_UNLIM,
         C.MAV_CMD_NAV_LOITER_TURNS: K.LOITER_TURNS, C.MAV_CMD_NAV_RETURN_TO_LAUNCH: K.RTL,
         C.MAV_CMD_NAV_LAND: K.LAND}
#: commands ArduPlane treats as navigation (AP_Mission::is_nav_cmd: ids up to MAV_CMD_NAV_LAST)
_NAV_LAST = C.MAV_CMD_NAV_LAST


@dataclass(frozen=True)
class NavItems:
    """The navigation items of a mission as the kernel takes them (north/east metres)."""

    seqs: tuple[int, ...]
    kind: np.ndarray
    pos_n: np.ndarray
    pos_e: np.ndarray
    acc_m: np.ndarray
    passby_m: np.ndarray
    radius_m: np.ndarray
    turns: np.ndarray
    next_course: np.ndarray
    home_ne: tuple[float, float]
    takeoff: tuple[float, float] | None      # (altitude m, pitch deg) of NAV_TAKEOFF, if any
    airspeed_mps: float | None               # from DO_CHANGE_SPEED before the first waypoint

    def __len__(self) -> int:
        return len(self.seqs)


def _byte(v: float) -> float:
    """A float mission parameter as AP_Mission stores it in a uint8 (whole metres, 0..255)."""
    if not math.isfinite(v) or v <= 0:
        return 0.0
    return float(min(255, int(v)))


def nav_items(mission, frame) -> NavItems:
    """The navigation items of an ArduPilot ``mission`` in ``frame`` (a LocalFrame)."""
    items = list(mission.items)
    first = 1 if mission.firmware == "ardupilot" else 0
    home = mission.home
    if home is not None:
        hlat, hlon = home.lat_deg, home.lon_deg
    elif mission.firmware == "ardupilot" and items and (items[0].x or items[0].y):
        hlat, hlon = items[0].lat_deg, items[0].lon_deg
    else:
        raise InputError("the flight prediction needs the mission's home (Mission.home, or item 0 for ArduPilot)")
    takeoff = None
    airspeed = None
    nav = []
    for it in items[first:]:
        if it.command == C.MAV_CMD_NAV_TAKEOFF and not nav:
            takeoff = (float(it.z), float(it.param1))
            continue
        if it.command == C.MAV_CMD_DO_CHANGE_SPEED and not nav and it.param2 > 0:
            airspeed = float(it.param2)
            continue
        if it.command <= _NAV_LAST:
            nav.append(it)
    if not nav:
        raise InputError("the mission has no navigation items to fly")
    m = len(nav)
    kind = np.array([_KIND.get(it.command, K.STOP) for it in nav], dtype=np.int64)
    lat = np.array([it.lat_deg for it in nav])
    lon = np.array([it.lon_deg for it in nav])
    positioned = np.array([bool(it.x or it.y) for it in nav])
    lat = np.where(positioned, lat, hlat)
    lon = np.where(positioned, lon, hlon)
    x, y = frame.to_local(lat, lon)
    hx, hy = frame.to_local(hlat, hlon)
    acc = np.zeros(m)
    pb = np.zeros(m)
    radius = np.zeros(m)
    turns = np.zeros(m)
    for i, it in enumerate(nav):
        if it.command == C.MAV_CMD_NAV_WAYPOINT:
            acc[i], pb[i] = _byte(it.param2), _byte(it.param3)
        elif it.command in (C.MAV_CMD_NAV_LOITER_UNLIM, C.MAV_CMD_NAV_LOITER_TIME, C.MAV_CMD_NAV_LOITER_TURNS):
            radius[i] = float(it.param3)
        elif it.command == C.MAV_CMD_NAV_LOITER_TO_ALT:
            radius[i] = float(it.param2)
        if it.command == C.MAV_CMD_NAV_LOITER_TURNS:
            turns[i] = max(float(it.param1), 0.0)
    # ArduPlane's next-leg course (for the default acceptance's turn angle) is the bearing from
    # this item to the next nav item's stored location; an RTL stores 0, 0, and Plane takes the
    # bearing to that point (Location::get_bearing_to, flat-earth, scaled at the far point)
    pn_, pe_ = np.asarray(y, float).reshape(m), np.asarray(x, float).reshape(m)
    course = np.full(m, np.nan)
    for i in range(m - 1):
        nxt = nav[i + 1]
        if nxt.x or nxt.y:
            course[i] = math.atan2(pe_[i + 1] - pe_[i], pn_[i + 1] - pn_[i])
        elif nxt.command <= _NAV_LAST:
            course[i] = math.atan2(-lon[i], -lat[i])    # longitude_scale at latitude 0 is 1
    return NavItems(seqs=tuple(int(it.seq) for it in nav), kind=kind, pos_n=pn_, pos_e=pe_, acc_m=acc, passby_m=pb,
                    radius_m=radius, turns=turns,
                    next_course=course, home_ne=(float(hy), float(hx)), takeoff=takeoff, airspeed_mps=airspeed)


@dataclass(frozen=True)
class ItemEvent:
    """Where and when the autopilot completes a mission item (MISSION_ITEM_REACHED)."""

    seq: int
    t_s: float
    lat_deg: float
    lon_deg: float
    distance_m: float         # to the item's position (what Plane reports: "dist Xm")
    passed: bool              # completed by crossing its finish line, not inside param2


@dataclass(frozen=True, eq=False)
class PredictedFlight:
    """The predicted track (t from the end of the take-off) and item completions."""

    t_s: np.ndarray
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    roll_deg: np.ndarray
    nav_roll_deg: np.ndarray
    events: tuple[ItemEvent, ...]
    model: FlightModel

    def event(self, seq: int) -> ItemEvent | None:
        return next((e for e in self.events if e.seq == seq), None)

    def score(self, targets_lat, targets_lon, names=(), plan=None, source: str = "prediction"):
        """The same score a flown track gets (:func:`uavmission.sitl.score.score_track`)."""
        from ..sitl.score import score_track
        return score_track(self.t_s, self.lat_deg, self.lon_deg, targets_lat, targets_lon, names=names,
                           plan=plan, source=source)


def start_state(items: NavItems, model: FlightModel, frame, *, takeoff_heading_deg: float | None = None
                ) -> np.ndarray:
    """Where the prediction starts: the end of the take-off climb (or home, in the air)."""
    hn, he = items.home_ne
    if takeoff_heading_deg is None:
        brg = math.atan2(items.pos_e[0] - he, items.pos_n[0] - hn)
    else:
        hlat, hlon = frame.to_geodetic(he, hn)
        brg = float(frame.heading_from_compass(takeoff_heading_deg, hlat, hlon))
        brg = math.pi / 2 - brg      # CCW from east -> clockwise from north
    d = 0.0
    if items.takeoff is not None:
        alt, pitch = items.takeoff
        pitch = pitch if pitch > 0 else 4.0       # Plane's own default when the mission gives none
        d = max(alt, 0.0) / (TAKEOFF_GRADIENT_FACTOR * math.tan(math.radians(min(pitch, 45.0))))
    wn, we = model.wind_ne()
    v = model.true_airspeed_mps
    # fly the ground track brg: air heading with the wind's crosswind part taken out
    cross = (-wn * math.sin(brg) + we * math.cos(brg)) / v
    chi = brg - math.asin(max(-1.0, min(1.0, cross)))
    return K.new_state(hn + d * math.cos(brg), he + d * math.sin(brg), chi)


def predict(mission, model: FlightModel, *, frame=None, takeoff_heading_deg: float | None = None,
            state: np.ndarray | None = None, max_time_s: float | None = None, after_s: float = 20.0
            ) -> PredictedFlight:
    """Fly ``mission`` (ArduPilot items) through ``model``; see the module docstring.

    frame: the LocalFrame to fly in (default: centred on the mission's positions);
    takeoff_heading_deg: the launch heading (compass; default: towards the first waypoint);
    state: a kernel state to start from instead (:func:`start_state`);
    max_time_s: stop after this much flight (default: long enough for the mission at half speed);
    after_s: keep flying this long after the last item completes (or a loiter / RTL starts
    after the last waypoint: those never complete).
    """
    from ..geo import LocalFrame

    if mission.firmware != "ardupilot":
        raise InputError(f"the flight prediction models ArduPlane; this mission is for {mission.firmware}")
    if frame is None:
        pts = [(it.lat_deg, it.lon_deg) for it in mission.items if it.x or it.y]
        if not pts:
            raise InputError("the mission has no positions to fly")
        frame = LocalFrame.centred_on([p[0] for p in pts], [p[1] for p in pts])
    items = nav_items(mission, frame)
    if items.airspeed_mps is not None and items.airspeed_mps != model.airspeed_mps:
        from dataclasses import replace
        model = replace(model, airspeed_mps=items.airspeed_mps)
    st = start_state(items, model, frame, takeoff_heading_deg=takeoff_heading_deg) if state is None \
        else np.array(state, dtype=float)
    kind = items.kind.copy()
    # an item that never completes (loiter, RTL) after the last waypoint ends the prediction
    never = (kind == K.LOITER_UNLIM) | (kind == K.RTL)
    if never.any():
        last_stop = int(np.flatnonzero(never)[0])
        kind[last_stop + 1:] = K.STOP
    if max_time_s is None:
        pts = np.column_stack([items.pos_n, items.pos_e])
        length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) + 2000.0
        max_time_s = 2.0 * length / max(model.true_airspeed_mps - model.wind_mps, 1.0) + 120.0
    cfg = model.cfg()
    rows_max = int((max_time_s + after_s) / model.sample_dt_s) + 2
    track = np.zeros((rows_max, K.N_TRACK))
    events = np.full((len(items), K.N_EVENT), np.nan)
    # a loiter / RTL is "done" for the prediction once it has been flown for after_s
    stop_t = st[K.S_T] + max_time_s
    rows, _ = K.simulate(kind, items.pos_n, items.pos_e, items.acc_m, items.passby_m, items.radius_m, items.turns,
                         items.next_course, items.home_ne[0], items.home_ne[1], cfg, st, stop_t, after_s,
                         track, events, np.zeros((0, K.N_STATE)), 0)
    if never.any():
        # flown only until after_s into the never-ending item
        cur_col = track[:rows, K.T_ITEM]
        idx = np.flatnonzero(cur_col >= int(np.flatnonzero(never)[0]))
        if idx.size:
            t_end = track[idx[0], K.T_T] + after_s
            rows = int(np.searchsorted(track[:rows, K.T_T], t_end))
    tr = track[:rows]
    lat, lon = frame.to_geodetic(tr[:, K.T_E], tr[:, K.T_N])
    ev = []
    for i, seq in enumerate(items.seqs):
        if math.isfinite(events[i, K.E_T]):
            elat, elon = frame.to_geodetic(events[i, K.E_E], events[i, K.E_N])
            ev.append(ItemEvent(seq=seq, t_s=float(events[i, K.E_T]), lat_deg=float(elat), lon_deg=float(elon),
                                distance_m=float(events[i, K.E_DIST]), passed=bool(events[i, K.E_PASSED] > 0)))
    return PredictedFlight(t_s=tr[:, K.T_T].copy(), lat_deg=np.atleast_1d(lat), lon_deg=np.atleast_1d(lon),
                           roll_deg=np.degrees(tr[:, K.T_ROLL]), nav_roll_deg=np.degrees(tr[:, K.T_NAVROLL]),
                           events=tuple(ev), model=model)





def mission_altitude_amsl_m(mission) -> float:
    """Home altitude AMSL plus the mean altitude of the positioned waypoints above home (m): what
    EAS2TAS is taken at (0 m AMSL home when the mission gives none)."""
    home = mission.home.alt_amsl_m if mission.home is not None else 0.0
    rel = [it.z for it in mission.items if it.command == C.MAV_CMD_NAV_WAYPOINT and (it.x or it.y)
           and it.frame in (C.MAV_FRAME_GLOBAL_RELATIVE_ALT, C.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)]
    return float(home) + (float(np.mean(rel)) if rel else 100.0)


def target_rows(pred: PredictedFlight, mission, targets_lat, targets_lon, names=(), plan=None) -> dict:
    """Per-target predicted figures: closest approach (m), the mission item at the target and
    how far from the target the autopilot completes it, plus the track's deviation from
    ``plan`` and flown / planned (when a plan is given)."""
    from ..sitl.compare import SAME_POINT_M, _dist_m
    sc = pred.score(targets_lat, targets_lon, names=names, plan=plan)
    rows = []
    wps = [it for it in mission.items if it.command == C.MAV_CMD_NAV_WAYPOINT and (it.x or it.y)
           and not (mission.firmware == "ardupilot" and it.seq == 0)]
    start = 0
    for t in sc.targets:
        item = None
        for k in range(start, len(wps)):
            if _dist_m(wps[k].lat_deg, wps[k].lon_deg, t.lat_deg, t.lon_deg) <= SAME_POINT_M:
                item, start = wps[k], k + 1
                break
        ev = pred.event(item.seq) if item is not None else None
        rows.append({"target": t.name, "miss_m": t.miss_m, "item": None if item is None else item.seq,
                     "reached_from_target_m": None if ev is None else _dist_m(ev.lat_deg, ev.lon_deg, t.lat_deg,
                                                                                 t.lon_deg),
                     "completed_by": None if ev is None else ("finish line" if ev.passed else "acceptance radius")})
    out = {"targets": rows, "miss_mean_m": sc.miss_mean_m, "miss_max_m": sc.miss_max_m}
    if plan is not None:
        out.update(deviation_max_m=sc.deviation_max_m, deviation_mean_m=sc.deviation_mean_m,
                   length_ratio=sc.length_ratio)
    return out

__all__ = ["NavItems", "nav_items", "ItemEvent", "PredictedFlight", "start_state", "predict", "target_rows",
           "mission_altitude_amsl_m"]
