"""How closely did the aircraft fly the plan? Scores a track (GLOBAL_POSITION_INT).

All geometry is done in a local metric frame (azimuthal equidistant, centred
on the targets), x east / y north, metres. The track is the polyline through
the position samples, so every figure is interpolated along it, never "the
nearest sample":

* **miss** per target: the shortest point-to-segment distance from the target
  to the track. Targets are matched to the track *in order* (target i's
  closest point never lies before target i-1's): a dynamic programme over the
  track segments minimises the sum of distances under that ordering, so a
  track that starts on top of the last waypoint (home) or loops back does not
  fool it. ``nearest_sample_m`` is also given (what a sample-based count shows).
* **flown** length: track arc length from the first target's closest point to
  the last one's; **planned**: the same stretch of the planned path (the plan's
  polyline cut at its own closest points to the first and last target), or,
  with no plan, the straight legs through the targets.
* **deviation**: distance of every track point between those two closest
  points (the two end points included) to the planned polyline; max and mean.
* **time per leg**: vehicle time between consecutive targets' closest points,
  interpolated within the segment.

For a recorded log with mission events (``score_log``) it also reports, per
waypoint, where the autopilot switched to the next item (the turn-early
distance, signed + before the waypoint) and, per loiter item, the circle flown
(algebraic Kasa fit, refined by Gauss-Newton on the geometric distance).
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field

import numba
import numpy as np

from ..errors import InputError
from ..geo import LocalFrame, geodesic_centroid
from ..kernels import check_cache
from ..mavlink import mavlink
from .flightlog import FlightLog

check_cache()  # before any kernel is loaded (see uavmission.kernels)

#: items whose x/y are a position the vehicle flies to
NAV_POSITION_COMMANDS = frozenset({
    mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_SPLINE_WAYPOINT,
    mavlink.MAV_CMD_NAV_LOITER_UNLIM, mavlink.MAV_CMD_NAV_LOITER_TURNS,
    mavlink.MAV_CMD_NAV_LOITER_TIME, mavlink.MAV_CMD_NAV_LOITER_TO_ALT,
    mavlink.MAV_CMD_NAV_LAND,
})
LOITER_COMMANDS = frozenset({
    mavlink.MAV_CMD_NAV_LOITER_UNLIM, mavlink.MAV_CMD_NAV_LOITER_TURNS,
    mavlink.MAV_CMD_NAV_LOITER_TIME, mavlink.MAV_CMD_NAV_LOITER_TO_ALT,
})



# --------------------------------------------------------------------------- frame
def centre_of(lat_deg, lon_deg) -> tuple[float, float]:
    """Geodesic centre of points (safe across the antimeridian); InputError if there is none."""
    try:
        return geodesic_centroid(lat_deg, lon_deg)
    except ValueError as exc:
        raise InputError(f"targets: {exc}") from None


def local_frame(lat0_deg: float, lon0_deg: float) -> LocalFrame:
    """The local metric frame (azimuthal equidistant, WGS84) at (lat0, lon0)."""
    return LocalFrame(lat0_deg, lon0_deg)


def to_xy(frame, lat, lon) -> np.ndarray:
    x, y = frame.to_local(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float))
    return np.column_stack([np.atleast_1d(x), np.atleast_1d(y)]).astype(float)


# --------------------------------------------------------------------------- geometry
@numba.njit(cache=True)
def _seg_dist2(x, y, poly, j):  # pragma: no cover - compiled
    """Squared distance from (x, y) to the segment poly[j]..poly[j+1] (a point if degenerate)."""
    ax, ay = poly[j, 0], poly[j, 1]
    dx, dy = poly[j + 1, 0] - ax, poly[j + 1, 1] - ay
    dd = dx * dx + dy * dy
    u = 0.0
    if dd > 0.0:
        u = ((x - ax) * dx + (y - ay) * dy) / dd
        u = min(max(u, 0.0), 1.0)
    ex, ey = ax + u * dx - x, ay + u * dy - y
    return ex * ex + ey * ey


@numba.njit(cache=True)
def _dist_matrix(px, py, poly, out):  # pragma: no cover - compiled
    """Fill ``out`` (k, m) with point-to-segment distances, point (px, py) to poly[j]..poly[j+1]."""
    k, m = len(px), len(poly) - 1
    for i in range(k):
        for j in range(m):
            out[i, j] = math.sqrt(_seg_dist2(px[i], py[i], poly, j))
    return out


@numba.njit(cache=True)
def _dist_min(px, py, poly):  # pragma: no cover - compiled
    """(k,) shortest distance from each point to the polyline."""
    k, m = len(px), len(poly) - 1
    out = np.empty(k)
    for i in range(k):
        best = np.inf
        for j in range(m):
            e2 = _seg_dist2(px[i], py[i], poly, j)
            if e2 < best:
                best = e2
        out[i] = math.sqrt(best)
    return out


def distance_to_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Shortest distance (k,) from each point to the polyline ``poly`` (m, 2)."""
    points = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    poly = np.ascontiguousarray(poly, dtype=float).reshape(-1, 2)
    if len(poly) == 1:
        poly = np.vstack([poly, poly])
    return _dist_min(points[:, 0].copy(), points[:, 1].copy(), poly)


@dataclass(frozen=True)
class Match:
    """Where each of n points is closest to a polyline, in order along it."""

    distance_m: np.ndarray   # (n,)
    segment: np.ndarray      # (n,) int, index of the segment
    u: np.ndarray            # (n,) parameter within the segment
    s_m: np.ndarray          # (n,) arc length along the polyline at the closest point
    point: np.ndarray        # (n, 2) the closest point


def match_in_order(points: np.ndarray, poly: np.ndarray) -> Match:
    """Closest points of ``points`` on ``poly`` with s non-decreasing in point order.

    Minimises the sum of the distances under the ordering (a dynamic programme
    over segments, O(n*m)); for a track that visits each point once this is
    each point's own closest approach. The order is kept per segment: two
    points closest to the same segment (a few metres of track) keep their own
    closest points on it.
    """
    pts = np.asarray(points, dtype=float)
    poly = np.asarray(poly, dtype=float)
    if len(poly) < 2:
        poly = np.vstack([poly, poly])
    a, b = poly[:-1], poly[1:]
    n = len(pts)
    # the DP table is n x m; a long log scored against hundreds of waypoints keeps it in float32
    # (the chosen segments' distances are recomputed in float64 below)
    cost = np.empty((n, len(a)), dtype=np.float64 if n * len(a) <= 4_000_000 else np.float32)
    _dist_matrix(np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]), np.ascontiguousarray(poly),
                 cost)
    for i in range(1, n):
        cost[i] += np.minimum.accumulate(cost[i - 1])
    seg = np.empty(n, dtype=int)
    seg[-1] = int(np.argmin(cost[-1]))
    for i in range(n - 2, -1, -1):
        seg[i] = int(np.argmin(cost[i, :seg[i + 1] + 1]))
    d_ab = b[seg] - a[seg]
    dd = np.maximum((d_ab * d_ab).sum(axis=1), 1e-18)
    u = np.clip(((pts - a[seg]) * d_ab).sum(axis=1) / dd, 0.0, 1.0)
    seglen = np.hypot(*(b - a).T)
    s0 = np.concatenate([[0.0], np.cumsum(seglen)])
    point = a[seg] + u[:, None] * (b[seg] - a[seg])
    d = np.hypot(*(point - pts).T)
    return Match(distance_m=d, segment=seg, u=u, s_m=s0[seg] + u * seglen[seg], point=point)


def polyline_length(poly: np.ndarray) -> float:
    poly = np.asarray(poly, dtype=float)
    return float(np.hypot(*np.diff(poly, axis=0).T).sum()) if len(poly) > 1 else 0.0


def cut_polyline(poly: np.ndarray, seg0: int, u0: float, seg1: int, u1: float) -> np.ndarray:
    """The piece of ``poly`` from (seg0, u0) to (seg1, u1), both ends interpolated."""
    p0 = poly[seg0] + u0 * (poly[seg0 + 1] - poly[seg0])
    p1 = poly[seg1] + u1 * (poly[seg1 + 1] - poly[seg1])
    inner = poly[seg0 + 1:seg1 + 1]
    return np.vstack([p0, inner, p1])


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class TargetScore:
    index: int                  # 0-based
    name: str
    lat_deg: float
    lon_deg: float
    miss_m: float               # closest approach, interpolated along the track
    nearest_sample_m: float     # closest single position sample (for comparison)
    t_s: float                  # vehicle time at the closest point
    along_track_m: float        # track arc length from the first sample
    closest_lat_deg: float
    closest_lon_deg: float
    rel_alt_m: float            # flown altitude (relative to home) at the closest point


@dataclass(frozen=True)
class LegScore:
    leg: int                    # 1-based: target leg -> leg + 1
    flown_m: float
    planned_m: float
    time_s: float


@dataclass(frozen=True)
class WaypointSwitch:
    """Where the autopilot moved on from one mission waypoint."""

    seq: int
    lat_deg: float
    lon_deg: float
    acceptance_m: float         # param2 as flown
    pass_by_m: float            # param3 (ArduPlane: pass-by distance)
    turn_deg: float | None      # heading change at the waypoint (None: no next position)
    event: str                  # "MISSION_ITEM_REACHED" or "MISSION_CURRENT"
    t_s: float
    switch_dist_m: float        # distance to the waypoint, signed: + before it, - beyond it along the
                                # incoming leg (position interpolated at the event)
    last_sample_dist_m: float   # same, from the last position received before the event
    switch_cross_m: float       # offset from the incoming leg's line at the event, + left of it
    closest_m: float            # closest approach while this item or the next was current
    autopilot_reported_m: float | None  # "Reached/Passed waypoint #n dist Xm" (ArduPilot STATUSTEXT)


@dataclass(frozen=True)
class LoiterFit:
    """The circle flown during a loiter item (steady part only)."""

    seq: int
    command: str
    commanded_radius_m: float | None    # |param| (None where the item gives 0: the autopilot default applies)
    commanded_direction: str | None     # "CW"/"CCW" from the sign of the radius param
    radius_m: float
    radius_std_m: float                 # spread of the distance of the steady track to the fitted centre
    centre_offset_m: float              # fitted centre from the item's position
    direction: str                      # flown: "CW" or "CCW"
    ground_speed_mps: float
    revolutions: float
    steady_from_s: float                # vehicle time the steady part starts
    duration_s: float


@dataclass(frozen=True)
class FlightScore:
    source: str
    targets: tuple[TargetScore, ...]
    legs: tuple[LegScore, ...]
    flown_m: float
    planned_m: float
    planned_source: str                 # "plan FILE" or "straight legs through the targets"
    deviation_max_m: float
    deviation_mean_m: float
    duration_s: float                   # first target -> last target
    deviation_max_leg: int = 0          # the leg (as LegScore.leg) the largest deviation is on
    deviation_max_into_leg_m: float = 0.0   # how far along the flown track past the leg's first target
    waypoints: tuple[WaypointSwitch, ...] = ()
    loiters: tuple[LoiterFit, ...] = ()
    notes: tuple[str, ...] = field(default=())

    @property
    def miss_mean_m(self) -> float:
        return float(np.mean([t.miss_m for t in self.targets]))

    @property
    def miss_max_m(self) -> float:
        return float(np.max([t.miss_m for t in self.targets]))

    @property
    def length_ratio(self) -> float:
        return self.flown_m / self.planned_m if self.planned_m > 0 else math.inf

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(miss_mean_m=self.miss_mean_m, miss_max_m=self.miss_max_m, length_ratio=self.length_ratio)
        return _jsonable(d)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


# --------------------------------------------------------------------------- scoring
@dataclass(frozen=True)
class PlannedPath:
    """A planned path as geodetic vertices (the polyline the aircraft should fly)."""

    lat_deg: np.ndarray
    lon_deg: np.ndarray
    source: str


def score_track(t_s, lat_deg, lon_deg, targets_lat, targets_lon, *, names=(), rel_alt_m=None,
                plan: PlannedPath | None = None, source: str = "<track>", frame=None) -> FlightScore:
    """Score a track (vehicle time, lat, lon arrays) against targets in order.

    The result's legs/flown/deviation are between the first and the last
    target's closest points. Needs at least two position samples.
    """
    t = np.asarray(t_s, dtype=float)
    lat = np.asarray(lat_deg, dtype=float)
    lon = np.asarray(lon_deg, dtype=float)
    tl = np.asarray(targets_lat, dtype=float)
    tn = np.asarray(targets_lon, dtype=float)
    if len(t) < 2:
        raise InputError(f"{source}: only {len(t)} position sample(s); a track needs at least 2")
    if len(tl) < 1:
        raise InputError(f"{source}: no targets to score against")
    names = tuple(names) or tuple(f"T{i + 1}" for i in range(len(tl)))
    alt = np.zeros_like(t) if rel_alt_m is None else np.asarray(rel_alt_m, dtype=float)
    if frame is None:
        frame = local_frame(*centre_of(tl, tn))
    track = to_xy(frame, lat, lon)
    tgt = to_xy(frame, tl, tn)
    # drop consecutive duplicate samples (zero-length segments carry no information)
    keep = np.concatenate([[True], np.any(np.diff(track, axis=0) != 0, axis=1)])
    keep[-1] = True
    track, t, alt = track[keep], t[keep], alt[keep]
    if len(track) < 2:
        track = np.vstack([track, track])
        t = np.concatenate([t, t])
        alt = np.concatenate([alt, alt])

    m = match_in_order(tgt, track)
    seg, u = m.segment, m.u
    t_at = t[seg] + u * (t[seg + 1] - t[seg])
    alt_at = alt[seg] + u * (alt[seg + 1] - alt[seg])
    c_lat, c_lon = frame.to_geodetic(m.point[:, 0], m.point[:, 1])
    c_lat, c_lon = np.atleast_1d(c_lat), np.atleast_1d(c_lon)
    # nearest single sample, searched between the neighbours' matches (keeps the order)
    nearest = np.empty(len(tgt))
    for i in range(len(tgt)):
        lo = seg[i - 1] if i > 0 else 0
        hi = (seg[i + 1] + 2) if i + 1 < len(tgt) else len(track)
        nearest[i] = np.hypot(*(track[lo:hi] - tgt[i]).T).min()
    scores = tuple(TargetScore(
        index=i, name=names[i], lat_deg=float(tl[i]), lon_deg=float(tn[i]), miss_m=float(m.distance_m[i]),
        nearest_sample_m=float(nearest[i]), t_s=float(t_at[i]), along_track_m=float(m.s_m[i]),
        closest_lat_deg=float(c_lat[i]), closest_lon_deg=float(c_lon[i]), rel_alt_m=float(alt_at[i]))
        for i in range(len(tgt)))

    flown_part = cut_polyline(track, int(seg[0]), float(u[0]), int(seg[-1]), float(u[-1]))
    if plan is not None:
        pxy = to_xy(frame, plan.lat_deg, plan.lon_deg)
        if len(pxy) < 2:
            raise InputError(f"{plan.source}: the planned path has fewer than 2 points")
        pm = match_in_order(tgt, pxy)
        planned_part = cut_polyline(pxy, int(pm.segment[0]), float(pm.u[0]),
                                    int(pm.segment[-1]), float(pm.u[-1]))
        planned_legs = np.diff(pm.s_m)
        planned_source = plan.source
    else:
        planned_part = tgt
        planned_legs = np.hypot(*np.diff(tgt, axis=0).T)
        planned_source = "straight legs through the targets"
    dev = distance_to_polyline(flown_part, planned_part) if len(tgt) > 1 else np.array([0.0])
    # where the largest deviation is: the leg and the distance flown into it
    worst_leg, into_leg = 0, 0.0
    if len(tgt) > 1:
        along = m.s_m[0] + np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(flown_part, axis=0).T))])
        at = float(along[int(np.argmax(dev))])
        worst_leg = int(np.clip(np.searchsorted(m.s_m, at, side="right"), 1, len(tgt) - 1))
        into_leg = at - float(m.s_m[worst_leg - 1])
    legs = tuple(LegScore(leg=i + 1, flown_m=float(m.s_m[i + 1] - m.s_m[i]), planned_m=float(planned_legs[i]),
                          time_s=float(t_at[i + 1] - t_at[i])) for i in range(len(tgt) - 1))
    notes = []
    if plan is not None:
        worst = int(np.argmax(pm.distance_m))
        if pm.distance_m[worst] > 1.0:
            notes.append(f"target {names[worst]} is {pm.distance_m[worst]:.1f} m off the planned path")
    return FlightScore(
        source=source, targets=scores, legs=legs, flown_m=float(m.s_m[-1] - m.s_m[0]),
        planned_m=polyline_length(planned_part), planned_source=planned_source,
        deviation_max_m=float(dev.max()), deviation_mean_m=float(dev.mean()),
        duration_s=float(t_at[-1] - t_at[0]), deviation_max_leg=worst_leg, deviation_max_into_leg_m=into_leg,
        notes=tuple(notes))


def mission_targets(log: FlightLog) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The NAV_WAYPOINT positions of the mission in the log (ArduPilot: item 0, home, left out)."""
    items = [it for it in log.mission if it.command == mavlink.MAV_CMD_NAV_WAYPOINT and (it.x or it.y)]
    if log.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        items = [it for it in items if it.seq != 0]
    if not items:
        raise InputError(f"{log.source}: no mission with waypoints in the log; give the targets with --targets")
    return (np.array([it.lat_deg for it in items]), np.array([it.lon_deg for it in items]),
            tuple(f"WP{it.seq}" for it in items))


def score_log(log: FlightLog, targets_lat=None, targets_lon=None, names=(), plan: PlannedPath | None = None
              ) -> FlightScore:
    """Score a recorded flight: targets (default: the log's mission waypoints), the
    waypoint switches and the loiters of the mission found in the log."""
    if targets_lat is None:
        targets_lat, targets_lon, names = mission_targets(log)
    frame = local_frame(*centre_of(targets_lat, targets_lon))
    sc = score_track(log.t_s, log.lat_deg, log.lon_deg, targets_lat, targets_lon, names=names,
                     rel_alt_m=log.rel_alt_m, plan=plan, source=log.source, frame=frame)
    from dataclasses import replace
    notes = list(sc.notes)
    seg = np.hypot(*np.diff(to_xy(frame, log.lat_deg, log.lon_deg), axis=0).T)
    if seg.sum() < 10.0:
        notes.append(f"the vehicle hardly moved (track {seg.sum():.1f} m long): nothing was flown")
    if log.mission_note:
        notes.append(log.mission_note)
    if not log.mission:
        return replace(sc, notes=tuple(notes))
    return replace(sc, waypoints=waypoint_switches(log, frame), loiters=loiter_fits(log), notes=tuple(notes))


# --------------------------------------------------------------------------- events
_REPORTED = re.compile(r"(?:Reached|Passed) waypoint #(\d+) dist (\d+)m")


def _item_windows(log: FlightLog) -> dict[int, tuple[float, float]]:
    """seq -> (first, last) vehicle time the item was current (the last current one runs to the end)."""
    win: dict[int, list[float]] = {}
    seqs = [(t, s) for t, s, _ in log.mission_current]
    for k, (t, s) in enumerate(seqs):
        if s not in win:
            win[s] = [t, t]
        nxt = seqs[k + 1][0] if k + 1 < len(seqs) else float(log.t_s[-1])
        win[s][1] = max(win[s][1], nxt)
    return {s: (a, b) for s, (a, b) in win.items()}


def waypoint_switches(log: FlightLog, frame=None) -> tuple[WaypointSwitch, ...]:
    """Per mission waypoint: where the vehicle moved on to the next item.

    The switch time is MISSION_ITEM_REACHED (sent the moment the autopilot
    accepts a waypoint) or, without it, the change of MISSION_CURRENT; the
    position there is interpolated along the track on the vehicle clock. The
    sign comes from the projection on the incoming leg: + still before the
    waypoint (turned early), - beyond it (passed by / overshot).
    """
    items = {it.seq: it for it in log.mission}
    if frame is None:
        frame = local_frame(*centre_of(log.lat_deg, log.lon_deg))
    track = to_xy(frame, log.lat_deg, log.lon_deg)
    is_home0 = log.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    positioned = [it for it in log.mission
                  if (it.x or it.y) and not (is_home0 and it.seq == 0)
                  and (it.command in NAV_POSITION_COMMANDS or it.command == mavlink.MAV_CMD_NAV_TAKEOFF)]
    order = [it.seq for it in positioned]
    reported = {}
    for _t, text in log.statustext:
        mm = _REPORTED.search(text)
        if mm:
            reported.setdefault(int(mm.group(1)), float(mm.group(2)))
    events: dict[int, tuple[float, float, str]] = {}
    for t, seq, wall in log.item_reached:
        events.setdefault(seq, (t, wall, "MISSION_ITEM_REACHED"))
    for t, a, _b, wall in log.switches():
        events.setdefault(a, (t, wall, "MISSION_CURRENT"))
    windows = _item_windows(log)
    out = []
    for seq in order:
        it = items[seq]
        if it.command != mavlink.MAV_CMD_NAV_WAYPOINT or seq not in events:
            continue
        t, wall, kind = events[seq]
        w = to_xy(frame, [it.lat_deg], [it.lon_deg])[0]
        k = order.index(seq)
        prev = to_xy(frame, [items[order[k - 1]].lat_deg], [items[order[k - 1]].lon_deg])[0] if k > 0 else None
        nxt = to_xy(frame, [items[order[k + 1]].lat_deg], [items[order[k + 1]].lon_deg])[0] \
            if k + 1 < len(order) else None
        pos = np.array([np.interp(t, log.t_s, track[:, 0]), np.interp(t, log.t_s, track[:, 1])])
        last = track[log.last_sample_before(wall)]
        if prev is not None and np.hypot(*(w - prev)) > 0:
            direction = (w - prev) / np.hypot(*(w - prev))
        else:
            i = max(int(np.searchsorted(log.t_s, t)) - 1, 0)
            v = np.array([log.ve_mps[i], log.vn_mps[i]])
            direction = v / max(np.hypot(*v), 1e-9)

        def signed(p):
            return float(math.copysign(np.hypot(*(w - p)), np.dot(w - p, direction)))

        turn = None
        if prev is not None and nxt is not None and np.hypot(*(nxt - w)) > 0 and np.hypot(*(w - prev)) > 0:
            h0 = math.atan2(*(w - prev)[::-1])
            h1 = math.atan2(*(nxt - w)[::-1])
            turn = math.degrees(abs((h1 - h0 + math.pi) % (2 * math.pi) - math.pi))
        lo_t = windows.get(seq, (t, t))[0]
        nseq = order[k + 1] if k + 1 < len(order) else seq
        hi_t = max(windows.get(nseq, (t, t))[1], t)
        i0 = max(int(np.searchsorted(log.t_s, lo_t)) - 1, 0)
        i1 = min(int(np.searchsorted(log.t_s, hi_t)) + 1, len(track))
        piece = track[i0:i1] if i1 - i0 >= 2 else track
        closest = float(distance_to_polyline(w[None], piece)[0])
        out.append(WaypointSwitch(
            seq=seq, lat_deg=it.lat_deg, lon_deg=it.lon_deg, acceptance_m=float(it.param2),
            pass_by_m=float(it.param3), turn_deg=turn, event=kind, t_s=float(t),
            switch_dist_m=signed(pos), last_sample_dist_m=signed(last),
            switch_cross_m=float(direction[0] * (pos - w)[1] - direction[1] * (pos - w)[0]), closest_m=closest,
            autopilot_reported_m=reported.get(seq)))
    return tuple(out)


def fit_circle(x, y, iterations: int = 50) -> tuple[float, float, float]:
    """Least-squares circle (cx, cy, r): Kasa's algebraic fit, then Gauss-Newton on
    the geometric residuals |p - c| - r."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(x) < 3:
        raise ValueError("a circle fit needs at least 3 points")
    mx, my = x.mean(), y.mean()
    X, Y = x - mx, y - my
    A = np.column_stack([2 * X, 2 * Y, np.ones_like(X)])
    (a, b, k), *_ = np.linalg.lstsq(A, X * X + Y * Y, rcond=None)
    r = math.sqrt(max(k + a * a + b * b, 0.0))
    for _ in range(iterations):
        dx, dy = X - a, Y - b
        d = np.maximum(np.hypot(dx, dy), 1e-12)
        J = np.column_stack([-dx / d, -dy / d, -np.ones_like(d)])
        step, *_ = np.linalg.lstsq(J, -(d - r), rcond=None)
        a, b, r = a + step[0], b + step[1], r + step[2]
        if np.abs(step).max() < 1e-10:
            break
    return float(a + mx), float(b + my), float(abs(r))


def _loiter_radius_param(it) -> float:
    return it.param2 if it.command == mavlink.MAV_CMD_NAV_LOITER_TO_ALT else it.param3


def loiter_fits(log: FlightLog, settle_band_m: float = 2.0) -> tuple[LoiterFit, ...]:
    """The circle flown in each loiter item that lasted at least one revolution.

    The entry (the spiral in from the previous leg and the first overshoot) is
    not part of the loiter: a first fit on the second half of the item's track
    gives a centre and radius; the steady part starts where the distance to
    that centre last left ``radius +- max(settle_band_m, 2 %)`` and the final
    fit uses only the steady part.
    """
    from ..mavlink import command_name
    items = {it.seq: it for it in log.mission}
    windows = _item_windows(log)
    out = []
    for seq, (t0, t1) in sorted(windows.items()):
        it = items.get(seq)
        if it is None or it.command not in LOITER_COMMANDS:
            continue
        m = (log.t_s >= t0) & (log.t_s <= t1)
        if m.sum() < 10:
            continue
        frame = local_frame(it.lat_deg, it.lon_deg) if (it.x or it.y) else \
            local_frame(float(log.lat_deg[m][0]), float(log.lon_deg[m][0]))
        xy = to_xy(frame, log.lat_deg[m], log.lon_deg[m])
        tt = log.t_s[m]
        half = tt >= tt[0] + (tt[-1] - tt[0]) / 2
        try:
            cx, cy, r = fit_circle(xy[half, 0], xy[half, 1])
        except (ValueError, np.linalg.LinAlgError):
            continue
        d = np.hypot(xy[:, 0] - cx, xy[:, 1] - cy)
        outside = np.flatnonzero(np.abs(d - r) > max(settle_band_m, 0.02 * r))
        start = int(outside[-1]) + 1 if len(outside) else 0
        if start >= len(tt) - 10:
            continue
        sx, sy = xy[start:, 0], xy[start:, 1]
        ang = np.unwrap(np.arctan2(sy - cy, sx - cx))
        revs = abs(ang[-1] - ang[0]) / (2 * math.pi)
        if revs < 1.0:
            continue
        cx, cy, r = fit_circle(sx, sy)
        d = np.hypot(sx - cx, sy - cy)
        ang = np.unwrap(np.arctan2(sy - cy, sx - cx))
        speed = np.hypot(log.vn_mps[m][start:], log.ve_mps[m][start:])
        rp = _loiter_radius_param(it)
        out.append(LoiterFit(
            seq=seq, command=command_name(it.command),
            commanded_radius_m=abs(float(rp)) if rp else None,
            commanded_direction=("CCW" if rp < 0 else "CW") if rp else None,
            radius_m=r, radius_std_m=float(np.std(d)),
            centre_offset_m=float(math.hypot(cx, cy)) if (it.x or it.y) else float("nan"),
            direction="CCW" if ang[-1] > ang[0] else "CW", ground_speed_mps=float(speed.mean()),
            revolutions=float(abs(ang[-1] - ang[0]) / (2 * math.pi)), steady_from_s=float(tt[start]),
            duration_s=float(tt[-1] - tt[start])))
    return tuple(out)


# --------------------------------------------------------------------------- planned paths from files
def planned_path_from_mission_json(data: dict, source: str) -> tuple[PlannedPath, tuple]:
    """The recorded flights' ``NAME.mission.json``: ``plan.dense`` (or, without it, the
    straight legs ``plan.targets_xy``), metres in an azimuthal-equidistant frame
    at the first target; returns the path and the targets (lat, lon, names).

    The frame is checked: the file's ``targets_xy`` must land within 0.5 m of
    its T-role items' positions, or the file is refused.
    """
    try:
        items = data["items"]
        plan = data["plan"]
        txy = np.asarray(plan["targets_xy"], dtype=float)
        tgt_items = [it for it in items if re.fullmatch(r"T\d+", str(it.get("role", "")))]
        tlat = np.array([float(it["lat"]) for it in tgt_items])
        tlon = np.array([float(it["lon"]) for it in tgt_items])
        names = tuple(str(it["role"]) for it in tgt_items)
        dense = np.asarray(plan.get("dense", plan["targets_xy"]), dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{source}: not a mission.json with items and plan.targets_xy ({exc})") from None
    if len(tlat) != len(txy) or len(tlat) < 1 or dense.ndim != 2 or dense.shape[1] != 2:
        raise InputError(f"{source}: plan.targets_xy has {len(txy)} points but {len(tlat)} T-role items")
    frame = local_frame(float(tlat[0]), float(tlon[0]))
    err = np.hypot(*(to_xy(frame, tlat, tlon) - txy).T).max()
    if err > 0.5:
        raise InputError(f"{source}: plan.targets_xy is not an azimuthal-equidistant frame at the first "
                         f"target (off by {err:.1f} m); cannot place the planned path")
    lat, lon = frame.to_geodetic(dense[:, 0], dense[:, 1])
    return PlannedPath(np.atleast_1d(lat), np.atleast_1d(lon), source), (tlat, tlon, names)


def planned_path_from_geojson(data: dict, source: str) -> PlannedPath:
    """The first LineString (or MultiLineString, joined) of a GeoJSON file: [lon, lat] pairs."""
    def lines(obj):
        typ = obj.get("type") if isinstance(obj, dict) else None
        if typ == "FeatureCollection":
            for f in obj.get("features", []):
                yield from lines(f)
        elif typ == "Feature":
            yield from lines(obj.get("geometry") or {})
        elif typ == "LineString":
            yield obj.get("coordinates", [])
        elif typ == "MultiLineString":
            for c in obj.get("coordinates", []):
                yield c
        elif typ == "GeometryCollection":
            for g in obj.get("geometries", []):
                yield from lines(g)
    for coords in lines(data):
        try:
            arr = np.asarray([[float(c[1]), float(c[0])] for c in coords])
        except (TypeError, ValueError, IndexError):
            raise InputError(f"{source}: LineString coordinates are not [lon, lat] numbers") from None
        if len(arr) >= 2:
            return PlannedPath(arr[:, 0], arr[:, 1], source)
    raise InputError(f"{source}: no LineString with 2 or more points (the planned path) in the GeoJSON")
