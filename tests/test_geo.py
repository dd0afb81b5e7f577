"""uavmission.geo.LocalFrame against pyproj.Geod (geodesics on WGS84)."""

from __future__ import annotations

import numpy as np
import pytest
from pyproj import Geod

from uavmission.geo import (
    LocalFrame, compass_deg_to_heading_rad, geodesic_centroid, heading_rad_to_compass_deg,
)

GEOD = Geod(ellps="WGS84")

# (name, centre lat, centre lon)
MISSIONS = [
    ("zurich", 47.3977, 8.5456),
    ("equator", 0.0, 0.0),
    ("antimeridian", -16.8, 179.97),
    ("antimeridian-north", 65.0, -179.99),
    ("near-north-pole", 89.85, 40.0),
    ("near-south-pole", -89.9, -120.0),
    ("south", -45.9, 170.5),
]


def mission_points(lat0, lon0, n=120, half_width_m=10_000.0, seed=0):
    """n points within a 20 km-wide disc around (lat0, lon0), via geodesic forward steps."""
    rng = np.random.default_rng(seed)
    az = rng.uniform(-180, 180, n)
    r = half_width_m * np.sqrt(rng.uniform(0, 1, n))
    r[:4] = half_width_m  # rim points: the widest pairs
    az[:4] = [0, 90, 180, 270]
    lon, lat, _ = GEOD.fwd(np.full(n, lon0), np.full(n, lat0), az, r)
    return lat, lon


@pytest.mark.parametrize("name,lat0,lon0", MISSIONS)
def test_round_trip_and_planar_distances(name, lat0, lon0):
    lat, lon = mission_points(lat0, lon0)
    frame = LocalFrame.centred_on(lat, lon)
    x, y = frame.to_local(lat, lon)
    assert np.all(np.hypot(x, y) < 10_500)
    lat2, lon2 = frame.to_geodetic(x, y)
    _, _, back = GEOD.inv(lon2, lat2, lon, lat)
    assert np.max(back) <= 1e-6
    assert np.all(np.abs(lon2) <= 180) and np.all(np.abs(lat2) <= 90)
    i, j = np.triu_indices(len(lat), 1)
    _, _, geodesic = GEOD.inv(lon[i], lat[i], lon[j], lat[j])
    planar = np.hypot(x[i] - x[j], y[i] - y[j])
    far = geodesic > 100.0
    assert np.max(np.abs(planar[far] - geodesic[far]) / geodesic[far]) <= 1e-5
    assert np.max(np.abs(planar - geodesic)) <= 0.2  # metres, over <= 20 km


@pytest.mark.parametrize("name,lat0,lon0", MISSIONS)
def test_axes_point_east_and_north(name, lat0, lon0):
    frame = LocalFrame(lat0, lon0)
    assert np.allclose(frame.to_local(lat0, lon0), (0.0, 0.0), atol=1e-9)
    # 1 km along the geodesic at azimuth 0 (north) and 90 (east) from the origin
    lon_n, lat_n, _ = GEOD.fwd(lon0, lat0, 0.0, 1000.0)
    lon_e, lat_e, _ = GEOD.fwd(lon0, lat0, 90.0, 1000.0)
    assert np.allclose(frame.to_local(lat_n, lon_n), (0.0, 1000.0), atol=1e-6)
    assert np.allclose(frame.to_local(lat_e, lon_e), (1000.0, 0.0), atol=1e-6)


def test_centroid_across_the_antimeridian():
    lat = np.array([10.0, 10.0, 10.2, 10.2])
    lon = np.array([179.9, -179.9, 179.95, -179.95])
    clat, clon = geodesic_centroid(lat, lon)
    assert abs(abs(clon) - 180.0) < 1e-9  # symmetric about the antimeridian
    assert abs(clat - 10.1) < 0.01
    frame = LocalFrame.centred_on(lat, lon)
    x, y = frame.to_local(lat, lon)
    assert np.all(np.abs(x) < 15_000) and np.all(np.abs(y) < 25_000)
    # the two points at 10 N are 0.2 deg of longitude apart, ~21.9 km, not ~40000 km
    _, _, d = GEOD.inv(lon[0], lat[0], lon[1], lat[1])
    assert abs(np.hypot(x[0] - x[1], y[0] - y[1]) - d) < 1e-5 * d


def test_centroid_at_a_pole():
    lat = np.array([89.95, 89.95, 89.95])
    lon = np.array([0.0, 120.0, -120.0])
    clat, _ = geodesic_centroid(lat, lon)
    assert clat > 89.999
    frame = LocalFrame.centred_on(lat, lon)
    x, y = frame.to_local(lat, lon)
    r = np.hypot(x, y)
    assert np.allclose(r, r[0], rtol=1e-6)  # symmetric about the pole


def test_centroid_needs_a_centre():
    with pytest.raises(ValueError, match="centre"):
        geodesic_centroid([0.0, 0.0], [0.0, 180.0])
    with pytest.raises(ValueError, match="no points"):
        geodesic_centroid([], [])


def test_vectorised_shapes_and_altitude_passthrough():
    frame = LocalFrame(47.0, 8.0)
    lat = np.full((2, 3), 47.01)
    lon = np.linspace(7.99, 8.01, 6).reshape(2, 3)
    x, y, alt = frame.to_local(lat, lon, alt_m=[[1, 2, 3], [4, 5, 6]])
    assert x.shape == y.shape == (2, 3)
    assert np.array_equal(alt, [[1, 2, 3], [4, 5, 6]])
    la, lo, alt2 = frame.to_geodetic(x, y, alt_m=alt)
    assert np.allclose(la, lat, atol=1e-12) and np.allclose(lo, lon, atol=1e-12)
    assert np.array_equal(alt2, alt)
    xs, ys = frame.to_local(47.0, 8.0)
    assert np.ndim(xs) == 0


@pytest.mark.parametrize("lat,lon,msg", [
    ([47.0, 91.0], [8.0, 8.0], r"point 1 \(lat 91.0, lon 8.0\) has latitude outside"),
    ([47.0, -90.5], [8.0, 8.0], r"point 1 .* latitude outside"),
    ([47.0, 47.0, 47.0], [8.0, 8.0, 180.5], r"point 2 .* longitude outside \[-180, 180\]"),
    ([47.0, np.nan], [8.0, 8.0], r"point 1 .* not finite"),
    ([np.inf], [8.0], r"point 0 .* not finite"),
    ([47.0], [-np.inf], r"point 0 .* not finite"),
])
def test_bad_coordinates_name_the_point(lat, lon, msg):
    frame = LocalFrame(47.0, 8.0)
    with pytest.raises(ValueError, match=msg):
        frame.to_local(lat, lon)
    with pytest.raises(ValueError, match=msg):
        LocalFrame.centred_on(lat, lon)


def test_bad_origin_and_local_points():
    with pytest.raises(ValueError, match="latitude outside"):
        LocalFrame(95.0, 0.0)
    with pytest.raises(ValueError, match="not finite"):
        LocalFrame(np.nan, 0.0)
    with pytest.raises(ValueError, match=r"point 1 \(x 1.0, y nan\) is not finite"):
        LocalFrame(0.0, 0.0).to_geodetic([0.0, 1.0], [0.0, np.nan])


def test_boundary_longitudes_are_valid():
    frame = LocalFrame(0.0, 179.99)
    x, y = frame.to_local([0.0, 0.0], [180.0, -180.0])
    assert np.allclose(x[0], x[1]) and np.allclose(y, 0.0, atol=1e-6)


def test_compass_conversions():
    comp = np.array([0.0, 90.0, 180.0, 270.0, 45.0, 359.0])
    h = compass_deg_to_heading_rad(comp)
    expected = np.array([np.pi / 2, 0.0, -np.pi / 2, np.pi, np.pi / 4, np.pi / 2 + np.radians(1)])
    assert np.allclose(np.cos(h), np.cos(expected)) and np.allclose(np.sin(h), np.sin(expected))
    assert np.all((h > -np.pi) & (h <= np.pi))
    back = heading_rad_to_compass_deg(h)
    assert np.allclose(back, comp)
    assert np.all((back >= 0) & (back < 360))
    assert heading_rad_to_compass_deg(-1e-18) == 90.0


def test_frames_pickle_and_compare_by_origin():
    import pickle
    frame = LocalFrame(-33.9, 151.2)
    again = pickle.loads(pickle.dumps(frame))
    assert again == frame and hash(again) == hash(frame)
    assert np.allclose(again.to_local(-33.91, 151.21), frame.to_local(-33.91, 151.21), atol=0)
