"""Geofence: waypoints (and the legs between them) against the plan's own fence.

Fence items are MAVLink's (MAV_MISSION_TYPE_FENCE): polygon vertices
(``NAV_FENCE_POLYGON_VERTEX_INCLUSION/EXCLUSION``, param1 = the polygon's vertex
count, consecutive vertices form one polygon) and circles
(``NAV_FENCE_CIRCLE_INCLUSION/EXCLUSION``, param1 = radius m). Each inclusion
zone says "the vehicle must stay within this area"; with inclusion groups
(param2) MAVLink says the vehicle "must be inside ALL inclusion zones in a
single group" and "inside at least one group". So a point must lie inside every
inclusion zone of at least one group (one group, 0, when param2 is unused) and
outside every exclusion zone.
Legs are sampled every 10 m so a leg that cuts through an exclusion zone or
across a concave inclusion boundary is found too.
"""

from __future__ import annotations

import math

import numpy as np

from ..mavlink import mavlink
from ..mission import Mission
from .findings import Finding, error, warning
from .flyability import flown_chains

M = mavlink
POLY_IN = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
POLY_OUT = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CIRC_IN = M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
CIRC_OUT = M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION


def fence_zones(mission: Mission) -> tuple[list[dict], list[Finding]]:
    """Zones: dicts with kind "polygon"/"circle", inclusion bool, group, and geodetic geometry."""
    zones: list[dict] = []
    f: list[Finding] = []
    items = list(mission.fence)
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in (POLY_IN, POLY_OUT):
            n = int(it.param1) if math.isfinite(it.param1) and it.param1 >= 1 else 0
            run = items[i:i + n] if n else []
            if run and len(run) == n and not all(_in_range(r) for r in run):
                f.append(error(it.seq, "fence-polygon", f"fence polygon starting at fence item {it.seq} has a "
                                                        f"vertex outside latitude/longitude range"))
                i += n
                continue
            if n < 3 or len(run) < n or any(r.command != it.command for r in run):
                f.append(error(it.seq, "fence-polygon", f"fence polygon starting at fence item {it.seq} declares "
                                                        f"{it.param1:g} vertices; needs >= 3 consecutive vertices"))
                i += 1
                continue
            zones.append({"kind": "polygon", "inclusion": it.command == POLY_IN,
                          "group": int(it.param2) if it.command == POLY_IN and math.isfinite(it.param2) else 0,
                          "lat": np.array([r.lat_deg for r in run]), "lon": np.array([r.lon_deg for r in run]),
                          "seq": it.seq})
            i += n
        elif it.command in (CIRC_IN, CIRC_OUT):
            if not _in_range(it):
                f.append(error(it.seq, "fence-circle", f"fence circle (fence item {it.seq}) centre outside "
                                                       f"latitude/longitude range"))
            elif not (math.isfinite(it.param1) and it.param1 > 0):
                f.append(error(it.seq, "fence-circle", f"fence circle (fence item {it.seq}) radius {it.param1:g}"))
            else:
                zones.append({"kind": "circle", "inclusion": it.command == CIRC_IN,
                              "group": int(it.param2) if it.command == CIRC_IN and math.isfinite(it.param2) else 0,
                              "lat": it.lat_deg, "lon": it.lon_deg, "radius": float(it.param1), "seq": it.seq})
            i += 1
        else:
            i += 1
    return zones, f


def _in_range(it) -> bool:
    return abs(it.x) <= 900_000_000 and abs(it.y) <= 1_800_000_000


def _inside_polygon(x, y, px, py) -> np.ndarray:
    """Even-odd rule, vectorised over points (x, y)."""
    inside = np.zeros(np.shape(x), dtype=bool)
    n = len(px)
    for k in range(n):
        x0, y0, x1, y1 = px[k], py[k], px[(k + 1) % n], py[(k + 1) % n]
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xc)
    return inside


def check_geofence(mission: Mission, step_m: float = 10.0) -> list[Finding]:
    """Findings ``outside-fence`` (a waypoint) and ``leg-crosses-fence`` (a leg between two inside waypoints)."""
    zones, f = fence_zones(mission)
    if not zones:
        return f
    from ..geo import LocalFrame
    chains = flown_chains(mission)
    pts_items = [it for c in chains for it in c]
    if not pts_items:
        return f
    lat_all = [it.lat_deg for it in pts_items]
    lon_all = [it.lon_deg for it in pts_items]
    for z in zones:
        lat_all.extend(np.atleast_1d(z["lat"]).tolist())
        lon_all.extend(np.atleast_1d(z["lon"]).tolist())
    frame = LocalFrame.centred_on(np.array(lat_all), np.array(lon_all))
    geo = []
    for z in zones:
        zx, zy = frame.to_local(np.atleast_1d(z["lat"]), np.atleast_1d(z["lon"]))
        geo.append((z, np.atleast_1d(zx), np.atleast_1d(zy)))

    def violations(x, y):
        """Per point: the first zone violated (its description) or None."""
        x, y = np.atleast_1d(x), np.atleast_1d(y)
        bad = np.full(x.shape, None, dtype=object)
        groups: dict[int, np.ndarray] = {}
        group_desc: dict[int, str] = {}
        for z, zx, zy in geo:
            if z["kind"] == "polygon":
                ins = _inside_polygon(x, y, zx, zy)
                desc = f"{'inclusion' if z['inclusion'] else 'exclusion'} polygon (fence item {z['seq']})"
            else:
                ins = np.hypot(x - zx[0], y - zy[0]) <= z["radius"]
                desc = (f"{'inclusion' if z['inclusion'] else 'exclusion'} circle of {z['radius']:.0f} m "
                        f"(fence item {z['seq']})")
            if z["inclusion"]:
                g = z["group"]
                if g not in groups:
                    groups[g] = ins.copy()
                    group_desc[g] = np.where(ins, None, desc).astype(object)
                else:
                    group_desc[g] = np.where(~ins & (group_desc[g] == None), desc, group_desc[g])  # noqa: E711
                    groups[g] &= ins
            else:
                bad = np.where(ins & (bad == None), "inside the " + desc, bad)  # noqa: E711
        if groups:
            inside_some_group = np.zeros(x.shape, dtype=bool)
            for ins in groups.values():
                inside_some_group |= ins
            first = group_desc[min(groups)]
            why = np.array([("outside the " + d) if d is not None else "outside every inclusion group"
                            for d in first], dtype=object)
            bad = np.where(~inside_some_group & (bad == None), why, bad)  # noqa: E711
        return bad

    for chain in chains:
        xy = np.array([frame.to_local(it.lat_deg, it.lon_deg) for it in chain], dtype=float).reshape(-1, 2)
        v = violations(xy[:, 0], xy[:, 1])
        for it, why in zip(chain, v):
            if why is not None:
                f.append(error(it.seq, "outside-fence", f"waypoint is {why}"))
        for j in range(len(chain) - 1):
            if v[j] is not None or v[j + 1] is not None:
                continue
            d = float(np.hypot(*(xy[j + 1] - xy[j])))
            n = int(d // step_m)
            if n < 1:
                continue
            s = np.linspace(0.0, 1.0, n + 2)[1:-1]
            px = xy[j, 0] + s * (xy[j + 1, 0] - xy[j, 0])
            py = xy[j, 1] + s * (xy[j + 1, 1] - xy[j, 1])
            vv = violations(px, py)
            hit = next((w for w in vv if w is not None), None)
            if hit is not None:
                f.append(warning(chain[j + 1].seq, "leg-crosses-fence",
                                 f"the leg from item {chain[j].seq} passes {hit}"))
    return f


__all__ = ["check_geofence", "fence_zones"]
