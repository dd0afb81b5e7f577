"""Local projection: geodetic (WGS84) latitude/longitude <-> a local plane in metres.

``LocalFrame`` is an azimuthal-equidistant projection on the WGS84 ellipsoid
centred on an origin (by default the targets' centroid): x east, y north,
metres. Distances from the origin are exact; between two points of a mission
20 km wide the planar distance is within ~1e-6 relative of the geodesic one.
Missions across the antimeridian or near a pole work because the projection is
centred on the mission, not on a fixed meridian. Altitudes pass through unchanged.

Headings in the plane are radians counter-clockwise from +x (east);
``compass_deg_to_heading_rad`` / ``heading_rad_to_compass_deg`` convert to and
from compass degrees (0 = north, clockwise) at the edges (CLI, files).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pyproj import CRS, Transformer

__all__ = ["LocalFrame", "geodesic_centroid", "compass_deg_to_heading_rad",
           "heading_rad_to_compass_deg"]


def _check_latlon(lat, lon) -> tuple[np.ndarray, np.ndarray]:
    la = np.asarray(lat, dtype=float)
    lo = np.asarray(lon, dtype=float)
    try:
        la, lo = np.broadcast_arrays(la, lo)
    except ValueError:
        raise ValueError(f"latitude shape {la.shape} and longitude shape {lo.shape} do not match") from None
    bad = ~(np.isfinite(la) & np.isfinite(lo) & (np.abs(la) <= 90.0) & (np.abs(lo) <= 180.0))
    if bad.any():
        i = int(np.flatnonzero(bad.reshape(-1))[0])
        a, o = float(la.reshape(-1)[i]), float(lo.reshape(-1)[i])
        where = f"point {i}" if la.ndim else "point"
        if not (math.isfinite(a) and math.isfinite(o)):
            why = "is not finite"
        elif abs(a) > 90.0:
            why = "has latitude outside [-90, 90]"
        else:
            why = "has longitude outside [-180, 180]"
        raise ValueError(f"{where} (lat {a}, lon {o}) {why}")
    return la, lo


def geodesic_centroid(lat_deg, lon_deg) -> tuple[float, float]:
    """Centre (lat, lon) in degrees of points on the ellipsoid: the normalised mean of
    their unit normal (n-)vectors. Well defined across the antimeridian and at the
    poles; ValueError if the points have no centre (e.g. spread evenly round the globe).
    """
    la, lo = _check_latlon(lat_deg, lon_deg)
    if la.size == 0:
        raise ValueError("no points to centre on")
    phi = np.radians(la.reshape(-1))
    lam = np.radians(lo.reshape(-1))
    v = np.array([np.mean(np.cos(phi) * np.cos(lam)), np.mean(np.cos(phi) * np.sin(lam)),
                  np.mean(np.sin(phi))])
    norm = float(np.linalg.norm(v))
    if norm < 1e-9:
        raise ValueError("the points have no geodesic centre (they surround the globe)")
    v /= norm
    lat = math.degrees(math.atan2(v[2], math.hypot(v[0], v[1])))
    lon = math.degrees(math.atan2(v[1], v[0])) if math.hypot(v[0], v[1]) > 1e-15 else 0.0
    return lat, lon


@dataclass(frozen=True)
class LocalFrame:
    """Azimuthal-equidistant WGS84 frame centred on (origin_lat_deg, origin_lon_deg)."""

    origin_lat_deg: float
    origin_lon_deg: float
    _fwd: Transformer = field(init=False, repr=False, compare=False)
    _inv: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        la, lo = _check_latlon(self.origin_lat_deg, self.origin_lon_deg)
        object.__setattr__(self, "origin_lat_deg", float(la))
        object.__setattr__(self, "origin_lon_deg", float(lo))
        crs = CRS.from_proj4(f"+proj=aeqd +lat_0={float(la)!r} +lon_0={float(lo)!r} "
                             "+x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs")
        geo = CRS.from_proj4("+proj=longlat +ellps=WGS84 +no_defs")
        object.__setattr__(self, "_fwd", Transformer.from_crs(geo, crs, always_xy=True))
        object.__setattr__(self, "_inv", Transformer.from_crs(crs, geo, always_xy=True))

    @classmethod
    def centred_on(cls, lat_deg, lon_deg) -> "LocalFrame":
        """The frame centred on the geodesic centroid of the given points."""
        return cls(*geodesic_centroid(lat_deg, lon_deg))

    def to_local(self, lat_deg, lon_deg, alt_m=None):
        """(x_east_m, y_north_m) arrays of the points' shape; with ``alt_m`` also
        returns the altitudes unchanged as a third element."""
        la, lo = _check_latlon(lat_deg, lon_deg)
        x, y = self._fwd.transform(lo, la, errcheck=True)
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if alt_m is None:
            return x, y
        return x, y, np.asarray(alt_m, dtype=float)

    def to_geodetic(self, x_m, y_m, alt_m=None):
        """(lat_deg, lon_deg) of local points (longitudes in [-180, 180]); with
        ``alt_m`` also returns the altitudes unchanged."""
        x = np.asarray(x_m, dtype=float)
        y = np.asarray(y_m, dtype=float)
        try:
            x, y = np.broadcast_arrays(x, y)
        except ValueError:
            raise ValueError(f"x shape {x.shape} and y shape {y.shape} do not match") from None
        bad = ~(np.isfinite(x) & np.isfinite(y))
        if bad.any():
            i = int(np.flatnonzero(bad.reshape(-1))[0])
            where = f"point {i}" if x.ndim else "point"
            raise ValueError(f"{where} (x {float(x.reshape(-1)[i])}, y {float(y.reshape(-1)[i])}) is not finite")
        lon, lat = self._inv.transform(x, y, errcheck=True)
        lat = np.asarray(lat, dtype=float)
        lon = np.asarray(lon, dtype=float)
        lon = np.where(lon > 180.0, lon - 360.0, np.where(lon < -180.0, lon + 360.0, lon))
        if alt_m is None:
            return lat, lon
        return lat, lon, np.asarray(alt_m, dtype=float)


def compass_deg_to_heading_rad(compass_deg):
    """Compass degrees (0 = north, clockwise) -> radians CCW from east, in (-pi, pi]."""
    h = np.radians(90.0 - np.asarray(compass_deg, dtype=float))
    return np.pi - np.mod(np.pi - h, 2.0 * np.pi)


def heading_rad_to_compass_deg(heading_rad):
    """Radians CCW from east -> compass degrees in [0, 360) (0 = north, clockwise)."""
    c = np.mod(90.0 - np.degrees(np.asarray(heading_rad, dtype=float)), 360.0)
    return np.where(c >= 360.0, 0.0, c)
