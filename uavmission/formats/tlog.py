"""Telemetry logs (``.tlog``): write, read, and recover mission transfers.

Format (as QGroundControl, MAVProxy and Mission Planner write it): each record is
an 8-byte big-endian unsigned UNIX time in microseconds followed by one raw
MAVLink frame (v1 or v2, signature included when signed).

* :class:`TlogWriter` records frames; :func:`attach_tlog` hooks it to a pymavlink
  connection so that both directions are logged (pymavlink's own
  ``setup_logfile`` writes nothing for UDP links, so this uses the send callback
  for outgoing frames and a message hook for incoming ones).
* :func:`read_tlog` iterates ``(t_us, message)`` pairs.
* :func:`mission_transfers` recovers the mission micro-service exchanges
  (uploads and downloads, any mission type) from a log: who sent the items to
  whom, the items in ``seq`` order, and the final MISSION_ACK result;
  :func:`mission_log` adds, in the same pass, how each vehicle's flight began
  (:class:`FlightStart`: home, launch course, wind).
"""

from __future__ import annotations

import os
import struct
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from ..errors import InputError
from ..mavlink import mavlink, mavutil
from ..mission import MissionItem

_STAMP = struct.Struct(">Q")

__all__ = ["TlogWriter", "attach_tlog", "read_tlog", "MissionTransfer", "mission_transfers", "mission_log",
           "FlightStart", "LAUNCH_SPEED_MPS", "last_complete_mission"]


class TlogWriter:
    """Append ``(t_us, frame)`` records to a log file, atomically published on close.

    The records go to a temporary sibling of ``path``; :meth:`close` renames it
    into place, so a reader never sees a half-written log (an aborted run still
    publishes what was recorded -- that is the point of a log). Thread-safe.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        folder = self.path.parent if str(self.path.parent) else Path(".")
        if not folder.is_dir():
            raise InputError(f"{self.path}: output folder {folder} does not exist")
        if self.path.is_dir():
            raise InputError(f"{self.path}: is a directory")
        fd, self._tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=folder)
        self._fh = os.fdopen(fd, "wb")
        self._lock = threading.Lock()
        self.records = 0

    def write(self, frame: bytes, t_us: int | None = None) -> None:
        """One record: ``t_us`` (default: now) and the raw frame bytes."""
        if t_us is None:
            t_us = int(time.time() * 1e6)
        with self._lock:
            if self._fh is None:
                return
            self._fh.write(_STAMP.pack(int(t_us)) + bytes(frame))
            self.records += 1

    def close(self) -> None:
        with self._lock:
            if self._fh is None:
                return
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            self._fh = None
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self._tmp, 0o666 & ~umask)  # mkstemp makes 0600; a log is an ordinary file
            os.replace(self._tmp, self.path)

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def attach_tlog(conn, writer: TlogWriter) -> None:
    """Record every frame ``conn`` (a pymavlink mavfile) sends and receives."""

    def on_send(msg, *_a, **_k):
        buf = msg.get_msgbuf()
        if buf:
            writer.write(bytes(buf))

    def on_receive(_mav, msg):
        if msg.get_type() == "BAD_DATA":
            return
        buf = msg.get_msgbuf()
        if buf:
            writer.write(bytes(buf))

    conn.mav.set_send_callback(on_send)
    conn.message_hooks.append(on_receive)


def read_tlog(path: str | os.PathLike) -> Iterator[tuple[int, object]]:
    """Yield ``(t_us, message)`` for every decodable frame of a tlog, in file order."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{p}: is a directory, not a tlog file")
    if not p.is_file():
        raise InputError(f"{p}: no such tlog file")
    # mavlogfile directly, not mavlink_connection(): that picks its reader by the
    # file name (a ".bin" would go to the DataFlash reader, which prints a "bad
    # header" line for every byte it cannot parse); this one parses quietly and
    # hands junk back as BAD_DATA, which is skipped below.
    conn = mavutil.mavlogfile(str(p), robust_parsing=True, notimestamps=False)
    try:
        while True:
            msg = conn.recv_match()
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                continue
            yield int(round(msg._timestamp * 1e6)), msg
    finally:
        conn.close()


@dataclass(frozen=True)
class MissionTransfer:
    """One mission micro-service transfer recovered from a log.

    ``sender`` sent MISSION_COUNT and the items, ``receiver`` requested them and
    acknowledged. ``direction`` is "upload" when the receiver is the vehicle
    (an autopilot heartbeat came from it, or it is not the side that sent
    GCS heartbeats), else "download". ``items`` holds the last copy of each
    ``seq`` seen, in order; ``complete`` means all ``count`` items were seen and
    the receiver acknowledged with MAV_MISSION_ACCEPTED.
    """

    direction: str
    mission_type: int
    sender: tuple[int, int]
    receiver: tuple[int, int]
    count: int
    items: tuple[MissionItem, ...]
    result: int | None
    t_start_us: int
    t_end_us: int

    @property
    def vehicle(self) -> tuple[int, int]:
        return self.receiver if self.direction == "upload" else self.sender

    @property
    def all_items_seen(self) -> bool:
        return len(self.items) == self.count and all(it.seq == i for i, it in enumerate(self.items))

    @property
    def complete(self) -> bool:
        return self.all_items_seen and self.result == mavlink.MAV_MISSION_ACCEPTED

    @property
    def result_name(self) -> str:
        if self.result is None:
            return "no MISSION_ACK"
        entry = mavlink.enums["MAV_MISSION_RESULT"].get(self.result)
        return entry.name if entry is not None else f"MAV_MISSION_RESULT {self.result}"


class _Open:
    def __init__(self, sender, receiver, mission_type, count, t_us):
        self.sender, self.receiver, self.mission_type = sender, receiver, mission_type
        self.count, self.t_start, self.t_end = count, t_us, t_us
        self.items: dict[int, MissionItem] = {}


#: ground speed (m/s) at which a logged take-off's course is read: past the launch, before any turn
LAUNCH_SPEED_MPS = 8.0


@dataclass(frozen=True)
class FlightStart:
    """How one vehicle's logged flight began (None where the log does not say).

    ``home``: (lat deg, lon deg, alt m AMSL) of its last HOME_POSITION with a position
    (ArduPilot resets its home when it arms, so the last one is where the flight started);
    ``launch_course_deg``: its course over the ground (GLOBAL_POSITION_INT, compass degrees)
    when it first reached ``LAUNCH_SPEED_MPS`` after the first arming in the log (ArduPlane
    climbs out holding the course it took off on; a log that starts armed has no launch in
    it); ``wind``: (m/s, compass degrees it blows from) of its WIND estimates after that, the
    median speed (the estimate starts at 0 and takes a while to settle) and the direction of
    their vector sum. ``*_s``: seconds into the log (receive time).
    """

    home: tuple[float, float, float] | None = None
    home_s: int = 0
    launch_course_deg: float | None = None
    launch_s: int = 0
    wind: tuple[float, float] | None = None
    wind_samples: int = 0


class _StartReader:
    """Collects :class:`FlightStart` per sending (system, component) from the messages fed."""

    def __init__(self):
        self.t_first = None
        self.by: dict[tuple[int, int], dict] = {}

    def feed(self, t_us: int, msg) -> None:
        import math

        self.t_first = t_us if self.t_first is None else self.t_first
        typ = msg.get_type()
        if typ not in ("HOME_POSITION", "HEARTBEAT", "GLOBAL_POSITION_INT", "WIND"):
            return
        v = self.by.setdefault((msg.get_srcSystem(), msg.get_srcComponent()),
                               {"home": None, "armed": False, "disarmed_seen": False, "launch": None,
                                "wind_n": 0.0, "wind_e": 0.0, "speeds": []})
        if typ == "HOME_POSITION" and (msg.latitude or msg.longitude):
            v["home"] = ((msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0), t_us)
        elif typ == "HEARTBEAT":
            now = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            # an arming seen in the log (one that starts in the air has no take-off in it)
            v["armed"] = v["armed"] or (now and v["disarmed_seen"])
            v["disarmed_seen"] = v["disarmed_seen"] or not now
        elif typ == "GLOBAL_POSITION_INT" and v["armed"] and v["launch"] is None \
                and math.hypot(msg.vx, msg.vy) >= 100.0 * LAUNCH_SPEED_MPS:
            v["launch"] = (math.degrees(math.atan2(msg.vy, msg.vx)) % 360.0, t_us)
        elif typ == "WIND" and v["launch"] is not None and math.isfinite(msg.speed) \
                and math.isfinite(msg.direction):
            d = math.radians(msg.direction)
            v["wind_n"] += msg.speed * math.cos(d)
            v["wind_e"] += msg.speed * math.sin(d)
            v["speeds"].append(float(msg.speed))

    def of(self, addr: tuple[int, int]) -> FlightStart:
        import math
        import statistics

        v = self.by.get(addr)
        if v is None:
            return FlightStart()
        home, launch, speeds = v["home"], v["launch"], v["speeds"]

        def secs(t_us):
            return round((t_us - self.t_first) / 1e6)

        return FlightStart(
            home=None if home is None else home[0], home_s=0 if home is None else secs(home[1]),
            launch_course_deg=None if launch is None else round(launch[0], 1),
            launch_s=0 if launch is None else secs(launch[1]),
            wind=None if not speeds else (round(statistics.median(speeds), 2),
                                          round(math.degrees(math.atan2(v["wind_e"], v["wind_n"])) % 360.0, 1)),
            wind_samples=len(speeds))


def mission_log(path: str | os.PathLike) -> tuple[list[MissionTransfer], dict[tuple[int, int], FlightStart]]:
    """In one pass over a tlog: :func:`mission_transfers` and each sender's :class:`FlightStart`
    (keyed by (system, component))."""
    starts = _StartReader()
    transfers = _transfers(path, starts)
    return transfers, {addr: starts.of(addr) for addr in starts.by}


def mission_transfers(path: str | os.PathLike) -> list[MissionTransfer]:
    """All mission transfers in a tlog, in the order they started.

    A transfer starts at a MISSION_COUNT and takes the MISSION_ITEM_INT /
    MISSION_ITEM messages the same sender addresses to the same receiver with
    the same mission type; it ends at the receiver's MISSION_ACK (any result but
    INVALID_SEQUENCE, which ArduPilot sends for each item it did not ask for),
    at a new MISSION_COUNT between the same pair once items have flowed (a
    COUNT resent before the first item belongs to the same transfer), or at the
    end of the log.
    Logs that hold only one direction (no requests) still yield the items.
    """
    return _transfers(path, None)


def _transfers(path, starts: _StartReader | None) -> list[MissionTransfer]:
    vehicles: set[tuple[int, int]] = set()
    gcs: set[tuple[int, int]] = set()
    open_: dict[tuple, _Open] = {}
    done: list[tuple[_Open, int | None]] = []

    def addr(msg):
        return (msg.get_srcSystem(), msg.get_srcComponent())

    def key_for(sender_sys, receiver_sys, mtype):
        return (sender_sys, receiver_sys, mtype)

    for t_us, msg in read_tlog(path):
        if starts is not None:
            starts.feed(t_us, msg)
        mtype_name = msg.get_type()
        if mtype_name == "HEARTBEAT":
            if msg.type == mavlink.MAV_TYPE_GCS or msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                gcs.add(addr(msg))
            else:
                vehicles.add(addr(msg))
            continue
        if mtype_name not in ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"):
            continue
        src = addr(msg)
        mission_type = getattr(msg, "mission_type", mavlink.MAV_MISSION_TYPE_MISSION)
        if mtype_name == "MISSION_COUNT":
            k = key_for(src[0], msg.target_system, mission_type)
            if k in open_:
                prev = open_[k]
                if prev.count == int(msg.count) and not prev.items:
                    continue  # MISSION_COUNT resent before the first item: the same transfer
                done.append((open_.pop(k), None))
            open_[k] = _Open(src, (msg.target_system, msg.target_component), mission_type, int(msg.count), t_us)
        elif mtype_name in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            k = key_for(src[0], msg.target_system, mission_type)
            tr = open_.get(k)
            if tr is None or not 0 <= msg.seq < tr.count:
                continue
            tr.items[int(msg.seq)] = MissionItem.from_message(msg)
            tr.t_end = t_us
        else:  # MISSION_ACK from the receiver back to the sender
            if msg.type == mavlink.MAV_MISSION_INVALID_SEQUENCE:
                continue  # ArduPilot's answer to an item it did not ask for: the transfer goes on
            k = key_for(msg.target_system, src[0], mission_type)
            tr = open_.pop(k, None)
            if tr is None:
                continue
            tr.t_end = t_us
            tr.receiver = (src[0], src[1])
            done.append((tr, int(msg.type)))
    done.extend((tr, None) for tr in open_.values())
    done.sort(key=lambda d: d[0].t_start)

    out = []
    for tr, result in done:
        if tr.receiver in vehicles or (tr.receiver[0], 1) in vehicles or tr.sender in gcs:
            direction = "upload"
        elif tr.sender in vehicles or tr.receiver in gcs:
            direction = "download"
        else:  # no heartbeats: by MAVLink habit a GCS uses system id 255 (or > 200)
            direction = "upload" if tr.sender[0] >= 200 else "download"
        items = tuple(tr.items[s] for s in sorted(tr.items))
        out.append(MissionTransfer(direction=direction, mission_type=tr.mission_type, sender=tr.sender,
                                   receiver=tr.receiver, count=tr.count, items=items, result=result,
                                   t_start_us=tr.t_start, t_end_us=tr.t_end))
    return out


def last_complete_mission(path: str | os.PathLike, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION
                          ) -> MissionTransfer:
    """The last complete (all items, ACCEPTED) transfer of ``mission_type`` in a log."""
    complete = [t for t in mission_transfers(path) if t.mission_type == mission_type and t.complete]
    if not complete:
        raise InputError(f"{path}: no complete mission transfer (all items and MISSION_ACK ACCEPTED) in the log")
    return complete[-1]
