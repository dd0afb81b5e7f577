"""The flight model's missions flown on the real firmware: ArduPlane SITL (UAVMISSION_ARDUPLANE),
through ``sitl run``'s own simulator (uavmission.bench.flight.fly_cell). One short calm and one
short windy flight of random targets (a home drawn anywhere between 60 S and 60 N); every
figure is from the flown GLOBAL_POSITION_INT track or the autopilot's own messages.

The limits here are what these flights must never exceed (the goals and what the benchmark
flew are in BENCHMARKS.md, "Flying what was planned"): every target within 5 m calm and 4 m
in 8 m/s of wind, deviation from the plan within 10 / 15 m, flown / planned within 2 %,
each target's waypoint completed (ArduPlane's own "Reached/Passed waypoint #n dist Xm")
within 6 m of it and the DO_ item after it run right then, and the prediction within 2.5 m
(3 m in the wind) of the flown miss at every target.
"""

from __future__ import annotations

import pytest

from uavmission.bench.flight import fly_cell
from uavmission.sitl.flightlog import read_flight_log


def _check(row, tlog, miss_limit, dev_limit, prediction_limit=2.5):
    f = row["flown"]
    assert f is not None and row["flight_error"] is None, row["flight_error"]
    assert max(f["miss_m"]) <= miss_limit, f["miss_m"]
    assert f["deviation_max_m"] <= dev_limit and f["length_ratio"] <= 1.02, f
    reached = f["target_reached_dist_m"]
    assert all(r is not None and r <= 6 for r in reached), reached
    assert row["prediction_error_max_m"] <= prediction_limit, (f["miss_m"], row["predicted"]["miss_m"])
    # the DO_SET_SERVO after each target's waypoint starts in the same mission update that
    # completes the waypoint: ArduPlane says "Mission: <seq+1> ..." right after "... waypoint #<seq>"
    texts = [t for _, t in read_flight_log(tlog).statustext]
    for seq in row["target_seqs"]:
        i = next(k for k, t in enumerate(texts) if t.endswith("m") and f"waypoint #{seq} dist" in t)
        assert texts[i + 1].startswith(f"Mission: {seq + 1} "), texts[i:i + 3]
    # the recording has the roll at the position's rate (ArduPlane's default: 1 Hz)
    from pymavlink import mavutil
    log = mavutil.mavlink_connection(str(tlog))
    count = {"ATTITUDE": 0, "GLOBAL_POSITION_INT": 0}
    while (msg := log.recv_match(type=list(count))) is not None:
        count[msg.get_type()] += 1
    assert count["ATTITUDE"] >= 0.8 * count["GLOBAL_POSITION_INT"], count


@pytest.mark.arduplane
def test_calm_flight_flies_over_every_target(tmp_path):
    tlog = tmp_path / "calm.tlog"
    row = fly_cell("random-11-5", "plane", (0.0, 0.0), end="rtl", tlog=str(tlog), servo_at_targets=True)
    _check(row, tlog, miss_limit=5.0, dev_limit=10.0)


@pytest.mark.arduplane
def test_windy_flight_flies_over_every_target(tmp_path):
    tlog = tmp_path / "wind.tlog"
    row = fly_cell("random-12-5", "plane", (8.0, 240.0), end="loiter", tlog=str(tlog), servo_at_targets=True)
    # the model is weakest in wind, on steep downwind turns: at the 108 m this wind derives, the
    # placed mission's fourth target is predicted 2.6 m off and SITL flew it 4.7 m off (twice, on
    # 2026-12-24); the radius search asks the model for 2 m in wind and widens the radius to 135 m,
    # where SITL flew it 3.0 m off (predicted 0.9 m): within the 4 m
    assert row["rho_m"] > 108.0, row["rho_m"]
    _check(row, tlog, miss_limit=4.0, dev_limit=15.0, prediction_limit=3.0)


@pytest.mark.arduplane
def test_upload_plans_with_the_parameters_the_vehicle_has(sitl_factory, capsys):
    """``upload TARGETS --vehicle-params vehicle``: the vehicle's own ROLL_LIMIT_DEG, NAVL1_PERIOD,
    WP_RADIUS ... read over the link (here set to values no default has) make the plan."""
    import json

    from conftest import FIXTURES
    from uavmission.cli import main
    from uavmission.sitl import launch
    sitl = sitl_factory(launch.SitlSpec("ardupilot", params={"ROLL_LIMIT_DEG": 55.0, "NAVL1_PERIOD": 16.0,
                                                             "WP_RADIUS": 70.0}))
    code = main(["upload", str(FIXTURES / "sitl" / "flights" / "targets.csv"), "--connect", sitl.connect,
                 "--vehicle-params", "vehicle", "--home", "47.397742,8.545594,488", "--json"])
    out = capsys.readouterr().out
    assert code == 0, out
    plan = json.loads(out)["plan"]
    got = {p["name"]: (p["value"], p["source"]) for p in plan["vehicle"]["parameters"]}
    assert got["ROLL_LIMIT_DEG"] == (55.0, "vehicle") and got["NAVL1_PERIOD"] == (16.0, "vehicle")
    assert got["WP_RADIUS"] == (70.0, "vehicle") and got["AIRSPEED_CRUISE"] == (22.0, "vehicle")
    # the radius rule with them: L1 = 0.75 16 22 / pi = 84.03 m, limit L1 / 2.25, x 2.25, rounded up: 85 m
    assert plan["turn_radius_m"] == 85.0
