"""Reading the file to validate: .plan, WPL (.waypoints/.txt), or a .tlog.

The format is chosen by content first (a JSON object, a ``QGC WPL`` header, a
binary tlog), then by extension. Unreadable input raises ``InputError``
(exit 2) with one line naming the file; everything else gives a Mission plus
structural findings.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

from ..errors import InputError
from ..mavlink import mavlink
from ..mission import Mission
from .findings import Finding
from .structure import decode_text, read_plan_text, read_wpl_text

MAX_BYTES = 64 * 1024 * 1024


def load_mission_file(path: str | os.PathLike) -> tuple[Mission, list[Finding], list[str]]:
    """(mission, structural findings, notes) for a mission or log file."""
    p = Path(path)
    src = str(p)
    if not p.exists():
        raise InputError(f"{src}: no such file")
    if p.is_dir():
        raise InputError(f"{src}: is a folder, not a mission file")
    try:
        size = p.stat().st_size
        if size > MAX_BYTES:
            raise InputError(f"{src}: {size} bytes is too large for a mission file")
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(f"{src}: cannot read ({exc.strerror or exc})") from None
    return load_mission_bytes(data, src, suffix=p.suffix.lower(), path=p)


def load_mission_bytes(data: bytes, source: str, suffix: str = "", path: Path | None = None
                       ) -> tuple[Mission, list[Finding], list[str]]:
    if not data.strip():
        raise InputError(f"{source}: empty file")
    head = data.lstrip()[:16]
    text_suffix = suffix in (".plan", ".waypoints", ".txt", ".wpl", ".mission", ".json")
    if suffix == ".tlog" or (not text_suffix and not head.startswith((b"{", b"[", b"QGC", b"\xef\xbb\xbf"))
                             and _looks_binary(data)):
        if data[:4] == b"\x0a\x0d\x0d\x0a":
            raise InputError(f"{source}: a pcapng packet capture, not a mission file or tlog")
        if path is None:
            raise InputError(f"{source}: binary data, not a mission file")
        if suffix == ".tlog":
            return _load_tlog(path, source)
        try:  # binary under another name: a tlog, or not a mission file at all
            return _load_tlog(path, source)
        except InputError as exc:
            if "no mission transfer" not in str(exc):
                raise
            raise InputError(f"{source}: binary data with no MAVLink mission transfer in it; "
                             f"not a .plan, WPL or .tlog mission file") from None
    text = decode_text(data, source)
    stripped = text.lstrip()
    if stripped.startswith(("{", "[")) or suffix == ".plan":
        m, f = read_plan_text(text, source)
        return m, f, []
    if stripped.startswith("QGC WPL") or suffix in (".waypoints", ".txt", ".wpl", ".mission"):
        m, f = read_wpl_text(text, source)
        return m, f, []
    raise InputError(f"{source}: not a QGC .plan, WPL or .tlog file (it starts with {stripped[:20]!r})")


def _looks_binary(data: bytes) -> bool:
    sample = data[:512]
    return b"\x00" in sample or sum(b < 9 or 13 < b < 32 for b in sample) > len(sample) // 20


def _load_tlog(path: Path, source: str) -> tuple[Mission, list[Finding], list[str]]:
    from ..formats.tlog import LAUNCH_SPEED_MPS, FlightStart, mission_log
    from ..mission import Home
    try:
        transfers, starts = mission_log(path)
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 -- pymavlink on garbage: unreadable, one line
        raise InputError(f"{source}: not a readable tlog ({type(exc).__name__}: {exc})") from None
    missions = [t for t in transfers if t.mission_type == mavlink.MAV_MISSION_TYPE_MISSION]
    if not missions:
        raise InputError(f"{source}: no mission transfer in the log (no MISSION_COUNT with its items)")
    complete = [t for t in missions if t.complete]
    if not complete:
        t = missions[-1]
        raise InputError(f"{source}: no complete mission transfer in the log; the last one "
                         f"({t.direction} of {t.count} items from {t.sender[0]}/{t.sender[1]}) has "
                         f"{len(t.items)} of its items and {t.result_name}")
    t = complete[-1]
    k = missions.index(t) + 1
    fences = [x for x in transfers if x.mission_type == mavlink.MAV_MISSION_TYPE_FENCE and x.complete
              and x.t_start_us <= t.t_end_us]
    rallies = [x for x in transfers if x.mission_type == mavlink.MAV_MISSION_TYPE_RALLY and x.complete
               and x.t_start_us <= t.t_end_us]
    note = (f"mission transfer {k} of {len(missions)} in the log: {t.direction} of {t.count} items "
            f"from system {t.sender[0]} component {t.sender[1]} to system {t.receiver[0]} component "
            f"{t.receiver[1]}, {t.result_name}")
    firmware = _tlog_firmware(path, t)
    home = None
    items = t.items
    m = Mission(items=tuple(items), firmware=firmware, home=home,
                fence=fences[-1].items if fences else (), rally=rallies[-1].items if rallies else (),
                meta={"format": "tlog", "home_item": firmware == "ardupilot", "transfer": k})
    if firmware == "ardupilot" and items and items[0].frame in (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT):
        h = items[0]
        if h.x or h.y:
            m = Mission(items=m.items, firmware=m.firmware, home=Home(h.lat_deg, h.lon_deg, h.z), fence=m.fence,
                        rally=m.rally, meta=m.meta)
    notes = [note]
    if firmware == "ardupilot":
        start = starts.get(t.vehicle, FlightStart())
        if m.home is None and start.home is not None:
            # read back before the vehicle had a home (item 0 empty): the home it reported later
            h = Home(*start.home)
            m = replace(m, home=h)
            notes.append(f"home {h.lat_deg:.7f}, {h.lon_deg:.7f}, {h.alt_amsl_m:.1f} m from the log's HOME_POSITION "
                         f"({start.home_s} s into the log; item 0 was empty)")
        if start.launch_course_deg is not None:
            m = replace(m, meta={**m.meta, "launch_course_deg": start.launch_course_deg})
            notes.append(f"launched on {start.launch_course_deg:.1f} deg (the course over the ground when it first "
                         f"flew {LAUNCH_SPEED_MPS:g} m/s after arming, {start.launch_s} s into the log)")
        if start.wind is not None:
            m = replace(m, meta={**m.meta, "logged_wind": start.wind})
            notes.append(f"wind {start.wind[0]:.1f} m/s from {start.wind[1]:.0f} deg (the vehicle's "
                         f"{start.wind_samples} WIND estimates after the launch: median speed, mean direction)")
    return m, [], notes


def _tlog_firmware(path: Path, transfer) -> str:
    """The vehicle's autopilot from its HEARTBEAT (ArduPilot when unknown but item 0 looks like home)."""
    from ..formats.tlog import read_tlog
    vehicle = transfer.vehicle
    try:
        for _, msg in read_tlog(path):
            if msg.get_type() == "HEARTBEAT" and (msg.get_srcSystem(), msg.get_srcComponent()) == vehicle:
                if msg.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
                    return "ardupilot"
                if msg.autopilot == mavlink.MAV_AUTOPILOT_PX4:
                    return "px4"
                return "generic"
    except Exception:  # noqa: BLE001
        pass
    return "ardupilot"


__all__ = ["load_mission_file", "load_mission_bytes"]
