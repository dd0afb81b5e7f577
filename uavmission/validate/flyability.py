"""Flyability: can a fixed wing with turn radius rho fly the mission as drawn?

The path model (documented in docs/parts/validate.md):

* The flown chain is the mission's navigation items with a position, in order
  (ArduPilot's home item 0 excluded; a take-off at 0, 0 climbs out where it is
  and is left out). Take-off, loiters, landings, and the first and last point
  of the chain are *free*: the aircraft arrives or leaves on any heading there.
* **Fly-by reading.** At a waypoint between legs ``a`` (in) and ``b`` (out)
  with heading change Delta, a turn of radius r tangent to both legs starts
  ``r·tan(Delta/2)`` before the waypoint and ends as far after it. On a leg of
  length L between turns j and k, both fit iff ``r·(tan(Delta_j/2) +
  tan(Delta_k/2)) <= L``. So the largest radius a turn can be flown with is::

      R_fly-by(i) = min( a / (tau_{i-1} + tau_i),  b / (tau_i + tau_{i+1}) ),  tau = tan(Delta/2)

  (tau = 0 at free points). A turn of 180 deg has tau = inf: R = 0.
* **Arc reading.** Densely sampled arcs (our own missions) are *not* corners:
  a regular polygon inscribed in a circle of radius R has fly-by radius
  R·cos(theta/2) < R, so the fly-by reading alone would reject every sampled
  arc for its own radius. A run of consecutive waypoints that all turn the same
  way by at most 36 deg (a chord at most 36 deg of arc, so the chord stays within
  5% of R of the arc) and that lie on one circle (every point within
  max(0.5 m, 1% R) of the circle through the run's first, middle and last
  point) is read as one arc of that circle's radius R (the circumradius of the
  run); the aircraft flies the arc through every waypoint, and its interior
  waypoints consume no straight leg (tau = 0 on their legs). A run that does
  not fit one circle is split at its longest leg and each part is tried again.
* A turn passes when its implied radius (arc radius if read as an arc, else
  the fly-by radius) is at least rho·(1 - 0.5%) -- the tolerance covers the
  1e-7 deg (1 cm) resolution of stored positions.

Findings: ``turn-too-tight`` (a turn that does not fit its legs even alone:
rho·tau > min(a, b)), ``leg-too-short`` (each turn fits alone but the leg
cannot hold the turns at both its ends), ``arc-too-tight`` (an arc of radius
< rho), ``loiter-radius`` (a loiter tighter than rho), ``duplicate-waypoint``,
``gradient`` (climb/descent steeper than the limit), ``altitude-range`` and
``below-home``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..mavlink import mavlink
from ..mission import Mission, MissionItem
from .findings import Finding, Turn, error, warning, info
from .firmware import LANDS, TAKEOFFS, mission_items
from .structure import GLOBAL_FRAMES, NAV_POSITION, _name

M = mavlink
RADIUS_TOL = 0.005
ARC_MAX_TURN_RAD = math.radians(36.0)
LOITERS = frozenset({M.MAV_CMD_NAV_LOITER_UNLIM, M.MAV_CMD_NAV_LOITER_TURNS, M.MAV_CMD_NAV_LOITER_TIME,
                     M.MAV_CMD_NAV_LOITER_TO_ALT})
TURN_COMMANDS = frozenset({M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_SPLINE_WAYPOINT})
RELATIVE = frozenset({M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
AMSL = frozenset({M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT})
TERRAIN = frozenset({M.MAV_FRAME_GLOBAL_TERRAIN_ALT, M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})


# --------------------------------------------------------------------------- helpers
def altitude_rel_home(mission: Mission, it: MissionItem) -> float | None:
    """The item's altitude above home (m), or None when it cannot be known offline."""
    if not math.isfinite(it.z):
        return None
    if it.frame in RELATIVE:
        return float(it.z)
    if it.frame in AMSL and mission.home is not None:
        return float(it.z) - mission.home.alt_amsl_m
    return None


def horizontal_distance(a: MissionItem, b: MissionItem) -> float:
    """Geodesic distance (m) between two items' positions (WGS84)."""
    from pyproj import Geod
    _, _, d = Geod(ellps="WGS84").inv(a.lon_deg, a.lat_deg, b.lon_deg, b.lat_deg)
    return float(d)


def _positioned(it: MissionItem) -> bool:
    return (it.command in NAV_POSITION and it.frame in GLOBAL_FRAMES and not (it.x == 0 and it.y == 0)
            and abs(it.x) <= 900_000_000 and abs(it.y) <= 1_800_000_000)


def flown_chains(mission: Mission) -> list[list[MissionItem]]:
    """The navigation items the aircraft flies through, split where the path is not
    a straight-leg sequence (RTL ends a chain)."""
    chains: list[list[MissionItem]] = [[]]
    for it in mission_items(mission):
        if it.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            chains.append([])
            continue
        if _positioned(it):
            chains[-1].append(it)
    return [c for c in chains if c]


def project(mission: Mission, items) -> tuple[np.ndarray, object]:
    """(k, 2) local coordinates (m, x east, y north) of ``items`` and the frame used."""
    from ..geo import LocalFrame
    lat = np.array([it.lat_deg for it in items], dtype=float)
    lon = np.array([it.lon_deg for it in items], dtype=float)
    frame = LocalFrame.centred_on(lat, lon)
    x, y = frame.to_local(lat, lon)
    return np.column_stack([np.atleast_1d(x), np.atleast_1d(y)]), frame


def circumradius(p0, p1, p2) -> tuple[float, np.ndarray | None]:
    """Radius and centre of the circle through three points (inf, None if collinear)."""
    ax, ay = p0
    bx, by = p1
    cx, cy = p2
    d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if abs(d) < 1e-12:
        return math.inf, None
    a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
    uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    centre = np.array([ux, uy])
    return float(math.hypot(ax - ux, ay - uy)), centre


@dataclass
class _Chain:
    items: list[MissionItem]
    pts: np.ndarray          # (k, 2)
    legs: np.ndarray         # (k-1,)
    turn: np.ndarray         # (k,) signed heading change (rad, + left), 0 at free points
    free: np.ndarray         # (k,) bool


def _chain_geometry(items: list[MissionItem], pts: np.ndarray) -> _Chain:
    k = len(items)
    legs = np.hypot(*(pts[1:] - pts[:-1]).T) if k > 1 else np.zeros(0)
    turn = np.zeros(k)
    free = np.ones(k, dtype=bool)
    for i in range(1, k - 1):
        if items[i].command not in TURN_COMMANDS:
            continue
        u, v = pts[i] - pts[i - 1], pts[i + 1] - pts[i]
        if legs[i - 1] <= 0 or legs[i] <= 0:
            continue
        cross = u[0] * v[1] - u[1] * v[0]
        dot = u[0] * v[0] + u[1] * v[1]
        turn[i] = math.atan2(cross, dot)
        free[i] = False
    return _Chain(items, pts, legs, turn, free)


def _arc_radii(c: _Chain) -> np.ndarray:
    """Arc-reading radius for each point (nan where the point is not read as on an arc)."""
    k = len(c.items)
    r_arc = np.full(k, np.nan)
    like = (~c.free) & (np.abs(c.turn) <= ARC_MAX_TURN_RAD) & (np.abs(c.turn) > 1e-9)
    sign = np.sign(c.turn)
    runs = []
    i = 0
    while i < k:
        if like[i]:
            j = i
            while j + 1 < k and like[j + 1] and sign[j + 1] == sign[i]:
                j += 1
            runs.append((i - 1, j + 1))
            i = j + 1
        else:
            i += 1
    stack = [r for r in runs if r[0] >= 0 and r[1] < k]
    while stack:
        lo, hi = stack.pop()
        if hi - lo < 2:
            continue
        mid = (lo + hi) // 2
        R, centre = circumradius(c.pts[lo], c.pts[mid], c.pts[hi])
        ok = centre is not None and math.isfinite(R)
        if ok:
            d = np.hypot(*(c.pts[lo:hi + 1] - centre).T)
            ok = bool(np.all(np.abs(d - R) <= max(0.5, 0.01 * R)))
        if ok:
            r_arc[lo + 1:hi] = R
            continue
        j = lo + int(np.argmax(c.legs[lo:hi]))        # the longest leg (j, j+1)
        stack.append((lo, j))
        stack.append((j + 1, hi))
    return r_arc


def check_flyability(mission: Mission, rho_m: float | None, *, max_gradient: float | None = None,
                     min_alt_m: float | None = None, max_alt_m: float | None = None
                     ) -> tuple[list[Finding], list[Turn]]:
    """Turn, leg, loiter, gradient and altitude checks. ``rho_m`` None: turn checks skipped."""
    f: list[Finding] = []
    turns: list[Turn] = []
    for chain_items in flown_chains(mission):
        # merge consecutive duplicates (a zero-length leg)
        merged: list[MissionItem] = []
        for it in chain_items:
            if merged and merged[-1].x == it.x and merged[-1].y == it.y and it.command in TURN_COMMANDS \
                    and merged[-1].command in TURN_COMMANDS:
                f.append(warning(it.seq, "duplicate-waypoint",
                                 f"same position as item {merged[-1].seq}: a zero-length leg"))
                continue
            merged.append(it)
        if len(merged) < 2:
            continue
        pts, _ = project(mission, merged)
        c = _chain_geometry(merged, pts)
        if rho_m is not None:
            f_t, t_t = _turn_checks(c, float(rho_m))
            f.extend(f_t)
            turns.extend(t_t)
        f.extend(_gradient_checks(mission, c, max_gradient))
    if rho_m is not None:
        f.extend(_loiter_checks(mission, float(rho_m)))
    f.extend(_altitude_checks(mission, min_alt_m, max_alt_m))
    return f, turns


def _turn_checks(c: _Chain, rho: float) -> tuple[list[Finding], list[Turn]]:
    f: list[Finding] = []
    turns: list[Turn] = []
    k = len(c.items)
    r_arc = _arc_radii(c)
    on_arc = np.isfinite(r_arc)
    with np.errstate(over="ignore"):
        tau = np.where(c.free | on_arc, 0.0, np.tan(np.abs(c.turn) / 2.0))
        tau = np.where(np.abs(np.abs(c.turn) - math.pi) < 1e-9, np.inf, tau)
    need = rho * (1.0 - RADIUS_TOL)
    # legs: both end turns must fit
    leg_fail = set()
    for j in range(k - 1):
        t = tau[j] + tau[j + 1]
        if t > 0 and rho * t > c.legs[j] * (1.0 + RADIUS_TOL) and not (
                rho * tau[j] > c.legs[j] or rho * tau[j + 1] > c.legs[j]):
            leg_fail.add(j)
    for i in range(k):
        if c.free[i]:
            continue
        a, b = float(c.legs[i - 1]), float(c.legs[i])
        ang = math.degrees(abs(c.turn[i]))
        it = c.items[i]
        if on_arc[i]:
            R = float(r_arc[i])
            ok = R >= need
            turns.append(Turn(it.seq, ang, a, b, R, "arc", ok))
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            ra = a / (tau[i - 1] + tau[i]) if tau[i - 1] + tau[i] > 0 else math.inf
            rb = b / (tau[i] + tau[i + 1]) if tau[i] + tau[i + 1] > 0 else math.inf
        R = float(min(ra, rb))
        if not math.isfinite(tau[i]):
            R = 0.0
        ok = R >= need
        turns.append(Turn(it.seq, ang, a, b, R, "fly-by", ok))
        if not ok and (not math.isfinite(tau[i]) or rho * tau[i] > min(a, b) * (1.0 + RADIUS_TOL)):
            alone = min(a, b) / tau[i] if tau[i] > 0 and math.isfinite(tau[i]) else 0.0
            f.append(error(it.seq, "turn-too-tight",
                           f"turn of {ang:.0f} deg between legs of {a:.0f} m and {b:.0f} m needs "
                           f"{rho * tau[i]:.0f} m of each leg at radius {rho:.0f} m; this turn is flyable only "
                           f"up to radius {alone:.0f} m"))
    for j in sorted(leg_fail):
        i0, i1 = c.items[j], c.items[j + 1]
        needed = rho * (tau[j] + tau[j + 1])
        f.append(error(i1.seq, "leg-too-short",
                       f"leg from item {i0.seq} to item {i1.seq} ({c.legs[j]:.0f} m) is too short for the turns "
                       f"at both ends ({math.degrees(abs(c.turn[j])):.0f} and "
                       f"{math.degrees(abs(c.turn[j + 1])):.0f} deg need {needed:.0f} m at radius {rho:.0f} m; "
                       f"flyable up to radius {c.legs[j] / (tau[j] + tau[j + 1]):.0f} m)"))
    # arcs tighter than rho: one finding per run
    i = 0
    while i < k:
        if on_arc[i] and r_arc[i] < need:
            j = i
            while j + 1 < k and on_arc[j + 1] and r_arc[j + 1] == r_arc[i]:
                j += 1
            f.append(error(c.items[i].seq, "arc-too-tight",
                           f"items {c.items[i].seq}-{c.items[j].seq} lie on an arc of radius {r_arc[i]:.1f} m, "
                           f"tighter than the turn radius {rho:.1f} m"))
            i = j + 1
        else:
            i += 1
    return f, turns


def _loiter_checks(mission: Mission, rho: float) -> list[Finding]:
    f: list[Finding] = []
    for it in mission_items(mission):
        if it.command not in LOITERS:
            continue
        r = it.param2 if it.command == M.MAV_CMD_NAV_LOITER_TO_ALT else it.param3
        if not math.isfinite(r) or r == 0:
            continue
        if abs(r) < rho * (1.0 - RADIUS_TOL):
            f.append(error(it.seq, "loiter-radius", f"{_name(it.command)} radius {abs(r):.0f} m is tighter than "
                                                    f"the turn radius {rho:.0f} m"))
    return f


def _gradient_checks(mission: Mission, c: _Chain, max_gradient: float | None) -> list[Finding]:
    f: list[Finding] = []
    if max_gradient is None:
        return f
    for j in range(len(c.items) - 1):
        a, b = c.items[j], c.items[j + 1]
        if b.command in LANDS or b.command in LOITERS or a.command in TAKEOFFS:
            continue
        za, zb = altitude_rel_home(mission, a), altitude_rel_home(mission, b)
        if za is None or zb is None:
            if a.frame in TERRAIN and b.frame in TERRAIN and math.isfinite(a.z) and math.isfinite(b.z):
                za, zb = a.z, b.z
            else:
                continue
        d = float(c.legs[j])
        dz = zb - za
        if d <= 0:
            continue
        g = abs(dz) / d
        if g > max_gradient:
            what = "climb" if dz > 0 else "descent"
            f.append(warning(b.seq, "gradient",
                             f"{what} of {abs(dz):.0f} m over {d:.0f} m from item {a.seq} "
                             f"({100 * g:.0f}%, limit {100 * max_gradient:.0f}%)"))
    return f


def _altitude_checks(mission: Mission, min_alt_m, max_alt_m) -> list[Finding]:
    f: list[Finding] = []
    unknown = []
    for it in mission_items(mission):
        if it.command not in NAV_POSITION or not math.isfinite(it.z) or it.frame not in GLOBAL_FRAMES:
            continue
        if it.command in LANDS:
            continue
        if it.frame in TERRAIN:
            alt, ref = float(it.z), "above terrain"
        else:
            alt, ref = altitude_rel_home(mission, it), "above home"
        if alt is None:
            unknown.append(it.seq)
            continue
        if ref == "above home" and alt <= 0 and it.command not in TAKEOFFS:
            f.append(warning(it.seq, "below-home", f"{_name(it.command)} at {alt:.1f} m, not above home"))
        if min_alt_m is not None and alt < min_alt_m:
            f.append(error(it.seq, "altitude-range", f"{_name(it.command)} at {alt:.1f} m {ref}, below the "
                                                     f"minimum {min_alt_m:g} m"))
        if max_alt_m is not None and alt > max_alt_m:
            f.append(error(it.seq, "altitude-range", f"{_name(it.command)} at {alt:.1f} m {ref}, above the "
                                                     f"maximum {max_alt_m:g} m"))
    if unknown and (min_alt_m is not None or max_alt_m is not None):
        f.append(info(unknown[0], "altitude-reference", f"{len(unknown)} item(s) use AMSL altitudes and the "
                                                        f"home altitude is unknown; their range is not checked"))
    return f


__all__ = ["check_flyability", "flown_chains", "project", "circumradius", "altitude_rel_home",
           "horizontal_distance", "RADIUS_TOL"]
