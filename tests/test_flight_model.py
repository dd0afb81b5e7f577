"""The flight model (uavmission.flight) against what ArduPlane SITL really did: the recorded flights
in tests/fixtures/sitl/flights (their missions read from the tlogs themselves, each track scored
from its GLOBAL_POSITION_INT), the L1 demand ArduPlane logged (NAV_CONTROLLER_OUTPUT), and the
facts of ArduPlane's waypoint logic read from its source (acceptance radius, finish line,
default turn distance). Parameter files: ArduPilot's own SITL plane.parm, and files laid out as
MAVProxy, Mission Planner and QGroundControl write them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import FIXTURES, ROOT
from uavmission.cli import main
from uavmission.errors import InputError
from uavmission.flight import kernel as K
from uavmission.flight.model import FlightModel, eas2tas
from uavmission.flight.predict import predict
from uavmission.formats import read_targets
from uavmission.mavlink import mavlink as M
from uavmission.mission import Home, Mission, MissionItem
from uavmission.sitl.flightlog import read_flight_log
from uavmission.sitl.score import score_log
from uavmission.vehicle import VehicleModel
from uavmission.vehicle_params import read_param_file

FLIGHTS = FIXTURES / "sitl" / "flights"
HOME = Home(47.397742, 8.545594, 488.0)
#: the parameters in force on the recorded flights (flights/RECORDING.md)
SITL_MODEL = dict(airspeed_mps=22.0, roll_limit_deg=65.0, l1_period_s=15.0, wp_radius_m=50.0, loiter_radius_m=80.0,
                  altitude_amsl_m=588.0)


def _recorded(name):
    log = read_flight_log(FLIGHTS / f"{name}.tlog")
    return log, Mission(items=tuple(log.mission), firmware="ardupilot", home=HOME)


@pytest.mark.parametrize("name", ["dubins_r080_acc80", "dubins_r080_acc0", "dubins_r023_acc40", "naive"])
def test_predicted_misses_match_the_recorded_flights(name):
    """Per target, the predicted closest approach against SITL's (launched north, as SITL's
    home faces): within 2.5 m at every target and 1.25 m on average -- for four missions whose
    misses range from 0 to 42 m. (The naive mission, long turns at the 65 deg bank limit, is the
    weakest: 1.19 m on average with the bank-dependent turn rate fitted to the 30 bench flights,
    1.00 m with the constant one it replaced, which predicted those flights' arcs 0.8 m tight.)"""
    t = read_targets(FLIGHTS / "targets.csv")
    log, mission = _recorded(name)
    pred = predict(mission, FlightModel(**SITL_MODEL), takeoff_heading_deg=0.0)
    p = np.array([s.miss_m for s in pred.score(t.lat_deg, t.lon_deg).targets])
    f = np.array([s.miss_m for s in score_log(log, t.lat_deg, t.lon_deg).targets])
    assert np.abs(p - f).max() <= 2.5 and np.abs(p - f).mean() <= 1.25, (np.round(p, 1), np.round(f, 1))


def test_prediction_ranks_the_missions_as_sitl_flew_them():
    t = read_targets(FLIGHTS / "targets.csv")
    means = {}
    for name in ("dubins_r080_acc80", "naive", "dubins_r080_acc0"):
        _, mission = _recorded(name)
        means[name] = predict(mission, FlightModel(**SITL_MODEL), takeoff_heading_deg=0.0).score(
            t.lat_deg, t.lon_deg).miss_mean_m
    # SITL: 2.6 < 9.8 < 25.2 m (RECORDING.md)
    assert means["dubins_r080_acc80"] < 4 < means["naive"] < 15 < means["dubins_r080_acc0"]


def test_waypoints_complete_where_arduplane_says_it_completed_them():
    """ArduPlane's own "Reached waypoint #n dist Xm" (the distance when param2 completed it) against
    the model's completion distance on the param2 = 80 flight: whole metres, Plane truncates."""
    log, mission = _recorded("dubins_r080_acc80")
    pred = predict(mission, FlightModel(**SITL_MODEL), takeoff_heading_deg=0.0)
    said = {}
    for _t, text in log.statustext:
        if text.startswith("Reached waypoint #"):
            seq, dist = text[len("Reached waypoint #"):].split(" dist ")
            said[int(seq)] = float(dist.rstrip("m"))
    got = [(said[e.seq], e.distance_m) for e in pred.events if e.seq in said and e.seq > 3 and not e.passed]
    assert len(got) > 100
    # within param2 and at most one 10 Hz step (2.3 m) inside it, as Plane reports them (76-80 m)
    assert all(79.0 - 2.5 <= d <= 80.0 for _, d in got)
    assert all(76.0 <= s <= 80.0 for s, _ in got)


def test_l1_demand_is_arduplanes_on_its_own_state():
    """ArduPlane's logged nav_roll (NAV_CONTROLLER_OUTPUT) against the model's L1 law evaluated on the
    vehicle's own position, velocity and active waypoints (no integrator): the same within 1.5 deg
    for 90 % of the samples (the rest: the cross-track integrator's few tenths, sample timing)."""
    log, mission = _recorded("dubins_r080_acc80")
    from uavmission.formats.tlog import read_tlog
    from uavmission.geo import LocalFrame
    frame = LocalFrame(HOME.lat_deg, HOME.lon_deg)
    items = {it.seq: it for it in mission.items}
    cfg = FlightModel(**SITL_MODEL).cfg()
    cur, pos, diffs = None, None, []
    for _t, msg in read_tlog(FLIGHTS / "dubins_r080_acc80.tlog"):
        typ = msg.get_type()
        if typ == "MISSION_CURRENT":
            cur = int(msg.seq)
        elif typ == "GLOBAL_POSITION_INT" and msg.relative_alt > 95_000:
            pos = msg
        elif typ == "NAV_CONTROLLER_OUTPUT" and pos is not None and cur is not None and 5 <= cur < 131:
            a, b = items[cur - 1], items[cur]
            if a.command != M.MAV_CMD_NAV_WAYPOINT or b.command != M.MAV_CMD_NAV_WAYPOINT:
                continue
            st = K.new_state(0.0, 0.0, 0.0)
            x, y = frame.to_local(pos.lat / 1e7, pos.lon / 1e7)
            st[K.S_N], st[K.S_E] = float(y), float(x)
            st[K.S_CHI] = math.atan2(pos.vy, pos.vx)
            ax, ay = frame.to_local(a.lat_deg, a.lon_deg)
            bx, by = frame.to_local(b.lat_deg, b.lon_deg)
            acc = K._l1_line(st, cfg, float(ay), float(ax), float(by), float(bx), pos.vx / 100, pos.vy / 100,
                             math.hypot(pos.vx, pos.vy) / 100, False)
            diffs.append(math.degrees(math.atan(acc / K.G)) - msg.nav_roll)
    diffs = np.abs(np.array(diffs))
    assert len(diffs) > 500 and np.percentile(diffs, 90) < 1.5, np.percentile(diffs, [50, 90, 99])


def test_default_acceptance_is_the_turn_distance():
    """param2 = 0: Plane completes at min(WP_RADIUS EAS2TAS^2, L1) x turn / 90 deg (AP_L1_Control::
    turn_distance) -- on the naive flight it reported 50-51 m at its 90+ deg corners (WP_RADIUS 50)."""
    log, mission = _recorded("naive")
    pred = predict(mission, FlightModel(**SITL_MODEL), takeoff_heading_deg=0.0)
    d90 = min(50.0 * eas2tas(588.0) ** 2, 0.75 * 15 * FlightModel(**SITL_MODEL).true_airspeed_mps / math.pi)
    reached = [e.distance_m for e in pred.events if not e.passed and e.seq > 2]
    assert max(reached) <= d90 + 1e-6 and max(reached) >= d90 - 2.5
    said = [float(t.split(" dist ")[1].rstrip("m")) for _, t in log.statustext if t.startswith("Reached waypoint #")]
    assert max(said) == pytest.approx(d90, abs=2.5)


def test_turn_rate_law_is_the_documented_one_at_every_bank():
    """Course rate k g tan(phi) / V, k = 0.76 from 45 deg up and 0.05 less per unit of (1 - tan phi)
    below (the fit to the 2026-12-24 bench flights, docs/flight.md), odd in the bank."""
    model = FlightModel(**SITL_MODEL)
    cfg, v, g = model.cfg(), model.true_airspeed_mps, 9.80665
    for deg, k in [(10.0, 0.76 - 0.05 * (1 - math.tan(math.radians(10.0)))), (30.0, 0.7388675), (45.0, 0.76),
                   (60.0, 0.76), (-30.0, 0.7388675)]:
        phi = math.radians(deg)
        assert K._turn_rate(cfg, phi, v) == pytest.approx(k * g * math.tan(phi) / v, rel=1e-6), deg
    assert K._turn_rate(cfg, 0.0, v) == 0.0


def test_eas2tas_is_the_isa_ratio():
    # ISA: T = 288.15 - 0.0065 h, rho/rho0 = (T/T0)^(g/(R L) - 1); ArduPlane SITL logged 1.0288 at 588 m
    assert eas2tas(0.0) == pytest.approx(1.0)
    assert eas2tas(588.0) == pytest.approx(1.0288, abs=2e-4)
    t = 288.15 - 0.0065 * 3000.0
    assert eas2tas(3000.0) == pytest.approx((t / 288.15) ** (-(9.80665 / (287.26 * 0.0065) - 1) / 2), rel=1e-9)


def test_a_target_waypoint_is_reached_at_the_target():
    """A target's waypoint has param2 = 1: Plane completes it at its finish line, i.e. where the
    aircraft passes the target -- not one look-ahead (param2 = rho) before it."""
    from uavmission.mission import MissionOptions
    from uavmission.pipeline import plan_mission
    from uavmission.sitl.compare import target_item_seqs
    t = read_targets(FLIGHTS / "targets.csv")
    v = VehicleModel.from_options("ardupilot", params=read_param_file(ROOT / "uavmission" / "data" / "arduplane_sitl.parm"))
    pm = plan_mission(t, v, MissionOptions(end="rtl", home=(HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m)))
    seqs = target_item_seqs(pm.mission, t.lat_deg, t.lon_deg)
    assert {pm.mission.items[s].param2 for s in seqs} == {1.0}
    pred = predict(pm.mission, FlightModel.from_vehicle(v, altitude_amsl_m=588.0))
    from uavmission.sitl.compare import _dist_m
    for s, la, lo in zip(seqs, t.lat_deg, t.lon_deg):
        e = pred.event(s)
        assert e is not None and _dist_m(e.lat_deg, e.lon_deg, la, lo) < 5.0, (s, e)
    # the last target too, with an RTL after it: completed at its finish line or inside its 1 m
    # acceptance radius (flown that close), then the turn for home
    last = pred.event(seqs[-1])
    assert last.passed or last.distance_m <= 1.0, last


def test_a_radius_the_model_flies_wide_is_widened_until_it_flies_over_the_targets_and_the_path(tmp_path, capsys):
    """Four of zigzag_tight's targets (134 m apart) at an 80 m radius: even placed, the flight
    model flies a target more than 2 m off, so `plan` plans again 1.25, 1.5, ... times wider
    until it flies every target within 2 m and the path within 8 m, and says so;
    `validate --predict` flies the written mission over every target within 2 m; --keep-radius
    (widen_radius=False) keeps 80 m."""
    import json
    from uavmission.mission import MissionOptions
    from uavmission.pipeline import plan_mission
    from uavmission.sitl.scenario import load_scenario
    t = load_scenario(ROOT / "sitl_scenarios" / "zigzag_tight.toml").targets
    csv = tmp_path / "zigzag4.csv"
    csv.write_text("lat,lon\n" + "".join(f"{a:.7f},{b:.7f}\n" for a, b in zip(t.lat_deg[:4], t.lon_deg[:4])))
    parm = ROOT / "uavmission" / "data" / "arduplane_sitl.parm"
    home = (HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m)
    v = VehicleModel.from_options("ardupilot", radius_m=80.0, params=read_param_file(parm))
    kept = plan_mission(str(csv), v, MissionOptions(end="loiter", home=home, widen_radius=False))
    pred = predict(kept.mission, FlightModel.from_vehicle(v, altitude_amsl_m=588.0))
    assert kept.rho == 80.0 and "radius_search" not in kept.mission.meta
    assert max(s.miss_m for s in pred.score(kept.targets.lat_deg, kept.targets.lon_deg).targets) > 2.0

    out = tmp_path / "m.plan"
    args = ["plan", str(csv), "--radius", "80", "--vehicle-params", str(parm), "--end", "loiter",
            "--home", "47.397742,8.545594,488", "-o", str(out)]
    assert main([*args, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    search = summary["radius_search"]
    radii = [r["turn_radius_m"] for r in search["tried"]]
    assert radii == [80.0 * f for f in (1.0, 1.25, 1.5, 1.75, 2.0)][:len(radii)] and len(radii) >= 2
    assert search["turn_radius_m"] == radii[-1] == summary["vehicle"]["turn_radius_m"]
    assert (search["goal_m"], search["deviation_goal_m"]) == (2.0, 8.0)
    met = [r["predicted_miss_max_m"] <= 2.0 and r["predicted_deviation_max_m"] <= 8.0 for r in search["tried"]]
    assert met == [False] * (len(radii) - 1) + [True]
    from uavmission.pipeline import radius_search_text
    assert radius_search_text(search).startswith(f"turn radius widened 80 -> {radii[-1]:g} m: at 80 m the "
                                                 "flight model predicts a target missed by ")
    assert main(args) == 0
    assert f"widened x{radii[-1] / 80:g} for the flight model" in capsys.readouterr().out
    assert main(["validate", str(out), "--predict", "--vehicle-params", str(parm), "--radius", "80",
                 "--targets", str(csv), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["prediction"]["targets"]
    assert len(rows) == 4 and max(r["miss_m"] for r in rows) <= 2.0


def _wandering_track(rng, n):
    """A track that doubles back and crosses itself (0.9 m steps), as a flown track can."""
    turn = np.cumsum(rng.normal(0.0, 0.08, n))
    return np.cumsum(0.9 * np.cos(turn)), np.cumsum(0.9 * np.sin(turn))


@pytest.mark.parametrize("seed", range(6))
def test_placement_nearest_point_searches_equal_a_plain_scan(seed):
    """The placement's in-order nearest-point searches skip blocks of track by their bounding
    boxes; they give what a scan of every sample in the window gives."""
    from uavmission.flight.place import _boxes, _closest_samples, signed_offsets
    rng = np.random.default_rng(seed)
    tx, ty = _wandering_track(rng, int(rng.integers(40, 3000)))
    n = int(rng.integers(1, 400))
    pick = np.sort(rng.integers(0, len(tx), n))
    sx, sy = tx[pick] + rng.normal(0, 6, n), ty[pick] + rng.normal(0, 6, n)
    sh = rng.uniform(-math.pi, math.pi, n)
    got = np.empty(n)
    signed_offsets(sx, sy, sh, tx, ty, 0, got)
    idx = np.empty(n, dtype=np.int64)
    _closest_samples(sx, sy, tx, ty, _boxes(tx, ty), 0, idx)
    want, want_idx, k, kp = np.empty(n), np.empty(n, dtype=np.int64), 0, 0
    for j in range(n):
        lo, hi = max(0, k - 20), min(len(tx) - 1, k + 600)
        ax, ay = tx[lo:hi], ty[lo:hi]
        vx, vy = tx[lo + 1:hi + 1] - ax, ty[lo + 1:hi + 1] - ay
        u = np.clip(((sx[j] - ax) * vx + (sy[j] - ay) * vy) / np.maximum(vx * vx + vy * vy, 1e-300), 0, 1)
        d = (ax + u * vx - sx[j]) ** 2 + (ay + u * vy - sy[j]) ** 2
        i = int(np.argmin(d))
        k = lo + i
        side = math.cos(sh[j]) * (ay[i] + u[i] * vy[i] - sy[j]) - math.sin(sh[j]) * (ax[i] + u[i] * vx[i] - sx[j])
        want[j] = math.copysign(math.sqrt(d[i]), side)
        seg = np.hypot(tx[kp:kp + 600] - sx[j], ty[kp:kp + 600] - sy[j])
        kp += int(np.argmin(seg))
        want_idx[j] = kp
    assert np.array_equal(got, want)
    assert np.array_equal(idx, want_idx)


def test_parameter_files_in_every_layout(tmp_path):
    sitl = read_param_file(ROOT / "uavmission" / "data" / "arduplane_sitl.parm")   # ArduPilot's own
    assert sitl["ROLL_LIMIT_DEG"].value == 65.0 and sitl["NAVL1_PERIOD"].value == 15.0
    assert sitl["ROLL_LIMIT_DEG"].source.startswith("arduplane_sitl.parm line ")
    mp = tmp_path / "mp.param"          # Mission Planner: NAME,VALUE
    mp.write_text("#NOTE: 17/12/2026 Frame : plane\nAIRSPEED_CRUISE,22\nROLL_LIMIT_DEG,55.5\n")
    qgc = tmp_path / "v.params"         # QGroundControl: sysid compid name value type, tabs
    qgc.write_text("# Onboard parameters for Vehicle 1\n#\n# Vehicle-Id Component-Id Name Value Type\n"
                   "1\t1\tNAVL1_PERIOD\t16.000000000000000000\t9\n1\t1\tWP_RADIUS\t60\t4\n")
    assert {k: v.value for k, v in read_param_file(mp).items()} == {"AIRSPEED_CRUISE": 22.0, "ROLL_LIMIT_DEG": 55.5}
    q = read_param_file(qgc)
    assert q["NAVL1_PERIOD"].value == 16.0 and q["WP_RADIUS"].source == "v.params line 5"
    bad = tmp_path / "bad.parm"
    bad.write_text("ROLL_LIMIT_DEG 65\nNAVL1_PERIOD fifteen\n")
    with pytest.raises(InputError, match="line 2: NAVL1_PERIOD: 'fifteen' is not a number"):
        read_param_file(bad)


def test_vehicle_options_win_over_the_file_and_sources_are_reported():
    params = read_param_file(ROOT / "uavmission" / "data" / "arduplane_sitl.parm")
    v = VehicleModel.from_options("ardupilot", bank_deg=50.0, params=params)
    src = {p.name: p.source for p in v.param_sources()}
    assert v.bank_deg == 50.0 and src["ROLL_LIMIT_DEG"] == "--bank"
    assert src["NAVL1_PERIOD"].startswith("arduplane_sitl.parm") and src["NAVL1_DAMPING"] == "ArduPlane default"
    assert v.airspeed_mps == 22.0   # AIRSPEED_CRUISE from the file


def test_plan_reports_the_parameters_and_validate_predicts(tmp_path, capsys):
    out = tmp_path / "m.plan"
    parm = ROOT / "uavmission" / "data" / "arduplane_sitl.parm"
    assert main(["plan", str(FLIGHTS / "targets.csv"), "--vehicle-params", str(parm), "--end", "loiter",
                 "--home", "47.397742,8.545594,488", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ROLL_LIMIT_DEG 65 (arduplane_sitl.parm line" in text and "NAVL1_DAMPING 0.75 (ArduPlane default)" in text
    assert main(["validate", str(out), "--predict", "--vehicle-params", str(parm), "--targets",
                 str(FLIGHTS / "targets.csv"), "--json"]) == 0
    import json
    doc = json.loads(capsys.readouterr().out)
    rows = doc["prediction"]["targets"]
    assert len(rows) == 10 and all(r["item"] is not None for r in rows)
    assert all(r["reached_from_target_m"] < 5.0 for r in rows)


@pytest.mark.parametrize("args, message", [
    (["--wind", "8@west"], "--wind '8@west': expected SPEED or SPEED@FROM_DEG"),
    (["--wind", "vehicle"], "--wind vehicle reads the vehicle's wind estimate over the link"),
    (["--vehicle-params", "vehicle"], "--vehicle-params vehicle reads the parameters over the link"),
    (["--vehicle-params", "no/such.parm"], "no/such.parm: no such parameter file"),
])
def test_bad_vehicle_inputs_are_one_line_errors(tmp_path, capsys, args, message):
    code = main(["plan", str(FLIGHTS / "targets.csv"), "--airspeed", "22", "-o", str(tmp_path / "m.plan")] + args)
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "m.plan").exists()


def test_validate_predict_needs_an_arduplane_mission(tmp_path, capsys):
    out = tmp_path / "m.plan"
    assert main(["plan", str(FLIGHTS / "targets.csv"), "--airspeed", "18", "--firmware", "px4", "--home",
                 "47.397742,8.545594,488", "--end", "land", "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["validate", str(out), "--predict", "--airspeed", "18"]) == 2
    assert "--predict models ArduPlane" in capsys.readouterr().err


READBACK = FIXTURES / "sitl" / "arduplane_home_after_readback.tlog"


def _last_home_position(path):
    """The last HOME_POSITION in a tlog, read with pymavlink alone."""
    from pymavlink import mavutil
    conn = mavutil.mavlogfile(str(path))
    last = None
    while True:
        msg = conn.recv_match(type="HOME_POSITION")
        if msg is None:
            break
        last = msg
    conn.close()
    return last


def _predict_log(log, target_set_name, tmp_path, capsys, *extra):
    """``validate LOG --predict`` with SITL's plane.parm and the ``bench flight`` target set: the
    JSON prediction."""
    import json
    from uavmission.bench.flight import target_set
    targets, _ = target_set(target_set_name)
    csv = tmp_path / "targets.csv"
    csv.write_text("lat,lon\n" + "".join(f"{a:.9f},{b:.9f}\n" for a, b in zip(targets.lat_deg, targets.lon_deg)))
    parm = ROOT / "uavmission" / "data" / "arduplane_sitl.parm"
    assert main(["validate", str(log), "--predict", "--vehicle-params", str(parm), "--targets", str(csv),
                 "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)["prediction"]


def test_a_log_read_back_before_the_home_was_set_takes_the_home_the_vehicle_reported(tmp_path, capsys):
    # ArduPlane SITL answered the download with an empty item 0 (home not yet set); it sent
    # HOME_POSITION later: the prediction flies from there
    from uavmission.validate import load_mission_file
    mission, _, notes = load_mission_file(READBACK)
    assert mission.items[0].x == 0 and mission.items[0].y == 0
    hp = _last_home_position(READBACK)
    assert mission.home.lat_deg == pytest.approx(hp.latitude / 1e7, abs=1e-9)
    assert mission.home.lon_deg == pytest.approx(hp.longitude / 1e7, abs=1e-9)
    assert mission.home.alt_amsl_m == pytest.approx(hp.altitude / 1000.0, abs=1e-6)
    assert "from the log's HOME_POSITION" in notes[1]
    # SITL was started facing 164.1 deg (its --home yaw) and ArduPlane took off on it
    assert mission.meta["launch_course_deg"] == pytest.approx(164.1, abs=0.3)
    # the flight it came from (``bench flight`` cell random-2 / plane / calm), flown from the log's
    # launch course: SITL flew these closest approaches to the eight targets (sitl/README.md)
    flown = [0.29, 0.14, 0.06, 0.40, 0.26, 0.52, 0.31, 0.10]
    doc = _predict_log(READBACK, "random-2", tmp_path, capsys)
    assert doc["takeoff_heading"]["source"] == "the log"
    # SITL blew no wind: its estimate (~0.2 m/s) is flown as calm air
    assert doc["wind"]["speed_mps"] == 0 and "under 1 m/s" in doc["wind"]["source"]
    rows = doc["targets"]
    assert len(rows) == 8
    assert all(abs(r["miss_m"] - f) < 1.5 for r, f in zip(rows, flown)), [r["miss_m"] for r in rows]


def test_a_windy_flight_log_is_predicted_with_the_wind_the_vehicle_estimated(tmp_path, capsys):
    # bench flight random-3 / plane, SITL blowing 8 m/s from 240 deg (SIM_WIND_SPD / SIM_WIND_DIR);
    # SITL flew the eight targets at these closest approaches (tests/fixtures/sitl/README.md)
    from uavmission.validate import load_mission_file
    log = FIXTURES / "sitl" / "arduplane_wind_8_from_240.tlog"
    flown = [0.18, 0.61, 0.37, 0.06, 0.17, 0.85, 0.94, 0.19]
    mission, _, _ = load_mission_file(log)
    speed, from_deg = mission.meta["logged_wind"]
    assert abs(speed - 8.0) < 0.5 and abs((from_deg - 240.0 + 180.0) % 360.0 - 180.0) < 5.0
    assert mission.meta["launch_course_deg"] == pytest.approx(195.7, abs=0.3)     # SITL's start yaw
    doc = _predict_log(log, "random-3", tmp_path, capsys)
    assert doc["wind"]["source"] == "the log's WIND" and doc["wind"]["speed_mps"] == pytest.approx(speed)
    assert all(abs(r["miss_m"] - f) < 1.5 for r, f in zip(doc["targets"], flown)), doc["targets"]
    # --wind wins over the log's
    assert _predict_log(log, "random-3", tmp_path, capsys, "--wind", "0")["wind"]["speed_mps"] == 0
    # the same log without the heartbeats before the arming (a log that starts armed): no take-off in it
    import struct
    from uavmission.formats.tlog import read_tlog
    cut = tmp_path / "armed.tlog"
    with open(cut, "wb") as f:
        armed = False
        for t_us, msg in read_tlog(log):
            if msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == 1:
                armed = armed or bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
                if not armed:
                    continue
            f.write(struct.pack(">Q", t_us) + msg.get_msgbuf())
    cut_mission, _, _ = load_mission_file(cut)
    assert len(cut_mission.items) == len(mission.items)
    assert "launch_course_deg" not in cut_mission.meta and "logged_wind" not in cut_mission.meta


def test_validate_predict_flies_from_the_home_given(tmp_path, capsys):
    import json
    from pyproj import Geod
    wpl = tmp_path / "m.waypoints"
    # item 0 left empty, as some tools write it; two waypoints 1 km north-east of the home given
    lines = ["QGC WPL 110", "0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1",
             "1\t0\t3\t22\t15\t0\t0\t0\t0\t0\t60\t1"]
    g = Geod(ellps="WGS84")
    for k, dist in enumerate((1000.0, 1600.0)):
        lon, lat, _ = g.fwd(HOME.lon_deg, HOME.lat_deg, 45.0, dist)
        lines.append(f"{k + 2}\t0\t3\t16\t0\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t60\t1")
    wpl.write_text("\n".join(lines) + "\n")
    code = main(["validate", str(wpl), "--predict", "--airspeed", "22"])
    err = capsys.readouterr().err
    assert code == 2 and "give --home" in err and len(err.strip().splitlines()) == 1
    assert main(["validate", str(wpl), "--predict", "--airspeed", "22", "--json", "--home",
                 f"{HOME.lat_deg},{HOME.lon_deg},{HOME.alt_amsl_m}"]) == 0
    rows = json.loads(capsys.readouterr().out)["prediction"]["targets"]
    # straight out from home on the bearing of both waypoints: each flown over
    assert len(rows) == 2 and all(r["miss_m"] < 2.0 for r in rows)
    code = main(["validate", str(wpl), "--home", "47.4,8.5"])
    err = capsys.readouterr().err
    assert code == 2 and "--home applies to --predict" in err


def test_arduplane_steering_points_are_not_corners():
    """Waypoints whose param2 covers the leg into them are left before they are reached (Plane
    moves on within param2): a jagged run of them passes; the same points with param2 = 0 (flown
    to) do not."""
    from uavmission.geo import LocalFrame
    from uavmission.validate import validate_mission
    fr = LocalFrame(HOME.lat_deg, HOME.lon_deg)

    def mission(p2):
        items = [MissionItem.at(0, M.MAV_CMD_NAV_WAYPOINT, HOME.lat_deg, HOME.lon_deg, 488.0, frame=M.MAV_FRAME_GLOBAL),
                 MissionItem.at(1, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 60.0, params=(15, 0, 0, 0))]
        for k in range(12):     # a zig-zag of 5 m either side every 20 m, heading north
            la, lo = fr.to_geodetic(5.0 * (-1) ** k, 300.0 + 20.0 * k)
            items.append(MissionItem.at(len(items), M.MAV_CMD_NAV_WAYPOINT, float(la), float(lo), 100.0,
                                        params=(0, p2, 0, 0)))
        items.append(MissionItem.at(len(items), M.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, frame=M.MAV_FRAME_MISSION))
        return Mission(items=tuple(items), firmware="ardupilot", home=HOME)
    assert validate_mission(mission(60.0), radius_m=50.0).ok
    assert not validate_mission(mission(0.0), radius_m=50.0).ok


def test_a_refused_placement_is_backed_off_around_the_refused_item_and_the_rest_re_placed(monkeypatch):
    """When the validator refuses a placed mission at some item, the moves of the waypoints around
    that item are halved (and so on) instead of the whole placement being dropped; the other
    waypoints are then placed again around the held ones, and that is kept if it validates --
    else every other waypoint keeps its first move."""
    import uavmission.flight.place as place
    from uavmission.bench.flight import target_set
    from uavmission.mission import MissionOptions
    from uavmission.pipeline import PLACEMENT_APPROACH_RHO, local_frame, mission_from_tour
    from uavmission.plan import plan_tour

    monkeypatch.setattr(place, "TARGET_WEIGHTS", (100.0,))
    targets, home = target_set("random-11-4")
    v = VehicleModel.from_options("ardupilot", params=read_param_file(ROOT / "uavmission" / "data" / "arduplane_sitl.parm"))
    frame = local_frame(targets)
    pts = np.column_stack(frame.to_local(targets.lat_deg, targets.lon_deg))
    tour = plan_tour(pts, v.turn_radius_m)
    opts = MissionOptions(end="rtl", home=home)
    wps, mission = mission_from_tour(tour, frame, v, opts, approach_m=PLACEMENT_APPROACH_RHO * v.turn_radius_m)
    alt = home[2] + opts.altitude_m
    full, _ = place.place_waypoints(mission, wps, tour, frame, v, altitude_amsl_m=alt)
    seqs = [it.seq for it in full.items if it.command == M.MAV_CMD_NAV_WAYPOINT]
    bad = seqs[len(seqs) // 2]

    def moved_from_full(placed):
        return [it.seq for it, b in zip(full.items, placed.items) if it.x and
                float(np.hypot(*(np.array(frame.to_local(it.x / 1e7, it.y / 1e7), dtype=float)
                                 - np.array(frame.to_local(b.x / 1e7, b.y / 1e7), dtype=float)))) > 0.01]

    def placed_with(refusals):
        calls = []

        def refuse(m):
            calls.append(m)
            return [bad] if len(calls) in refusals else []
        placed, rep = place.place_waypoints(mission, wps, tour, frame, v, altitude_amsl_m=alt, refused=refuse)
        assert len(calls) == 3            # refused, the backed-off candidate, the re-placed one
        assert len(placed.items) == len(full.items) and rep.after_miss_max_m < rep.before_miss_max_m
        return placed

    # the re-placed candidate refused too: the backed-off one, changed only around the refused item
    backed = placed_with({1, 3})
    near = moved_from_full(backed)
    assert near and all(abs(s - bad) <= place.BACK_OFF_REACH for s in near), (bad, near)
    # the re-placed candidate taken: the held waypoints as backed off, others free to move again
    again = placed_with({1})
    held = {it.seq: (it.x, it.y) for it in backed.items if abs(it.seq - bad) <= place.BACK_OFF_REACH}
    assert all((it.x, it.y) == held[it.seq] for it in again.items if it.seq in held)
    assert set(moved_from_full(again)) > set(near)


def test_placement_is_the_same_on_one_thread_and_on_several(monkeypatch):
    """The Jacobian's columns run on a thread pool; every column is its own flight, so the placed
    mission is the same item for item whatever the number of threads."""
    import uavmission.flight.place as place
    from uavmission.bench.flight import target_set
    from uavmission.dubins import set_threads
    from uavmission.mission import MissionOptions
    from uavmission.pipeline import PLACEMENT_APPROACH_RHO, local_frame, mission_from_tour
    from uavmission.plan import plan_tour

    monkeypatch.setattr(place, "TARGET_WEIGHTS", (100.0,))
    targets, home = target_set("random-11-3")
    v = VehicleModel.from_options("ardupilot", params=read_param_file(ROOT / "uavmission" / "data" / "arduplane_sitl.parm"))
    frame = local_frame(targets)
    tour = plan_tour(np.column_stack(frame.to_local(targets.lat_deg, targets.lon_deg)), v.turn_radius_m)
    opts = MissionOptions(end="rtl", home=home)
    wps, mission = mission_from_tour(tour, frame, v, opts, approach_m=PLACEMENT_APPROACH_RHO * v.turn_radius_m)
    out = []
    try:
        for n in (1, 2):
            set_threads(n)
            out.append(place.place_waypoints(mission, wps, tour, frame, v, altitude_amsl_m=home[2] + opts.altitude_m,
                                             iterations=4)[0])
    finally:
        set_threads(None)
    assert out[0].items == out[1].items and out[0].items != mission.items
