"""mission.build: item skeleton, firmware hints, end sequences, and fidelity of the written files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pyproj import Geod

from uavmission.dubins import shortest_path
from uavmission.errors import InputError
from uavmission.geo import LocalFrame
from uavmission.mavlink import mavlink as M
from uavmission.mission import Home, MissionOptions, build
from uavmission.plan.tour import Tour
from uavmission.sample import sample_tour
from uavmission.vehicle import VehicleModel

from conftest import FIXTURES

FRAME = LocalFrame(47.40, 8.56)
GEOD = Geod(ellps="WGS84")
HOME = Home(47.397742, 8.545594, 488.0)
PTS = np.array([[0, 0], [400, 0], [420, 420], [0, 300], [250, 620]], dtype=float)
HEAD = np.array([0.0, math.pi / 2, math.pi, -math.pi / 2, 0.3])


def _tour(rho):
    legs = tuple(shortest_path((*PTS[i], HEAD[i]), (*PTS[i + 1], HEAD[i + 1]), rho) for i in range(len(PTS) - 1))
    return Tour(points=PTS, rho=rho, headings=HEAD, legs=legs, method="test")


def _mission(firmware, rho=80.0, tol=1.0, **opts):
    tour = _tour(rho)
    wps = sample_tour(tour, tolerance_m=tol)
    vehicle = VehicleModel.from_options(firmware, radius_m=rho, airspeed_mps=22.0)
    return tour, wps, build(wps, FRAME, vehicle, MissionOptions(**opts))


def _local(items):
    lat = np.array([it.x / 1e7 for it in items])
    lon = np.array([it.y / 1e7 for it in items])
    x, y = FRAME.to_local(lat, lon)
    return np.column_stack([x, y])


def _path_items(mission, wps):
    """The sampled path's NAV_WAYPOINTs (from the first target's item on)."""
    first = mission.meta["first_waypoint_seq"]
    return [it for it in mission.items[first:] if it.command == M.MAV_CMD_NAV_WAYPOINT][:len(wps)]


def test_ardupilot_skeleton():
    tour, wps, m = _mission("ardupilot", home=HOME)
    cmds = [it.command for it in m.items]
    ntr = m.meta["transition_waypoints"]     # the climb-out's turn onto the lead-in, as arcs
    assert ntr > 0
    assert cmds[:3] == [M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_DO_CHANGE_SPEED]
    assert cmds[3:4 + ntr] == [M.MAV_CMD_NAV_WAYPOINT] * (ntr + 1)
    assert cmds[4 + ntr:-1] == [M.MAV_CMD_NAV_WAYPOINT] * len(wps)
    assert cmds[-1] == M.MAV_CMD_NAV_RETURN_TO_LAUNCH
    assert [it.seq for it in m.items] == list(range(len(m.items)))
    home = m.items[0]
    assert home.frame == M.MAV_FRAME_GLOBAL and (home.x, home.y, home.z) == (473977420, 85455940, 488.0)
    # current = 1 on home (item 0), as in ArduPilot's own mission file (autotest MainFlight/ap1.txt,
    # Mission Planner's layout): line 0 "0 1 0 16 ...", every other line current 0
    ap1 = [ln.split("\t") for ln in (FIXTURES / "formats" / "ArduPlane_MainFlight_ap1.txt").read_text().splitlines()[1:]]
    assert [int(f[1]) for f in ap1] == [1] + [0] * (len(ap1) - 1) and (ap1[0][2], ap1[0][3]) == ("0", "16")
    assert [it.current for it in m.items] == [1] + [0] * (len(m.items) - 1)
    tk = m.items[1]
    assert tk.param1 == 15.0 and tk.z == 60.0 and (tk.x, tk.y) == (0, 0)
    assert m.items[2].params[:3] == (0.0, 22.0, -1.0)
    assert m.cruise_speed_mps == 22.0 and m.home == HOME and m.firmware == "ardupilot"
    # lead-in: 5 rho = 400 m before the first target on its heading (east here)
    lead = _local([m.items[3 + ntr]])[0]
    np.testing.assert_allclose(lead, PTS[0] - [400.0, 0.0], atol=0.02)
    assert m.items[3 + ntr].param1 == 0.0 and m.items[3 + ntr].param3 == 0.0


def test_ardupilot_climb_out_turn_is_arcs_no_tighter_than_rho():
    # with a home ArduPlane's climb-out (60 m at 15 deg: 224 m on the take-off heading from home)
    # is joined to the lead-in start by waypoints on arcs of rho, never one corner it would fly on
    # its own: every three consecutive points, the climb's end and the lead-in start included,
    # lie on a circle of at least rho, and the last chord meets the lead-in within the arc step
    rho = 80.0
    for heading in (None, 200.0):
        opts = dict(home=HOME) if heading is None else dict(home=HOME, takeoff_heading_rad=math.radians(heading))
        tour, wps, m = _mission("ardupilot", rho=rho, **opts)
        ntr = m.meta["transition_waypoints"]
        h_tk = m.meta["takeoff_heading_rad"]
        hx, hy = FRAME.to_local(HOME.lat_deg, HOME.lon_deg)
        climb = 60.0 / math.tan(math.radians(15.0))
        c = np.array([hx, hy]) + climb * np.array([math.cos(h_tk), math.sin(h_tk)])
        pts = np.vstack([c, _local(m.items[3:4 + ntr])])
        assert ntr > 0 and np.hypot(*(pts[-1] - (PTS[0] - [400.0, 0.0]))) < 0.05
        a, b, q = pts[:-2], pts[1:-1], pts[2:]
        ab, bq, aq = (np.hypot(*(u - v).T) for u, v in ((a, b), (b, q), (a, q)))
        area2 = np.abs((b - a)[:, 0] * (q - a)[:, 1] - (b - a)[:, 1] * (q - a)[:, 0])
        circum = ab * bq * aq / np.maximum(2 * area2, 1e-9)
        assert circum.min() >= 0.99 * rho, (heading, circum.min())
        last = pts[-1] - pts[-2]
        assert abs(math.atan2(last[1], last[0])) <= math.radians(10.0), heading   # lead-in heads east


@pytest.mark.parametrize("firmware", ["ardupilot", "px4", "generic"])
def test_hints_per_firmware(firmware):
    tour, wps, m = _mission(firmware, rho=78.6, home=HOME)
    path = _path_items(m, wps)
    for it, r, target in zip(path, wps.turn_radius, wps.is_target):
        if firmware == "generic":
            assert (it.param2, it.param3) == (0.0, 0.0)   # passed through (see the test below)
        elif firmware == "px4":
            assert (it.param2, it.param3) == (78.6, 0.0)
        elif target:   # ArduPlane completes a target's waypoint at its finish line: at the target
            assert (it.param2, it.param3) == (1.0, 0.0)
        else:
            assert (it.param2, it.param3) == (79.0, 0.0)
    if firmware != "ardupilot":
        assert m.items[0].command == M.MAV_CMD_NAV_TAKEOFF and m.items[0].current == 1
        # PX4/generic take off towards a climb-out point: 60 / tan 15 deg = 223.9 m from home
        hx, hy = FRAME.to_local(HOME.lat_deg, HOME.lon_deg)
        d = float(np.hypot(*(_local([m.items[0]])[0] - [hx, hy])))
        assert d == pytest.approx(60 / math.tan(math.radians(15)), abs=0.05)


def test_altitudes_relative_and_per_target():
    tour = _tour(80.0)
    wps = sample_tour(tour)
    v = VehicleModel.from_options("ardupilot", radius_m=80.0)
    alt = np.array([np.nan, 150.0, np.nan, 60.0, np.nan])
    m = build(wps, FRAME, v, MissionOptions(altitude_m=100.0), target_alt_m=alt)
    path = _path_items(m, wps)
    z = np.array([it.z for it in path])
    want_t = np.array([100.0, 150.0, 100.0, 60.0, 100.0])
    np.testing.assert_allclose(z[wps.is_target], want_t)
    assert all(it.frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT for it in path)
    # between targets 0 and 1 the altitude rises linearly with distance along the path
    sel = (wps.s > 0) & (wps.s < wps.s[wps.target_index == 1][0])
    expect = 100.0 + 50.0 * wps.s[sel] / wps.s[wps.target_index == 1][0]
    np.testing.assert_allclose(z[sel], expect, atol=0.005)
    assert not any(it.command == M.MAV_CMD_DO_CHANGE_SPEED for it in m.items)  # no airspeed given


def test_loiter_end_tangent_and_signed():
    tour, wps, m = _mission("generic", end="loiter")
    lo = m.items[-1]
    assert lo.command == M.MAV_CMD_NAV_LOITER_UNLIM
    c = _local([lo])[0]
    last = wps.xy[-1]
    assert float(np.hypot(*(c - last))) == pytest.approx(80.0, abs=0.02)
    t = np.array([math.cos(wps.heading[-1]), math.sin(wps.heading[-1])])
    r = c - last
    assert abs(float(r @ t)) < 0.05  # entered tangentially
    left = (t[0] * r[1] - t[1] * r[0]) > 0  # centre on the left = counter-clockwise
    assert (lo.param3 < 0) == left and abs(lo.param3) == 80.0
    # turning as the last arc did
    last_turn = wps.turn_radius[wps.turn_radius != 0][-1]
    assert (lo.param3 > 0) == (last_turn > 0)
    m2 = _mission("generic", end="loiter", loiter_clockwise=False)[2]
    assert m2.items[-1].param3 == -80.0


def test_land_end_geometry():
    tour, wps, m = _mission("ardupilot", end="land", home=HOME, land_heading_rad=0.0)
    cmds = [it.command for it in m.items[-3:]]
    assert cmds == [M.MAV_CMD_DO_LAND_START, M.MAV_CMD_NAV_LOITER_TO_ALT, M.MAV_CMD_NAV_LAND]
    start, loiter, land = m.items[-3:]
    assert (land.x, land.y) == (473977420, 85455940)
    touch = _local([land])[0]
    a = _local([start])[0]
    # a 4 deg glide from 40 m (PX4 rejects steeper than FW_LND_ANG, default 5 deg), heading east
    np.testing.assert_allclose(a, touch - [40.0 / math.tan(math.radians(4.0)), 0.0], atol=0.05)
    c = _local([loiter])[0]
    assert abs(c[1] - touch[1]) == pytest.approx(80.0, abs=0.05)  # circle tangent to the approach line
    assert c[0] == pytest.approx(a[0], abs=0.05)
    assert loiter.z == 40.0 and loiter.param1 == 1.0 and abs(loiter.param2) == 80.0
    # CCW (negative) when the centre is left (north) of an eastbound approach
    assert (loiter.param2 < 0) == (c[1] > touch[1])


def test_land_needs_home_and_bad_options():
    with pytest.raises(InputError, match="--home"):
        _mission("ardupilot", end="land")
    with pytest.raises(InputError, match="mission end"):
        _mission("ardupilot", end="crash")
    with pytest.raises(InputError, match="altitude"):
        _mission("ardupilot", altitude_m=-5.0)


def _triple_radius(p):
    a, b, c = p[:-2], p[1:-1], p[2:]
    ab, bc, ca = (np.hypot(*(b - a).T), np.hypot(*(c - b).T), np.hypot(*(a - c).T))
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore"):
        return np.where(cross > 1e-12, ab * bc * ca / (2 * cross), np.inf)


@pytest.mark.parametrize("firmware", ["ardupilot", "generic"])
def test_fidelity_of_written_plan(firmware):
    """Read the .plan's lat/lon back (plain JSON), to the local plane: within tolerance of
    the planned path, through every target, turns no tighter than rho."""
    from uavmission.formats.plan import write_plan

    tol = 1.0
    tour, wps, m = _mission(firmware, tol=tol, home=HOME)
    doc = json.loads(write_plan(m))
    items = doc["mission"]["items"]
    wp = [it for it in items if it["command"] == M.MAV_CMD_NAV_WAYPOINT][-len(wps):]
    lat = np.array([it["params"][4] for it in wp])
    lon = np.array([it["params"][5] for it in wp])
    x, y = FRAME.to_local(lat, lon)
    poly = np.column_stack([x, y])
    dense = np.vstack([leg.sample(0.25)[:, :2] for leg in tour.legs])

    def seg_dist(p, a, b):
        d = b - a
        t = np.clip(((p - a) @ d) / float(d @ d), 0, 1)
        return np.hypot(*(p - (a + t[:, None] * d)).T)

    dist = np.min(np.stack([seg_dist(dense, poly[i], poly[i + 1]) for i in range(len(poly) - 1)]), axis=0)
    assert dist.max() <= tol + 0.03  # + the 1e-7 deg wire rounding
    for k, target in enumerate(PTS):
        assert float(np.min(np.hypot(*(poly - target).T))) < 0.02, f"target {k}"
    r = _triple_radius(poly)
    assert r.min() >= 0.97 * tour.rho


def test_recorded_lead_in_geometry():
    """The recorded flights' lead-in: 400 m straight ending at T1 on the planned T1 heading."""
    from pathlib import Path
    doc = json.loads((Path(__file__).parent / "fixtures" / "mission" / "dubins_r080_acc80.mission.json").read_text())
    lead = next(it for it in doc["items"] if it["role"] == "leadin")
    t1 = next(it for it in doc["items"] if it["role"] == "T1")
    # the recording's headings_deg are degrees CCW from east (58.87 = compass 31.13)
    h = math.radians(doc["plan"]["headings_deg"][0])
    frame = LocalFrame(t1["lat"], t1["lon"])
    legs = (shortest_path((0, 0, h), (300 * math.cos(h), 300 * math.sin(h), h), 80.0),)
    tour = Tour(points=np.array([[0.0, 0.0], [300 * math.cos(h), 300 * math.sin(h)]]), rho=80.0,
                headings=np.array([h, h]), legs=legs, method="test")
    wps = sample_tour(tour)
    m = build(wps, frame, VehicleModel.from_options("ardupilot", radius_m=80.0), MissionOptions())
    ours = m.items[2]
    assert abs(ours.x / 1e7 - lead["lat"]) < 2e-7 and abs(ours.y / 1e7 - lead["lon"]) < 2e-7


def test_ardupilot_param2_capped_at_l1_distance():
    tour = _tour(120.0)
    wps = sample_tour(tour)
    v = VehicleModel.from_options("ardupilot", radius_m=120.0, airspeed_mps=22.0)
    m = build(wps, FRAME, v, MissionOptions())
    # L1 = 0.75 * 17 * 22 / pi = 89.29 m < rho: param2 = 89 on every path waypoint but the targets' (1)
    path = _path_items(m, wps)
    assert {it.param2 for it, t in zip(path, wps.is_target) if not t} == {89.0}
    assert {it.param2 for it, t in zip(path, wps.is_target) if t} == {1.0}


# --------------------------------------------------------------------------- climb-out and lead-in
def _fly_by_fits(p_prev, p, p_next, rho, room_in, room_out):
    """The fly-by turn at p (legs p_prev->p, p->p_next) of radius rho fits the room it has on
    each leg (rho tan(delta/2) <= room): the rule written out here, not the validator's."""
    u, v = p - p_prev, p_next - p
    delta = abs(math.atan2(u[0] * v[1] - u[1] * v[0], u @ v))
    if delta >= math.radians(179.0):
        return False
    need = rho * math.tan(delta / 2)
    return need <= room_in * (1 + 1e-6) and need <= room_out * (1 + 1e-6)


@pytest.mark.parametrize("firmware", ["px4", "generic"])
def test_climb_out_never_doubles_back_from_the_default_home(firmware):
    # no home: it is the first target, and the lead-in start lies 150 m behind it on the first
    # heading (east); climbing out straight at it (60 m / tan 15 deg = 224 m) would end 74 m
    # past it and double back
    tour, wps, m = _mission(firmware, rho=50.0, lead_in_m=150.0)
    tk = next(it for it in m.items if it.command == M.MAV_CMD_NAV_TAKEOFF)
    i = m.items.index(tk)
    home = np.array(FRAME.to_local(m.home.lat_deg, m.home.lon_deg))
    c, lead, first = _local([tk, m.items[i + 2], m.items[i + 3]])
    climb = 60.0 / math.tan(math.radians(15.0))
    assert float(np.hypot(*(c - home))) == pytest.approx(climb, abs=0.05)
    np.testing.assert_allclose(lead, first - 150.0 * np.array([1.0, 0.0]), atol=0.05)
    leg = float(np.hypot(*(lead - c)))
    # both turns (at the climb-out point and at the lead-in start) fit the leg between them
    u_c = (c - home) / climb
    u_l = (lead - c) / leg
    d_c = abs(math.atan2(u_c[0] * u_l[1] - u_c[1] * u_l[0], u_c @ u_l))
    d_l = abs(math.atan2(-u_l[1], u_l[0]))  # onto the lead-in heading, east
    assert 50.0 * (math.tan(d_c / 2) + math.tan(d_l / 2)) <= leg
    assert _fly_by_fits(home, c, lead, 50.0, climb, leg) and _fly_by_fits(c, lead, first, 50.0, leg, 150.0)


@pytest.mark.parametrize("firmware", ["ardupilot", "px4"])
def test_home_behind_a_u_turn_gets_a_dubins_transition(firmware):
    # home 1.5 km east of the first target, whose path heads east: from the climb-out the
    # lead-in start lies behind, a U-turn no fly-by can make. The items between take-off and
    # lead-in follow the shortest Dubins path from the climb-out pose to the lead-in pose.
    home_xy = np.array([1500.0, 30.0])
    hlat, hlon = FRAME.to_geodetic(*home_xy)
    # ArduPlane climbs out on its launch heading (here given: west); without a home it gets none
    tk = {"takeoff_heading_rad": math.pi} if firmware == "ardupilot" else {}
    tour, wps, m = _mission(firmware, rho=60.0, home=Home(float(hlat), float(hlon), 400.0), end="rtl", **tk)
    assert m.meta["transition_waypoints"] > 0
    if firmware == "ardupilot":
        assert _mission(firmware, rho=60.0)[2].meta["transition_waypoints"] == 0
    k_tk = next(k for k, it in enumerate(m.items) if it.command == M.MAV_CMD_NAV_TAKEOFF)
    k_first = m.meta["first_waypoint_seq"]         # the path waypoints from here on
    between = [it for it in m.items[k_tk + 1:k_first] if it.command == M.MAV_CMD_NAV_WAYPOINT]
    pts = _local(between)
    lead = pts[-1]
    np.testing.assert_allclose(lead, PTS[0] - 5 * 60.0 * np.array([1.0, 0.0]), atol=0.05)
    climb = 60.0 / math.tan(math.radians(15.0))
    h_tk = m.meta["takeoff_heading_rad"]
    c = home_xy + climb * np.array([math.cos(h_tk), math.sin(h_tk)])
    ref = shortest_path((*c, h_tk), (*lead, 0.0), 60.0)
    dense = ref.sample(0.5)[:, :2]
    for p in pts:  # every transition waypoint on the reference path (to the cm of storage)
        assert float(np.min(np.hypot(*(dense - p).T))) < 0.3
    # chords of at most the sampling step: each leaves the arc by at most the tolerance (1 m)
    chords = np.hypot(*np.diff(np.vstack([c, pts]), axis=0).T)
    arc_chord = 2 * 60.0 * math.sin(wps.step_rad / 2)
    assert np.all((chords <= arc_chord + 0.05) | (chords > 2 * 60.0))  # arc chords, or straights
    from uavmission.validate import validate_mission
    rep = validate_mission(m, radius_m=60.0)
    assert [f.code for f in rep.findings if f.severity == "error"] == []


def test_land_approach_within_px4_glide_slope_and_no_transition_from_the_default_home():
    tour, wps, m = _mission("px4", end="land", home=HOME, land_heading_rad=0.0)
    loiter, land = m.items[-2], m.items[-1]
    c, touch = _local([loiter, land])
    # the approach leaves the orbit tangentially: horizontal distance sqrt(|C - T|^2 - r^2)
    run = math.sqrt(float(np.hypot(*(c - touch))) ** 2 - 80.0 ** 2)
    assert math.degrees(math.atan2(loiter.z - land.z, run)) <= 5.0 - 0.5   # FW_LND_ANG default 5
    # ArduPilot with the placeholder home (the first target) gets no transition
    assert _mission("ardupilot")[2].meta["transition_waypoints"] == 0


def _nav_waypoint_param_doc(index: int) -> str:
    """MAV_CMD_NAV_WAYPOINT's param ``index`` as the MAVLink definition (pymavlink's common.xml) says."""
    import xml.etree.ElementTree as ET
    from pathlib import Path

    import pymavlink
    xml = Path(pymavlink.__file__).parent / "dialects" / "v20" / "common.xml"
    entry = next(e for e in ET.parse(xml).getroot().iter("entry") if e.get("name") == "MAV_CMD_NAV_WAYPOINT")
    return next(p for p in entry.iter("param") if p.get("index") == str(index)).text


def test_generic_waypoints_on_the_arc_are_passed_through_as_mavlink_defines_param3():
    """The MAVLink definition: param3 is a pass radius, 0 = pass through the waypoint. Every
    sampled waypoint lies on the planned path (checked here against the path sampled every
    10 cm), so an autopilot that honours param3 must pass through it: param3 = 0, also on
    arcs (a signed radius there would make it pass each point rho away)."""
    doc = _nav_waypoint_param_doc(3)
    assert doc.startswith("0 to pass through the WP, if > 0 radius to pass by WP")
    tour, wps, m = _mission("generic", rho=78.6, home=HOME)
    path = _path_items(m, wps)
    dense = np.vstack([np.asarray(leg.sample(0.1))[:, :2] for leg in tour.legs])
    xy = _local(path)
    on_path = [float(np.min(np.hypot(*(dense - p).T))) for p in xy]
    assert max(on_path) < 0.05
    on_arc = [it for it, r in zip(path, wps.turn_radius) if r != 0]
    assert len(on_arc) > 10
    assert {(it.param2, it.param3) for it in path} == {(0.0, 0.0)}


# --------------------------------------------------------------------------- PX4: the last target's run-out
def _px4_switch_m(ground_speed_mps):
    """PX4's fixed-wing waypoint completion, written out from its source and defaults: Navigator
    (mission_block.cpp) counts a NAV_WAYPOINT reached within max(NAV_ACC_RAD, the controller's
    switch distance) of it -- NAV_ACC_RAD 10 m (rc.fw_defaults); NPFG's switch distance
    NPFG_SW_DST_MLT 0.32 x track-error bound, which on a straight is ground speed x NPFG_PERIOD
    10 s x NPFG_DAMPING 0.7 (npfg DirectionalGuidance.cpp, fw_mode_manager_params.yaml)."""
    return max(10.0, 0.32 * ground_speed_mps * 10.0 * 0.7)


def _wrap_deg(a):
    return (a + 180.0) % 360.0 - 180.0


def _leg(a, b):
    """(forward azimuth at a, the course arriving at b, distance) of the geodesic a -> b, compass."""
    az12, az21, dist = GEOD.inv(a.y / 1e7, a.x / 1e7, b.y / 1e7, b.x / 1e7)
    return az12 % 360.0, (az21 + 180.0) % 360.0, dist


@pytest.mark.parametrize("end", ["rtl", "loiter", "land"])
def test_px4_last_target_is_followed_by_a_run_out_on_its_course(end):
    tour, wps, m = _mission("px4", home=HOME, end=end)        # rho 80 m, 22 m/s
    first = m.meta["first_waypoint_seq"]
    target, run_out, after = m.items[first + len(wps) - 1], m.items[first + len(wps)], m.items[first + len(wps) + 1]
    assert (target.x, target.y) == tuple(round(v * 1e7) for v in FRAME.to_geodetic(*PTS[-1]))
    assert run_out.command == M.MAV_CMD_NAV_WAYPOINT and run_out.z == target.z
    az, _, dist = _leg(target, run_out)
    # the switch distance at 22 m/s (0.32 x 22 x 10 x 0.7 = 49.28 m, above NAV_ACC_RAD) plus rho
    want = _px4_switch_m(22.0) + 80.0
    assert want == pytest.approx(129.28)
    assert dist == pytest.approx(want, abs=0.05) and m.meta["run_out_m"] == pytest.approx(want)
    # on the planned course at the target: the tour's final heading (CCW from east) as a compass course
    course = 90.0 - math.degrees(float(tour.legs[-1].q1[2]))
    assert abs(_wrap_deg(az - course)) < 0.05
    if end == "rtl":
        assert after.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH
    elif end == "loiter":   # the orbit is entered tangentially at the run-out's end
        assert after.command == M.MAV_CMD_NAV_LOITER_UNLIM
        az_c, _, r = _leg(run_out, after)
        assert r == pytest.approx(80.0, abs=0.05) and abs(abs(_wrap_deg(az_c - course)) - 90.0) < 0.05
        assert (after.param3 > 0) == (_wrap_deg(az_c - course) > 0)   # clockwise: centre on the right
    else:   # the landing pattern, or the Dubins path to its approach start, follows the run-out
        assert after.command in (M.MAV_CMD_DO_LAND_START, M.MAV_CMD_NAV_WAYPOINT)
        assert [it.command for it in m.items[-3:]] == [M.MAV_CMD_DO_LAND_START, M.MAV_CMD_NAV_LOITER_TO_ALT,
                                                      M.MAV_CMD_NAV_LAND]


def test_px4_run_out_length_follows_the_switch_distance():
    from uavmission.mission import last_target_run_out_m, overhead_items
    from uavmission.vehicle_params import ParamValue

    def run_out(**kw):
        return last_target_run_out_m(VehicleModel.from_options("px4", **kw), 30.0)

    # slow: NAV_ACC_RAD (10 m) is the larger; fast or downwind: NPFG's 2.24 s of ground speed
    assert run_out(radius_m=30.0, airspeed_mps=4.0) == pytest.approx(10.0 + 30.0)
    assert run_out(radius_m=30.0, airspeed_mps=15.0) == pytest.approx(0.32 * 15 * 7 + 30.0)
    assert run_out(radius_m=30.0, airspeed_mps=15.0, wind_mps=5.0) == pytest.approx(0.32 * 20 * 7 + 30.0)
    # the aircraft's own parameters win over the defaults
    params = {"NAV_ACC_RAD": ParamValue("NAV_ACC_RAD", 60.0, "px4.params line 3"),
              "NPFG_PERIOD": ParamValue("NPFG_PERIOD", 20.0, "px4.params line 4")}
    assert run_out(radius_m=30.0, airspeed_mps=15.0, params=params) == pytest.approx(0.32 * 15 * 14 + 30.0)
    assert run_out(radius_m=30.0, airspeed_mps=4.0, params=params) == pytest.approx(60.0 + 30.0)
    # no airspeed: the speed that turns on rho at the bank limit (50 deg): sqrt(g rho tan 50)
    v = math.sqrt(9.80665 * 30.0 * math.tan(math.radians(50.0)))
    assert run_out(radius_m=30.0) == pytest.approx(_px4_switch_m(v) + 30.0)
    # the item budget counts it for PX4 only
    opts = MissionOptions(end="rtl")
    assert overhead_items("px4", opts) == overhead_items("generic", opts) + 1


@pytest.mark.parametrize("firmware", ["ardupilot", "generic"])
@pytest.mark.parametrize("end", ["rtl", "loiter", "land"])
def test_no_run_out_outside_px4(firmware, end):
    tour, wps, m = _mission(firmware, home=HOME, end=end)
    first = m.meta["first_waypoint_seq"]
    after = m.items[first + len(wps)]
    assert "run_out_m" not in m.meta
    if end == "rtl":
        assert after.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH and after is m.items[-1]
    elif end == "loiter":
        assert after.command == M.MAV_CMD_NAV_LOITER_UNLIM and after is m.items[-1]
    else:   # the end starts at the last target itself: the orbit lies behind it here, and the waypoints
        # before DO_LAND_START follow the Dubins path from the target's own pose to the approach start
        # (DO_LAND_START's position)
        k = next(i for i, it in enumerate(m.items) if it.command == M.MAV_CMD_DO_LAND_START)
        between = m.items[first + len(wps):k]
        assert between and all(it.command == M.MAV_CMD_NAV_WAYPOINT for it in between)
        a = _local([m.items[k]])[0]
        ref = shortest_path((*PTS[-1], float(tour.legs[-1].q1[2])), (*a, m.meta["takeoff_heading_rad"]), 80.0)
        dense = ref.sample(0.5)[:, :2]
        assert max(float(np.min(np.hypot(*(dense - p).T))) for p in _local(between)) < 0.3
    from uavmission.mission import overhead_items
    # home (ArduPilot), take-off, speed, lead-in, the end: no run-out counted
    assert overhead_items(firmware, MissionOptions(end=end, home=HOME)) == \
        (1 if firmware == "ardupilot" else 0) + 3 + {"rtl": 1, "loiter": 1, "land": 3}[end]
