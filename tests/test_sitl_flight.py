"""`sitl run --fly` against the real firmware: ArduPlane SITL (UAVMISSION_ARDUPLANE) and PX4
SITL with SIH (UAVMISSION_PX4), started through uavmission.sitl.launch. Each flight is a short
scenario made for it (sitl_scenarios/quick_*.toml, a minute or two of simulated time at
speed-up 10); the parameter checks are the firmware's own refusals. Without the environment
variables these tests are left out (one summary line, see conftest.py).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from pyproj import Geod

from conftest import ROOT
from uavmission.cli import main
from uavmission.errors import FlightError
from uavmission.link.connection import Link
from uavmission.link.params import check_mission_params, read_param, set_param
from uavmission.mavlink import mavlink as C
from uavmission.sitl import launch
from uavmission.sitl.fly import Flight, FlyOptions
from uavmission.sitl.flightlog import read_flight_log
from uavmission.sitl.run import prepare, run
from uavmission.sitl.score import score_log

SCENARIOS = ROOT / "sitl_scenarios"
GEOD = Geod(ellps="WGS84")
HOME = (47.397742, 8.545594, 488.0, 0.0)


@pytest.mark.arduplane
def test_arduplane_quick_flight_end_to_end_from_the_command_line(sitl_factory, tmp_path, capsys):
    sitl = sitl_factory(launch.SitlSpec("ardupilot", home=HOME, speedup=10.0))
    tlog = tmp_path / "quick.tlog"
    code = main(["sitl", "run", str(SCENARIOS / "quick_arduplane.toml"), "--connect", sitl.connect, "--fly",
                 "--json", "--tlog", str(tlog)])
    doc = json.loads(capsys.readouterr().out)
    assert doc["flight_error"] is None, doc["flight_error"]
    assert (code == 0) == doc["ok"] and doc["sitl"] is None
    assert doc["vehicle"]["autopilot"] == C.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert doc["end"]["kind"] == "loiter" and doc["uploaded"] == "dubins"
    events = [e["what"].split(":")[0] for e in doc["flight"]["events"]]
    assert events == ["ready", "armed", "mode AUTO", "end"]
    t = [e["t_s"] for e in doc["flight"]["events"]]
    assert t == sorted(t)
    # the score is the flown track: the live recording and the tlog read back agree
    pr = prepare(SCENARIOS / "quick_arduplane.toml", naive=False)
    dub = next(v for v in doc["variants"] if v["name"] == "dubins")
    again = score_log(read_flight_log(tlog), pr.targets.lat_deg, pr.targets.lon_deg)
    assert [round(a.miss_m, 2) for a in again.targets] == [round(b["miss_m"], 2) for b in dub["score"]["targets"]]
    assert all(tt.miss_m < 50.0 for tt in again.targets)


@pytest.mark.arduplane
def test_arduplane_refuses_to_arm_a_landing_without_rtl_autoland_and_sitl_run_says_so_first(sitl_factory, tmp_path,
                                                                                          capsys):
    from uavmission.formats import write_mission
    sitl = sitl_factory(launch.SitlSpec("ardupilot", home=HOME, speedup=10.0))
    pr = prepare(SCENARIOS / "landing.toml", naive=False)
    mission = pr.variants[0].mission
    # sitl run reads the parameter and does not fly (nothing is uploaded)
    res = run(SCENARIOS / "landing.toml", sitl.connect, fly=True, prepared=pr)
    assert res.uploaded is None and res.flight_error.startswith("not flown: RTL_AUTOLAND is 0 on the vehicle")
    assert "--set-param" in res.flight_error
    # upload reads it too, uploads, and warns
    plan = tmp_path / "landing.plan"
    write_mission(plan, mission)
    capsys.readouterr()
    assert main(["upload", str(plan), "--connect", sitl.connect, "--verify", "--json"]) == 0
    out = capsys.readouterr()
    assert "uavmission: warning: the vehicle will refuse to arm with this mission: RTL_AUTOLAND is 0" in out.err
    assert [w.split()[0] for w in json.loads(out.out)["warnings"]] == ["RTL_AUTOLAND"]
    with Link(sitl.connect) as link:
        ts, tc = link.wait_vehicle(20.0)
        # the firmware's own refusal, when the mission is flown anyway
        fl = Flight(link, ts, tc, "ardupilot", FlyOptions(arm_timeout_s=40.0))
        with pytest.raises(FlightError, match="DO_LAND_START set and RTL_AUTOLAND disabled"):
            fl.start(mission)
        assert not fl.armed
        assert [p.split()[0] for p in check_mission_params(link, ts, tc, mission)] == ["RTL_AUTOLAND"]
        assert set_param(link, ts, tc, "RTL_AUTOLAND", 1) == 1.0
        assert read_param(link, ts, tc, "RTL_AUTOLAND") == 1.0
        assert check_mission_params(link, ts, tc, mission) == []
    # --set-param: set (confirmed) before the upload, and then nothing to warn about
    assert main(["upload", str(plan), "--connect", sitl.connect, "--set-param", "RTL_AUTOLAND=2", "--json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["warnings"] == [] and "warning" not in out.err
    with Link(sitl.connect) as link:
        ts, tc = link.wait_vehicle(20.0)
        assert read_param(link, ts, tc, "RTL_AUTOLAND") == 2.0


@pytest.mark.px4
def test_px4_quick_flight_end_to_end_from_the_command_line(tmp_path, capsys):
    # no --connect: sitl run starts PX4 SITL at the scenario's home itself, and stops it
    tlog = tmp_path / "quick_px4.tlog"
    code = main(["sitl", "run", str(SCENARIOS / "quick_px4.toml"), "--fly", "--json", "--tlog", str(tlog)])
    out = capsys.readouterr().out
    doc = json.loads(out)
    assert doc["flight_error"] is None, doc["flight_error"]
    assert doc["end"]["kind"] == "landed" and doc["vehicle"]["autopilot"] == C.MAV_AUTOPILOT_PX4
    assert doc["sitl"]["firmware"] == "px4" and doc["sitl"]["home"][:2] == list(HOME[:2])
    landing = doc["flight"]["landing"]
    assert landing["ground_speed_mps"] < 1.0 and landing["distance_to_land_point_m"] < 150.0
    dub = next(v for v in doc["variants"] if v["name"] == "dubins")
    assert dub["upload"]["verified"] and len(dub["score"]["targets"]) == 2
    # every target flown over, the last one (before the landing pattern) too: within the scenario's
    # max_miss_m (issue #13: T2 was missed by 6.8-8.1 m while the tour ended on an arc into it)
    from uavmission.sitl.scenario import load_scenario
    limit = load_scenario(SCENARIOS / "quick_px4.toml").expect.max_miss_m
    assert max(t["miss_m"] for t in dub["score"]["targets"]) <= limit, dub["score"]["targets"]
    assert code in (0, 1) and (code == 0) == doc["ok"]
    # the simulator is gone: its instance can be taken again
    n, lock = launch._take_instance("px4", doc["sitl"]["instance"])
    lock.close()


@pytest.mark.px4
def test_px4_wants_a_landing_and_its_integer_parameters_bytewise(sitl_factory):
    sitl = sitl_factory(launch.SitlSpec("px4", home=HOME))
    pr = prepare(SCENARIOS / "quick_px4.toml", naive=False)
    from dataclasses import replace
    loiter = replace(pr.variants[0].mission, items=tuple(
        it for it in pr.variants[0].mission.items if it.command not in (
            C.MAV_CMD_DO_LAND_START, C.MAV_CMD_NAV_LOITER_TO_ALT, C.MAV_CMD_NAV_LAND)))
    with Link(sitl.connect) as link:
        ts, tc = link.wait_vehicle(20.0)
        # rc.fw_defaults: MIS_TKO_LAND_REQ 2 for every fixed wing (an INT32, sent bytewise)
        assert read_param(link, ts, tc, "MIS_TKO_LAND_REQ") == 2.0
        assert check_mission_params(link, ts, tc, pr.variants[0].mission) == []    # it lands
        assert [p.split()[0] for p in check_mission_params(link, ts, tc, loiter)] == ["MIS_TKO_LAND_REQ"]
        assert set_param(link, ts, tc, "MIS_TKO_LAND_REQ", 0) == 0.0
        assert read_param(link, ts, tc, "MIS_TKO_LAND_REQ") == 0.0
        assert check_mission_params(link, ts, tc, loiter) == []


@pytest.mark.arduplane
def test_a_link_that_goes_quiet_in_flight_is_waited_for(tmp_path):
    # ArduPlane SITL behind the relay; when the first target's item becomes current the relay
    # drops everything both ways for 4 s (wall; 40 s of flight at speed-up 10): the vehicle flies
    # on by itself, the run waits, reports the gap, and sees the mission's end once it is back
    import threading

    from uavmission.bench.sitl_link import sitl_link

    from uavmission.sitl.run import prepare

    pr = prepare(SCENARIOS / "quick_arduplane.toml", naive=False)
    first = pr.variant("dubins").target_seqs[0]       # the first target's item
    with sitl_link("ardupilot", speedup=10.0) as v:
        cut = {}

        def progress(text):
            if text.startswith(f"item {first}/") and not cut:
                cut["at"] = text
                v.relay.cut = True
                threading.Timer(4.0, lambda: setattr(v.relay, "cut", False)).start()

        tlog = tmp_path / "gap.tlog"
        res = run(SCENARIOS / "quick_arduplane.toml", v.url, fly=True, tlog=str(tlog), progress=progress,
                  prepared=pr)
    assert cut and res.flight_error is None, res.flight_error
    assert res.end.kind == "loiter"
    gaps = res.flight["link_gaps"]
    assert len(gaps) == 1 and 3.0 < gaps[0]["seconds"] < 8.0 and gaps[0]["at_item"] == first
    # the vehicle flew on by itself: the recording has a hole of over 10 s of vehicle time, and
    # across it the aircraft went on along its mission (at least 150 m from where it was: the
    # targets are 250 m apart and the final loiter circles the last one, 500 m on)
    log = read_flight_log(tlog)
    k = int(np.argmax(np.diff(log.t_s)))
    moved = float(GEOD.inv(log.lon_deg[k], log.lat_deg[k], log.lon_deg[k + 1], log.lat_deg[k + 1])[2])
    before = [seq for t, seq, _w in log.mission_current if t <= log.t_s[k]]
    assert log.t_s[k + 1] - log.t_s[k] > 10.0 and moved > 150.0 and max(before) <= first
