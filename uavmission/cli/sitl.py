"""``uavmission sitl``: run scenarios against a (simulated) vehicle and score flights.

    uavmission sitl run SCENARIO [--connect URL | --speedup X] [--fly] [--set-param N=V] [--tlog FILE] [--json]
    uavmission sitl score TLOG [--targets FILE] [--plan FILE] [--json] [--plot F]
    uavmission sitl start [--firmware ardupilot|px4] [--instance N] [--wind SPEED@FROM] [--param NAME=VALUE] …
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
    r.add_argument("--connect", metavar="URL",
                   help="vehicle link, e.g. tcp:127.0.0.1:5760 (ArduPlane SITL), udpin:0.0.0.0:14550 (PX4 SITL); "
                        "default: start the scenario's simulator (UAVMISSION_ARDUPLANE / UAVMISSION_PX4) at its "
                        "home for this run")
    r.add_argument("--speedup", type=float, default=10.0, metavar="X",
                   help="without --connect: the simulator's speed-up (default 10)")
    r.add_argument("--set-param", action="append", default=[], metavar="NAME=VALUE",
                   help="set a vehicle parameter before uploading (repeat), e.g. RTL_AUTOLAND=2")
    r.add_argument("--fly", action="store_true",
                   help="wait until the vehicle is ready, arm, switch to the mission mode, fly the mission to its "
                        "end, score it")
    r.add_argument("--tlog", metavar="FILE", help="record every message both ways to FILE")
    r.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="flight timeout in the vehicle's seconds (simulated time under SITL; default: from the "
                        "scenario, else twice the mission's flight time + 5 min)")
    r.add_argument("--fly-naive", action="store_true",
                   help="with --fly: then upload the naive mission and fly it from the air, scoring both")
    r.add_argument("--no-naive", action="store_true", help="do not build the naive comparison mission")
    r.add_argument("--placement", choices=("predict", "plain"), default=None,
                   help="a scenario's waypoint placement: predict (default; ArduPilot: moved so the flight model "
                        "flies the plan) or plain (on the planned path), e.g. to fly both and compare")
    r.add_argument("--radius", type=float, metavar="M",
                   help="mission file only: turn radius its turns are validated against")
    r.add_argument("--airspeed", type=float, metavar="M/S",
                   help="mission file only: airspeed (turn radius from the firmware's bank limit) for validation")
    r.add_argument("--variant", choices=("dubins", "naive"), default=None,
                   help="which of the scenario's missions goes up (and flies); default: dubins")
    r.add_argument("--json", action="store_true", help="print the result as JSON")
    r.add_argument("--plot", metavar="FILE", help="with --fly: plot the planned path over the flown track")
    r.set_defaults(func=_run)

    st = ss.add_parser("start", help="start ArduPlane or PX4 SITL (from UAVMISSION_ARDUPLANE / UAVMISSION_PX4) "
                                     "and keep it running until Ctrl-C",
                       description="Start a simulated autopilot in a temporary folder, print the --connect URL, "
                                   "and stop it on Ctrl-C / SIGTERM. The firmware comes from UAVMISSION_ARDUPLANE "
                                   "(an ArduPlane SITL binary) or UAVMISSION_PX4 (a PX4 SITL build folder).")
    st.add_argument("--firmware", choices=("ardupilot", "px4"), default="ardupilot")
    st.add_argument("--instance", type=int, metavar="N", help="instance number (default: the first free one)")
    st.add_argument("--speedup", type=float, default=10.0, metavar="X", help="simulation speed-up (default 10)")
    st.add_argument("--home", metavar="LAT,LON[,ALT[,YAW]]", help="airfield (default 47.397742,8.545594,488,0)")
    st.add_argument("--wind", metavar="SPEED@FROM", help="ArduPlane: steady wind, m/s @ compass degrees it blows from")
    st.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="a parameter at start (repeat)")
    st.add_argument("--param-file", action="append", default=[], metavar="FILE",
                    help="ArduPlane: a parameter file applied after the SITL defaults (repeat)")
    st.add_argument("--serial0", metavar="SPEC", help="ArduPlane: SERIAL0, e.g. udpclient:127.0.0.1:14600")
    st.set_defaults(func=_start)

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
        from .._extras import require_extra
        require_extra("plot", "--plot")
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
    if not (math.isfinite(args.speedup) and args.speedup > 0):
        raise InputError(f"--speedup must be a finite number > 0, got {args.speedup}")
    _check_outputs(args, tlog=True)
    return run_cli(args)


def _start(args) -> int:
    import math
    import signal
    import time

    from ..errors import InputError
    from ..sitl.launch import DEFAULT_HOME, SitlSpec, start

    home = DEFAULT_HOME
    if args.home:
        try:
            vals = [float(v) for v in args.home.split(",")]
        except ValueError:
            raise InputError(f"--home {args.home!r}: expected LAT,LON[,ALT[,YAW]] numbers") from None
        if not 2 <= len(vals) <= 4 or abs(vals[0]) > 90 or abs(vals[1]) > 180:
            raise InputError(f"--home {args.home!r}: expected LAT,LON[,ALT[,YAW]] with |LAT| <= 90, |LON| <= 180")
        home = tuple(vals + list(DEFAULT_HOME[len(vals):]))
    params = {}
    for text in args.param:
        name, sep, value = text.partition("=")
        try:
            params[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise InputError(f"--param {text!r}: expected NAME=VALUE with a number")
    wind, wind_from = 0.0, 0.0
    if args.wind:
        speed, _, frm = args.wind.partition("@")
        try:
            wind, wind_from = float(speed), float(frm or 0.0)
        except ValueError:
            raise InputError(f"--wind {args.wind!r}: expected SPEED@FROM_DEG, e.g. 8@240") from None
        if not (math.isfinite(wind) and wind >= 0 and math.isfinite(wind_from)):
            raise InputError(f"--wind {args.wind!r}: speed must be >= 0 and the direction finite")
    spec = SitlSpec(args.firmware, home=home, speedup=args.speedup, params=params,
                    param_files=tuple(args.param_file), serial0=args.serial0, wind_mps=wind,
                    wind_from_deg=wind_from)
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    with start(spec, instance=args.instance) as sitl:
        where = sitl.connect or f"SERIAL0 {args.serial0}"
        print(f"{args.firmware} SITL instance {sitl.instance} (pid {sitl.pid}, folder {sitl.workdir}): "
              f"--connect {where}", flush=True)
        try:
            while sitl.alive():
                time.sleep(0.5)
        except KeyboardInterrupt:
            return 0
        raise InputError(f"{args.firmware} SITL exited ({sitl.process.returncode}): {sitl.log_tail(3)}")
