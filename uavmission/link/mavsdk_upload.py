"""Upload a mission with MAVSDK 4.x ``MissionRaw`` (a script users can run as it is).

    python -m uavmission.mavsdk_upload survey.plan --connect udpin://0.0.0.0:14550
    uavmission-mavsdk-upload survey.plan --connect udpin://0.0.0.0:14550 --start
    uavmission-mavsdk-upload survey.plan --connect udpin://0.0.0.0:14550 --qgc-import

By default the items are ours (read with :func:`uavmission.formats.read_mission`,
exactly what ``uavmission upload`` sends, fence and rally included).
``--qgc-import`` lets MAVSDK parse the ``.plan`` itself
(``import_qgroundcontrol_mission``); MAVSDK's importer does not put ArduPilot's
home item at seq 0, so for ArduPilot (the plan's ``firmwareType``, or
``--firmware``) the plan's ``plannedHomePosition`` is prepended as item 0.
Progress goes to stderr, the result to stdout (``--json`` for a summary);
bad input or a failed upload: one line on stderr and exit status 2 / 1.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path

from ..errors import InputError, LinkError, UavMissionError


def _to_mavsdk(items, item_cls):
    return [item_cls(seq=i, frame=int(it.frame), command=int(it.command), current=int(it.current),
                     autocontinue=int(it.autocontinue), param1=float(it.param1), param2=float(it.param2),
                     param3=float(it.param3), param4=float(it.param4), x=int(it.x), y=int(it.y), z=float(it.z),
                     mission_type=int(it.mission_type)) for i, it in enumerate(items)]


def _plan_home(path: Path):
    """(lat, lon, alt) of a .plan's plannedHomePosition, and its firmwareType."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        mission = doc["mission"]
        home = mission.get("plannedHomePosition")
        firmware = int(mission.get("firmwareType", doc.get("firmwareType", 0)))
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise InputError(f"{path}: not a readable QGC .plan ({exc})") from None
    return home, firmware


def load_items(path: Path, qgc_import: bool, firmware: str | None, mission_raw=None):
    """(mission, fence, rally) lists of our MissionItem for the upload."""
    from ..mavlink import mavlink
    from ..mission import FENCE, MISSION, RALLY, MissionItem
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    if not qgc_import:
        from ..formats import read_mission
        m = read_mission(str(path), firmware=firmware)
        return list(m.items), list(m.fence), list(m.rally)
    if path.suffix.lower() != ".plan":
        raise InputError(f"{path}: --qgc-import needs a QGC .plan file")
    from mavsdk.plugins.mission_raw.mission_raw import MissionRawError
    try:
        data = mission_raw.import_qgroundcontrol_mission(str(path))
    except MissionRawError as exc:
        raise InputError(f"{path}: MAVSDK could not import the plan: {exc.result.name}") from None
    from .vehicle_sim import mavsdk_item_to_ours
    items = [mavsdk_item_to_ours(it) for it in data.mission_items]
    fence = [mavsdk_item_to_ours(it) for it in data.geofence_items]
    rally = [mavsdk_item_to_ours(it) for it in data.rally_items]
    home, fw_type = _plan_home(path)
    ardupilot = firmware == "ardupilot" or (firmware is None and fw_type == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)
    if ardupilot:
        if not (isinstance(home, list) and len(home) >= 2):
            raise InputError(f"{path}: ArduPilot needs a home item 0, but the plan has no plannedHomePosition")
        alt = float(home[2]) if len(home) > 2 and home[2] is not None else 0.0
        items = [MissionItem.at(0, mavlink.MAV_CMD_NAV_WAYPOINT, float(home[0]), float(home[1]), alt,
                                frame=mavlink.MAV_FRAME_GLOBAL_INT)] + items
    from dataclasses import replace
    return ([replace(it, seq=i, mission_type=MISSION) for i, it in enumerate(items)],
            [replace(it, seq=i, mission_type=FENCE) for i, it in enumerate(fence)],
            [replace(it, seq=i, mission_type=RALLY) for i, it in enumerate(rally)])


def _upload_with_progress(mission_raw, plan_items, timeout_s: float, progress) -> str:
    from mavsdk.plugins.mission_raw.mission_raw import MissionPlan
    done = threading.Event()
    outcome = {"result": None}

    def cb(result, data, _ud):
        name = result.name
        if name == "NEXT":
            if progress is not None and data is not None and data.progress == data.progress:
                progress(float(data.progress))
            return
        outcome["result"] = name
        done.set()

    mission_raw.upload_mission_with_progress_async(MissionPlan(plan_items), cb)
    if not done.wait(timeout_s):
        try:
            mission_raw.cancel_mission_upload()
        except Exception:
            pass
        return "TIMEOUT (no result from MAVSDK)"
    return outcome["result"]


def upload(path: str, connect: str, *, qgc_import: bool = False, firmware: str | None = None,
           start: bool = False, heartbeat_timeout_s: float = 10.0, timeout_s: float = 300.0,
           progress=None) -> dict:
    """Upload ``path`` with MAVSDK's MissionRaw; returns a summary, raises LinkError/InputError."""
    from .vehicle_sim import _quiet_mavsdk
    _quiet_mavsdk()
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw
    from mavsdk.plugins.mission_raw.mission_raw import MissionItem as RawItem, MissionRawError
    p = Path(path)
    if not qgc_import:  # read (and fail on bad input) before touching the link
        items, fence, rally = load_items(p, False, firmware)
    if "://" not in connect:
        raise InputError(f"--connect {connect}: MAVSDK wants a URL like udpin://0.0.0.0:14550, "
                         "udpout://HOST:PORT, tcpout://HOST:PORT or serial:///dev/ttyUSB0:57600")
    t0 = time.monotonic()
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        result = mavsdk.add_any_connection(connect)
        if int(result) != 0:
            raise LinkError(f"--connect {connect}: MAVSDK could not open it ({result.name})")
        system = mavsdk.first_autopilot(heartbeat_timeout_s)
        if system is None:
            raise LinkError(f"{connect}: no autopilot found within {heartbeat_timeout_s:g} s")
        mission_raw = MissionRaw(system)
        if qgc_import:
            items, fence, rally = load_items(p, True, firmware, mission_raw)
        summary = {"ok": False, "file": str(p), "connect": connect, "items": len(items),
                   "fence": len(fence), "rally": len(rally), "qgc_import": qgc_import}
        res = _upload_with_progress(mission_raw, _to_mavsdk(items, RawItem), timeout_s, progress)
        if res != "SUCCESS":
            raise LinkError(f"MAVSDK mission upload of {len(items)} items failed: {res}")
        for name, extra, fn in (("fence", fence, mission_raw.upload_geofence),
                                ("rally", rally, mission_raw.upload_rally_points)):
            if extra:
                try:
                    fn(_to_mavsdk(extra, RawItem))
                except MissionRawError as exc:
                    raise LinkError(f"MAVSDK {name} upload of {len(extra)} items failed: {exc.result.name}") from None
        if start:
            try:
                mission_raw.start_mission()
            except MissionRawError as exc:
                raise LinkError(f"the mission was uploaded but could not be started: {exc.result.name}") from None
        summary.update(ok=True, started=start, duration_s=round(time.monotonic() - t0, 3))
        return summary
    finally:
        mavsdk.destroy()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uavmission-mavsdk-upload", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE", help="mission file (.plan or .waypoints)")
    p.add_argument("--connect", default="udpin://0.0.0.0:14550", metavar="URL",
                   help="MAVSDK connection URL (default udpin://0.0.0.0:14550)")
    p.add_argument("--qgc-import", action="store_true", help="let MAVSDK import the .plan instead of our reader")
    p.add_argument("--firmware", choices=("ardupilot", "px4", "generic"),
                   help="override the firmware named by the file (decides the home item 0)")
    p.add_argument("--start", action="store_true", help="start the mission after the upload")
    p.add_argument("--heartbeat-timeout", type=float, default=10.0, metavar="S")
    p.add_argument("--timeout", type=float, default=300.0, metavar="S", help="give up the upload after S seconds")
    p.add_argument("--progress", action="store_true", help="progress on stderr even when it is not a terminal")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    show = args.progress or sys.stderr.isatty()

    def progress(frac: float) -> None:
        if show:
            sys.stderr.write(f"\rupload {100 * frac:5.1f}%")
            sys.stderr.flush()

    try:
        summary = upload(args.file, args.connect, qgc_import=args.qgc_import, firmware=args.firmware,
                         start=args.start, heartbeat_timeout_s=args.heartbeat_timeout,
                         timeout_s=args.timeout, progress=progress)
    except UavMissionError as exc:
        if show:
            sys.stderr.write("\n")
        print(f"uavmission-mavsdk-upload: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("uavmission-mavsdk-upload: interrupted", file=sys.stderr)
        return 130
    if show:
        sys.stderr.write("\n")
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"uploaded {summary['items']} mission items"
              + (f", {summary['fence']} fence" if summary["fence"] else "")
              + (f", {summary['rally']} rally" if summary["rally"] else "")
              + (" and started the mission" if summary.get("started") else "") + " with MAVSDK")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
