"""tlog reading, writing and mission-transfer recovery, checked against an independent frame walker."""

from __future__ import annotations

import struct

import numpy as np

import pytest

from conftest import FIXTURES
from uavmission.errors import InputError
from uavmission.formats.tlog import TlogWriter, last_complete_mission, mission_transfers, read_tlog
from uavmission.mavlink import mavlink

SITL = FIXTURES / "link" / "mission_upload_download.tlog"
VTOL = FIXTURES / "link" / "uavlogviewer_vtol.tlog"


def walk_frames(path):
    """(t_us, msgid) per record, by the format alone: 8-byte BE time, then a v1/v2 frame."""
    data = path.read_bytes()
    i, out = 0, []
    while i + 8 < len(data):
        (t,) = struct.unpack(">Q", data[i:i + 8])
        magic = data[i + 8]
        if magic == 0xFD:  # MAVLink 2: len, incompat, compat, seq, sys, comp, msgid(3), payload, crc, [sig 13]
            plen, incompat = data[i + 9], data[i + 10]
            msgid = int.from_bytes(data[i + 15:i + 18], "little")
            size = 10 + plen + 2 + (13 if incompat & 1 else 0)
        elif magic == 0xFE:  # MAVLink 1: len, seq, sys, comp, msgid, payload, crc
            plen = data[i + 9]
            msgid = data[i + 13]
            size = 6 + plen + 2
        else:
            raise AssertionError(f"no frame at byte {i + 8}")
        out.append((t, msgid))
        i += 8 + size
    return out


@pytest.mark.parametrize("path", [SITL, VTOL], ids=["sitl", "vtol"])
def test_reader_sees_every_record_with_its_timestamp(path):
    frames = walk_frames(path)
    got = [(t, m.get_msgId()) for t, m in read_tlog(path)]
    assert got == frames


def test_writer_roundtrip(tmp_path):
    mav = mavlink.MAVLink(None, srcSystem=7, srcComponent=9)
    msgs = [mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
            mavlink.MAVLink_mission_count_message(1, 1, 3, 0),
            mavlink.MAVLink_mission_item_int_message(1, 1, 2, 6, 16, 0, 1, 0, 5, 0, 0, 473977420, 85455940, 80.0, 0)]
    path = tmp_path / "out.tlog"
    with TlogWriter(path) as w:
        for k, m in enumerate(msgs):
            w.write(m.pack(mav), t_us=1_700_000_000_000_000 + k * 1000)
        assert not path.exists()  # published only on close
    frames = walk_frames(path)
    assert [t for t, _ in frames] == [1_700_000_000_000_000 + k * 1000 for k in range(3)]
    back = [m for _, m in read_tlog(path)]
    assert [m.get_type() for m in back] == ["HEARTBEAT", "MISSION_COUNT", "MISSION_ITEM_INT"]
    assert back[2].x == 473977420 and back[2].get_srcSystem() == 7


def test_sitl_transfers_recovered():
    ups_downs = mission_transfers(SITL)
    assert [(t.direction, t.count, t.complete) for t in ups_downs] == [("upload", 6, True), ("download", 6, True)]
    up = ups_downs[0]
    assert up.sender == (255, 190) and up.receiver == (1, 1) and up.vehicle == (1, 1)
    # values as the README documents the uploaded mission
    assert [it.param3 for it in up.items[2:5]] == [pytest.approx(25.7), 300.0, -20.0]
    assert last_complete_mission(SITL).direction == "download"


def test_vtol_log_items_recovered():
    # UAVLogViewer's quadplane log: the vehicle's side only, MISSION_COUNT 14, items 0-4 (INT and legacy)
    (t,) = mission_transfers(VTOL)
    assert t.direction == "download" and t.count == 14 and not t.complete and t.result is None
    assert [it.seq for it in t.items] == [0, 1, 2, 3, 4]
    assert [it.command for it in t.items] == [mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_TAKEOFF,
                                              mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_CONDITION_YAW,
                                              mavlink.MAV_CMD_NAV_LOITER_TIME]
    assert t.items[1].x == pytest.approx(-353628800, abs=20) and t.items[1].z == 20.0
    assert t.items[3].params == (640.0, 20.0, 1.0, 1.0)
    assert t.items[4].param1 == 5.0
    with pytest.raises(InputError, match="no complete mission transfer"):
        last_complete_mission(VTOL)


def test_missing_tlog_is_input_error(tmp_path):
    with pytest.raises(InputError, match="no such tlog"):
        list(read_tlog(tmp_path / "nope.tlog"))


MAVSDK_CLEAN = FIXTURES / "link" / "mavsdk_upload_download.tlog"
MAVSDK_LOSSY = FIXTURES / "link" / "mavsdk_lossy_upload.tlog"


def _fields(items):
    return [(it.seq, it.frame, it.command, it.x, it.y, float(np.float32(it.z)), float(np.float32(it.param2)))
            for it in items]


def test_mavsdk_recorded_exchange_recovered():
    from uavmission.bench.link import survey_items
    ups = [t for t in mission_transfers(MAVSDK_CLEAN)]
    assert [(t.direction, t.count, t.complete) for t in ups] == [("upload", 12, True), ("download", 12, True)]
    assert ups[0].vehicle == (1, 1) and ups[1].vehicle == (1, 1)
    assert _fields(ups[0].items) == _fields(survey_items(12)) == _fields(ups[1].items)
    assert _fields(last_complete_mission(MAVSDK_CLEAN).items) == _fields(survey_items(12))


def test_mavsdk_lossy_exchange_recovered():
    from uavmission.bench.link import survey_items
    ts = mission_transfers(MAVSDK_LOSSY)
    uploads = [t for t in ts if t.direction == "upload"]
    assert uploads and all(t.count == 20 for t in ts)
    # every upload attempt that got all items carried exactly the mission
    assert any(t.all_items_seen for t in uploads)
    assert all(_fields(t.items) == _fields(survey_items(20))[:len(t.items)] for t in uploads if t.all_items_seen)
    assert _fields(last_complete_mission(MAVSDK_LOSSY).items) == _fields(survey_items(20))


def _junk(n=4000, seed=5):
    return np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()


def test_directory_is_not_a_tlog(tmp_path):
    with pytest.raises(InputError, match="is a directory"):
        list(read_tlog(tmp_path))
    with pytest.raises(InputError, match="is a directory"):
        TlogWriter(tmp_path)


@pytest.mark.parametrize("name", ["log.bin", "log.tlog", "log.px4log", "log"])
def test_reader_is_quiet_and_ignores_the_file_name(tmp_path, capfd, name):
    """A real log under any name is read as a tlog (pymavlink picks a DataFlash reader for .bin,
    which prints a line per unparseable byte); junk after it yields nothing and prints nothing."""
    path = tmp_path / name
    path.write_bytes(SITL.read_bytes() + _junk())
    got = [(t, m.get_msgId()) for t, m in read_tlog(path)]
    assert got[:len(walk_frames(SITL))] == walk_frames(SITL)
    assert [(t.direction, t.count, t.complete) for t in mission_transfers(path)][:2] == \
        [("upload", 6, True), ("download", 6, True)]
    cap = capfd.readouterr()
    assert cap.out == "" and cap.err == ""


def _one_line(capfd) -> str:
    cap = capfd.readouterr()
    assert cap.out == "", cap.out[:300]
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uavmission: error: ") and "Traceback" not in cap.err, cap.err[:300]
    return err[0]


@pytest.mark.parametrize("name", ["junk.tlog", "junk.bin"])
def test_validate_junk_binary_is_one_line(tmp_path, capfd, name):
    from uavmission.cli import main
    path = tmp_path / name
    path.write_bytes(_junk())
    assert main(["validate", str(path)]) == 2
    assert str(path) in _one_line(capfd)
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


@pytest.mark.parametrize("name", ["junk.tlog", "junk.bin"])
def test_sitl_score_junk_binary_is_one_line(tmp_path, capfd, name):
    from uavmission.cli import main
    path = tmp_path / name
    path.write_bytes(_junk())
    targets = FIXTURES / "link" / "targets4.csv"
    assert main(["sitl", "score", str(path), "--targets", str(targets)]) == 2
    assert str(path) in _one_line(capfd)
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]
