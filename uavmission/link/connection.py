"""A MAVLink 2 connection to a vehicle: URL parsing, heartbeats, signing, tlog.

URLs are what pymavlink takes (``udpin:0.0.0.0:14550``, ``udpout:host:port``,
``tcp:host:port``, ``/dev/ttyUSB0``, ``COM3``), and MAVSDK-style spellings with
``://`` are accepted too (``udpin://0.0.0.0:14550``, ``tcp://host:port``,
``serial:///dev/ttyUSB0:57600``); a serial device may carry ``:BAUD`` or
``,BAUD``.
"""

from __future__ import annotations

import errno
import hashlib
import re
import time

from ..errors import InputError, LinkError
from ..mavlink import mavlink, mavutil

#: our identity on the link: a ground station (QGC's and MAVProxy's habit)
GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER  # 190


def pymavlink_device(url: str, default_baud: int = 57600) -> tuple[str, int]:
    """``(device, baud)`` for ``mavutil.mavlink_connection`` from a user's URL."""
    u = url.strip()
    if not u:
        raise InputError("--connect: empty connection URL")
    m = re.match(r"^(udpin|udpout|udp|tcp|tcpin|udpbcast)://(.*)$", u)
    if m:
        scheme, rest = m.groups()
        if scheme == "udp":  # MAVSDK's old spelling of "listen on"
            scheme = "udpin"
        if not re.match(r"^[^:]*:\d+$", rest):
            raise InputError(f"--connect {url}: expected {scheme}://HOST:PORT")
        return f"{scheme}:{rest}", default_baud
    m = re.match(r"^serial://(.*)$", u)
    if m:
        u = m.group(1)
    m = re.match(r"^(udpin|udpout|udp|tcp|tcpin|udpbcast):(.*)$", u)
    if m:
        if not re.match(r"^[^:]*:\d+$", m.group(2)):
            raise InputError(f"--connect {url}: expected {m.group(1)}:HOST:PORT")
        return u, default_baud
    # serial: DEVICE[:BAUD] or DEVICE,BAUD
    m = re.match(r"^(.*?)[,:](\d+)$", u)
    if m and m.group(1):
        return m.group(1), int(m.group(2))
    return u, default_baud


def signing_key_bytes(key: str) -> bytes:
    """The 32-byte MAVLink 2 secret key: 64 hex digits as they are, else SHA-256 of the passphrase.

    (SHA-256 of a passphrase is how MAVProxy's ``signing setup`` and Mission
    Planner derive the key, so the same passphrase works with them.)
    """
    k = key.strip()
    if re.fullmatch(r"[0-9a-fA-F]{64}", k):
        return bytes.fromhex(k)
    if not k:
        raise InputError("--signing-key: empty key")
    return hashlib.sha256(k.encode("utf-8")).digest()


class Link:
    """A pymavlink connection speaking MAVLink 2 as a ground station.

    ``recv`` sends our GCS HEARTBEAT once a second (so a vehicle on udpout or a
    MAVSDK autopilot sees us); ``tlog`` (a :class:`uavmission.formats.tlog.TlogWriter`)
    records both directions; ``signing_key`` (32 bytes) signs every message we
    send. Incoming unsigned messages are accepted (whether the *vehicle*
    enforces signing is its policy); badly signed ones are dropped by pymavlink.
    """

    def __init__(self, url: str, *, source_system: int = GCS_SYSTEM_ID,
                 source_component: int = GCS_COMPONENT_ID, baud: int = 57600, tlog=None,
                 signing_key: bytes | None = None, heartbeat_period_s: float = 1.0):
        device, baud = pymavlink_device(url, baud)
        self.url = url
        try:
            self.conn = mavutil.mavlink_connection(device, baud=baud, source_system=source_system,
                                                   source_component=source_component,
                                                   dialect="ardupilotmega", autoreconnect=False)
        except Exception as exc:  # pymavlink raises bare OSError/SerialException/...
            raise LinkError(f"--connect {url}: cannot open: {exc}") from None
        self.conn.mav.robust_parsing = True
        self.tlog = tlog
        if tlog is not None:
            from ..formats.tlog import attach_tlog
            attach_tlog(self.conn, tlog)
        if signing_key is not None:
            self.conn.setup_signing(signing_key, sign_outgoing=True,
                                    allow_unsigned_callback=lambda _mav, _msgid: True)
        self.heartbeat_period_s = heartbeat_period_s
        self._next_heartbeat = 0.0
        self.sent = 0
        self.received = 0
        self.target_system: int | None = None
        self.target_component: int | None = None

    # -- sending and receiving
    def send(self, msg) -> None:
        try:
            self.conn.mav.send(msg)
            self.sent += 1
        except OSError as exc:
            # a UDP link that has not heard from the vehicle yet cannot send; a
            # lost datagram is what the protocol's retries are for
            if getattr(exc, "errno", None) not in (None, errno.ECONNREFUSED, errno.EHOSTUNREACH, errno.ENETUNREACH):
                raise LinkError(f"{self.url}: send failed: {exc}") from None

    def _heartbeat_if_due(self) -> None:
        now = time.monotonic()
        if now >= self._next_heartbeat:
            self._next_heartbeat = now + self.heartbeat_period_s
            self.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                                        0, 0, mavlink.MAV_STATE_ACTIVE, 3))

    def recv(self, timeout_s: float):
        """The next message, or None after ``timeout_s``. Sends heartbeats as due."""
        deadline = time.monotonic() + max(0.0, timeout_s)
        while True:
            self._heartbeat_if_due()
            left = deadline - time.monotonic()
            wait = min(max(left, 0.0), max(0.0, self._next_heartbeat - time.monotonic()), 0.2)
            try:
                msg = self.conn.recv_match(blocking=wait > 0, timeout=wait if wait > 0 else None)
            except (OSError, ValueError) as exc:
                raise LinkError(f"{self.url}: receive failed: {exc}") from None
            if msg is not None and msg.get_type() != "BAD_DATA":
                self.received += 1
                return msg
            if time.monotonic() >= deadline:
                return None

    @staticmethod
    def clock() -> float:
        return time.monotonic()

    def wait_vehicle(self, timeout_s: float = 10.0, target_system: int | None = None,
                     target_component: int | None = None) -> tuple[int, int]:
        """Wait for an autopilot HEARTBEAT; returns and remembers its (system, component)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self.recv(deadline - time.monotonic())
            if msg is None or msg.get_type() != "HEARTBEAT":
                continue
            if msg.type == mavlink.MAV_TYPE_GCS or msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                continue
            sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
            if target_system is not None and sysid != target_system:
                continue
            if target_component is not None and compid != target_component:
                continue
            self.target_system, self.target_component = sysid, compid
            self.autopilot = msg.autopilot
            return sysid, compid
        raise LinkError(f"{self.url}: no autopilot HEARTBEAT within {timeout_s:g} s"
                        + (f" from system {target_system}" if target_system is not None else "")
                        + " (check the connection URL, and --signing-key if the vehicle requires signing)")

    def close(self) -> None:
        try:
            self.conn.close()
        except Exception:
            pass
        if self.tlog is not None:
            self.tlog.close()

    def __enter__(self) -> "Link":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
