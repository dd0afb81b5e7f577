"""Missions made by our own plan command validate clean for their own turn radius; the
same targets as a naive straight-line mission fail the flyability check, turns named.

The expected failing turns of the naive mission are computed here from the fly-by
rule written out in the test (tangent length rho*tan(delta/2) on each leg), with
geodesic azimuths and distances from pyproj.Geod -- not with the validator's code.
"""

from __future__ import annotations

import math

import pytest
from pyproj import Geod

from conftest import FIXTURES, ROOT
from uavmission.cli import main
from uavmission.formats import read_targets, write_mission
from uavmission.mavlink import mavlink as M
from uavmission.mission import Home, Mission, MissionItem
from uavmission.mission import MissionOptions
from uavmission.pipeline import plan_mission
from uavmission.vehicle import VehicleModel
from uavmission.validate import validate_file, validate_mission

TARGETS = FIXTURES / "validate" / "flights_targets.csv"
EXAMPLE = ROOT / "examples" / "airfield_survey.csv"


@pytest.fixture(scope="module")
def planned():
    t = read_targets(TARGETS)
    # the sampled path as it is (placement "plain"): the arcs of the plan, read as arcs
    return t, {fw: plan_mission(t, VehicleModel.from_options(fw, airspeed_mps=22), MissionOptions(placement="plain"))
               for fw in ("ardupilot", "px4", "generic")}


@pytest.mark.parametrize("fw", ["ardupilot", "px4", "generic"])
def test_our_mission_validates_clean_for_its_own_radius(planned, fw):
    targets, pms = planned
    pm = pms[fw]
    r = validate_mission(pm.mission, radius_m=pm.rho, targets=targets, target_tolerance_m=1.0)
    assert r.ok, r.to_table()
    # the arcs really were checked as arcs of the planning radius
    arcs = [t for t in r.turns if t.reading == "arc"]
    assert len(arcs) > len(targets)
    assert min(t.implied_radius_m for t in arcs) == pytest.approx(pm.rho, rel=5e-3)
    # and a vehicle that cannot turn that tight fails on them
    assert not validate_mission(pm.mission, radius_m=1.1 * pm.rho).ok


def naive_mission(targets, home):
    items = [MissionItem.at(0, M.MAV_CMD_NAV_WAYPOINT, home.lat_deg, home.lon_deg, home.alt_amsl_m,
                            frame=M.MAV_FRAME_GLOBAL),
             MissionItem(seq=1, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT, command=M.MAV_CMD_NAV_TAKEOFF,
                         param1=15.0, z=60.0)]
    for lat, lon in zip(targets.lat_deg, targets.lon_deg):
        items.append(MissionItem.at(len(items), M.MAV_CMD_NAV_WAYPOINT, float(lat), float(lon), 100.0))
    items.append(MissionItem(seq=len(items), frame=M.MAV_FRAME_MISSION, command=M.MAV_CMD_NAV_RETURN_TO_LAUNCH))
    return Mission(items=tuple(items), firmware="ardupilot", home=home)


def expected_failing_turns(targets, rho):
    """Seqs (target k is item k + 2) whose fly-by turn does not fit, by the rule in the test."""
    g = Geod(ellps="WGS84")
    lat, lon = list(targets.lat_deg), list(targets.lon_deg)
    n = len(lat)
    az, dist = [], []
    for k in range(n - 1):
        a, _, d = g.inv(lon[k], lat[k], lon[k + 1], lat[k + 1])
        az.append(a)
        dist.append(d)
    tau = [0.0] * n
    for k in range(1, n - 1):
        delta = abs((az[k] - az[k - 1] + 180.0) % 360.0 - 180.0)   # heading change at target k
        tau[k] = math.tan(math.radians(delta) / 2)
    fail = set()
    for k in range(1, n - 1):
        r_in = dist[k - 1] / (tau[k - 1] + tau[k])
        r_out = dist[k] / (tau[k] + tau[k + 1])
        if min(r_in, r_out) < rho * 0.995:
            fail.add(k + 2)
    return fail


def test_naive_mission_fails_flyability_with_the_turns_named(planned):
    targets, pms = planned
    rho = pms["ardupilot"].rho
    naive = naive_mission(targets, Home(47.397742, 8.545594, 488.0))
    r = validate_mission(naive, radius_m=rho, targets=targets)
    want = expected_failing_turns(targets, rho)
    assert want, "the recorded zig-zag must have turns too tight for the planning radius"
    assert {t.seq for t in r.turns if not t.ok} == want
    named = set()
    for f in r.findings:
        if f.code == "turn-too-tight":
            named.add(f.seq)
        if f.code == "leg-too-short":
            a, b = (int(w) for w in f.message.split("from item ")[1].split(" (")[0].split(" to item "))
            named.update({a, b} & want)
    assert named == want
    assert not r.by_code("target-missed")          # every target is a waypoint
    # the same targets planned by us pass at that radius
    assert validate_mission(pms["ardupilot"].mission, radius_m=rho).ok


def test_demo_command_passes_on_our_written_files(tmp_path, capsys):
    t = read_targets(EXAMPLE)
    pm = plan_mission(t, VehicleModel.from_options("ardupilot", airspeed_mps=22))
    # the demo's waypoints are placed for the flight model (a move the validator refuses is backed
    # off around the refused item, not dropped), and the placed mission validates below
    assert pm.mission.meta["placement"]["used"], pm.mission.meta["placement"]
    plan, wpl = tmp_path / "airfield_survey.plan", tmp_path / "airfield_survey.waypoints"
    write_mission(plan, pm.mission)
    write_mission(wpl, pm.mission)
    for path in (plan, wpl):
        assert main(["validate", str(path), "--airspeed", "22", "--firmware", "ardupilot"]) == 0, \
            capsys.readouterr().out
        assert main(["validate", str(path), "--airspeed", "22", "--targets", str(EXAMPLE),
                     "--target-tolerance", "1"]) == 0, capsys.readouterr().out
    # the planned path as sampled (no placement for the flight model) holds the planning radius
    plain = plan_mission(t, VehicleModel.from_options("ardupilot", airspeed_mps=22), MissionOptions(placement="plain"))
    write_mission(plan, plain.mission)
    assert main(["validate", str(plan), "--radius", f"{plain.rho}", "--targets", str(EXAMPLE),
                 "--target-tolerance", "1"]) == 0, capsys.readouterr().out
    write_mission(plan, pm.mission)
    out = capsys.readouterr().out
    assert "OK:" in out and "FAILED" not in out
    r = validate_file(plan, radius_m=pm.rho)
    assert r.item_count == len(pm.mission.items)
