"""MAVLink 2 signing: a vehicle that enforces signing takes a signed upload and refuses unsigned peers.

MAVSDK 4's Python binding exposes no signing, so the vehicle here is a small
pymavlink mission server with pymavlink's signing in enforcing mode
(``allow_unsigned_callback=None``: unsigned or wrongly signed frames are
dropped by the parser). The client is the one under test.
"""

from __future__ import annotations

import hashlib
import threading
import time

import pytest

from conftest import free_udp_port
from uavmission.errors import LinkError
from uavmission.link.connection import Link, signing_key_bytes
from uavmission.link.protocol import MissionClient, TransferOptions
from uavmission.mavlink import mavlink, mavutil
from uavmission.mission import MissionItem

KEY = hashlib.sha256(b"uavmission test key").digest()


class SigningVehicle(threading.Thread):
    """Heartbeats and the upload half of the mission protocol, signed and signature-enforcing."""

    def __init__(self, port: int, key: bytes):
        super().__init__(daemon=True)
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1,
                                               dialect="ardupilotmega")
        self.conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None)
        self.stop = threading.Event()
        self.mission: list | None = None
        self.accepted_from_gcs = 0
        self.bad_frames = 0

    def run(self):
        expected, items, next_hb = None, [], 0.0
        while not self.stop.is_set():
            now = time.monotonic()
            if now >= next_hb and self.conn.clients:
                self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                             0, 0, mavlink.MAV_STATE_STANDBY)
                next_hb = now + 0.2
            m = self.conn.recv_match(blocking=True, timeout=0.05)
            if m is None:
                continue
            if m.get_type() == "BAD_DATA":
                self.bad_frames += 1
                continue
            if m.get_srcSystem() != 255:
                continue
            self.accepted_from_gcs += 1
            t = m.get_type()
            if t == "MISSION_COUNT":
                expected, items = m.count, []
                self.conn.mav.mission_request_int_send(255, 190, 0, m.mission_type)
            elif t == "MISSION_ITEM_INT" and expected is not None and m.seq == len(items):
                items.append(MissionItem.from_message(m))
                if len(items) == expected:
                    self.mission = items
                    self.conn.mav.mission_ack_send(255, 190, mavlink.MAV_MISSION_ACCEPTED, m.mission_type)
                    expected = None
                else:
                    self.conn.mav.mission_request_int_send(255, 190, len(items), m.mission_type)

    def close(self):
        self.stop.set()
        self.join(2)
        self.conn.close()


@pytest.fixture
def signing_vehicle():
    port = free_udp_port()
    v = SigningVehicle(port, KEY)
    v.start()
    yield v
    v.close()


ITEMS = [MissionItem.at(i, mavlink.MAV_CMD_NAV_WAYPOINT, 47.39 + i * 1e-3, 8.54, 80.0) for i in range(8)]
FAST = TransferOptions(attempts=1, timeout_s=1.0, item_timeout_s=0.2, retries=3)


def _upload(port, key):
    with Link(f"udpout:127.0.0.1:{port}", signing_key=key) as link:
        ts, tc = link.wait_vehicle(5)
        MissionClient(link, ts, tc, FAST).upload(ITEMS)


def test_signed_upload_accepted(signing_vehicle):
    _upload(signing_vehicle.conn.port.getsockname()[1], KEY)
    assert signing_vehicle.mission is not None
    assert [(m.seq, m.x, m.y, m.z) for m in signing_vehicle.mission] == [(i.seq, i.x, i.y, i.z) for i in ITEMS]


@pytest.mark.parametrize("key", [None, hashlib.sha256(b"some other key").digest()], ids=["unsigned", "wrong-key"])
def test_unsigned_or_wrong_key_refused(signing_vehicle, key):
    port = signing_vehicle.conn.port.getsockname()[1]
    with pytest.raises(LinkError, match="no answer to MISSION_COUNT"):
        _upload(port, key)
    assert signing_vehicle.mission is None
    assert signing_vehicle.accepted_from_gcs == 0 and signing_vehicle.bad_frames > 0


def test_signing_key_forms():
    assert signing_key_bytes("ab" * 32) == bytes.fromhex("ab" * 32)
    assert signing_key_bytes("uavmission test key") == KEY  # passphrase: SHA-256, as MAVProxy does
