"""The client against the vehicle side of a recorded ArduPlane SITL exchange.

``mission_upload_download.tlog`` (tests/fixtures/link, recorded against
ArduPlane SITL built from ArduPilot commit 90700977c5) is a real 6-item upload and download with ArduPlane: Plane
asked with legacy MISSION_REQUEST, replaced item 0 by its home, answered frame
3 for frame 6, and rewrote NAV_WAYPOINT params. The replay releases Plane's
recorded messages one by one, each only after the client sent the message the
recorded ground station sent before it (same type and seq), on a virtual clock.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import pytest

from conftest import FIXTURES
from uavmission.errors import LinkError, VerifyError
from uavmission.formats.tlog import mission_transfers, read_tlog
from uavmission.link.compare import compare_items
from uavmission.link.protocol import MissionClient, MissionResultError, TransferOptions, upload_mission
from uavmission.mavlink import mavlink
from uavmission.mission import Mission

TLOG = FIXTURES / "link" / "mission_upload_download.tlog"
PROTO = {"MISSION_COUNT", "MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ITEM", "MISSION_ITEM_INT",
         "MISSION_ACK", "MISSION_REQUEST_LIST", "MISSION_CLEAR_ALL", "STATUSTEXT"}


class _Mav:
    srcSystem, srcComponent = 255, 190


class _Conn:
    mav = _Mav()


def vehicle_msg(msg, sysid=1, compid=1):
    """A message as if received from the vehicle (packed and parsed by pymavlink)."""
    packer = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    parser = mavlink.MAVLink(None)
    (out,) = parser.parse_buffer(msg.pack(packer))
    return out


def key(msg):
    t = msg.get_type()
    if t in ("MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST", "MISSION_REQUEST_INT"):
        return (t.replace("MISSION_ITEM_INT", "MISSION_ITEM"), msg.seq)
    if t == "MISSION_COUNT":
        return (t, msg.count)
    return (t,)


class ReplayVehicle:
    """Plays the vehicle side of ``script`` (messages of both sides, in order)."""

    def __init__(self, script, gcs_sysid=255):
        self.script = list(script)
        self.gcs = gcs_sysid
        self.i = 0
        self.t = 0.0
        self.sent = []       # (released_before_index, msg) the client sent
        self.conn = _Conn()

    def _skip_matched(self):
        pass

    def send(self, msg):
        self.sent.append((self.i, msg))
        if self.i < len(self.script):
            nxt = self.script[self.i]
            if nxt.get_srcSystem() == self.gcs and key(nxt) == key(msg):
                self.i += 1

    def recv(self, timeout_s):
        if self.i < len(self.script) and self.script[self.i].get_srcSystem() != self.gcs:
            m = self.script[self.i]
            self.i += 1
            return m
        self.t += max(timeout_s, 1e-3)
        return None

    def clock(self):
        return self.t

    @property
    def finished(self):
        return self.i == len(self.script)


@functools.lru_cache(maxsize=None)
def _recorded():
    return tuple(m for _, m in read_tlog(TLOG) if m.get_type() in PROTO and
            (m.get_type() != "STATUSTEXT" or m.get_srcSystem() == 1))


def recorded():
    return list(_recorded())


@functools.lru_cache(maxsize=None)
def transfers():
    ups = [t for t in mission_transfers(TLOG) if t.direction == "upload"]
    downs = [t for t in mission_transfers(TLOG) if t.direction == "download"]
    return ups[0], downs[0]


def test_log_has_the_documented_plane_behaviour():
    up, down = transfers()
    assert up.complete and down.complete and up.count == down.count == 6
    kinds = [m.get_type() for m in recorded() if m.get_srcSystem() == 1]
    assert "MISSION_REQUEST" in kinds and "MISSION_REQUEST_INT" not in kinds  # legacy requests
    assert down.items[0].frame == mavlink.MAV_FRAME_GLOBAL and abs(down.items[0].z - 488.1) < 0.01
    assert up.items[1].frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert down.items[1].frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT


def test_client_answers_every_legacy_request_with_the_right_item():
    up, _ = transfers()
    script = [m for m in recorded()]
    upload_end = next(i for i, m in enumerate(script) if m.get_type() == "MISSION_ACK") + 1
    vehicle = ReplayVehicle(script[:upload_end])
    client = MissionClient(vehicle, 1, 1, TransferOptions(), firmware="ardupilot")
    rep = client.upload(up.items)
    assert vehicle.finished and rep.attempts == 1
    requests = [(i, m) for i, m in enumerate(vehicle.script) if m.get_type() == "MISSION_REQUEST"]
    assert [m.seq for _, m in requests] == list(range(6))
    for idx, req in requests:
        answers = [m for released, m in vehicle.sent if released == idx + 1 and m.get_type() == "MISSION_ITEM_INT"]
        assert answers, f"no answer to request {req.seq}"
        first = answers[0]
        rec = up.items[req.seq]
        assert first.seq == req.seq
        assert (first.command, first.frame, first.x, first.y, first.z) == (rec.command, rec.frame, rec.x, rec.y,
                                                                          pytest.approx(rec.z))


def test_verify_accepts_planes_rewriting_over_the_replay():
    up, _ = transfers()
    vehicle = ReplayVehicle(recorded())
    client = MissionClient(vehicle, 1, 1, TransferOptions(), firmware="ardupilot")
    summary = upload_mission(client, Mission(items=up.items, firmware="ardupilot"), verify=True)
    assert summary["verified"] and vehicle.finished


@pytest.mark.parametrize("change", ["moved", "command", "altitude"])
def test_verify_catches_a_real_difference(change):
    up, _ = transfers()
    items = list(up.items)
    if change == "moved":  # ~11 m north
        items[2] = replace(items[2], x=items[2].x + 1000)
    elif change == "command":
        items[3] = replace(items[3], command=mavlink.MAV_CMD_NAV_LOITER_UNLIM)
    else:
        items[4] = replace(items[4], z=items[4].z + 5)
    vehicle = ReplayVehicle(recorded())
    client = MissionClient(vehicle, 1, 1, TransferOptions(), firmware="ardupilot")
    with pytest.raises(VerifyError) as exc:
        upload_mission(client, Mission(items=tuple(items), firmware="ardupilot"), verify=True)
    assert "item" in str(exc.value) and exc.value.exit_code == 1


def test_tolerance_is_only_for_ardupilot():
    up, down = transfers()
    assert compare_items(up.items, down.items, "ardupilot") == []
    generic = compare_items(up.items, down.items, "generic")
    # the documented rewriting, each seen: frame 6 -> 3 is an equivalence, the params are not
    text = " ".join(generic)
    assert "item 0" in text and "param1 0 on the vehicle, sent 5" in text
    assert "param3 255 on the vehicle, sent 300" in text and "param3 255 on the vehicle, sent -20" in text
    assert not any("frame" in d and "item 1 " in d for d in generic)


def test_no_space_before_ready_is_retried():
    # what Plane does right after boot (tests/fixtures/sitl/RECORDING.md): NO_SPACE, "Only 0 items are supported"
    up, _ = transfers()
    first = [m for m in recorded()]
    count = first[0]
    assert count.get_type() == "MISSION_COUNT"
    refusal = [count,
               vehicle_msg(mavlink.MAVLink_statustext_message(4, b"Only 0 items are supported")),
               vehicle_msg(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_NO_SPACE, 0))]
    vehicle = ReplayVehicle(refusal * 3 + first)
    client = MissionClient(vehicle, 1, 1, TransferOptions(ready_timeout_s=10), firmware="ardupilot")
    summary = upload_mission(client, Mission(items=up.items, firmware="ardupilot"), verify=True)
    assert summary["verified"] and vehicle.t >= 3.0  # waited ~1 s per refusal


def test_no_space_for_too_long_says_so():
    up, _ = transfers()
    count = recorded()[0]
    refusal = [count, vehicle_msg(mavlink.MAVLink_statustext_message(4, b"Only 0 items are supported")),
               vehicle_msg(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_NO_SPACE, 0))]
    vehicle = ReplayVehicle(refusal * 50)
    client = MissionClient(vehicle, 1, 1, TransferOptions(ready_timeout_s=5), firmware="ardupilot")
    with pytest.raises(MissionResultError, match="MAV_MISSION_NO_SPACE .*retrying for [5-9] s.*Only 0 items"):
        client.upload(up.items)


def test_denied_while_another_upload_holds_the_vehicle_is_retried():
    # ArduPilot denies a COUNT while it receives another system's upload, until it drops that one (8 s)
    up, _ = transfers()
    first = recorded()
    denied = [first[0], vehicle_msg(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_DENIED, 0))]
    vehicle = ReplayVehicle(denied * 4 + first)
    client = MissionClient(vehicle, 1, 1, TransferOptions(ready_timeout_s=10), firmware="ardupilot")
    summary = upload_mission(client, Mission(items=up.items, firmware="ardupilot"), verify=True)
    assert summary["verified"] and vehicle.t >= 4.0  # waited ~1 s per refusal
    assert "MISSION_COUNT answered MAV_MISSION_DENIED" in summary["transfers"][0]["notes"][0]


def test_denied_for_too_long_says_so_in_one_line():
    up, _ = transfers()
    denied = [recorded()[0], vehicle_msg(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_DENIED, 0))]
    vehicle = ReplayVehicle(denied * 50)
    client = MissionClient(vehicle, 1, 1, TransferOptions(ready_timeout_s=5), firmware="ardupilot")
    with pytest.raises(MissionResultError, match="MAV_MISSION_DENIED .*retrying for [5-9] s: the vehicle may be "
                                                 "receiving an upload from another ground station") as exc:
        client.upload(up.items)
    assert "\n" not in str(exc.value) and not exc.value.items_requested


def test_denied_after_the_first_request_does_not_end_the_upload():
    """ArduPilot answers a MISSION_REQUEST_LIST that reaches it while it receives with DENIED (a
    settling download of ours sent after an attempt timed out; tests/test_link_sitl.py provokes it
    on ArduPlane SITL): once the vehicle asks us for items that DENIED is not this transfer's."""
    up, _ = transfers()
    script = recorded()
    upload_end = next(i for i, m in enumerate(script) if m.get_type() == "MISSION_ACK") + 1
    first_request = next(i for i, m in enumerate(script) if m.get_type() == "MISSION_REQUEST")
    denied = vehicle_msg(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_DENIED, 0))
    vehicle = ReplayVehicle(script[:first_request + 1] + [denied] + script[first_request + 1:upload_end])
    client = MissionClient(vehicle, 1, 1, TransferOptions(ready_timeout_s=10), firmware="ardupilot")
    rep = client.upload(up.items)
    assert vehicle.finished and rep.attempts == 1
    assert any("MAV_MISSION_DENIED after the vehicle asked for items" in note for note in rep.notes), rep.notes


# INVALID_SEQUENCE (ArduPilot's answer to an item it did not ask for) and OPERATION_CANCELLED (the end
# of an earlier transfer) are never a refusal of ours; NO_SPACE has its own tests
RESULTS = [e for v, e in mavlink.enums["MAV_MISSION_RESULT"].items()
           if v not in (mavlink.MAV_MISSION_ACCEPTED, mavlink.MAV_MISSION_NO_SPACE,
                        mavlink.MAV_MISSION_OPERATION_CANCELLED, mavlink.MAV_MISSION_INVALID_SEQUENCE)
           and not e.name.endswith("ENUM_END")]


@pytest.mark.parametrize("entry", RESULTS, ids=lambda e: e.name)
def test_every_refusal_is_a_clear_error(entry):
    up, _ = transfers()
    value = next(v for v, e in mavlink.enums["MAV_MISSION_RESULT"].items() if e is entry)
    count = recorded()[0]
    refusal = [count, vehicle_msg(mavlink.MAVLink_mission_ack_message(255, 190, value, 0))]
    # a vehicle repeats its refusal for every COUNT (one ERROR alone may answer an earlier transfer's
    # copy; PX4 answers ERROR while busy and ArduPilot DENIED, both waited out for --ready-timeout)
    vehicle = ReplayVehicle(refusal * 50)
    client = MissionClient(vehicle, 1, 1, TransferOptions(ready_timeout_s=3))
    with pytest.raises(MissionResultError) as exc:
        client.upload(up.items)
    assert entry.name in str(exc.value) and exc.value.exit_code == 1 and exc.value.result == value


def test_silent_vehicle_fails_after_retries_never_claims_success():
    up, _ = transfers()
    vehicle = ReplayVehicle([recorded()[0]])  # takes our COUNT and never answers
    client = MissionClient(vehicle, 1, 1, TransferOptions(attempts=2))
    with pytest.raises(LinkError, match="failed after 2 attempts: no answer to MISSION_COUNT"):
        client.upload(up.items)
    counts = [m for _, m in vehicle.sent if m.get_type() == "MISSION_COUNT"]
    assert len(counts) >= 2 * 6  # resent every item timeout, per attempt


def test_invalid_sequence_answers_to_lookahead_items_are_ignored():
    # ArduPilot answers an item it did not ask for (our look-ahead copy) with MISSION_ACK
    # INVALID_SEQUENCE and carries on; the client must carry on too
    up, _ = transfers()
    script = recorded()
    upload_end = next(i for i, m in enumerate(script) if m.get_type() == "MISSION_ACK") + 1
    noisy = []
    for m in script[:upload_end]:
        noisy.append(m)
        if m.get_type() == "MISSION_REQUEST" and m.seq > 0:
            noisy.append(vehicle_msg(mavlink.MAVLink_mission_ack_message(
                255, 190, mavlink.MAV_MISSION_INVALID_SEQUENCE, 0)))
    vehicle = ReplayVehicle(noisy)
    rep = MissionClient(vehicle, 1, 1, TransferOptions(), firmware="ardupilot").upload(up.items)
    assert vehicle.finished and rep.attempts == 1


def test_a_stale_error_before_the_first_request_does_not_end_the_upload():
    # ArduPlane answers a copy that arrives after a transfer ended with MAV_MISSION_ERROR
    # (tests/fixtures/link/arduplane_copies_then_download.tlog); one such late answer right after
    # our COUNT must not be taken for a refusal
    up, _ = transfers()
    script = recorded()
    upload_end = next(i for i, m in enumerate(script) if m.get_type() == "MISSION_ACK") + 1
    stale = vehicle_msg(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_ERROR, 0))
    vehicle = ReplayVehicle([script[0], stale] + script[:upload_end])
    rep = MissionClient(vehicle, 1, 1, TransferOptions(), firmware="ardupilot").upload(up.items)
    assert vehicle.finished and rep.attempts == 1
