"""Every shipped scenario goes up to upload-and-verify against a real autopilot
stack (MAVSDK 4.x in-process AUTOPILOT with MissionRawServer); the scenario
format's errors; the naive-vs-Dubins comparison checked against independent
references (pyproj.Geod distances, MAVSDK's own decoding of the received items)."""

from __future__ import annotations

import functools
import math
import json

import numpy as np
import pytest
from pyproj import Geod

from conftest import ROOT, free_udp_port
from uavmission.cli import main
from uavmission.errors import InputError
from uavmission.link.vehicle_sim import MavsdkVehicle
from uavmission.mavlink import mavlink
from uavmission.sitl.run import prepare, run
from uavmission.sitl.scenario import load_scenario

SCENARIOS = sorted((ROOT / "sitl_scenarios").glob("*.toml"))
GEOD = Geod(ellps="WGS84")
# one xdist worker runs this module, so that each scenario is planned once (_prepared)
pytestmark = pytest.mark.xdist_group("scenarios")
REQUIRED = {"survey_line", "zigzag_tight", "closed_loop", "long_route_200", "antimeridian", "landing"}


@functools.lru_cache(maxsize=None)
def _prepared(path):
    """prepare(path), once per scenario for this module. The 200-target route is prepared with
    its waypoints on the planned path (placement "plain": moving 600 of them for the flight model
    takes minutes and is tested on its own; the plain mission is the larger upload, 633 items)."""
    return prepare(path, placement="plain" if path.stem == "long_route_200" else None)


def _fields(it):
    return (it.seq, it.frame, it.command, it.autocontinue, np.float32(it.param1), np.float32(it.param2),
            np.float32(it.param3), np.float32(it.param4), it.x, it.y, np.float32(it.z))


def test_the_required_scenarios_are_shipped():
    assert REQUIRED <= {p.stem for p in SCENARIOS}
    for p in SCENARIOS:
        sc = load_scenario(p)
        assert sc.description and len(sc.targets) >= 2


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_scenario_uploads_and_verifies_on_mavsdk_autopilot(path):
    pr = _prepared(path)
    dub = pr.variants[0]
    assert dub.name == "dubins" and dub.report.ok, dub.report.to_table()
    port = free_udp_port()
    with MavsdkVehicle(port) as vehicle:
        res = run(path, f"udpout:127.0.0.1:{port}", prepared=pr)
        received = vehicle.wait_mission(timeout_s=10)
    assert res.uploaded == "dubins" and res.ok, res.notes
    assert res.prepared.variants[0].upload["verified"] is True
    # the autopilot holds exactly our items, as MAVSDK decoded them
    assert [_fields(a) for a in received] == [_fields(b) for b in dub.mission.items]
    # every target is one of the received waypoints, in order
    assert len(dub.target_seqs) == len(pr.targets)
    for seq, la, lo in zip(dub.target_seqs, pr.targets.lat_deg, pr.targets.lon_deg):
        it = received[seq]
        assert it.command == mavlink.MAV_CMD_NAV_WAYPOINT
        assert GEOD.inv(lo, la, it.y / 1e7, it.x / 1e7)[2] < 0.02
    up = [c for c in res.checks if c.name.startswith("upload")]
    assert up and up[0].ok is True
    assert all(c.ok is None for c in res.checks if not c.name.startswith("upload"))  # not flown: not measured


@pytest.mark.parametrize("name", ["closed_loop", "zigzag_tight", "zurich_zigzag"])
def test_loiter_ending_scenarios_validate_without_findings(name):
    # the loiter is entered tangentially at the last target: no turn there to judge
    pr = _prepared(ROOT / "sitl_scenarios" / f"{name}.toml")
    dub = pr.variants[0]
    assert dub.name == "dubins" and dub.mission.items[-1].command == mavlink.MAV_CMD_NAV_LOITER_UNLIM
    assert dub.report.ok and not dub.report.warnings, dub.report.to_table()


def test_long_route_has_200_targets_and_fits_the_ardupilot_budget():
    pr = _prepared(ROOT / "sitl_scenarios" / "long_route_200.toml")
    assert len(pr.targets) == 200
    assert 200 < len(pr.variants[0].mission.items) <= 700
    # the Dubins path through the targets can never be shorter than the straight legs (Geod)
    t = pr.targets
    straight = sum(GEOD.inv(t.lon_deg[i], t.lat_deg[i], t.lon_deg[i + 1], t.lat_deg[i + 1])[2] for i in range(199))
    assert pr.variants[1].planned_length_m == pytest.approx(straight, rel=1e-5)
    assert pr.variants[0].planned_length_m >= straight


def test_naive_mission_is_one_default_waypoint_per_target():
    pr = _prepared(ROOT / "sitl_scenarios" / "zigzag_tight.toml")
    dub, naive = pr.variants
    nav = [it for it in naive.mission.items if it.command == mavlink.MAV_CMD_NAV_WAYPOINT][1:]  # [0]: home
    assert len(nav) == len(pr.targets)
    for it, la, lo in zip(nav, pr.targets.lat_deg, pr.targets.lon_deg):
        assert GEOD.inv(lo, la, it.lon_deg, it.lat_deg)[2] < 0.02
        assert it.params == (0.0, 0.0, 0.0, 0.0)
    # same skeleton: take-off first, the same end
    cmds = [it.command for it in naive.mission.items]
    assert mavlink.MAV_CMD_NAV_TAKEOFF in cmds[:3]
    assert naive.mission.items[-1].command == dub.mission.items[-1].command
    # adjacent targets < 2 rho: the straight-leg mission is not flyable, the planned one is
    t = pr.targets
    d = [GEOD.inv(t.lon_deg[i], t.lat_deg[i], t.lon_deg[i + 1], t.lat_deg[i + 1])[2] for i in range(len(t) - 1)]
    assert max(d) < 2 * pr.rho_m
    assert naive.report.errors and not dub.report.errors
    assert {"turn-too-tight", "leg-too-short"} & naive.report.codes("error")
    assert naive.planned_length_m == pytest.approx(sum(d), rel=1e-6)
    assert dub.planned_length_m > naive.planned_length_m


def test_closed_loop_naive_returns_to_the_first_target():
    pr = _prepared(ROOT / "sitl_scenarios" / "closed_loop.toml")
    nav = [it for it in pr.variants[1].mission.items if it.command == mavlink.MAV_CMD_NAV_WAYPOINT][1:]
    assert len(nav) == len(pr.targets) + 1
    assert (nav[-1].x, nav[-1].y) == (nav[0].x, nav[0].y)


def test_antimeridian_scenario_plans_short_legs():
    """Across longitude 180 the legs are a few hundred metres, not 40 000 km."""
    pr = _prepared(ROOT / "sitl_scenarios" / "antimeridian.toml")
    lon = pr.targets.lon_deg
    assert lon.max() > 179.9 and lon.min() < -179.9
    t = pr.targets
    straight = sum(GEOD.inv(t.lon_deg[i], t.lat_deg[i], t.lon_deg[i + 1], t.lat_deg[i + 1])[2]
                   for i in range(len(t) - 1))
    assert straight < 5000
    assert pr.variants[1].planned_length_m == pytest.approx(straight, rel=1e-5)
    assert straight <= pr.variants[0].planned_length_m < 1.5 * straight


def test_landing_scenario_ends_with_a_landing_at_home():
    pr = _prepared(ROOT / "sitl_scenarios" / "landing.toml")
    items = pr.variants[0].mission.items
    cmds = [it.command for it in items]
    assert cmds[-1] == mavlink.MAV_CMD_NAV_LAND and mavlink.MAV_CMD_DO_LAND_START in cmds
    land = items[-1]
    assert GEOD.inv(8.545594, 47.397742, land.lon_deg, land.lat_deg)[2] < 1.0


def test_cli_run_json_against_mavsdk(capsys):
    port = free_udp_port()
    with MavsdkVehicle(port) as vehicle:
        rc = main(["sitl", "run", str(ROOT / "sitl_scenarios" / "survey_line.toml"),
                   "--connect", f"udpout:127.0.0.1:{port}", "--json"])
        vehicle.wait_mission(timeout_s=5)
    out = capsys.readouterr().out
    assert rc == 0
    doc = json.loads(out)
    assert doc["uploaded"] == "dubins" and doc["ok"] is True and doc["flown"] is None
    names = [v["name"] for v in doc["variants"]]
    assert names == ["dubins", "naive"]
    assert doc["variants"][0]["upload"]["verified"] is True
    assert doc["variants"][1]["upload"] is None


def test_cli_run_flies_a_mission_file_as_it_is(tmp_path, capsys):
    """A .plan is uploaded as it is: its waypoints are the targets."""
    from uavmission.formats import read_mission, write_mission
    pr = _prepared(ROOT / "sitl_scenarios" / "survey_line.toml")
    plan = tmp_path / "line.plan"
    write_mission(plan, pr.variants[0].mission)
    port = free_udp_port()
    with MavsdkVehicle(port) as vehicle:
        rc = main(["sitl", "run", str(plan), "--connect", f"udpout:127.0.0.1:{port}"])
        received = vehicle.wait_mission(timeout_s=5)
    out = capsys.readouterr().out
    assert rc == 0, out
    assert [_fields(a) for a in received] == [_fields(b) for b in read_mission(plan).items]
    assert "mission" in out and "OK" in out.splitlines()[-1]


def test_run_refuses_to_upload_a_mission_with_errors(tmp_path):
    """The naive zig-zag is not flyable: asked to upload it, the run stops before the link."""
    path = ROOT / "sitl_scenarios" / "zigzag_tight.toml"
    res = run(path, "udpout:127.0.0.1:9", variant="naive", prepared=_prepared(path))
    assert res.uploaded is None and not res.ok
    assert "validation error" in res.notes[0]


def test_cli_mission_file_with_unflyable_turns_is_not_uploaded(tmp_path, capsys):
    from uavmission.formats import write_mission
    pr = _prepared(ROOT / "sitl_scenarios" / "zigzag_tight.toml")
    plan = tmp_path / "naive.plan"
    write_mission(plan, pr.variants[1].mission)
    rc = main(["sitl", "run", str(plan), "--connect", "udpout:127.0.0.1:9", "--radius", "80", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 1 and doc["uploaded"] is None and doc["ok"] is False
    assert doc["variants"][0]["validate"]["errors"] >= 1
    assert any("not uploaded" in n for n in doc["notes"])


def test_no_vehicle_is_a_link_error_exit_1(capsys):
    from uavmission.errors import LinkError
    port = free_udp_port()
    scen = ROOT / "sitl_scenarios" / "survey_line.toml"
    with pytest.raises(LinkError, match="HEARTBEAT"):
        run(scen, f"udpout:127.0.0.1:{port}", heartbeat_timeout_s=0.5, prepared=_prepared(scen))


def test_placement_plain_keeps_the_waypoints_on_the_planned_path(capsys):
    path = ROOT / "sitl_scenarios" / "zigzag_tight.toml"
    placed, plain = _prepared(path), prepare(path, naive=False, placement="plain")
    assert placed.variants[0].mission.meta["placement"]["used"] is True
    assert "placement" not in plain.variants[0].mission.meta
    # every sampled waypoint of the plain mission is on the planned Dubins path: its distance to the
    # nearest chord of the path's dense samples (pyproj.Geod lengths, Heron's formula) is within
    # the 1 m sampling tolerance
    v = plain.variants[0]
    lat, lon = np.asarray(v.planned_path.lat_deg), np.asarray(v.planned_path.lon_deg)
    first = v.mission.meta["first_waypoint_seq"]
    checked = 0
    for it in v.mission.items[first:]:
        if it.command != mavlink.MAV_CMD_NAV_WAYPOINT:
            continue
        k = int(np.argmin(np.hypot(lat - it.lat_deg, (lon - it.lon_deg) * math.cos(math.radians(it.lat_deg)))))
        best = math.inf
        for i in (k - 1, k):
            if i < 0 or i + 1 >= len(lat):
                continue
            a = GEOD.inv(it.lon_deg, it.lat_deg, lon[i], lat[i])[2]
            b = GEOD.inv(it.lon_deg, it.lat_deg, lon[i + 1], lat[i + 1])[2]
            c = GEOD.inv(lon[i], lat[i], lon[i + 1], lat[i + 1])[2]
            if c < 1e-9 or abs(a * a - b * b) >= c * c:   # the foot is outside the chord
                best = min(best, a, b)
            else:
                s_ = 0.5 * (a + b + c)
                best = min(best, 2.0 * math.sqrt(max(s_ * (s_ - a) * (s_ - b) * (s_ - c), 0.0)) / c)
        assert best <= 1.0 + 0.05, (it.seq, best)
        checked += 1
    assert checked >= 10
    # a mission file is flown as it is: no placement to choose
    assert main(["sitl", "run", "x.plan", "--placement", "plain", "--connect", "udpout:127.0.0.1:9"]) == 2
    assert "--placement applies to a scenario" in capsys.readouterr().err


# ----------------------------------------------------------------------------- the format
GOOD = """
[scenario]
name = "t"
[targets]
points = [[47.40, 8.54], [47.41, 8.55]]
[vehicle]
radius_m = 80
"""


@pytest.mark.parametrize("text, needle", [
    (GOOD.replace("[vehicle]", "[vehicel]"), "unknown table [vehicel]"),
    (GOOD.replace("radius_m = 80", "radius = 80"), "[vehicle] radius: unknown key"),
    (GOOD.replace("radius_m = 80", 'radius_m = "80"'), "[vehicle] radius_m: expected int/float"),
    (GOOD.replace("radius_m = 80", "radius_m = -5"), "[vehicle] radius_m: must be > 0"),
    (GOOD.replace("radius_m = 80", "bank_deg = 30"), "[vehicle] needs radius_m or airspeed_mps"),
    (GOOD.replace("[47.40, 8.54], ", "[97.40, 8.54], "), "points[0]: latitude 97.4"),
    (GOOD.replace("[47.40, 8.54], ", "[47.40], "), "points[0]: expected [lat, lon]"),
    (GOOD.replace("[47.40, 8.54], ", ""), "needs at least 2"),
    (GOOD + '[landing]\nend = "land"\n', "needs a [home]"),
    (GOOD + '[landing]\nend = "ditch"\n', "[landing] end: 'ditch'"),
    (GOOD + '[plan]\nmethod = "fast"\n', "[plan] method: 'fast'"),
    (GOOD + "[plan]\nclosed = 1\n", "[plan] closed: expected bool"),
    (GOOD + '[plan]\nkeep_radius = "yes"\n', "[plan] keep_radius: expected bool"),
    (GOOD.replace('name = "t"', 'name = "t"\nfirmware = "inav"'), "[scenario] firmware: 'inav'"),
    (GOOD.replace("[targets]\n", '[targets]\nfile = "x.csv"\n'), "exactly one of points"),
    (GOOD.replace("radius_m = 80", "radius_m = 80\nradius_m = 90"), "not valid TOML"),
    (GOOD + "[params]\nRTL_AUTOLAND = \"2\"\n", "[params] RTL_AUTOLAND: expected int/float"),
    (GOOD + "[params]\n\"RTL-AUTOLAND\" = 2\n", "[params] RTL-AUTOLAND: not a parameter name"),
    ("\x00\xff", "not"),
])
def test_bad_scenarios_are_one_line_exit_2(tmp_path, capsys, text, needle):
    p = tmp_path / "bad.toml"
    p.write_bytes(text.encode("latin-1") if text.startswith("\x00") else text.encode())
    with pytest.raises(InputError) as ei:
        load_scenario(p)
    assert needle in str(ei.value) and str(p) in str(ei.value)
    rc = main(["sitl", "run", str(p), "--connect", "udpout:127.0.0.1:9"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err


def test_scenario_targets_file_relative_to_the_scenario(tmp_path):
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "pts.csv").write_text("lat,lon\n47.40,8.54\n47.41,8.55\n47.40,8.56\n")
    p = tmp_path / "s.toml"
    p.write_text('[targets]\nfile = "t/pts.csv"\n[vehicle]\nairspeed_mps = 20\nbank_deg = 30\n'
                 '[plan]\nstart_heading_deg = 90\n[expect]\nmax_miss_m = 3\n')
    sc = load_scenario(p)
    assert len(sc.targets) == 3 and sc.name == "s" and sc.expect.max_miss_m == 3
    vehicle, mission, planner = sc.planning_options()
    # compass 90 = east at the first target; the plane's x axis there is east to within the
    # meridian convergence of a point ~600 m from the frame's origin (~0.006 deg)
    assert planner.start_heading == pytest.approx(0.0, abs=2e-4)
    assert vehicle.airspeed_mps == 20 and vehicle.bank_deg == 30 and vehicle.radius_m is None
    assert mission.tolerance_m == 1.0 and planner.method == "optimal"
    missing = tmp_path / "m.toml"
    missing.write_text('[targets]\nfile = "nope.csv"\n[vehicle]\nradius_m = 50\n')
    with pytest.raises(InputError, match="nope.csv"):
        load_scenario(missing)


def test_ardupilot_scenario_is_planned_for_the_simulators_parameters(tmp_path):
    # quick_arduplane names no navigation parameter: it is planned for what the simulator `sitl run`
    # starts flies -- ArduPilot's SITL plane.parm (Tools/autotest/models/plane.parm: ROLL_LIMIT_DEG 65,
    # NAVL1_PERIOD 15, WP_RADIUS 50), not ArduPlane's firmware defaults (45, 17, 90)
    vehicle, _, _ = load_scenario(ROOT / "sitl_scenarios" / "quick_arduplane.toml").planning_options()
    assert (vehicle.param("ROLL_LIMIT_DEG"), vehicle.param("NAVL1_PERIOD"), vehicle.param("WP_RADIUS")) == (65, 15, 50)
    src = {pv.name: pv.source for pv in vehicle.param_sources()}
    assert src["ROLL_LIMIT_DEG"].startswith("arduplane_sitl.parm line ")
    # rho = 4 zeta^2 x max(bank radius, L1 limit), whole metres (docs/flight.md): L1 = zeta P V / pi,
    # its tightest circle L1 / (4 zeta^2); the bank radius V^2 / (g tan 65 deg)
    v, zeta, period = 22.0, 0.75, 15.0
    l1 = zeta * period * v / math.pi
    bank = v * v / (9.80665 * math.tan(math.radians(65.0)))
    assert vehicle.turn_radius_m == math.ceil(4 * zeta ** 2 * max(bank, l1 / (4 * zeta ** 2)))
    # a scenario's own [params] and [vehicle] options still win over the simulator's file
    p = tmp_path / "s.toml"
    p.write_text('[targets]\npoints = [[47.40, 8.54], [47.41, 8.55]]\n[vehicle]\nairspeed_mps = 22\nbank_deg = 40\n'
                 '[params]\nNAVL1_PERIOD = 18\n')
    vehicle, _, _ = load_scenario(p).planning_options()
    assert vehicle.bank_deg == 40 and vehicle.l1_period_s == 18 and vehicle.param("WP_RADIUS") == 50
    # a scenario that gives its radius keeps the simulator's bank limit and L1 terms (the placement's
    # flight model and the look-ahead are the aircraft's)
    vehicle, _, _ = load_scenario(ROOT / "sitl_scenarios" / "zigzag_tight.toml").planning_options()
    assert (vehicle.turn_radius_m, vehicle.bank_deg, vehicle.l1_period_s) == (80.0, 65.0, 15.0)
    # PX4 scenarios get no ArduPilot file underneath
    vehicle, _, _ = load_scenario(ROOT / "sitl_scenarios" / "quick_px4.toml").planning_options()
    assert vehicle.param("WP_RADIUS") is None


def test_scenario_missions_are_validated_for_the_aircraft_they_were_planned_for():
    # quick_arduplane flies the simulator's plane.parm (65 deg, NAVL1_PERIOD 15) at 22 m/s: its turns
    # are checked against that aircraft's tightest turn, max(V^2 / (g tan 65 deg), L1 / (4 zeta^2)) --
    # the limit the waypoint placement keeps to -- not ArduPlane's 45 deg default (49.4 m); a given
    # radius (zigzag_tight: 80 m) is the radius checked
    v, zeta, period = 22.0, 0.75, 15.0
    tightest = max(v * v / (9.80665 * math.tan(math.radians(65.0))), zeta * period * v / math.pi / (4 * zeta ** 2))
    for name, radius in (("quick_arduplane", tightest), ("zigzag_tight", 80.0)):
        pr = prepare(ROOT / "sitl_scenarios" / f"{name}.toml", placement="plain")
        assert [vr.report.radius_m for vr in pr.variants] == [pytest.approx(radius, abs=0.01)] * 2, name


def test_scenario_params_are_the_vehicle_it_is_flown_with():
    sc = load_scenario(ROOT / "sitl_scenarios" / "landing.toml")
    assert sc.params == {"RTL_AUTOLAND": 2.0}
    pr = _prepared(ROOT / "sitl_scenarios" / "landing.toml")
    # with the scenario's RTL_AUTOLAND the landing's DO_LAND_START needs nothing more
    assert not [f for v in pr.variants for f in v.report.findings if f.code == "vehicle-param"]
    assert not [n for n in pr.notes if "RTL_AUTOLAND" in n]


@pytest.mark.parametrize("argv, env, needle", [
    ([], {"UAVMISSION_ARDUPLANE": ""}, "give --connect URL or set UAVMISSION_ARDUPLANE"),
    (["--speedup", "20", "--connect", "udpout:127.0.0.1:9"], {}, "--speedup sets the simulator"),
    (["--speedup", "0"], {}, "--speedup must be a finite number > 0"),
    (["--set-param", "RTL_AUTOLAND"], {}, "--set-param 'RTL_AUTOLAND': expected NAME=VALUE"),
    (["--set-param", "RTL AUTOLAND=2"], {}, "expected NAME=VALUE"),
    (["--set-param", "X=nan"], {}, "expected NAME=VALUE"),
])
def test_sitl_run_bad_simulator_options_are_one_line_exit_2(monkeypatch, capsys, argv, env, needle):
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    rc = main(["sitl", "run", str(ROOT / "sitl_scenarios" / "survey_line.toml"), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_a_generic_scenario_needs_a_connect_url(tmp_path, capsys):
    p = tmp_path / "g.toml"
    p.write_text(GOOD.replace('name = "t"', 'name = "t"\nfirmware = "generic"'))
    rc = main(["sitl", "run", str(p)])
    err = capsys.readouterr().err
    assert rc == 2 and "no simulator to start for it; give --connect URL" in err
