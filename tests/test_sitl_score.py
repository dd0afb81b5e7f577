"""`sitl score` on real recorded ArduPlane SITL flights, against the figures their
recording notes state (tests/fixtures/sitl/RECORDING.md, flights/RECORDING.md; written
when the flights were recorded, not by this code), plus
the geometry checked against brute force."""

from __future__ import annotations

import itertools
import json
import math
import re

import numpy as np
import pytest
from pyproj import Geod

from conftest import FIXTURES
from uavmission.cli import main
from uavmission.errors import InputError
from uavmission.sitl.flightlog import read_flight_log
from uavmission.sitl.inputs import load_planned_path, load_targets
from uavmission.sitl.score import fit_circle, match_in_order, score_log

SITL = FIXTURES / "sitl"
FLIGHTS = SITL / "flights"
GEOD = Geod(ellps="WGS84")

# tests/fixtures/sitl/flights/RECORDING.md, the table, column for column:
# miss mean, miss max, flown, planned, max deviation, T1->T10 seconds
TABLE = {
    "naive": (9.8, 15.4, 3562, 3465, 74.8, 152.7),
    "dubins_r080_acc0": (25.2, 41.8, 4349, 3745, 42.7, 186.9),
    "dubins_r080_acc80": (2.6, 4.2, 3780, 3745, 17.6, 162.4),
    "dubins_r023_acc40": (2.9, 5.6, 3685, 3527, 54.5, 158.2),
}
RATIO = {"dubins_r080_acc0": 1.161, "dubins_r080_acc80": 1.010, "dubins_r023_acc40": 1.045}


@pytest.fixture(scope="module")
def auto():
    log = read_flight_log(SITL / "auto_flight.tlog")
    return log, score_log(log)


@pytest.fixture(scope="module")
def flights():
    out = {}
    for name in TABLE:
        log = read_flight_log(FLIGHTS / f"{name}.tlog")
        t = load_targets(FLIGHTS / f"{name}.mission.json")
        plan = load_planned_path(FLIGHTS / f"{name}.mission.json")
        out[name] = (log, score_log(log, t.lat_deg, t.lon_deg, t.names, plan=plan))
    return out


# ----------------------------------------------------------------------------- the flights table
@pytest.mark.parametrize("name", list(TABLE))
def test_flights_table_reproduced_to_half_a_metre(flights, name):
    miss_mean, miss_max, flown, planned, dev, secs = TABLE[name]
    sc = flights[name][1]
    assert [t.name for t in sc.targets] == [f"T{i}" for i in range(1, 11)]
    assert sc.miss_mean_m == pytest.approx(miss_mean, abs=0.5)
    assert sc.miss_max_m == pytest.approx(miss_max, abs=0.5)
    assert sc.flown_m == pytest.approx(flown, abs=0.5 + 0.5)   # table gives whole metres
    assert sc.planned_m == pytest.approx(planned, abs=0.5 + 0.5)
    assert sc.deviation_max_m == pytest.approx(dev, abs=0.5)
    assert sc.duration_s == pytest.approx(secs, abs=0.1)
    if name in RATIO:
        assert sc.length_ratio == pytest.approx(RATIO[name], abs=0.0015)
    assert sum(leg.flown_m for leg in sc.legs) == pytest.approx(sc.flown_m, abs=1e-6)
    assert sum(leg.time_s for leg in sc.legs) == pytest.approx(sc.duration_s, abs=1e-6)


@pytest.mark.parametrize("name", ["naive", "dubins_r080_acc80"])
def test_the_largest_deviation_is_placed_on_its_leg(flights, name):
    """The leg and the distance into it of the largest deviation, against a brute-force scan of
    every position sample between T1 and T10 (pyproj's own azimuthal projection, point-to-segment
    distances to the straight legs or the planned polyline)."""
    from pyproj import Proj
    log, _ = flights[name]
    t = load_targets(FLIGHTS / "targets.csv")
    plan = load_planned_path(FLIGHTS / f"{name}.mission.json") if name != "naive" else None
    sc = score_log(log, t.lat_deg, t.lon_deg, t.names, plan=plan)
    proj = Proj(proj="aeqd", lat_0=float(np.mean(t.lat_deg)), lon_0=float(np.mean(t.lon_deg)), ellps="WGS84")
    poly = np.column_stack(proj(*(plan.lon_deg, plan.lat_deg) if plan else (t.lon_deg, t.lat_deg)))
    inside = (log.t_s >= sc.targets[0].t_s) & (log.t_s <= sc.targets[-1].t_s)
    pts = np.column_stack(proj(log.lon_deg[inside], log.lat_deg[inside]))
    a, b = poly[:-1], poly[1:]
    ab = b - a
    u = np.clip(np.einsum("pkj,kj->pk", pts[:, None, :] - a, ab) / np.einsum("kj,kj->k", ab, ab), 0.0, 1.0)
    d = np.hypot(*(pts[:, None, :] - (a + u[..., None] * ab)).transpose(2, 0, 1)).min(axis=1)
    k = int(np.argmax(d))
    assert sc.deviation_max_m == pytest.approx(d[k], abs=0.5)
    t_worst = log.t_s[inside][k]
    leg = sc.deviation_max_leg
    assert sc.targets[leg - 1].t_s <= t_worst + 0.5 and t_worst - 0.5 <= sc.targets[leg].t_s
    # flown from the leg's first target to the worst sample: the samples' steps summed
    after = (log.t_s[inside] >= sc.targets[leg - 1].t_s) & (log.t_s[inside] <= t_worst)
    flown = float(np.hypot(*np.diff(pts[after], axis=0).T).sum()) if after.sum() > 1 else 0.0
    assert sc.deviation_max_into_leg_m == pytest.approx(flown, abs=5.0)
    from uavmission.sitl.report import format_score
    a_name, b_name = t.names[leg - 1], t.names[leg]
    assert f"({'on ' + a_name + '->' + b_name}, {sc.deviation_max_into_leg_m:.0f} m past {a_name})" \
        in format_score(sc)


def test_naive_planned_is_straight_legs_without_plan(flights):
    """The naive row is measured 'from the straight legs': with no --plan the score uses them."""
    log, _ = flights["naive"]
    t = load_targets(FLIGHTS / "targets.csv")
    sc = score_log(log, t.lat_deg, t.lon_deg, t.names)
    assert sc.planned_source.startswith("straight legs")
    # the legs' length straight from pyproj.Geod (independent of our frame)
    geo = sum(GEOD.inv(t.lon_deg[i], t.lat_deg[i], t.lon_deg[i + 1], t.lat_deg[i + 1])[2] for i in range(9))
    assert sc.planned_m == pytest.approx(geo, abs=0.05)
    assert sc.planned_m == pytest.approx(3465, abs=1.0)
    assert sc.deviation_max_m == pytest.approx(74.8, abs=0.5)


def test_dubins_acc80_flies_the_plan_better_than_acc0(flights):
    """The README's finding, from our numbers: param2 = rho follows the plan, param2 = 0 runs wide."""
    acc0, acc80 = flights["dubins_r080_acc0"][1], flights["dubins_r080_acc80"][1]
    assert acc80.miss_max_m < 5 < acc0.miss_max_m
    assert acc80.length_ratio < 1.02 < 1.12 < acc0.length_ratio


# ----------------------------------------------------------------------------- auto_flight.tlog
def test_auto_flight_log_contents(auto):
    log, _ = auto
    # tests/fixtures/sitl/RECORDING.md: 7526 GLOBAL_POSITION_INT, 6 MISSION_ITEM_REACHED
    assert len(log) == 7526
    assert len(log.item_reached) == 6
    assert [it.command for it in log.mission] == [16, 22, 16, 16, 16, 16, 16, 17]
    assert log.mission[0].z == pytest.approx(488.1, abs=0.05)     # Plane's own home as item 0
    assert log.home[:2] == pytest.approx((47.397742, 8.545594), abs=1e-6)


def test_auto_flight_closest_approach_interpolated_not_nearest_sample(auto):
    log, sc = auto
    by = {t.name: t for t in sc.targets}
    # the README's 1.9 m / 1.8 m are the nearest position *samples* (5 Hz, ~4.6 m apart) ...
    assert by["WP3"].nearest_sample_m == pytest.approx(1.9, abs=0.05)
    assert by["WP4"].nearest_sample_m == pytest.approx(1.8, abs=0.05)
    # ... the track between the samples passes closer; check against an independent
    # brute force: geodesic distances (pyproj.Geod) to a dense linear resampling of the samples
    for name in ("WP2", "WP3", "WP4", "WP5", "WP6"):
        t = by[name]
        assert t.miss_m <= t.nearest_sample_m + 1e-9
        i = int(np.argmin(np.abs(log.t_s - t.t_s)))
        lo, hi = max(i - 30, 0), min(i + 30, len(log) - 1)
        u = np.linspace(0, 1, 400)[:-1]
        lat = (log.lat_deg[lo:hi, None] + u * (log.lat_deg[lo + 1:hi + 1, None] - log.lat_deg[lo:hi, None])).ravel()
        lon = (log.lon_deg[lo:hi, None] + u * (log.lon_deg[lo + 1:hi + 1, None] - log.lon_deg[lo:hi, None])).ravel()
        d = GEOD.inv(np.full(lat.shape, t.lon_deg), np.full(lat.shape, t.lat_deg), lon, lat)[2]
        assert t.miss_m == pytest.approx(d.min(), abs=0.03), name
    assert by["WP3"].miss_m < 0.5 and by["WP4"].miss_m < 0.5   # flew over them
    # the default waypoints (param2 = 0) were cut by ~15 m
    assert 13 < by["WP2"].miss_m < 17 and 13 < by["WP5"].miss_m < 17


def test_auto_flight_turn_early_distances(auto):
    log, sc = auto
    sw = {w.seq: w for w in sc.waypoints}
    assert sorted(sw) == [2, 3, 4, 5, 6]
    assert all(w.event == "MISSION_ITEM_REACHED" for w in sw.values())
    # README: default waypoint switched about 53 m before it, param2 = 10 12 m before,
    # param3 = 100 (pass-by) 100 m beyond -- as the last position sample before the event shows
    assert sw[2].last_sample_dist_m == pytest.approx(53, abs=1.0)
    assert sw[3].last_sample_dist_m == pytest.approx(12, abs=0.5)
    assert sw[4].last_sample_dist_m == pytest.approx(-100, abs=0.5)
    assert (sw[3].acceptance_m, sw[4].pass_by_m) == (10, 100)
    # interpolated at the event itself it agrees with what ArduPlane said at that moment
    # ("Reached waypoint #n dist Xm", whole metres, truncated)
    for seq in (2, 3, 5):
        assert sw[seq].autopilot_reported_m is not None
        assert 0 <= sw[seq].switch_dist_m - sw[seq].autopilot_reported_m < 1.0
    # early by about WP_RADIUS (50 m) at the default waypoints, ~90 degree turns
    for seq in (2, 5):
        assert 45 < sw[seq].switch_dist_m < 56 and 85 < sw[seq].turn_deg < 100
    assert sw[4].switch_dist_m < -95 and sw[6].switch_dist_m < -45   # pass-by 100 m / 50 m
    assert sw[3].closest_m < 0.5 and sw[4].closest_m < 0.5


def test_auto_flight_loiter_radius(auto):
    _, sc = auto
    assert len(sc.loiters) == 1
    lo = sc.loiters[0]
    assert lo.seq == 7 and lo.command == "MAV_CMD_NAV_LOITER_UNLIM"
    assert lo.commanded_radius_m == 120 and lo.commanded_direction == "CCW"
    # README: counter-clockwise at a steady 134.7 +- 0.3 m radius at 23.2 m/s
    assert lo.direction == "CCW"
    assert lo.radius_m == pytest.approx(134.7, abs=0.3)
    assert lo.radius_std_m <= 0.3
    assert lo.ground_speed_mps == pytest.approx(23.2, abs=0.1)
    assert lo.centre_offset_m < 1.0 and lo.revolutions > 30


# ----------------------------------------------------------------------------- geometry vs brute force
def test_fit_circle_recovers_known_circle():
    rng = np.random.default_rng(7)
    a = rng.uniform(0, 1.5 * np.pi, 400)  # three quarters of the circle, noisy radius
    r = 134.7 + rng.normal(0, 0.5, a.size)
    cx, cy, rr = fit_circle(250 + r * np.cos(a), -40 + r * np.sin(a))
    assert (cx, cy, rr) == pytest.approx((250, -40, 134.7), abs=0.15)


def _brute_seg_dist(p, a, b, k=2001):
    u = np.linspace(0, 1, k)
    q = a + u[:, None] * (b - a)
    return np.hypot(*(q - p).T).min()


def test_match_in_order_against_brute_force():
    rng = np.random.default_rng(11)
    for trial in range(25):
        poly = np.cumsum(rng.normal(0, 30, (7, 2)), axis=0)
        pts = rng.normal(0, 40, (3, 2)) + poly.mean(axis=0)
        m = match_in_order(pts, poly)
        dist = np.array([[_brute_seg_dist(p, poly[j], poly[j + 1]) for j in range(len(poly) - 1)] for p in pts])
        best = min(sum(dist[i, js[i]] for i in range(3))
                   for js in itertools.product(range(len(poly) - 1), repeat=3) if list(js) == sorted(js))
        # sampled segments can only over-estimate a distance (by < 0.01 m at this density)
        assert best - 0.01 <= m.distance_m.sum() <= best + 1e-9
        assert np.all(np.diff(m.segment) >= 0)
        for i in range(3):
            assert dist[i, m.segment[i]] - 0.01 <= m.distance_m[i] <= dist[i, m.segment[i]] + 1e-9


def test_ordering_keeps_a_revisited_point_in_sequence():
    """A track that starts on top of the last target (home) must not match it there."""
    track = np.array([[0, 0], [0, 100], [100, 100], [100, 0], [1, 1]], dtype=float)
    pts = np.array([[0, 100], [100, 100], [100, 0], [0, 0]], dtype=float)
    m = match_in_order(pts, track)
    assert list(m.segment) == [0, 1, 2, 3]
    assert m.distance_m[-1] == pytest.approx(math.sqrt(2), abs=1e-9)


# ----------------------------------------------------------------------------- the command
def test_cli_score_json_and_plot(tmp_path, capsys):
    plot = tmp_path / "acc80.png"
    rc = main(["sitl", "score", str(FLIGHTS / "dubins_r080_acc80.tlog"),
               "--targets", str(FLIGHTS / "dubins_r080_acc80.mission.json"),
               "--plan", str(FLIGHTS / "dubins_r080_acc80.mission.json"), "--json", "--plot", str(plot)])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["targets"]) == 10
    assert doc["miss_max_m"] == pytest.approx(4.2, abs=0.5)
    assert doc["deviation_max_m"] == pytest.approx(17.6, abs=0.5)
    assert {"name", "miss_m", "t_s", "nearest_sample_m"} <= set(doc["targets"][0])
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_score_text_report_on_auto_flight(capsys):
    rc = main(["sitl", "score", str(SITL / "auto_flight.tlog")])
    out = capsys.readouterr().out
    assert rc == 0
    assert re.search(r"loiter item 7 \(LOITER_UNLIM\): flew CCW r = 134\.\d", out)
    assert "waypoint switches" in out


@pytest.mark.parametrize("bad", ["missing", "empty", "noise", "text"])
def test_cli_score_bad_log_is_one_line_exit_2(tmp_path, capsys, bad):
    p = tmp_path / "bad.tlog"
    if bad == "empty":
        p.write_bytes(b"")
    elif bad == "noise":
        p.write_bytes(np.random.default_rng(3).bytes(5000))
    elif bad == "text":
        p.write_text("QGC WPL 110\n")
    rc = main(["sitl", "score", str(p)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and str(p) in err and "Traceback" not in err


def test_cli_score_bad_targets_and_plan(tmp_path, capsys):
    bad = tmp_path / "plan.json"
    bad.write_text('{"type": "FeatureCollection", "features": []}')
    rc = main(["sitl", "score", str(SITL / "auto_flight.tlog"), "--plan", str(bad)])
    err = capsys.readouterr().err
    assert rc == 2 and "LineString" in err and err.count("\n") == 1
    broken = tmp_path / "t.json"
    broken.write_text('{"items": [], "plan": {}}')
    rc = main(["sitl", "score", str(SITL / "auto_flight.tlog"), "--targets", str(broken)])
    err = capsys.readouterr().err
    assert rc == 2 and str(broken) in err and err.count("\n") == 1


def test_flight_log_without_positions_is_refused(tmp_path):
    from uavmission.mavlink import mavlink
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    hb = mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 3).pack(mav)
    p = tmp_path / "hb.tlog"
    p.write_bytes((1_700_000_000_000_000).to_bytes(8, "big") + bytes(hb))
    with pytest.raises(InputError, match="no GLOBAL_POSITION_INT"):
        read_flight_log(p)


def test_flight_log_framing_v1_v2_signed_and_garbage(tmp_path):
    """Frames packed by pymavlink itself: MAVLink 1, MAVLink 2, signed MAVLink 2, noise between."""
    from pymavlink.dialects.v10 import ardupilotmega as v1
    from uavmission.mavlink import mavlink
    ts = 1_700_000_000_000_000
    rec = bytearray()

    def add(frame, k):
        rec.extend((ts + k * 100_000).to_bytes(8, "big") + bytes(frame))

    m1 = v1.MAVLink(None, srcSystem=1, srcComponent=1)
    add(m1.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 3).pack(m1), 0)
    m2 = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    signer = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    signer.signing.secret_key = bytes(range(32))
    signer.signing.link_id = 1
    signer.signing.sign_outgoing = True
    signer.signing.timestamp = 1
    for k in range(6):
        enc = signer if k % 2 else m2
        msg = mavlink.MAVLink_global_position_int_message(1000 * (k + 1), 473977420 + 1000 * k, 85455940, 0, 0,
                                                          0, 0, 0, 0)
        add(msg.pack(enc), k + 1)
        if k == 2:
            rec.extend(b"\x00\x01garbage\xfd\x02")   # not a record: the reader resynchronises
    p = tmp_path / "mixed.tlog"
    p.write_bytes(bytes(rec))
    log = read_flight_log(p)
    assert log.sysid == 1 and log.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert list(log.t_s) == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert list(np.round(log.lat_deg * 1e7).astype(int)) == [473977420 + 1000 * k for k in range(6)]


def test_public_log_with_an_incomplete_mission_transfer():
    """ArduPilot quadplane SITL (UAVLogViewer's vtol.tlog): its README says MISSION_COUNT 14 but only
    items 0-4 in the log (0-2 as MISSION_ITEM_INT, 3-4 as legacy MISSION_ITEM)."""
    log = read_flight_log(SITL / "uavlogviewer_vtol.tlog")
    assert [it.seq for it in log.mission] == [0, 1, 2, 3, 4]
    assert "5 of 14 items seen" in log.mission_note
    assert log.autopilot == 3 and len(log) > 100
    sc = score_log(log)
    assert any("5 of 14" in n for n in sc.notes)


def test_flight_log_reader_never_crashes_on_damaged_logs(tmp_path):
    """Cuts, flipped bytes and noise in a real log: a FlightLog or an InputError, nothing else."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
    real = (FLIGHTS / "naive.tlog").read_bytes()[:60_000]

    @settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(cut=st.integers(0, len(real)), flips=st.lists(st.tuples(st.integers(0, len(real) - 1),
                                                                   st.integers(0, 255)), max_size=40),
           noise=st.binary(max_size=300), at=st.integers(0, len(real)))
    def check(cut, flips, noise, at):
        data = bytearray(real[:cut])
        for i, b in flips:
            if i < len(data):
                data[i] = b
        data[min(at, len(data)):min(at, len(data))] = noise
        p = tmp_path / "damaged.tlog"
        p.write_bytes(bytes(data))
        try:
            log = read_flight_log(p)
        except InputError as exc:
            assert str(p) in str(exc)
            return
        assert len(log) >= 1 and np.all(np.diff(log.t_s) > 0)
        assert np.all(np.abs(log.lat_deg) <= 90) and np.all(np.abs(log.lon_deg) <= 180)

    check()
