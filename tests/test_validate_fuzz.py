"""Fuzzing every input format of ``uavmission validate``: truncated files, wrong types, huge
numbers, binary noise, wrong encodings. Never a traceback: exit 0/1 with findings, or exit 2
with one line on stderr.
"""

from __future__ import annotations

import json
import math
import os
import struct
import tempfile

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import FIXTURES, stress_size
from uavmission.cli import main
from uavmission.errors import InputError
from uavmission.mavlink import mavlink
from uavmission.validate import validate_file

D = FIXTURES / "validate"
PLAN = (D / "ArduPilotSITL-ArduPlane.plan").read_text()
PLAN_DOC = json.loads(PLAN)
WPL = (D / "ArduPlane_MAV_CMD_NAV_LOITER_TO_ALT_mission.txt").read_text()

SETTINGS = settings(max_examples=stress_size(60, 600), deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

json_scalars = st.one_of(st.none(), st.booleans(), st.integers(-2 ** 70, 2 ** 70),
                         st.floats(allow_nan=False, allow_infinity=False), st.sampled_from([1e308, -1e308, 2 ** 63]),
                         st.text(max_size=8))
json_values = st.recursive(json_scalars, lambda c: st.one_of(st.lists(c, max_size=4),
                                                            st.dictionaries(st.text(max_size=6), c, max_size=4)),
                           max_leaves=8)


def run(data: bytes, suffix: str, capsys) -> int:
    fd, path = tempfile.mkstemp(suffix=suffix)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        try:
            validate_file(path, radius_m=60.0)
        except InputError:
            pass
        code = main(["validate", path, "--radius", "60"])
        out, err = capsys.readouterr()
        assert code in (0, 1, 2)
        if code == 2:
            assert err.count("\n") == 1 and err.startswith("uavmission: error:"), err
        else:
            assert ("OK:" if code == 0 else "FAILED:") in out
        assert "Traceback" not in out + err
        return code
    finally:
        os.unlink(path)


def encodings(text: str):
    return st.sampled_from(["utf-8", "utf-16", "latin-1", "utf-8-sig"]).map(
        lambda enc: text.encode(enc, errors="replace"))


def mutate_bytes(data: bytes):
    return st.one_of(
        st.integers(0, len(data)).map(lambda n: data[:n]),                                   # truncated
        st.tuples(st.integers(0, len(data)), st.binary(min_size=1, max_size=64)).map(
            lambda t: data[:t[0]] + t[1] + data[t[0]:]),                                      # noise inserted
        st.tuples(st.integers(0, max(0, len(data) - 1)), st.integers(0, 255)).map(
            lambda t: data[:t[0]] + bytes([t[1]]) + data[t[0] + 1:]),                         # one byte flipped
        st.binary(max_size=256),                                                              # pure noise
    )


def set_path(doc, path, value):
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return doc


def plan_paths(doc, prefix=()):
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.extend(plan_paths(v, prefix + (k,)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.extend(plan_paths(v, prefix + (i,)))
    return out


PATHS = plan_paths(PLAN_DOC)


@SETTINGS
@given(path=st.sampled_from(PATHS), value=json_values)
def test_plan_wrong_types_and_huge_numbers(path, value, capsys):
    doc = set_path(json.loads(PLAN), path, value)
    run(json.dumps(doc).encode(), ".plan", capsys)


@SETTINGS
@given(data=mutate_bytes(PLAN.encode()))
def test_plan_truncated_and_noisy(data, capsys):
    run(data, ".plan", capsys)


@SETTINGS
@given(data=encodings(PLAN))
def test_plan_encodings(data, capsys):
    run(data, ".plan", capsys)


def test_plan_infinite_numbers_in_text(capsys):
    # JSON text may spell numbers Python reads as inf: 1e999 in params and home
    text = PLAN.replace("-35.3605661", "1e999", 1).replace("488.", "-1e999", 1)
    assert run(text.encode(), ".plan", capsys) in (1, 2)


wpl_fields = st.one_of(st.text(max_size=6), st.sampled_from(["nan", "inf", "-inf", "1e308", "99999999999",
                                                             "-2147483649", "0x10", ""]),
                       st.floats(allow_nan=True).map(repr), st.integers(-2 ** 40, 2 ** 40).map(str))


@SETTINGS
@given(line=st.integers(1, WPL.count("\n") - 1), field=st.integers(0, 11), value=wpl_fields)
def test_wpl_wrong_types_and_huge_numbers(line, field, value, capsys):
    lines = WPL.splitlines()
    parts = lines[line].split("\t")
    parts[field] = value
    lines[line] = "\t".join(parts)
    run("\n".join(lines).encode(), ".waypoints", capsys)


@SETTINGS
@given(data=mutate_bytes(WPL.encode()))
def test_wpl_truncated_and_noisy(data, capsys):
    run(data, ".waypoints", capsys)


@SETTINGS
@given(data=encodings(WPL))
def test_wpl_encodings(data, capsys):
    run(data, ".txt", capsys)


def small_tlog() -> bytes:
    """A tlog of one complete 4-item upload (GCS 255/190 -> vehicle 1/1), MAVLink 2."""
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    veh = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = [(veh, mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                    0, 0, 0, 3)),
            (gcs, mavlink.MAVLink_mission_count_message(1, 1, 4, 0))]
    pts = [(0, 16, -35.36, 149.16, 584.0), (1, 22, 0.0, 0.0, 60.0), (2, 16, -35.361, 149.165, 100.0),
           (3, 16, -35.366, 149.162, 100.0)]
    for seq, cmd, lat, lon, alt in pts:
        msgs.append((veh, mavlink.MAVLink_mission_request_int_message(255, 190, seq, 0)))
        msgs.append((gcs, mavlink.MAVLink_mission_item_int_message(1, 1, seq, 3 if seq else 0, cmd, 0, 1, 0, 0, 0, 0,
                                                                   int(lat * 1e7), int(lon * 1e7), alt, 0)))
    msgs.append((veh, mavlink.MAVLink_mission_ack_message(255, 190, 0, 0)))
    out = b""
    t = 1_700_000_000_000_000
    for k, (link, msg) in enumerate(msgs):
        out += struct.pack(">Q", t + 1000 * k) + msg.pack(link)
    return out


TLOG = small_tlog()


def test_small_tlog_is_read(capsys):
    assert run(TLOG, ".tlog", capsys) == 0


@SETTINGS
@given(data=mutate_bytes(TLOG))
def test_tlog_truncated_and_noisy(data, capsys):
    run(data, ".tlog", capsys)


# --------------------------------------------------------------------------- random missions
from uavmission.mission import Home, Mission, MissionItem  # noqa: E402

commands = st.sampled_from([16, 17, 18, 19, 20, 21, 22, 31, 82, 84, 85, 177, 178, 189, 206, 530, 0, 5, 9999, 65535])
frames = st.sampled_from([0, 2, 3, 5, 6, 10, 11, 1, 8, 99])
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, 1.0, -1.0, 80.0]))
coords = st.one_of(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(-350_000_000, -349_000_000))
items = st.builds(lambda seq, c, fr, p, x, y, z: MissionItem(seq=seq, frame=fr, command=c, param1=p[0],
                                                             param2=p[1], param3=p[2], param4=p[3], x=x, y=y, z=z),
                  st.integers(0, 12), commands, frames, st.tuples(floats, floats, floats, floats), coords,
                  st.integers(1_490_000_000, 1_500_000_000), floats)


@SETTINGS
@given(its=st.lists(items, max_size=12), fw=st.sampled_from(["ardupilot", "px4", "generic"]),
       fence=st.lists(items.map(lambda it: MissionItem(**{**it.__dict__, "command": 5001 + it.seq % 4,
                                                          "mission_type": 1})), max_size=5),
       rho=st.one_of(st.none(), st.floats(1.0, 500.0)))
def test_random_missions_never_crash(its, fw, fence, rho):
    m = Mission(items=tuple(its), firmware=fw, home=Home(-35.0, 149.0, 500.0), fence=tuple(fence))
    r = validate_mission(m, radius_m=rho, min_alt_m=10.0, max_alt_m=200.0, max_items=8)
    json.loads(r.to_json())
    r.to_table()


# --------------------------------------------------------------------------- the fly-by rule, independently
from pyproj import Geod  # noqa: E402
from uavmission.validate import validate_mission  # noqa: E402
from uavmission.mavlink import mavlink as M  # noqa: E402


@SETTINGS
@given(legs=st.lists(st.floats(200.0, 2000.0), min_size=3, max_size=7),
       turns=st.lists(st.floats(40.0, 170.0).flatmap(lambda a: st.sampled_from([a, -a])), min_size=6, max_size=6),
       scale=st.sampled_from([1.0, 3.0]))
def test_fly_by_radius_matches_the_formula_and_scales(legs, turns, scale):
    """Waypoints laid out with pyproj.Geod.fwd (legs in metres, turns > 36 deg so no arc
    reading); each turn's implied radius must be min over its legs of L / (tau_j + tau_k)
    computed here, and scaling every leg by k scales every radius by k."""
    g = Geod(ellps="WGS84")
    lat, lon, az = -35.0, 149.0, 30.0
    pts = [(lat, lon)]
    for k, L in enumerate(legs):
        lon, lat, back = g.fwd(lon, lat, az, L * scale)
        pts.append((lat, lon))
        # turn relative to the heading on arrival (a geodesic's azimuth drifts along it)
        az = back + 180.0 + (turns[k % len(turns)] if k < len(legs) - 1 else 0.0)
    items = [MissionItem.at(0, M.MAV_CMD_NAV_WAYPOINT, -35.0, 149.0, 500.0, frame=M.MAV_FRAME_GLOBAL)]
    items += [MissionItem.at(k + 1, M.MAV_CMD_NAV_WAYPOINT, la, lo, 100.0) for k, (la, lo) in enumerate(pts)]
    r = validate_mission(Mission(items=tuple(items), firmware="ardupilot"), radius_m=50.0)
    n = len(pts)
    tau = [0.0] + [abs(math.tan(math.radians(turns[k % len(turns)]) / 2)) for k in range(n - 2)] + [0.0]
    L = [x * scale for x in legs]
    want = {k + 1: min(L[k - 1] / (tau[k - 1] + tau[k]), L[k] / (tau[k] + tau[k + 1])) for k in range(1, n - 1)}
    got = {t.seq: t.implied_radius_m for t in r.turns}
    assert set(got) == set(want)
    for s in want:
        assert got[s] == pytest.approx(want[s], rel=2e-3)
        assert next(t for t in r.turns if t.seq == s).reading == "fly-by"
