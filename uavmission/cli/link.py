"""``uavmission upload`` / ``download`` / ``clear``: the mission protocol over pymavlink.

    uavmission upload survey.plan --connect udpin:0.0.0.0:14550 --verify
    uavmission upload targets.csv --connect tcp:127.0.0.1:5760 --airspeed 22   # planned on the fly
    uavmission download --connect udpin:0.0.0.0:14550 -o onboard.plan
    uavmission clear --connect udpin:0.0.0.0:14550
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

from ..errors import InputError, LinkError, UavMissionError

MISSION_SUFFIXES = (".plan", ".waypoints", ".txt", ".wpl", ".mission")


class ProgressBar:
    """A one-line progress bar on stderr (drawn at most 10 times a second)."""

    def __init__(self, enabled: bool, stream=None):
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self._last = 0.0
        self._drawn = False

    def __call__(self, phase: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if done < total and now - self._last < 0.1:
            return
        self._last = now
        width = 30
        filled = width if total == 0 else int(width * done / total)
        self.stream.write(f"\r{phase:>8} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
        self._drawn = True
        if done >= total:
            self.stream.write("\n")
            self._drawn = False
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False


def _add_link_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("link")
    g.add_argument("--connect", required=True, metavar="URL",
                   help="pymavlink connection: udpin:0.0.0.0:14550, udpout:HOST:PORT, tcp:HOST:PORT, "
                        "/dev/ttyUSB0[:BAUD] (MAVSDK's udpin://... spelling works too)")
    g.add_argument("--baud", type=int, default=57600, help="serial baud rate (default 57600)")
    g.add_argument("--target-system", type=int, metavar="ID", help="vehicle system id (default: first autopilot heard)")
    g.add_argument("--target-component", type=int, metavar="ID", help="vehicle component id")
    g.add_argument("--source-system", type=int, default=255, metavar="ID", help="our system id (default 255)")
    g.add_argument("--source-component", type=int, default=190, metavar="ID", help="our component id (default 190)")
    g.add_argument("--heartbeat-timeout", type=float, default=10.0, metavar="S",
                   help="how long to wait for the autopilot's HEARTBEAT (default 10 s)")
    g.add_argument("--signing-key", metavar="KEY",
                   help="MAVLink 2 signing secret: 64 hex digits, or a passphrase (SHA-256 of it, as MAVProxy)")
    g.add_argument("--tlog", metavar="FILE", help="record every message both ways (8-byte big-endian us + frame)")
    t = p.add_argument_group("transfer")
    t.add_argument("--timeout-ms", type=float, default=1500, metavar="MS",
                   help="silence that ends a transfer attempt (default 1500)")
    t.add_argument("--item-timeout-ms", type=float, default=250, metavar="MS",
                   help="resend interval per item / request (default 250)")
    t.add_argument("--retries", type=int, default=5, help="silent resend intervals before an attempt ends (default 5)")
    t.add_argument("--copies", type=int, default=1,
                   help="copies of each requested item sent (default 1: one answer per request)")
    t.add_argument("--lookahead", type=int, default=0,
                   help="unrequested items sent after each requested one (default 0; more pays only with a "
                        "vehicle that takes them, e.g. MAVSDK's autopilot over a slow link: docs/upload.md)")
    t.add_argument("--window", type=int, default=None,
                   help="consecutive item requests per round when downloading (default 8; 1 on PX4)")
    t.add_argument("--attempts", type=int, default=3, help="whole transfers tried before failing (default 3)")
    t.add_argument("--ready-timeout", type=float, default=30.0, metavar="S",
                   help="keep retrying while the vehicle answers NO_SPACE or DENIED before a transfer starts "
                        "(default 30 s)")
    o = p.add_argument_group("output")
    o.add_argument("--progress", action="store_true", help="draw a progress bar even when stderr is not a terminal")
    o.add_argument("--json", action="store_true", help="print a JSON summary on stdout")


def _options(args):
    from ..link.protocol import TransferOptions
    try:
        return TransferOptions(timeout_s=args.timeout_ms / 1000.0, item_timeout_s=args.item_timeout_ms / 1000.0,
                               retries=args.retries, copies=args.copies, lookahead=args.lookahead,
                               window=args.window, attempts=args.attempts, ready_timeout_s=args.ready_timeout)
    except ValueError as exc:
        raise InputError(f"transfer options: {exc}") from None


def _firmware_of_autopilot(autopilot: int | None) -> str:
    from ..mavlink import mavlink
    if autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return "ardupilot"
    if autopilot == mavlink.MAV_AUTOPILOT_PX4:
        return "px4"
    return "generic"


def _check_link_outputs(args) -> None:
    """The URL and output paths (--tlog, -o) are checked before any link or file is opened: exit 2."""
    from ..link.connection import pymavlink_device
    from .plan import _check_output
    pymavlink_device(args.connect, args.baud)
    outputs = []
    if getattr(args, "output", None):
        outputs.append(("-o", args.output, MISSION_SUFFIXES))
    if getattr(args, "tlog", None):
        outputs.append(("--tlog", args.tlog, None))
    for flag, path, suffixes in outputs:
        _check_output(flag, path, suffixes)
    if getattr(args, "output", None) and getattr(args, "tlog", None) \
            and Path(args.output).resolve() == Path(args.tlog).resolve():
        raise InputError(f"--tlog {args.tlog}: the same file as -o")
    infile = getattr(args, "file", None)
    if args.tlog and infile and Path(args.tlog).resolve() == Path(infile).resolve():
        raise InputError(f"--tlog {args.tlog}: would overwrite the input file")


def _open(args):
    """Link + MissionClient after the vehicle's heartbeat."""
    from ..link.connection import Link, signing_key_bytes
    from ..formats.tlog import TlogWriter
    key = signing_key_bytes(args.signing_key) if args.signing_key else None
    _check_link_outputs(args)
    tlog = TlogWriter(args.tlog) if args.tlog else None
    try:
        link = Link(args.connect, source_system=args.source_system, source_component=args.source_component,
                    baud=args.baud, tlog=tlog, signing_key=key)
    except BaseException:
        if tlog is not None:
            tlog.close()
        raise
    try:
        ts, tc = link.wait_vehicle(args.heartbeat_timeout, args.target_system, args.target_component)
    except BaseException:
        link.close()
        raise
    return link, ts, tc


def _from_vehicle(args) -> bool:
    """``--vehicle-params vehicle`` / ``--wind vehicle``: planning waits for the link."""
    return getattr(args, "vehicle_params", None) == "vehicle" or getattr(args, "wind", None) == "vehicle"


def _load_mission(args, link=None, ts=None, tc=None):
    path = Path(args.file)
    if path.is_dir():
        raise InputError(f"{path}: is a directory, not a mission or targets file")
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    if path.suffix.lower() in MISSION_SUFFIXES:
        from ..formats import read_mission
        return read_mission(str(path), firmware=getattr(args, "firmware", None)), None
    # a targets file: plan it now with the shared planning flags
    try:
        from ..formats.targets import read_targets
        from ..pipeline import plan_mission
        from .plan import planning_options_from_args
    except ImportError as exc:  # pragma: no cover - the planner is part of the package
        raise InputError(f"{path}: planning a targets file needs the planner ({exc})") from None
    targets = read_targets(str(path))
    params = None
    if link is not None:
        from ..vehicle_params import flight_params, merge, read_param_file, read_vehicle_params, read_vehicle_wind
        if args.vehicle_params == "vehicle":
            params = read_vehicle_params(link, ts, tc, flight_params(args.firmware))
            if not params:
                raise InputError("--vehicle-params vehicle: the vehicle answered none of "
                                 f"{', '.join(flight_params(args.firmware))}")
        elif args.vehicle_params:
            params = read_param_file(args.vehicle_params)
        if args.wind == "vehicle":
            wind = read_vehicle_wind(link, ts, tc)
            if wind is None:
                raise InputError("--wind vehicle: the vehicle sent no WIND message (ArduPilot's wind estimate)")
            args = _replace_ns(args, wind=f"{wind[0]:.2f}@{wind[1]:.1f}")
        params = merge(params)
    options = planning_options_from_args(args, targets, params=params)
    from ..kernels import ensure_compiled
    ensure_compiled("order" if options.planner.optimizes_order else options.planner.method)
    planned = plan_mission(targets, *options)
    return planned.mission, planned.summary()


def _replace_ns(args, **changes):
    import argparse
    d = dict(vars(args))
    d.update(changes)
    return argparse.Namespace(**d)


def _emit_json(args, payload: dict) -> None:
    if args.json:
        print(json.dumps(payload, indent=2, default=str))


@contextlib.contextmanager
def _vehicle_session(args, payload: dict):
    """Open the progress bar and the link; close both on the way out and print
    ``--json`` (with the error, when the transfer failed)."""
    bar = ProgressBar(args.progress or sys.stderr.isatty())
    link, ts, tc = _open(args)
    try:
        yield link, ts, tc, bar
    except UavMissionError as exc:
        payload["error"] = str(exc)
        state = getattr(exc, "state", None) or getattr(exc, "vehicle_state", None)
        if state is not None:
            payload["vehicle_holds"] = state.as_dict()
        _emit_json(args, payload)
        raise
    finally:
        bar.close()
        link.close()
    _emit_json(args, payload)


def run_upload(args) -> int:
    from ..link.protocol import MissionClient, check_mission_fits_vehicle, upload_mission
    _check_link_outputs(args)
    opts = _options(args)
    later = _from_vehicle(args)
    if later and Path(args.file).suffix.lower() in MISSION_SUFFIXES:
        raise InputError("--vehicle-params vehicle / --wind vehicle plan a targets file: this is a mission file")
    mission, plan_summary = (None, None) if later else _load_mission(args)
    payload = {"ok": False, "file": args.file, "connect": args.connect}
    from ..link.params import check_mission_params, parse_assignments
    set_params = parse_assignments(args.set_param)
    with _vehicle_session(args, payload) as (link, ts, tc, bar):
        if later:   # planned with what the vehicle says about itself
            mission, plan_summary = _load_mission(args, link, ts, tc)
        client = MissionClient(link, ts, tc, opts, firmware=mission.firmware, progress=bar)
        check_mission_fits_vehicle(mission, client.vehicle_firmware)   # before any parameter is read or set
        # what the mission needs on the vehicle to be armed (ArduPlane RTL_AUTOLAND with DO_LAND_START,
        # PX4 MIS_TKO_LAND_REQ without a landing): set what was asked, read the rest, say so
        problems = check_mission_params(link, ts, tc, mission, set_params)
        for text in problems:
            print(f"uavmission: warning: the vehicle will refuse to arm with this mission: {text}; "
                  f"set it (--set-param NAME=VALUE)", file=sys.stderr)
        payload["warnings"] = problems
        summary = upload_mission(client, mission, verify=args.verify, clear_first=args.clear,
                                 on_failure=args.on_failure)
        payload.update(summary, ok=True)
        if plan_summary is not None:
            payload["plan"] = plan_summary
    if not args.json:
        parts = [f"{t['count']} {t['mission_type']} items" for t in payload["transfers"] if t["direction"] == "upload"]
        settled = any(t.get("settled_by_download") for t in payload["transfers"])
        print(f"uploaded {', '.join(parts)} to system {ts} component {tc}"
              + (" (final ACK lost; the vehicle's copy was checked by download)" if settled else "")
              + ("; verified by download" if payload.get("verified") else ""))
    return 0


def run_download(args) -> int:
    from ..mission import FENCE, MISSION, RALLY, Home, Mission
    from ..link.protocol import MissionClient, MissionResultError
    out = Path(args.output)
    if out.is_dir():
        raise InputError(f"-o {out}: is a directory")
    if out.suffix.lower() not in (".plan", ".waypoints", ".txt", ".wpl", ".mission"):
        raise InputError(f"-o {out}: use .plan (QGroundControl) or .waypoints (Mission Planner)")
    if not (out.parent if str(out.parent) else Path(".")).is_dir():
        raise InputError(f"-o {out}: output folder {out.parent} does not exist")
    _check_link_outputs(args)
    opts = _options(args)
    payload = {"ok": False, "connect": args.connect, "output": str(out)}
    with _vehicle_session(args, payload) as (link, ts, tc, bar):
        firmware = args.firmware or _firmware_of_autopilot(getattr(link, "autopilot", None))
        client = MissionClient(link, ts, tc, opts, firmware=firmware, progress=bar)
        items = client.download(MISSION)
        fence, rally, notes = (), (), []
        if args.all:
            for mtype, name in ((FENCE, "fence"), (RALLY, "rally")):
                try:
                    got = tuple(client.download(mtype))
                except (MissionResultError, LinkError) as exc:
                    notes.append(f"{name}: {exc}")
                    continue
                if mtype == FENCE:
                    fence = got
                else:
                    rally = got
        home = None
        if firmware == "ardupilot" and items:
            h = items[0]
            home = Home(h.x / 1e7, h.y / 1e7, float(h.z))
        mission = Mission(items=tuple(items), firmware=firmware, home=home, fence=fence, rally=rally)
        from ..formats import write_mission
        write_mission(str(out), mission)
        payload.update(ok=True, items=len(items), fence=len(fence), rally=len(rally), firmware=firmware,
                       target={"system": ts, "component": tc}, notes=notes)
    if not args.json:
        print(f"downloaded {payload['items']} mission items"
              + (f", {payload['fence']} fence, {payload['rally']} rally" if args.all else "")
              + f" from system {ts} to {out}")
    return 0


def run_clear(args) -> int:
    from ..link.protocol import ALL_TYPES, MissionClient
    from ..mission import FENCE, MISSION, RALLY
    mtype = {"all": ALL_TYPES, "mission": MISSION, "fence": FENCE, "rally": RALLY}[args.type]
    opts = _options(args)
    link, ts, tc = _open(args)
    try:
        MissionClient(link, ts, tc, opts).clear(mtype)
    finally:
        link.close()
    _emit_json(args, {"ok": True, "cleared": args.type, "target": {"system": ts, "component": tc}})
    if not args.json:
        print(f"cleared {args.type} on system {ts} component {tc}")
    return 0


def register(sub) -> None:
    up = sub.add_parser("upload", help="upload a mission (.plan, .waypoints, or targets planned now) over MAVLink",
                        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    up.add_argument("file", metavar="FILE", help=".plan, .waypoints, or a targets file (CSV/GeoJSON/KML) to plan")
    up.add_argument("--verify", action="store_true",
                    help="download the mission again and compare item by item (autopilot rounding tolerated)")
    up.add_argument("--clear", action="store_true", help="MISSION_CLEAR_ALL before uploading")
    up.add_argument("--set-param", action="append", default=[], metavar="NAME=VALUE",
                    help="set a vehicle parameter (confirmed) before uploading, e.g. RTL_AUTOLAND=2 (repeat)")
    up.add_argument("--on-failure", choices=("auto", "clear", "keep"), default="auto",
                    help="when an upload fails part way and the vehicle holds part of the new list: clear that "
                         "list, keep it, or auto (default): clear it unless the vehicle is armed")
    _add_link_arguments(up)
    try:
        from .plan import add_planning_arguments
        add_planning_arguments(up)
    except ImportError:  # pragma: no cover
        pass
    up.set_defaults(func=run_upload)

    down = sub.add_parser("download", help="download the vehicle's mission to a .plan or .waypoints file",
                          description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    down.add_argument("-o", "--output", required=True, metavar="FILE", help="where to write (.plan or .waypoints)")
    down.add_argument("--all", action="store_true", help="also download the fence and rally points")
    down.add_argument("--firmware", choices=("ardupilot", "px4", "generic"),
                      help="how to read item 0 (default: from the autopilot's HEARTBEAT)")
    _add_link_arguments(down)
    down.set_defaults(func=run_download)

    clear = sub.add_parser("clear", help="MISSION_CLEAR_ALL on the vehicle", description=__doc__,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    clear.add_argument("--type", choices=("all", "mission", "fence", "rally"), default="all",
                       help="which list to clear (default all)")
    _add_link_arguments(clear)
    clear.set_defaults(func=run_clear)
