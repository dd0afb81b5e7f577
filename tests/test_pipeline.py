"""plan_mission end to end, checked against the mission ArduPlane SITL actually flew."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from uavmission.errors import InputError, MissionTooLargeError, PlanningError
from uavmission.mavlink import mavlink as M
from uavmission.mission import MissionOptions
from uavmission.pipeline import mission_from_tour, plan_mission
from uavmission.plan import PlannerOptions, plan_tour
from uavmission.targets import Targets
from uavmission.vehicle import VehicleModel

APPROX = PlannerOptions(method="approx")


def _vehicle(firmware: str = "ardupilot", **kw) -> VehicleModel:
    return VehicleModel.from_options(firmware, **kw)

from conftest import FIXTURES

FIX = FIXTURES / "mission"


def _recorded_targets() -> Targets:
    rows = list(csv.DictReader(open(FIX / "sitl_flights_targets.csv")))
    return Targets.from_lists([float(r["lat"]) for r in rows], [float(r["lon"]) for r in rows],
                              source="sitl_flights_targets.csv",
                              locations=[f"line {i + 2}" for i in range(len(rows))])


def _seg_dist(p, a, b):
    d = b - a
    t = np.clip(((p - a) @ d) / float(d @ d), 0, 1)
    return np.hypot(*(p - (a + t[:, None] * d)).T)


def _poly_dist(p, poly):
    return np.min(np.stack([_seg_dist(p, poly[i], poly[i + 1]) for i in range(len(poly) - 1)]), axis=0)


@pytest.fixture(scope="module")
def flown():
    return json.loads((FIX / "dubins_r080_acc80.mission.json").read_text())


@pytest.fixture(scope="module")
def optimal80():
    return plan_mission(_recorded_targets(), _vehicle(radius_m=80.0), MissionOptions(end="loiter"))


def test_reproduces_the_flown_mission(optimal80, flown):
    """With the flights' rho = 80 the optimal plan IS the mission ArduPlane flew within 4.2 m:
    same length, same lead-in, waypoint polylines within 2 cm of each other both ways."""
    pm = optimal80
    assert pm.tour.length == pytest.approx(flown["plan"]["dp_length"], abs=0.05)
    assert pm.tour.lower_bound <= pm.tour.length
    ours = [it for it in pm.mission.items if it.command == M.MAV_CMD_NAV_WAYPOINT][1:]  # not home
    theirs = [it for it in flown["items"] if it["command"] == M.MAV_CMD_NAV_WAYPOINT]
    o = np.column_stack(pm.frame.to_local([it.x / 1e7 for it in ours], [it.y / 1e7 for it in ours]))
    t = np.column_stack(pm.frame.to_local([it["lat"] for it in theirs], [it["lon"] for it in theirs]))
    np.testing.assert_allclose(o[0], t[0], atol=0.05)            # the 400 m lead-in point
    assert _poly_dist(t, o).max() < 0.05 and _poly_dist(o, t).max() < 0.05
    # the hints the flight used: param2 = rho = 80 on every path waypoint, param3 = 0; the
    # targets' own waypoints have param2 = 1, so Plane reaches them at the target (docs/flight.md)
    from uavmission.sitl.compare import target_item_seqs
    tseqs = set(target_item_seqs(pm.mission, pm.targets.lat_deg, pm.targets.lon_deg))
    is_t = [it.seq in tseqs for it in ours[1:]]
    assert sum(is_t) == len(pm.targets)
    assert {(it.param2, it.param3) for it, t in zip(ours[1:], is_t) if not t} == {(80.0, 0.0)}
    assert {(it.param2, it.param3) for it, t in zip(ours[1:], is_t) if t} == {(1.0, 0.0)}
    assert {it["p2"] for it in theirs if it["role"] != "leadin"} == {80}
    # take-off as flown: 60 m, pitch 15
    tk = next(it for it in pm.mission.items if it.command == M.MAV_CMD_NAV_TAKEOFF)
    assert (tk.z, tk.param1) == (60.0, 15.0)


def test_defaults_with_the_flights_parameters():
    """--airspeed 22 with the parameters in force there (ROLL_LIMIT_DEG 65, NAVL1_PERIOD 15):
    rho 79 m, param2 79 -- within 1 m of the flown 80/80 (the rule itself: the radius search,
    which widens this approximate tour, is held off)."""
    pm = plan_mission(_recorded_targets(), _vehicle(airspeed_mps=22.0, bank_deg=65.0, l1_period_s=15.0),
                      MissionOptions(widen_radius=False), planner=APPROX)
    assert pm.rho == 79.0 and pm.vehicle.limiting == "L1"
    from uavmission.sitl.compare import target_item_seqs
    tseqs = set(target_item_seqs(pm.mission, pm.targets.lat_deg, pm.targets.lon_deg))
    wp = [it for it in pm.mission.items if it.command == M.MAV_CMD_NAV_WAYPOINT][2:]
    assert {it.param2 for it in wp if it.seq not in tseqs} == {79.0} and {it.param3 for it in wp} == {0.0}
    assert {it.param2 for it in wp if it.seq in tseqs} == {1.0}
    speed = next(it for it in pm.mission.items if it.command == M.MAV_CMD_DO_CHANGE_SPEED)
    assert speed.param2 == 22.0


def test_targets_exact_and_in_order():
    targets = _recorded_targets()
    pm = plan_mission(targets, _vehicle("px4", radius_m=60.0), MissionOptions(altitude_m=120.0), APPROX)
    w = pm.waypoints
    first = pm.mission.meta["first_waypoint_seq"]
    path = [it for it in pm.mission.items[first:] if it.command == M.MAV_CMD_NAV_WAYPOINT][:len(w)]
    tgt = [path[i] for i in np.flatnonzero(w.is_target)]
    # exactly the targets, at the wire's 1e-7 degree resolution
    assert [it.x for it in tgt] == [round(v * 1e7) for v in targets.lat_deg]
    assert [it.y for it in tgt] == [round(v * 1e7) for v in targets.lon_deg]
    assert all(it.z == 120.0 for it in tgt)
    assert pm.mission.firmware == "px4" and pm.mission.items[0].command == M.MAV_CMD_NAV_TAKEOFF


def test_max_items_and_too_small():
    targets = _recorded_targets()
    pm = plan_mission(targets, _vehicle(radius_m=80.0), MissionOptions(max_items=60), APPROX)
    assert len(pm.mission.items) <= 60 and pm.warnings
    with pytest.raises((PlanningError, MissionTooLargeError), match="max items is 12"):
        plan_mission(targets, _vehicle(radius_m=80.0), MissionOptions(max_items=12), APPROX)


@pytest.mark.parametrize("lat, lon, words", [
    ([47.4], [8.5], "1 target"),
    ([47.4, 47.4, 47.41], [8.5, 8.5, 8.51], "line 3 is the same place as line 2"),
    ([47.4, float("nan")], [8.5, 8.6], "line 3: latitude/longitude is not a finite"),
    ([47.4, 91.0], [8.5, 8.6], "latitude 91.0"),
    ([47.4, 47.5], [8.5, 181.0], "longitude 181.0"),
])
def test_bad_targets(lat, lon, words):
    t = Targets.from_lists(lat, lon, source="t.csv", locations=[f"line {i + 2}" for i in range(len(lat))])
    with pytest.raises(InputError, match=words):
        plan_mission(t, _vehicle(radius_m=50.0), planner=APPROX)


def test_bad_vehicle_and_end():
    t = _recorded_targets()
    with pytest.raises(InputError, match="turn radius"):
        _vehicle(radius_m=-1.0)
    with pytest.raises(InputError, match="mission end"):
        MissionOptions(end="ditch")
    with pytest.raises(InputError, match="--home"):
        plan_mission(t, _vehicle(radius_m=50.0), MissionOptions(end="land"), APPROX)
    with pytest.raises(InputError, match="VehicleModel"):
        plan_mission(t, 50.0)
    for bad in (dict(tolerance_m=0.001), dict(max_items=0), dict(altitude_m=float("nan")), dict(lead_in_m=-1.0)):
        with pytest.raises(InputError):
            MissionOptions(**bad)


def test_land_and_closed():
    t = _recorded_targets()
    home = (47.397742, 8.545594, 488.0)
    pm = plan_mission(t, _vehicle(radius_m=70.0), MissionOptions(end="land", home=home, land_heading_rad=math.pi / 2),
                      APPROX)
    assert [it.command for it in pm.mission.items[-3:]] == [M.MAV_CMD_DO_LAND_START, M.MAV_CMD_NAV_LOITER_TO_ALT,
                                                             M.MAV_CMD_NAV_LAND]
    assert pm.mission.home.alt_amsl_m == 488.0
    pc = plan_mission(t, _vehicle(radius_m=70.0), planner=PlannerOptions(closed=True))
    w = pc.waypoints
    assert w.target_index[w.is_target][-1] == 0 and pc.tour.closed


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=12, deadline=None)
@given(st.lists(st.tuples(st.floats(-3000, 3000), st.floats(-3000, 3000)), min_size=2, max_size=6),
       st.floats(20, 150), st.sampled_from(["ardupilot", "px4", "generic"]), st.sampled_from([0.3, 1.0, 3.0]))
def test_property_written_mission_flies_the_plan(xy, rho, firmware, tol):
    """Random targets -> plan_mission -> .plan text -> lat/lon back to the local plane: the
    polyline stays within the tolerance of the planned path, passes every target, and
    turns no tighter than rho."""
    from uavmission.formats.plan import write_plan
    from uavmission.geo import LocalFrame

    pts = np.array(xy)
    if np.min(np.hypot(*np.diff(pts, axis=0).T)) < 2 * rho + 1:
        return  # the approx method needs adjacent targets >= 2 rho apart
    f0 = LocalFrame(-33.9, 151.2)
    lat, lon = f0.to_geodetic(pts[:, 0], pts[:, 1])
    t = Targets.from_lists(np.atleast_1d(lat), np.atleast_1d(lon), source="random")
    pm = plan_mission(t, _vehicle(firmware, radius_m=rho), MissionOptions(tolerance_m=tol), APPROX)
    doc = json.loads(write_plan(pm.mission))
    # the path's waypoints: from the first target's item on (ArduPilot's home item 0 is not a plan item)
    first = pm.mission.meta["first_waypoint_seq"] - (1 if firmware == "ardupilot" else 0)
    wp = [it for it in doc["mission"]["items"][first:] if it["command"] == M.MAV_CMD_NAV_WAYPOINT][:len(pm.waypoints)]
    x, y = pm.frame.to_local([it["params"][4] for it in wp], [it["params"][5] for it in wp])
    poly = np.column_stack([x, y])
    dense = np.vstack([leg.sample(max(tol, 0.5))[:, :2] for leg in pm.tour.legs])
    assert _poly_dist(dense, poly).max() <= tol + 0.03
    tx, ty = pm.frame.to_local(t.lat_deg, t.lon_deg)
    for p in np.column_stack([tx, ty]):
        assert float(np.min(np.hypot(*(poly - p).T))) < 0.02
    a, b, c = poly[:-2], poly[1:-1], poly[2:]
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    ab, bc, ca = np.hypot(*(b - a).T), np.hypot(*(c - b).T), np.hypot(*(a - c).T)
    sel = cross > 1e-9 * ab * bc
    circum = ab[sel] * bc[sel] * ca[sel] / (2 * cross[sel])
    # positions are stored to 1e-7 deg (<= 1.12 cm): on a chord c the sagitta c^2 / (8 rho)
    # moves by up to 2 x 1.12 cm, and the circumradius by that fraction of rho
    chord = 0.5 * (ab[sel] + bc[sel])
    rounding = rho * 0.0224 / (chord ** 2 / (8 * rho))
    assert circum.size == 0 or np.all(circum >= 0.97 * rho - rounding)


@pytest.mark.parametrize("firmware", ["ardupilot", "px4", "generic"])
@pytest.mark.parametrize("end", ["rtl", "loiter", "land"])
def test_random_missions_validate_without_findings(firmware, end):
    """The seams: take-off / climb-out / lead-in, the path, and the end sequence of planned
    missions pass the validator (a separate stage with its own flyability rules) with no
    error or warning, for random targets and homes near and far."""
    from uavmission.geo import LocalFrame
    from uavmission.validate import validate_mission

    rng = np.random.default_rng([7, len(firmware), len(end)])
    f0 = LocalFrame(47.3977, 8.5456)
    for k in range(4):
        n = int(rng.integers(3, 7))
        xy = rng.uniform(-800, 800, (n, 2)) + (rng.uniform(-4000, 4000, 2) if k % 2 else 0.0)
        lat, lon = f0.to_geodetic(xy[:, 0], xy[:, 1])
        t = Targets.from_lists(np.atleast_1d(lat), np.atleast_1d(lon), source=f"random{k}")
        home = (47.3977, 8.5456, 488.0) if end == "land" or k % 3 else None
        pm = plan_mission(t, _vehicle(firmware, airspeed_mps=22.0), MissionOptions(end=end, home=home),
                          PlannerOptions(gap=0.02))
        # what the firmware needs to arm it: ArduPlane RTL_AUTOLAND with DO_LAND_START, PX4
        # MIS_TKO_LAND_REQ without a landing (its fixed-wing default refuses such a mission)
        need = {("ardupilot", "land"): "RTL_AUTOLAND", ("px4", "rtl"): "MIS_TKO_LAND_REQ",
                ("px4", "loiter"): "MIS_TKO_LAND_REQ"}.get((firmware, end))
        rep = validate_mission(pm.mission, airspeed_mps=22.0)
        bad = [f for f in rep.findings if f.severity in ("error", "warning")]
        assert [(f.code, f.severity, f.message.split()[3]) for f in bad] == (
            [("vehicle-param", "warning", need)] if need else []), (k, [(f.seq, f.code, f.message) for f in bad])
        if need:
            ok = {"RTL_AUTOLAND": 2, "MIS_TKO_LAND_REQ": 0}[need]
            rep = validate_mission(pm.mission, airspeed_mps=22.0, vehicle_params={need: ok})
            assert [f for f in rep.findings if f.severity in ("error", "warning")] == [], k
            rep = validate_mission(pm.mission, airspeed_mps=22.0, vehicle_params={need: 2 - ok})
            assert [(f.code, f.severity) for f in rep.findings if f.severity in ("error", "warning")] == [
                ("vehicle-param", "error")], k


def test_targets_file_path_is_read_and_planned_the_same():
    t = _recorded_targets()
    a = plan_mission(t, _vehicle(radius_m=80.0), planner=APPROX)
    b = plan_mission(str(FIX / "sitl_flights_targets.csv"), _vehicle(radius_m=80.0), planner=APPROX)
    assert a.tour.length == b.tour.length and a.mission.items == b.mission.items


def test_mission_from_tour_is_the_second_half_of_plan_mission():
    """A tour planned outside the pipeline goes through the same sampling and mission build:
    the same items as plan_mission for the same tour."""
    t = _recorded_targets()
    vehicle = _vehicle(radius_m=80.0)
    options = MissionOptions(end="loiter", tolerance_m=0.5)
    pm = plan_mission(t, vehicle, options, APPROX)
    tour = plan_tour(pm.points, vehicle.turn_radius_m, APPROX)
    waypoints, mission = mission_from_tour(tour, pm.frame, vehicle, options, meta={"source": t.source})
    assert mission.items == pm.mission.items
    assert len(waypoints) == len(pm.waypoints) and waypoints.max_deviation_m <= 0.5
    with pytest.raises(PlanningError, match="max items is 5"):
        mission_from_tour(tour, pm.frame, vehicle, MissionOptions(max_items=5))


@pytest.mark.parametrize("compass_deg", [270.0, 180.0])
def test_a_given_landing_heading_survives_the_replan_for_the_landing_entry(compass_deg):
    # the targets of sitl_scenarios/landing.toml end heading away from home, so the tour is
    # planned again to end towards the landing orbit; the final approach stays the one asked
    # for (it used to fall back to the take-off heading: a westward landing flown eastward)
    from uavmission.geo import LocalFrame
    lat = [47.4022392, 47.4035881, 47.4022385, 47.4035871, 47.4022371]
    lon = [8.5495684, 8.5542054, 8.5588420, 8.5634792, 8.5681155]
    home = (47.397742, 8.545594, 488.0)
    t = Targets.from_lists(np.array(lat), np.array(lon), source="landing")
    f0 = LocalFrame(home[0], home[1])
    heading = math.radians(90.0 - compass_deg)          # compass (clockwise from north) to CCW from east
    pm = plan_mission(t, _vehicle(airspeed_mps=22.0), MissionOptions(end="land", home=home, land_heading_rad=heading,
                                                                     takeoff_heading_rad=0.0), PlannerOptions(gap=0.02))
    start = next(it for it in pm.mission.items if it.command == M.MAV_CMD_DO_LAND_START)
    x, y = (float(v) for v in f0.to_local(start.lat_deg, start.lon_deg))
    approach = 40.0 / math.tan(math.radians(4.0))         # the default 40 m at 4 degrees
    # the approach starts behind the touchdown point (home), against the landing heading
    assert x == pytest.approx(-approach * math.cos(heading), abs=1.0)
    assert y == pytest.approx(-approach * math.sin(heading), abs=1.0)


def test_px4_missions_end_in_the_landing_px4_arms_with():
    # PX4 refuses to arm a fixed-wing mission without a landing (MIS_TKO_LAND_REQ 2) and takes
    # DO_LAND_START only in MAV_FRAME_MISSION; it keeps no take-off pitch (measured on PX4 SITL)
    lat = [47.4010, 47.4010, 47.4030]
    lon = [8.5440, 8.5480, 8.5500]
    t = Targets.from_lists(np.array(lat), np.array(lon), source="px4")
    home = (47.397742, 8.545594, 488.0)
    pm = plan_mission(t, _vehicle("px4", airspeed_mps=15.0), MissionOptions(home=home), PlannerOptions(gap=0.02))
    cmds = [it.command for it in pm.mission.items]
    assert pm.mission.meta["end"] == "land" and cmds[-3:] == [M.MAV_CMD_DO_LAND_START, M.MAV_CMD_NAV_LOITER_TO_ALT,
                                                               M.MAV_CMD_NAV_LAND]
    start = pm.mission.items[-3]
    assert start.frame == M.MAV_FRAME_MISSION and (start.x, start.y) == (0, 0)
    takeoff = pm.mission.items[0]
    assert takeoff.command == M.MAV_CMD_NAV_TAKEOFF and takeoff.param1 == 0.0
    assert not [w for w in pm.warnings if "MIS_TKO_LAND_REQ" in w]
    # without a home there is no runway to land on: RTL, and the plan says what PX4 then needs
    pm = plan_mission(t, _vehicle("px4", airspeed_mps=15.0), MissionOptions(), PlannerOptions(gap=0.02))
    assert pm.mission.meta["end"] == "rtl" and pm.mission.items[-1].command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH
    assert [w.split()[3] for w in pm.warnings if "MIS_TKO_LAND_REQ" in w] == ["MIS_TKO_LAND_REQ"]
    # ArduPilot keeps its RTL default, and its take-off pitch
    pm = plan_mission(t, _vehicle("ardupilot", airspeed_mps=22.0), MissionOptions(home=home), PlannerOptions(gap=0.02))
    assert pm.mission.meta["end"] == "rtl" and pm.mission.items[1].param1 == 15.0


def test_lead_in_gets_the_approach_waypoints_of_the_straights():
    """With approach waypoints on the straights the lead-in carries them too: on the line from the
    lead-in start to the first target, at most rho/3 apart within 1.5 rho of either end, none
    within 15 m of the target, each with the path waypoints' look-ahead (param2 = rho)."""
    t = _recorded_targets()
    vehicle = _vehicle(radius_m=80.0)
    options = MissionOptions(end="loiter", lead_in_m=400.0)
    pm = plan_mission(t, vehicle, options, APPROX)
    tour = plan_tour(pm.points, vehicle.turn_radius_m, APPROX)
    _, plain = mission_from_tour(tour, pm.frame, vehicle, options)
    waypoints, mission = mission_from_tour(tour, pm.frame, vehicle, options, approach_m=120.0)
    assert waypoints.approach_m == 120.0 and plain.meta["lead_in_points"] == 0
    first = mission.meta["first_waypoint_seq"]
    n = mission.meta["lead_in_points"]
    chain = mission.items[first - 1 - n:first + 1]      # lead-in start, its points, the first target
    assert n > 0 and all(it.command == M.MAV_CMD_NAV_WAYPOINT for it in chain)
    xy = np.array([pm.frame.to_local(it.x / 1e7, it.y / 1e7) for it in chain], dtype=float)
    a, b = xy[0], xy[-1]
    assert float(np.hypot(*(b - a))) == pytest.approx(400.0, abs=0.05)
    u = (b - a) / np.hypot(*(b - a))
    across = (xy - a) @ np.array([-u[1], u[0]])
    along = (xy - a) @ u
    assert np.abs(across).max() < 0.05 and np.all(np.diff(along) > 0)
    gaps, mids = np.diff(along), 0.5 * (along[1:] + along[:-1])
    near = np.minimum(mids, 400.0 - mids) <= 120.0
    assert np.all(gaps[near][:-1] <= 80.0 / 3 + 0.05), gaps        # the last gap: the 15 m clearance
    assert 400.0 - along[-2] >= 15.0
    assert all(it.param2 == 80.0 for it in chain[1:-1])


# --------------------------------------------------------------------------- PX4: the last target on a straight
QUICK_PX4 = ([47.401, 47.401], [8.544, 8.548])          # sitl_scenarios/quick_px4.toml
AWAY_FROM_HOME = ([47.401, 47.404], [8.5456, 8.5462])    # heading north: the landing orbit lies behind
PX4_HOME = (47.397742, 8.545594, 488.0)


def _px4_switch_m(ground_speed_mps):
    """PX4 completes a fixed-wing NAV_WAYPOINT within max(NAV_ACC_RAD 10 m, NPFG_SW_DST_MLT 0.32 x
    ground speed x NPFG_PERIOD 10 s x NPFG_DAMPING 0.7) of it (navigator mission_block.cpp, npfg
    DirectionalGuidance.cpp, their defaults) and then follows the line to the next item."""
    return max(10.0, 0.32 * ground_speed_mps * 10.0 * 0.7)


@pytest.mark.parametrize("end", ["rtl", "loiter", "land"])
@pytest.mark.parametrize("where", [QUICK_PX4, AWAY_FROM_HOME])
def test_px4_last_target_is_passed_on_a_straight_into_its_run_out(end, where):
    """Where PX4 completes the last target (up to the switch distance d before it, on the leg into
    it) it starts following the line to the run-out: it is d sin(delta) off that line, delta the turn
    at the target. The leg into the target is a straight at least d long, the turn nil (the plan's
    end heading is left free: a heading fixed for the landing orbit ends the tour on an arc into the
    target), and the turn to the end begins a turn radius past the target. Geodesics by pyproj."""
    from pyproj import Geod

    geod = Geod(ellps="WGS84")
    t = Targets.from_lists(*where, source="t")
    vehicle = _vehicle("px4", airspeed_mps=15.0)
    pm = plan_mission(t, vehicle, MissionOptions(altitude_m=40.0, end=end, home=PX4_HOME, lead_in_m=100.0))
    items, rho = pm.mission.items, pm.rho
    last = pm.mission.meta["first_waypoint_seq"] + len(pm.waypoints) - 1
    prev, target, run_out = items[last - 1], items[last], items[last + 1]
    assert (target.x, target.y) == (round(where[0][-1] * 1e7), round(where[1][-1] * 1e7))
    assert prev.command == target.command == run_out.command == M.MAV_CMD_NAV_WAYPOINT

    def leg(a, b):
        az12, az21, dist = geod.inv(a.y / 1e7, a.x / 1e7, b.y / 1e7, b.x / 1e7)
        return az12, az21 + 180.0, dist

    _, arriving, into = leg(prev, target)
    leaving, _, out = leg(target, run_out)
    d = _px4_switch_m(15.0)
    assert d == pytest.approx(33.6)
    delta = math.radians((leaving - arriving + 180.0) % 360.0 - 180.0)
    assert into >= d and d * abs(math.sin(delta)) < 0.05
    assert out == pytest.approx(d + rho, abs=0.05) and out - d >= rho - 0.05
    assert items[last + 2].command == {"rtl": M.MAV_CMD_NAV_RETURN_TO_LAUNCH, "loiter": M.MAV_CMD_NAV_LOITER_UNLIM,
                                       "land": items[last + 2].command}[end]
    if end == "land":
        assert [it.command for it in items[-3:]] == [M.MAV_CMD_DO_LAND_START, M.MAV_CMD_NAV_LOITER_TO_ALT,
                                                    M.MAV_CMD_NAV_LAND]


def test_ardupilot_still_ends_its_tour_heading_for_the_landing_orbit():
    """ArduPilot's missions are as before: no run-out, and a landing whose orbit lies off the last
    target's course gets the tour re-planned to end heading for it (turn <= 10 deg there)."""
    from uavmission.pipeline import LAND_ENTRY_TURN_RAD, _landing_entry

    t = Targets.from_lists(*AWAY_FROM_HOME, source="t")
    pm = plan_mission(t, _vehicle("ardupilot", airspeed_mps=22.0),
                      MissionOptions(altitude_m=100.0, end="land", home=PX4_HOME))
    assert "run_out_m" not in pm.mission.meta
    entry = _landing_entry(pm.mission, pm.frame, pm.waypoints)
    assert entry is not None and entry[1] <= LAND_ENTRY_TURN_RAD


def test_a_placed_mission_fits_max_items_with_its_lead_in_waypoints():
    """The waypoints on the lead-in (and the climb-out's turn onto it) are not in the overhead's
    count: they come out of the sampling's budget until the mission fits (195 items came out as 198
    when only the nominal budget was cut once), and no path waypoint is within 15 m of a target."""
    targets = _recorded_targets()
    limit = 195
    pm = plan_mission(targets, _vehicle(airspeed_mps=22.0), MissionOptions(max_items=limit), APPROX)
    items = pm.mission.items
    assert len(items) <= limit and pm.mission.meta["placement"]["used"]
    assert pm.mission.meta["lead_in_points"] > 0
    from pyproj import Geod
    geod = Geod(ellps="WGS84")
    tlat, tlon = np.asarray(targets.lat_deg), np.asarray(targets.lon_deg)
    first = pm.mission.meta["first_waypoint_seq"]
    for it in items[first:]:
        if it.command != M.MAV_CMD_NAV_WAYPOINT:
            continue
        lat, lon = it.x / 1e7, it.y / 1e7
        _, _, d = geod.inv(np.full(len(tlat), lon), np.full(len(tlat), lat), tlon, tlat)
        assert d.min() < 0.05 or d.min() >= 15.0 - 0.05, (it.seq, d.min())
