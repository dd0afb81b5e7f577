"""``uavmission sitl``: run scenarios against a (simulated) vehicle and score flights.

    uavmission sitl run SCENARIO --connect URL [--fly] [--tlog FILE] [--json] [--plot F]
    uavmission sitl score TLOG [--targets FILE] [--plan FILE] [--json] [--plot F]
"""

from __future__ import annotations

import json
import os
import sys


def register(sub) -> None:
    p = sub.add_parser("sitl", help="end-to-end scenarios against SITL / a vehicle, and flight scoring",
                       description="Run scenarios (plan, validate, upload and verify, optionally fly) "
                                   "and score recorded flights.")
    ss = p.add_subparsers(dest="sitl_command", metavar="SUBCOMMAND", parser_class=type(p))
    ss.required = True

    r = ss.add_parser("run", help="plan, validate, upload (verify) a scenario; --fly flies and scores it")
    r.add_argument("scenario", metavar="SCENARIO",
                   help="scenario .toml (see sitl_scenarios/README.md), or a .plan/.waypoints flown as it is")
    r.add_argument("--connect", required=True, metavar="URL",
                   help="vehicle link, e.g. tcp:127.0.0.1:5760 (ArduPlane SITL), udpin:0.0.0.0:14540 (PX4 SITL)")
    r.add_argument("--fly", action="store_true", help="arm, switch to AUTO, fly the mission, score it")
    r.add_argument("--tlog", metavar="FILE", help="record every message both ways to FILE")
    r.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="flight timeout in seconds (default: from the scenario, else from the mission length)")
    r.add_argument("--fly-naive", action="store_true",
                   help="with --fly: then upload the naive mission and fly it from the air, scoring both")
    r.add_argument("--no-naive", action="store_true", help="do not build the naive comparison mission")
    r.add_argument("--radius", type=float, metavar="M",
                   help="mission file only: turn radius its turns are validated against")
    r.add_argument("--airspeed", type=float, metavar="M/S",
                   help="mission file only: airspeed (turn radius from the firmware's bank limit) for validation")
    r.add_argument("--variant", choices=("dubins", "naive"), default=None,
                   help="which of the scenario's missions goes up (and flies); default: dubins")
    r.add_argument("--json", action="store_true", help="print the result as JSON")
    r.add_argument("--plot", metavar="FILE", help="with --fly: plot the planned path over the flown track")
    r.set_defaults(func=_run)

    s = ss.add_parser("score", help="score a recorded flight (tlog) against its targets")
    s.add_argument("tlog", metavar="TLOG", help="telemetry log with GLOBAL_POSITION_INT")
    s.add_argument("--targets", metavar="FILE",
                   help="targets (CSV/GeoJSON/KML/.plan/.waypoints, a scenario .toml or a flight's mission.json); "
                        "default: the waypoints of the mission found in the log")
    s.add_argument("--plan", metavar="FILE",
                   help="planned path: a mission.json (plan.dense), a GeoJSON LineString or a .plan/.waypoints; "
                        "default: straight legs through the targets")
    s.add_argument("--sysid", type=int, default=None, help="vehicle system id (default: the first autopilot)")
    s.add_argument("--json", action="store_true", help="print the score as JSON (per-target list)")
    s.add_argument("--plot", metavar="FILE", help="plot the planned path over the flown track (.png/.svg/.pdf)")
    s.set_defaults(func=_score)


PLOT_SUFFIXES = (".png", ".svg", ".pdf")


def _check_outputs(args, tlog: bool) -> None:
    """Refuse unwritable output paths before any work (or any link traffic) is done."""
    from ..errors import InputError
    from .plan import _check_output

    if args.plot:
        _check_output("--plot", args.plot, PLOT_SUFFIXES)
    if tlog and args.tlog:
        _check_output("--tlog", args.tlog)
    if tlog and args.plot and args.tlog and os.path.abspath(args.plot) == os.path.abspath(args.tlog):
        raise InputError(f"--plot {args.plot}: the same file as --tlog")


def _score(args) -> int:
    from ..errors import InputError
    from ..sitl.flightlog import read_flight_log
    from ..sitl.inputs import load_planned_path, load_targets
    from ..sitl.report import format_score
    from ..sitl.score import score_log

    if args.sysid is not None and not 1 <= args.sysid <= 255:
        raise InputError(f"--sysid must be a MAVLink system id 1..255, got {args.sysid}")
    _check_outputs(args, tlog=False)
    targets = load_targets(args.targets) if args.targets else None
    plan = load_planned_path(args.plan) if args.plan else None
    log = read_flight_log(args.tlog, sysid=args.sysid)
    if targets is not None:
        sc = score_log(log, targets.lat_deg, targets.lon_deg, targets.names, plan=plan)
    else:
        sc = score_log(log, plan=plan)
    if args.plot:
        from ..sitl.plot import plot_flight
        plot_flight(args.plot, log.lat_deg, log.lon_deg, sc, plan)
    if args.json:
        json.dump(sc.to_dict(), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(format_score(sc))
    return 0


def _run(args) -> int:
    import math

    from ..errors import InputError
    from ..sitl.run import run_cli

    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        raise InputError(f"--timeout must be a finite number of seconds > 0, got {args.timeout}")
    _check_outputs(args, tlog=True)
    return run_cli(args)
