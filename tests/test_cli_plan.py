"""`uavmission plan`: outputs read back by real readers (MAVSDK, pymavlink); bad input -> one line, exit 2, no file."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from test_formats_mavsdk import Importer  # MAVSDK MissionRaw importers, offline

from conftest import FIXTURES
from uavmission.cli import main
from uavmission.mavlink import mavlink as M

TARGETS = FIXTURES / "mission" / "sitl_flights_targets.csv"
FAST = ["--method", "approx"]


def run(capsys, *argv):
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse errors
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture
def targets(tmp_path):
    p = tmp_path / "targets.csv"
    shutil.copy(TARGETS, p)
    return p


def f32(v):
    return float(np.float32(v))


@pytest.fixture(scope="module")
def ardupilot_importer():
    imp = Importer(M.MAV_AUTOPILOT_ARDUPILOTMEGA)
    yield imp
    imp.sdk.destroy()


def _same_items(ours, theirs):
    assert len(ours) == len(theirs)
    for a, b in zip(ours, theirs):
        assert (a.command, a.x, a.y, a.autocontinue) == (b.command, b.x, b.y, b.autocontinue), a
        assert a.frame == b.frame or (a.frame, b.frame) == (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT)
        for name in ("param1", "param2", "param3", "param4", "z"):
            assert f32(getattr(a, name)) == f32(getattr(b, name)), (a, name)


def test_plan_all_outputs_read_by_real_readers(capsys, tmp_path, targets, ardupilot_importer):
    from pymavlink import mavparm, mavwp

    from uavmission.formats import read_targets
    from uavmission.pipeline import plan_mission

    out = {k: tmp_path / f"m.{k}" for k in ("plan", "waypoints", "png", "param", "geojson", "kml")}
    # waypoints on the path (--placement plain): what the readers see is the same kind of items
    # either way, and placing them twice (command and API) would double the test's time
    code, stdout, err = run(capsys, "plan", targets, "-o", out["plan"], "--waypoints", out["waypoints"],
                            "--plot", out["png"], "--params", out["param"], "--geojson", out["geojson"],
                            "--kml", out["kml"], "--airspeed", 22, "--bank", 65,
                            "--l1-period", 15, "--end", "loiter", "--placement", "plain", "--json", *FAST)
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["turn_radius_m"] == 79.0 and summary["targets"] == 10
    assert summary["vehicle"]["rule"] == "L1" and summary["method"] == "approx"

    from uavmission.mission import MissionOptions
    from uavmission.plan import PlannerOptions
    from uavmission.vehicle import VehicleModel
    ours = plan_mission(read_targets(targets), VehicleModel.from_options(airspeed_mps=22, bank_deg=65, l1_period_s=15),
                        MissionOptions(end="loiter", placement="plain"), PlannerOptions(method="approx")).mission
    assert summary["items"] == len(ours.items)
    # MAVSDK (ArduPilot System) imports the .plan: plannedHomePosition as item 0, then exactly our items
    res = ardupilot_importer.raw.import_qgroundcontrol_mission_from_string(out["plan"].read_text())
    _same_items(ours.items[1:], res.mission_items[1:])
    hm = res.mission_items[0]
    assert (hm.x, hm.y) == (ours.items[0].x, ours.items[0].y)
    # pymavlink's MAVWPLoader reads the .waypoints: home first, every item
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(out["waypoints"])) == len(ours.items)
    for it, w in zip(ours.items, [loader.wp(i) for i in range(loader.count())]):
        assert (w.command, w.frame) == (it.command, it.frame)
        assert abs(w.x - it.x / 1e7) < 1e-8 and abs(w.y - it.y / 1e7) < 1e-8 and f32(w.param2) == f32(it.param2)
    # pymavlink's parameter loader reads the ArduPlane .param
    p = mavparm.MAVParmDict()
    assert p.load(str(out["param"]))
    assert (p["ROLL_LIMIT_DEG"], p["NAVL1_PERIOD"], p["WP_LOITER_RAD"], p["AIRSPEED_CRUISE"]) == (65, 15, 79, 22)
    assert out["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the maps parse (json / ElementTree) and hold the targets at their positions
    import xml.etree.ElementTree as ET
    gj = json.loads(out["geojson"].read_text())
    pts = [f["geometry"]["coordinates"] for f in gj["features"] if f["geometry"]["type"] == "Point"
           and f["properties"].get("layer") == "targets"]
    want = read_targets(targets)
    assert len(pts) == len(want)
    np.testing.assert_allclose([[p[1], p[0]] for p in pts], np.column_stack([want.lat_deg, want.lon_deg]),
                               atol=2e-8)
    assert ET.parse(out["kml"]).getroot().tag.endswith("kml")


def test_default_method_is_optimal(capsys, tmp_path, targets):
    code, stdout, err = run(capsys, "plan", targets, "--radius", 80, "--json")
    assert code == 0, err
    s = json.loads(stdout)
    assert s["method"] == "optimal" and s["length_m"] == pytest.approx(3744.50, abs=0.05)
    assert s["lower_bound_m"] <= s["length_m"]


def test_px4_plan_and_params(capsys, tmp_path, targets):
    from uavmission.formats import read_targets
    from uavmission.mission import MissionOptions
    from uavmission.pipeline import local_frame, plan_mission
    from uavmission.plan import PlannerOptions
    from uavmission.vehicle import VehicleModel

    plan, params = tmp_path / "p.plan", tmp_path / "p.params"
    code, _, err = run(capsys, "plan", targets, "-o", plan, "--params", params, "--airspeed", 18,
                       "--firmware", "px4", "--takeoff-heading", 90, "--end", "land", "--home",
                       "47.397742,8.545594,488", *FAST)
    assert code == 0, err
    t = read_targets(targets)
    east_at_home = local_frame(t).heading_from_compass(90.0, 47.397742, 8.545594)  # compass 90 at home
    assert east_at_home == pytest.approx(0.0, abs=1e-3)
    ours = plan_mission(t, VehicleModel.from_options("px4", airspeed_mps=18),
                        MissionOptions(end="land", takeoff_heading_rad=east_at_home, home=(47.397742, 8.545594, 488)),
                        PlannerOptions(method="approx")).mission
    imp = Importer(M.MAV_AUTOPILOT_PX4)
    try:  # MAVSDK with a PX4 System: exactly our items, no home inserted
        res = imp.raw.import_qgroundcontrol_mission_from_string(plan.read_text())
        _same_items(ours.items, res.mission_items)
    finally:
        imp.sdk.destroy()
    doc = json.loads(plan.read_text())
    assert doc["mission"]["firmwareType"] == M.MAV_AUTOPILOT_PX4
    assert doc["mission"]["items"][0]["command"] == M.MAV_CMD_NAV_TAKEOFF
    rows = [line.split("\t") for line in params.read_text().splitlines() if not line.startswith("#")]
    vals = {r[2]: float(r[3]) for r in rows}
    rho = 1.2 * 18 ** 2 / (9.80665 * math.tan(math.radians(50)))
    assert vals["FW_R_LIM"] == 50.0 and vals["NAV_LOITER_RAD"] == pytest.approx(rho, abs=1e-5)


def test_replan_a_straight_line_mission(capsys, tmp_path, targets):
    """A .waypoints with one waypoint per target (home first) is re-planned through the same targets."""
    from uavmission.formats import read_targets
    from uavmission.formats.wpl import write_wpl
    from uavmission.mission import Home, Mission, MissionItem

    t = read_targets(targets)
    items = [MissionItem.at(0, M.MAV_CMD_NAV_WAYPOINT, 47.397742, 8.545594, 488.0, frame=M.MAV_FRAME_GLOBAL)]
    items += [MissionItem.at(i + 1, M.MAV_CMD_NAV_WAYPOINT, a, b, 100.0) for i, (a, b) in
              enumerate(zip(t.lat_deg, t.lon_deg))]
    naive = tmp_path / "naive.waypoints"
    naive.write_text(write_wpl(Mission(items=tuple(items), home=Home(47.397742, 8.545594, 488.0))))
    code, stdout, err = run(capsys, "plan", naive, "-o", tmp_path / "dubins.plan", "--radius", 80, "--json", *FAST)
    assert code == 0, err
    s = json.loads(stdout)
    assert s["targets"] == len(t) and s["turn_radius_m"] == 80.0
    doc = json.loads((tmp_path / "dubins.plan").read_text())
    pos = {(round(it["params"][4] * 1e7), round(it["params"][5] * 1e7)) for it in doc["mission"]["items"]}
    assert all((round(a * 1e7), round(b * 1e7)) in pos for a, b in zip(t.lat_deg, t.lon_deg))


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


BAD = [
    (["--radius", 0], "turn radius"),
    (["--radius", "nan"], "turn radius"),
    (["--radius", "abc"], "invalid float"),
    (["--radius", 50, "--bank", 30], "cannot be combined with --radius"),
    ([], "--airspeed"),
    (["--airspeed", 22, "--bank", 95], "below 90"),
    (["--radius", 50, "--tolerance", 0], "tolerance"),
    (["--radius", 50, "--max-items", 8], "max items is 8"),
    (["--radius", 50, "--end", "land"], "--home"),
    (["--radius", 50, "--home", "47.4"], "--home"),
    (["--radius", 50, "--home", "95,8"], "--home"),
    (["--radius", 50, "--firmware", "generic", "--params", "{tmp}/x.param"], "--params needs"),
    (["--radius", 50, "--land-heading", 90], "--land-heading"),
    (["--radius", 50, "--end", "fly-away"], "invalid choice"),
    (["--radius", 50, "-o", "{tmp}/nofolder/m.plan"], "does not exist"),
    (["--radius", 50, "-o", "{tmp}/m.kmz"], "expected a file ending"),
    (["--radius", 50, "--takeoff-heading", "inf"], "--takeoff-heading"),
]


@pytest.mark.parametrize("extra, words", BAD)
def test_bad_arguments_one_line_exit2_no_file(capsys, tmp_path, targets, extra, words):
    extra = [str(a).replace("{tmp}", str(tmp_path)) for a in extra]
    before = set(tmp_path.iterdir())
    code, _, err = run(capsys, "plan", targets, "-o", tmp_path / "out.plan", "--waypoints",
                       tmp_path / "out.waypoints", *FAST, *extra)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("uavmission") and words in lines[0], err
    assert set(tmp_path.iterdir()) == before  # nothing written, no temp files left


@pytest.mark.parametrize("text, words", [
    ("lat,lon\n47.40,8.55\n47.41,abc\n", "line 3"),
    ("lat,lon\n47.40,8.55\n", "2"),
    ("lat,lon\n47.40,8.55\n47.40,8.55\n47.41,8.56\n", "line 3 is the same place as line 2"),
    ("lat,lon\n47.40,8.55\n147.41,8.56\n", "line 3"),
    ("lat,lon,speed\n47.40,8.55,3\n47.41,8.56,3\n", "speed"),
])
def test_bad_targets_file(capsys, tmp_path, text, words):
    src = _write(tmp_path, "bad.csv", text)
    before = set(tmp_path.iterdir())
    code, _, err = run(capsys, "plan", src, "-o", tmp_path / "out.plan", "--radius", 30, *FAST)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "bad.csv" in lines[0] and words in lines[0], err
    assert set(tmp_path.iterdir()) == before


def test_console_script_one_line_no_traceback(tmp_path, targets):
    exe = shutil.which("uavmission", path=str(__import__("pathlib").Path(sys.executable).parent))
    r = subprocess.run([exe, "plan", str(tmp_path / "missing.csv"), "-o", str(tmp_path / "m.plan"), "--radius", "50"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "missing.csv" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "m.plan").exists()


@pytest.mark.parametrize("firmware", ["ardupilot", "px4"])
def test_plan_end_land_validates_clean_by_default(capsys, tmp_path, targets, firmware):
    # the default approach: 40 m over 40 / tan 4 deg = 572 m, inside PX4's FW_LND_ANG (5 deg,
    # its feasibility check rejects steeper) -- and no finding of any kind from validate
    # -- once the vehicle has the parameters plan --params writes (ArduPlane arms a mission with
    # DO_LAND_START only with RTL_AUTOLAND set)
    out, params = tmp_path / "m.plan", tmp_path / ("m.param" if firmware == "ardupilot" else "m.params")
    code, _, err = run(capsys, "plan", targets, "--airspeed", "22", "--firmware", firmware, "--end", "land",
                       "--home", "47.397742,8.545594,488", "-o", out, "--params", params)
    assert code == 0, err
    assert ("RTL_AUTOLAND" in err) == (firmware == "ardupilot")      # plan says what the vehicle needs
    code, stdout, _ = run(capsys, "validate", out, "--airspeed", "22", "--json", "--params", params)
    doc = json.loads(stdout)
    assert code == 0 and doc["findings"] == [], doc["findings"]
    code, stdout, _ = run(capsys, "validate", out, "--airspeed", "22", "--json")
    codes = [(f["code"], f["severity"]) for f in json.loads(stdout)["findings"]]
    assert codes == ([("vehicle-param", "warning")] if firmware == "ardupilot" else [])
    items = json.loads(out.read_text())["mission"]["items"]
    loiter, land = items[-2], items[-1]
    assert [loiter["command"], land["command"]] == [M.MAV_CMD_NAV_LOITER_TO_ALT, M.MAV_CMD_NAV_LAND]
    from pyproj import Geod
    d = Geod(ellps="WGS84").inv(loiter["params"][5], loiter["params"][4], land["params"][5], land["params"][4])[2]
    run_m = math.sqrt(d ** 2 - loiter["params"][1] ** 2)     # the tangent from the orbit to touchdown
    assert math.degrees(math.atan2(loiter["params"][6], run_m)) == pytest.approx(4.0, abs=0.05)


def test_planner_flags_that_do_not_apply_are_one_line_errors(capsys, tmp_path, targets):
    out = str(tmp_path / "x.plan")
    for extra, words in ((["--method", "approx", "--gap", "1"], "--gap only apply to --method optimal"),
                         (["--method", "approx", "--closed"], "--closed only apply"),
                         (["--time-budget", "5"], "--time-budget was replaced"),
                         (["--max-rounds", "0"], "--max-rounds must be >= 1"),
                         (["--gap", "-1"], "--gap must be")):
        code, _, err = run(capsys, "plan", targets, "--radius", 80, "-o", out, *extra)
        assert code == 2 and words in err and err.count("\n") == 1, (extra, err)
        assert not os.path.exists(out)


def test_gap_is_in_percent_and_the_work_budget_is_reported(capsys, tmp_path, targets):
    code, stdout, err = run(capsys, "plan", targets, "--radius", 80, "--gap", "2", "--json")
    assert code == 0, err
    s = json.loads(stdout)
    assert s["gap"] <= 0.02 and s["stopped"] in ("gap", "exact")
    code, stdout, err = run(capsys, "plan", targets, "--radius", 80, "--gap", "0", "--max-rounds", "2",
                             "-o", tmp_path / "m.plan")
    assert code == 0, err
    assert "the work budget (2 rounds) ran out before the gap was reached" in stdout


def test_plot_without_matplotlib_is_one_line_naming_the_extra(capsys, tmp_path, targets, monkeypatch):
    import importlib.util
    monkeypatch.setitem(sys.modules, "matplotlib", None)      # as if it were not installed
    assert importlib.util.find_spec("matplotlib") is None
    out = tmp_path / "m.plan"
    code, _, err = run(capsys, "plan", targets, "--radius", 80, "-o", out, "--plot", tmp_path / "m.png")
    assert code == 2 and err.count("\n") == 1
    assert "--plot needs matplotlib" in err and "uavmission[plot]" in err
    assert not out.exists()


@pytest.mark.parametrize("given", [None, 250.0], ids=["chosen", "given"])
def test_plan_says_the_take_off_heading_it_planned_for(capsys, tmp_path, targets, given):
    """The climb-out heading the mission is planned for, in compass degrees at home: PX4's
    NAV_TAKEOFF is at the climb's end on it, so pyproj's azimuth from home to that item is it."""
    from pyproj import Geod

    home = (47.397742, 8.545594)
    plan = tmp_path / "p.plan"
    extra = [] if given is None else ["--takeoff-heading", given]
    code, out, err = run(capsys, "plan", targets, "-o", plan, "--airspeed", 18, "--firmware", "px4",
                         "--home", "47.397742,8.545594,488", "--json", *extra, *FAST)
    assert code == 0, err
    s = json.loads(out)
    takeoff = json.loads(plan.read_text())["mission"]["items"][0]
    assert takeoff["command"] == M.MAV_CMD_NAV_TAKEOFF
    az, _, dist = Geod(ellps="WGS84").inv(home[1], home[0], takeoff["params"][5], takeoff["params"][4])
    assert dist > 50
    assert abs((s["takeoff_heading_deg"] - az + 180) % 360 - 180) < 0.05, (s["takeoff_heading_deg"], az)
    assert s["takeoff_heading_given"] is (given is not None)
    if given is not None:
        assert s["takeoff_heading_deg"] == pytest.approx(given, abs=1e-6)
    code, out, err = run(capsys, "plan", targets, "-o", plan, "--airspeed", 18, "--firmware", "px4",
                         "--home", "47.397742,8.545594,488", *extra, *FAST)
    line = next(x for x in out.splitlines() if x.startswith("take-off:"))
    assert f"climb-out on {s['takeoff_heading_deg']:.0f} deg" in line
    assert ("as given" in line) is (given is not None) and ("--takeoff-heading" in line) is (given is None)
