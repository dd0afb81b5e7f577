"""`uavmission validate FILE`: check a mission offline (see uavmission.validate).

Exit 0: no errors (warnings allowed); 1: errors found; 2: the file (or an
option) cannot be read -- one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import sys


def _number(kind, ok, what: str, noun: str = "a number"):
    """An argparse ``type``: ``kind(text)`` that must satisfy ``ok``, else "'text' must be <what>"."""
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {noun}") from None
        if not ok(v):
            raise argparse.ArgumentTypeError(f"{text!r} must be {what}")
        return v
    return parse


_positive = _number(float, lambda v: math.isfinite(v) and v > 0, "a positive number")
_finite = _number(float, math.isfinite, "a finite number")
_count = _number(int, lambda v: v >= 1, "at least 1", "a whole number")


def register(sub) -> None:
    p = sub.add_parser(
        "validate", help="check a mission file (.plan, .waypoints, .tlog) offline",
        description="Check a mission offline: structure, firmware rules, flyability with the turn radius, "
                    "geofence, targets. Exit 0: no errors; 1: errors found; 2: unreadable file.")
    p.add_argument("file", metavar="FILE", help="QGC .plan, WPL .waypoints/.txt (110 or 120), or .tlog")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--radius", type=_positive, metavar="M", help="turn radius to check the turns against (m)")
    g.add_argument("--airspeed", type=_positive, metavar="V",
                   help="airspeed (m/s): the turn radius is the tightest the vehicle flies at this speed "
                        "(bank limit, and ArduPlane's L1 limit)")
    p.add_argument("--bank", type=_positive, metavar="DEG", help="bank limit with --airspeed (default: firmware's)")
    p.add_argument("--wind", metavar="SPEED[@FROM]", default=None,
                   help="wind (m/s, optionally @ the compass direction it blows from, e.g. 8@240): the turn "
                        "radius with --airspeed; --predict flies it")
    p.add_argument("--l1-period", type=_positive, metavar="S",
                   help="ArduPlane NAVL1_PERIOD with --airspeed (default: the firmware's, 17 s)")
    p.add_argument("--l1-damping", type=_positive, metavar="Z",
                   help="ArduPlane NAVL1_DAMPING with --airspeed (default 0.75)")
    p.add_argument("--firmware", choices=("ardupilot", "px4", "generic"),
                   help="rules to apply (default: the file's own firmware)")
    p.add_argument("--min-alt", type=_finite, metavar="M", help="lowest allowed altitude above home (m)")
    p.add_argument("--max-alt", type=_finite, metavar="M", help="highest allowed altitude above home (m)")
    p.add_argument("--max-items", type=_count, metavar="N", help="item budget (default: the firmware's)")
    p.add_argument("--max-gradient", type=_positive, metavar="G",
                   help="steepest climb/descent, rise over run (default: 5 m/s over the airspeed)")
    p.add_argument("--targets", metavar="FILE", help="targets file: every target must be passed")
    p.add_argument("--target-tolerance", type=_positive, default=10.0, metavar="M",
                   help="how close the path must pass each target (m, default 10)")
    p.add_argument("--params", "--vehicle-params", dest="params", metavar="FILE",
                   help="the vehicle's parameters (MAVProxy / Mission Planner .param/.parm, QGroundControl "
                        ".params): checks the ones the mission needs to be armed (ArduPlane RTL_AUTOLAND, PX4 "
                        "MIS_TKO_LAND_REQ); with --predict (and for the turn radius) the aircraft's "
                        "AIRSPEED_CRUISE, ROLL_LIMIT_DEG, NAVL1_PERIOD, NAVL1_DAMPING, WP_RADIUS ...")
    p.add_argument("--turns", action="store_true",
                   help="also list every checked turn with the radius it implies")
    p.add_argument("--predict", action="store_true",
                   help="ArduPilot: also fly the mission through the flight model of ArduPlane's L1 and waypoint "
                        "logic (docs/flight.md) and report the predicted misses per target (--targets, else per "
                        "waypoint), where each is reached, and the deviation")
    p.add_argument("--takeoff-heading", type=_finite, metavar="DEG",
                   help="--predict: the launch heading, compass degrees (default: a tlog's own take-off course, else "
                        "towards the first waypoint)")
    p.add_argument("--home", metavar="LAT,LON[,ALT]",
                   help="--predict: the vehicle's home (degrees, metres AMSL, default 0), for a mission that "
                        "carries none or to fly it from another; ArduPlane takes off and returns there")
    p.add_argument("--json", action="store_true", help="machine-readable report on stdout")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import InputError
    from ..validate import validate_file
    from .plan import parse_wind
    wind, wind_from = parse_wind(args.wind)
    params = None
    if args.params:
        from ..vehicle_params import read_param_file
        params = read_param_file(args.params)
    given = {k: getattr(args, k) for k in ("airspeed", "bank", "l1_period", "l1_damping")}
    if params and args.airspeed is None and args.radius is None:
        cruise = params.get("AIRSPEED_CRUISE")
        if cruise is not None:
            args.airspeed = cruise.value
        for flag, name in (("bank", "ROLL_LIMIT_DEG"), ("l1_period", "NAVL1_PERIOD"), ("l1_damping", "NAVL1_DAMPING")):
            if getattr(args, flag) is None and name in params and args.airspeed is not None:
                setattr(args, flag, params[name].value)
    for flag in ("takeoff_heading", "home"):
        if getattr(args, flag) is not None and not args.predict:
            raise InputError(f"--{flag.replace('_', '-')} applies to --predict")
    if args.home is not None:
        from .plan import parse_home
        args.home = parse_home(args.home)
    for name in ("bank", "l1_period", "l1_damping"):
        if getattr(args, name) is not None and args.airspeed is None:
            raise InputError(f"--{name.replace('_', '-')} needs --airspeed")
    if args.bank is not None and args.bank >= 90:
        raise InputError(f"--bank must be below 90 degrees, got {args.bank:g}")
    if args.min_alt is not None and args.max_alt is not None and args.min_alt > args.max_alt:
        raise InputError(f"--min-alt {args.min_alt:g} is above --max-alt {args.max_alt:g}")
    vehicle_params = None if params is None else {name: pv.value for name, pv in params.items()}
    targets = None
    if args.targets:
        from ..formats import read_targets
        targets = read_targets(args.targets)
    try:
        report = validate_file(args.file, radius_m=args.radius, airspeed_mps=args.airspeed, bank_deg=args.bank,
                               wind_mps=wind, l1_period_s=args.l1_period, l1_damping=args.l1_damping,
                               firmware=args.firmware, min_alt_m=args.min_alt,
                               max_alt_m=args.max_alt, max_items=args.max_items, targets=targets,
                               target_tolerance_m=args.target_tolerance, max_gradient=args.max_gradient,
                               vehicle_params=vehicle_params)
    except InputError:
        raise
    except (ValueError, TypeError, OverflowError, KeyError, IndexError, RecursionError) as exc:
        # a check met input no rule foresaw: still one line, exit 2
        raise InputError(f"{args.file}: cannot be validated ({type(exc).__name__}: {exc})") from None
    prediction = _predict(args, given, targets, params, wind, wind_from) if args.predict else None
    if args.json:
        if prediction is None:
            print(report.to_json())
        else:
            import json
            from ..pipeline import json_plain
            doc = json.loads(report.to_json())
            doc["prediction"] = prediction
            print(json.dumps(json_plain(doc), indent=2))
    else:
        print(report.to_table(turns=args.turns))
        if prediction is not None:
            print(format_prediction(prediction))
    sys.stdout.flush()
    return report.exit_code


#: a flight log's wind estimate below this (m/s) is flown as calm air: ArduPlane SITL's read
#: 0.16-0.59 m/s in calm air, and flying that made the prediction worse (zig-zag: 0.7 -> 1.7 m)
LOGGED_WIND_MIN_MPS = 1.0


def _predict(args, given: dict, targets, params, wind: float, wind_from) -> dict:
    """The flight model's prediction of the file's mission (see docs/flight.md)."""
    from ..errors import InputError
    from ..flight.model import FlightModel
    from ..flight.predict import mission_altitude_amsl_m, predict, target_rows
    from ..kernels import ensure_compiled
    from ..validate import load_mission_file
    from ..vehicle import VehicleModel

    mission, _, _ = load_mission_file(args.file)
    if args.firmware and args.firmware != "ardupilot" or mission.firmware != "ardupilot" and not args.firmware:
        raise InputError("--predict models ArduPlane: the mission must be for ArduPilot (--firmware ardupilot)")
    ensure_compiled("predict")
    from dataclasses import replace
    if args.firmware:
        mission = replace(mission, firmware="ardupilot")
    if args.home is not None:
        from ..mission import Home
        lat, lon, alt = (tuple(args.home) + (0.0,))[:3]
        mission = replace(mission, home=Home(lat, lon, alt))
    elif mission.home is None and not (mission.items and (mission.items[0].x or mission.items[0].y)):
        raise InputError(f"{args.file}: --predict needs the vehicle's home and item 0 holds none: give --home "
                         "LAT,LON[,ALT]")
    wind_source = "--wind" if wind else None
    logged = mission.meta.get("logged_wind")
    if args.wind is None and logged is not None:
        if float(logged[0]) >= LOGGED_WIND_MIN_MPS:
            wind, wind_from = (float(v) for v in logged)
            wind_source = "the log's WIND"
        else:
            wind_source = f"the log's WIND {float(logged[0]):g} m/s is under {LOGGED_WIND_MIN_MPS:g} m/s"
    speed = given["airspeed"]
    if speed is None and not (params and "AIRSPEED_CRUISE" in params):
        speed = mission.cruise_speed_mps
    if speed is None and not (params and "AIRSPEED_CRUISE" in params):
        raise InputError("--predict needs the airspeed: --airspeed, --vehicle-params with AIRSPEED_CRUISE, or a "
                         "mission with DO_CHANGE_SPEED")
    vehicle = VehicleModel.from_options("ardupilot", airspeed_mps=speed, bank_deg=given["bank"],
                                        l1_period_s=given["l1_period"], l1_damping=given["l1_damping"],
                                        wind_mps=wind, wind_from_deg=wind_from, params=params)
    if wind and wind_from is None:
        raise InputError("--predict flies one wind: give its direction too (--wind SPEED@FROM_DEG)")
    model = FlightModel.from_vehicle(vehicle, altitude_amsl_m=mission_altitude_amsl_m(mission))
    launch, launch_source = args.takeoff_heading, "--takeoff-heading"
    if launch is None and mission.meta.get("launch_course_deg") is not None:
        launch, launch_source = float(mission.meta["launch_course_deg"]), "the log"
    pred = predict(mission, model, takeoff_heading_deg=launch)
    if targets is not None:
        lat, lon, names = targets.lat_deg, targets.lon_deg, targets.names
    else:
        wps = [it for it in mission.items if it.command == 16 and (it.x or it.y) and it.seq != 0]
        lat = [it.lat_deg for it in wps]
        lon = [it.lon_deg for it in wps]
        names = tuple(f"item {it.seq}" for it in wps)
    if len(lat) < 1:
        raise InputError(f"{args.file}: no waypoints or targets to predict the misses of")
    out = target_rows(pred, mission, lat, lon, names)
    out["parameters"] = [{"name": p.name, "value": p.value, "source": p.source} for p in vehicle.param_sources()]
    out["wind"] = {"speed_mps": wind, "from_deg": wind_from, "source": wind_source}
    out["true_airspeed_mps"] = model.true_airspeed_mps
    out["takeoff_heading"] = None if launch is None else {"deg": launch, "source": launch_source}
    return out


def format_prediction(p: dict) -> str:
    lines = ["", "predicted flight (flight model of ArduPlane's L1 and waypoint logic, docs/flight.md):"]
    params = ", ".join(f"{q['name']} {q['value']:g} ({q['source']})" for q in p["parameters"])
    lines.append(f"  aircraft: {params}; true airspeed {p['true_airspeed_mps']:.1f} m/s"
                 + (f"; wind {p['wind']['speed_mps']:g} m/s from {p['wind']['from_deg']:g} deg"
                    + (f" ({p['wind']['source']})" if p["wind"].get("source") else "")
                    if p["wind"]["speed_mps"] else
                    (f"; calm air ({p['wind']['source']})" if p["wind"].get("source") else ""))
                 + (f"; launched on {p['takeoff_heading']['deg']:g} deg ({p['takeoff_heading']['source']})"
                    if p.get("takeoff_heading") else "; launched towards the first waypoint"))
    lines.append(f"  {'target':<16} {'miss m':>7} {'item':>5} {'reached m from it':>18}")
    for r in p["targets"]:
        reached = "-" if r["reached_from_target_m"] is None else f"{r['reached_from_target_m']:.1f}"
        item = "-" if r["item"] is None else str(r["item"])
        lines.append(f"  {r['target'][:16]:<16} {r['miss_m']:>7.1f} {item:>5} {reached:>18}")
    lines.append(f"  miss mean {p['miss_mean_m']:.1f} m, max {p['miss_max_m']:.1f} m")
    return "\n".join(lines)
