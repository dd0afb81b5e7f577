"""``uavmission plan TARGETS -o mission.plan``: targets file in, flyable mission files out.

Also the shared planning flags: :func:`add_planning_arguments` and
:func:`planning_options_from_args` give ``upload`` and ``sitl run`` the same
options (their result is the vehicle, mission and planner options that
:func:`uavmission.pipeline.plan_mission` takes).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from ..errors import InputError

if TYPE_CHECKING:
    from ..mission import MissionOptions
    from ..plan import PlannerOptions
    from ..vehicle import VehicleModel

HELP = "plan a curvature-bounded mission through a targets file"


def add_planning_arguments(parser: argparse.ArgumentParser, survey: bool = False) -> None:
    """The vehicle, mission and planning flags (read back with :func:`planning_options_from_args`).

    ``survey``: for ``uavmission survey`` -- no target-order planning flags (method, start/end
    heading, closed, gap and work budget), and ``--altitude`` may come from the camera's GSD.
    """
    v = parser.add_argument_group("vehicle (the turn radius: --radius, or --airspeed with the rest defaulting "
                                  "to the firmware's own values)")
    v.add_argument("--radius", type=float, metavar="M", help="minimum turn radius, used exactly (m)")
    v.add_argument("--airspeed", type=float, metavar="V",
                   help="cruise airspeed (m/s): derives the radius and sets DO_CHANGE_SPEED")
    v.add_argument("--bank", type=float, metavar="DEG", help="bank limit (default: the firmware's, "
                   "ArduPlane ROLL_LIMIT_DEG 45, PX4 FW_R_LIM 50)")
    v.add_argument("--wind", metavar="SPEED[@FROM]", default=None,
                   help="wind: m/s, optionally @ the compass direction it blows from (e.g. 8@240); the "
                        "radius is planned for the worst direction, the waypoints for the one given; upload "
                        "--connect: 'vehicle' takes the autopilot's estimate (WIND)")
    v.add_argument("--vehicle-params", metavar="FILE",
                   help="the aircraft's autopilot parameters (MAVProxy / Mission Planner .param/.parm, QGC "
                        ".params): AIRSPEED_CRUISE, ROLL_LIMIT_DEG, NAVL1_PERIOD, NAVL1_DAMPING, WP_RADIUS ... "
                        "(the options above win); upload --connect: 'vehicle' reads them from the vehicle")
    v.add_argument("--l1-period", type=float, metavar="S", help="ArduPlane NAVL1_PERIOD (default 17)")
    v.add_argument("--l1-damping", type=float, metavar="Z", help="ArduPlane NAVL1_DAMPING (default 0.75)")
    v.add_argument("--firmware", choices=("ardupilot", "px4", "generic"), default="ardupilot",
                   help="autopilot: where the turn hints go, home item, item limit (default ardupilot)")
    m = parser.add_argument_group("mission")
    if survey:
        m.add_argument("--altitude", type=float, metavar="M", default=None,
                       help="survey altitude relative to home (default 100, or from --gsd)")
    else:
        m.add_argument("--altitude", type=float, metavar="M", default=100.0,
                       help="waypoint altitude relative to home (default 100; per-target altitudes win)")
    m.add_argument("--home", metavar="LAT,LON[,ALT]",
                   help="planned home / landing site (degrees, metres AMSL; default: the first target)")
    m.add_argument("--takeoff-alt", type=float, metavar="M", help="take-off altitude (default min(60, --altitude))")
    m.add_argument("--takeoff-pitch", type=float, metavar="DEG", default=15.0, help="take-off pitch (default 15)")
    m.add_argument("--takeoff-heading", type=float, metavar="DEG",
                   help="runway / climb-out heading, compass degrees (default: towards the first waypoint)")
    m.add_argument("--lead-in", type=float, metavar="M",
                   help="straight lead-in to the first target on its heading (default 5 x radius; 0: none)")
    m.add_argument("--end", choices=("rtl", "loiter", "land"), default=None,
                   help="how the mission ends (default: land for --firmware px4 with --home -- PX4 refuses to "
                        "arm a fixed-wing mission without a landing --, else rtl)")
    m.add_argument("--land-heading", type=float, metavar="DEG",
                   help="final approach heading for --end land, compass degrees (default: take-off heading)")
    m.add_argument("--placement", choices=("predict", "plain"), default="predict",
                   help="ArduPilot: predict (default) places the path waypoints so that ArduPlane, as the "
                        "flight model predicts it, flies the plan and over every target; plain keeps them on "
                        "the path")
    m.add_argument("--keep-radius", action="store_true",
                   help="ArduPilot with --placement predict: plan at the turn radius given or derived even where "
                        "the flight model predicts a target missed by more than 2 m or the path left by more than "
                        "8 m (15 m in a --wind); by default the mission is planned again with a radius "
                        "1.25-2 times wider")
    p = parser.add_argument_group("planning" if not survey else "sampling")
    p.add_argument("--tolerance", type=float, metavar="M", default=1.0,
                   help="how far the waypoint polyline may leave the path (default 1 m)")
    p.add_argument("--max-items", type=int, metavar="N", help="mission item limit (default per firmware)")
    if survey:
        return
    p.add_argument("--method", choices=("optimal", "approx"), default="optimal",
                   help="optimal (certified near-optimal, default) or approx (the 1+pi/3 paper algorithm)")
    p.add_argument("--start-heading", type=float, metavar="DEG",
                   help="heading at the first target, compass degrees (optimal only)")
    p.add_argument("--end-heading", type=float, metavar="DEG",
                   help="heading at the last target, compass degrees (optimal only)")
    p.add_argument("--closed", action="store_true", help="return to the first target at the end (optimal only)")
    p.add_argument("--order", choices=("keep", "optimize"), default="keep",
                   help="keep: fly the targets in the order given (default); optimize: choose the visiting "
                        "order and the headings for the turn radius, with a certified bound over every order "
                        "(optimal only)")
    p.add_argument("--start-at", metavar="TARGET",
                   help="--order optimize: the target flown first, by name or 1-based number (default: free; "
                        "--closed: where the loop starts, default the first target)")
    p.add_argument("--end-at", metavar="TARGET",
                   help="--order optimize: the target flown last, by name or 1-based number (not with --closed)")
    p.add_argument("--gap", type=float, metavar="PCT",
                   help="optimal: stop once the path is proved within PCT percent of the shortest (default 0.1)")
    p.add_argument("--max-rounds", type=int, metavar="N",
                   help="optimal: the work budget, at most N bound-refinement rounds (default 200); "
                        "results do not depend on the machine")
    p.add_argument("--time-limit", type=float, metavar="S",
                   help="optimal: an opt-in wall-clock cap in seconds (default none); a run it cuts short "
                        "says so and is not reproducible")
    p.add_argument("--time-budget", type=float, help=argparse.SUPPRESS)  # replaced: a clear error


def parse_wind(text, flag: str = "--wind") -> tuple[float, float | None]:
    """``"8"`` / ``"8@240"`` -> (speed m/s, compass degrees it blows from, None when not given)."""
    if text is None:
        return 0.0, None
    if text == "vehicle":
        raise InputError(f"{flag} vehicle reads the vehicle's wind estimate over the link: it goes with "
                         "upload TARGETS --connect URL")
    speed, sep, frm = str(text).partition("@")
    try:
        w = float(speed)
        d = float(frm) if sep else None
    except ValueError:
        raise InputError(f"{flag} {text!r}: expected SPEED or SPEED@FROM_DEG, e.g. 8@240") from None
    if not (math.isfinite(w) and w >= 0) or (d is not None and not math.isfinite(d)):
        raise InputError(f"{flag} {text!r}: the speed must be a finite number >= 0 and the direction finite")
    return w, (None if d is None else d % 360.0)


def vehicle_params_from_args(args):
    """The parameters ``--vehicle-params FILE`` names (NAME -> ParamValue), or None."""
    path = getattr(args, "vehicle_params", None)
    if not path:
        return None
    if path == "vehicle":
        raise InputError("--vehicle-params vehicle reads the parameters over the link: it goes with "
                         "upload TARGETS --connect URL")
    from ..vehicle_params import read_param_file
    return read_param_file(path)


def _compass(name: str, value):
    if value is not None and not math.isfinite(value):
        raise InputError(f"{name} must be a finite compass heading in degrees, got {value}")
    return value


def parse_home(text: str | None):
    """``"LAT,LON[,ALT]"`` -> (lat, lon[, alt]) with range checks; None passes through."""
    if text is None:
        return None
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) not in (2, 3):
        raise InputError(f"--home {text!r}: expected LAT,LON or LAT,LON,ALT")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"--home {text!r}: not numbers") from None
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"--home {text!r}: values must be finite")
    if abs(vals[0]) > 90 or abs(vals[1]) > 180:
        raise InputError(f"--home {text!r}: latitude must be in [-90, 90] and longitude in [-180, 180]")
    return tuple(vals)


class PlanningOptions(NamedTuple):
    """The option objects :func:`uavmission.pipeline.plan_mission` takes after the targets:
    ``plan_mission(targets, *planning_options_from_args(args, targets))``."""

    vehicle: VehicleModel
    mission: MissionOptions
    planner: PlannerOptions


def planning_options_from_args(args: argparse.Namespace, targets=None, *, frame=None,
                               params=None) -> PlanningOptions:
    """The vehicle, mission and planner options from the shared flags, for ``targets``.

    Compass headings are converted where they apply, in the plane the mission is planned in
    (``frame``; default: the one :func:`uavmission.pipeline.plan_mission` uses for
    ``targets``): ``--start-heading`` at the first target, ``--end-heading`` at the last,
    ``--takeoff-heading`` and ``--land-heading`` at home (without ``--home``: the first
    target, or the frame's origin when there are no targets, as for a survey).
    """
    from ..mission import MissionOptions
    from ..pipeline import local_frame
    from ..plan import PlannerOptions
    from ..vehicle import VehicleModel

    derived = {"--bank": args.bank, "--wind": args.wind, "--l1-period": args.l1_period,
               "--l1-damping": args.l1_damping}
    if args.radius is not None:
        given = [k for k, v in derived.items() if v is not None]
        if given:
            raise InputError(f"{', '.join(given)} derive the turn radius; they cannot be combined with --radius")
    elif args.airspeed is None and not getattr(args, "vehicle_params", None) and params is None:
        raise InputError("give the turn radius (--radius M), the airspeed (--airspeed M/S) or the aircraft's "
                         "parameters (--vehicle-params FILE with AIRSPEED_CRUISE)")
    if getattr(args, "time_budget", None) is not None:
        raise InputError("--time-budget was replaced: the optimal planner stops at --gap within --max-rounds "
                         "rounds (reproducible); --time-limit S adds an opt-in wall-clock cap")
    if args.max_items is not None and args.max_items < 1:
        raise InputError(f"--max-items must be >= 1, got {args.max_items}")
    if not (math.isfinite(args.takeoff_pitch) and args.takeoff_pitch > 0):
        raise InputError(f"--takeoff-pitch must be a finite number > 0, got {args.takeoff_pitch}")
    if args.lead_in is not None and not (math.isfinite(args.lead_in) and args.lead_in >= 0):
        raise InputError(f"--lead-in must be a finite number >= 0, got {args.lead_in}")
    if args.takeoff_alt is not None and not (math.isfinite(args.takeoff_alt) and args.takeoff_alt > 0):
        raise InputError(f"--takeoff-alt must be a finite number > 0, got {args.takeoff_alt}")
    if args.land_heading is not None and args.end not in (None, "land"):
        raise InputError("--land-heading only applies with --end land")
    gap, max_rounds, time_limit = (getattr(args, k, None) for k in ("gap", "max_rounds", "time_limit"))
    optimal_only = {"--gap": gap, "--max-rounds": max_rounds, "--time-limit": time_limit,
                    "--start-heading": args.start_heading, "--end-heading": args.end_heading,
                    "--closed": args.closed or None}
    order = getattr(args, "order", "keep")
    ends = {"--start-at": getattr(args, "start_at", None), "--end-at": getattr(args, "end_at", None)}
    if order == "keep" and any(v is not None for v in ends.values()):
        given = [k for k, v in ends.items() if v is not None]
        raise InputError(f"{' and '.join(given)} choose{'s' if len(given) == 1 else ''} the ends of a free "
                         "visiting order: add --order optimize")
    if order == "optimize":
        optimal_only["--order optimize"] = True
        if args.closed and ends["--end-at"] is not None:
            raise InputError("--end-at does not apply with --closed (the loop ends where it starts: --start-at)")
    if args.method == "approx":
        given = [k for k, v in optimal_only.items() if v is not None]
        if given:
            raise InputError(f"{', '.join(given)} only apply to --method optimal (approx plans free end "
                             "headings with the paper's fixed algorithm)")
    if gap is not None and not (math.isfinite(gap) and gap >= 0):
        raise InputError(f"--gap must be a finite percentage >= 0, got {gap}")
    if max_rounds is not None and max_rounds < 1:
        raise InputError(f"--max-rounds must be >= 1, got {max_rounds}")
    if time_limit is not None and not (math.isfinite(time_limit) and time_limit > 0):
        raise InputError(f"--time-limit must be a finite number > 0 s, got {time_limit}")
    for flag, value in (("--start-heading", args.start_heading), ("--end-heading", args.end_heading),
                        ("--takeoff-heading", args.takeoff_heading), ("--land-heading", args.land_heading)):
        _compass(flag, value)

    wind, wind_from = parse_wind(args.wind)
    params = vehicle_params_from_args(args) if params is None else params
    vehicle = VehicleModel.from_options(args.firmware, radius_m=args.radius, airspeed_mps=args.airspeed,
                                        bank_deg=args.bank, wind_mps=wind, l1_period_s=args.l1_period,
                                        l1_damping=args.l1_damping, wind_from_deg=wind_from, params=params)
    home = parse_home(args.home)
    start_at = end_at = None
    if order == "optimize":
        start_at = target_number(targets, ends["--start-at"], "--start-at")
        end_at = target_number(targets, ends["--end-at"], "--end-at")
        if start_at is not None and start_at == end_at:
            raise InputError(f"--start-at and --end-at name the same target ({targets.names[start_at]}); "
                             "for a tour back to its start use --closed")
        if args.start_heading is not None and start_at is None and not args.closed:
            raise InputError("--start-heading with --order optimize needs --start-at (the target it applies to)")
        if args.end_heading is not None and end_at is None and not args.closed:
            raise InputError("--end-heading with --order optimize needs --end-at (the target it applies to)")
    headings = {}
    wanted = {"start": args.start_heading, "end": args.end_heading, "takeoff": args.takeoff_heading,
              "land": args.land_heading}
    if any(v is not None for v in wanted.values()):
        frame = local_frame(targets) if frame is None else frame
        if targets is not None:
            # where the tour starts and ends: the first / last target, or the ones --start-at /
            # --end-at name; a closed tour's end heading is the heading on returning to its start
            first = (start_at or 0) if order == "optimize" else 0
            last = first if args.closed else (end_at if order == "optimize" else len(targets) - 1)
            at = {"start": (targets.lat_deg[first], targets.lon_deg[first]),
                  "end": (targets.lat_deg[last], targets.lon_deg[last])}
        else:
            at = {"start": (frame.origin_lat_deg, frame.origin_lon_deg)}
            at["end"] = at["start"]
        at["takeoff"] = at["land"] = (home[0], home[1]) if home is not None else at["start"]
        for key, deg in wanted.items():
            if deg is not None:
                headings[key] = float(frame.heading_from_compass(deg, *at[key]))
    mission = MissionOptions(altitude_m=args.altitude, takeoff_alt_m=args.takeoff_alt,
                             takeoff_pitch_deg=args.takeoff_pitch, takeoff_heading_rad=headings.get("takeoff"),
                             lead_in_m=args.lead_in, end=args.end, land_heading_rad=headings.get("land"),
                             home=home, tolerance_m=args.tolerance, max_items=args.max_items,
                             placement=getattr(args, "placement", "predict"),
                             widen_radius=not getattr(args, "keep_radius", False))
    planner = PlannerOptions(method=args.method, gap=None if gap is None else gap / 100.0,
                             max_rounds=max_rounds, time_limit_s=time_limit,
                             start_heading=headings.get("start"), end_heading=headings.get("end"),
                             closed=bool(args.closed), order=order, start_at=start_at, end_at=end_at)
    return PlanningOptions(vehicle, mission, planner)


def target_number(targets, text, flag: str) -> int | None:
    """A target given on the command line or in a scenario -- its name, else its 1-based
    number in the file -> its 0-based index; None passes. InputError otherwise."""
    if text is None:
        return None
    if targets is None:
        raise InputError(f"{flag} needs the targets it picks from")
    key = str(text).strip() if not isinstance(text, int) or isinstance(text, bool) else str(text)
    hits = [i for i, nm in enumerate(targets.names) if nm == key]
    if len(hits) == 1:
        return hits[0]
    n = len(targets)
    if len(hits) > 1:
        raise InputError(f"{flag} {key!r}: {len(hits)} targets have that name; give its number (1..{n})")
    if key.isdigit() and 1 <= int(key) <= n:
        return int(key) - 1
    raise InputError(f"{flag} {key!r}: no target has that name, and it is not a number 1..{n}")


def register(sub) -> None:
    parser = sub.add_parser("plan", help=HELP, description=(
        "Plan the shortest curvature-bounded path through TARGETS in order (or, with --order optimize, "
        "in the order best for the turn radius), sample it into "
        "waypoints with turn-radius hints for the firmware, and write the mission. "
        "Headings are compass degrees; altitudes metres above home."))
    parser.add_argument("targets", metavar="TARGETS",
                        help="targets: CSV (lat,lon[,alt][,name]), GeoJSON, KML, QGC .plan or WPL .waypoints")
    out = parser.add_argument_group("outputs (all written together, only when everything succeeded)")
    out.add_argument("-o", "--output", metavar="FILE", help="the mission: FILE.plan (QGC) or FILE.waypoints (WPL 110)")
    out.add_argument("--waypoints", metavar="FILE", help="also a Mission Planner WPL 110 .waypoints file")
    out.add_argument("--geojson", metavar="FILE", help="path, waypoints and targets as GeoJSON")
    out.add_argument("--kml", metavar="FILE", help="path, waypoints and targets as KML")
    out.add_argument("--plot", metavar="FILE.png", help="a map of the plan (PNG)")
    out.add_argument("--params", metavar="FILE", help="matching autopilot parameters (ArduPlane .param / PX4 QGC params)")
    out.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    add_planning_arguments(parser)
    parser.set_defaults(func=run)


def _mission_text(path: str, mission) -> str:
    from ..formats.plan import write_plan
    from ..formats.wpl import write_wpl

    ext = Path(path).suffix.lower()
    if ext == ".plan":
        return write_plan(mission)
    if ext in (".waypoints", ".txt", ".wpl", ".mission"):
        return write_wpl(mission)
    raise InputError(f"{path}: unknown mission file extension {ext or '(none)'!r}; "
                     "use .plan (QGroundControl) or .waypoints (Mission Planner)")


def _check_output(flag: str, path: str, suffixes: tuple[str, ...] | None = None) -> None:
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{flag} {path}: output folder {folder} does not exist")
    if p.is_dir():
        raise InputError(f"{flag} {path}: is a directory")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise InputError(f"{flag} {path}: expected a file ending in {' or '.join(suffixes)}")


def run(args: argparse.Namespace) -> int:
    from ..formats import read_targets
    from ..pipeline import plan_mission

    outputs = {"-o": args.output, "--waypoints": args.waypoints, "--geojson": args.geojson,
               "--kml": args.kml, "--plot": args.plot, "--params": args.params}
    if not any(outputs.values()) and not args.json:
        raise InputError("nothing to write: give -o FILE.plan (and/or --waypoints, --geojson, --kml, "
                         "--plot, --params, --json)")
    suffixes = {"-o": (".plan", ".waypoints", ".txt", ".wpl", ".mission"), "--plot": (".png",)}
    seen: dict[str, str] = {}
    for flag, path in outputs.items():
        if path:
            _check_output(flag, path, suffixes.get(flag))
            key = os.path.abspath(path)
            if key in seen:
                raise InputError(f"{flag} {path}: the same file as {seen[key]}")
            if os.path.exists(args.targets) and os.path.abspath(args.targets) == key:
                raise InputError(f"{flag} {path}: would overwrite the targets file")
            seen[key] = flag
    if args.plot:
        from .._extras import require_extra
        require_extra("plot", "--plot")
    if args.params and args.firmware == "generic":
        raise InputError("--params needs --firmware ardupilot or px4 (generic has no parameter names)")
    targets = read_targets(args.targets)
    options = planning_options_from_args(args, targets)
    from ..kernels import ensure_compiled
    from ..pipeline import places_for_flight
    ensure_compiled("order" if options.planner.optimizes_order else options.planner.method,
                    flight=places_for_flight(options.vehicle, options.mission))
    planned = plan_mission(targets, *options)

    files: dict[str, str | bytes] = {}
    if args.output:
        files[args.output] = _mission_text(args.output, planned.mission)
    if args.waypoints:
        from ..formats.wpl import write_wpl
        files[args.waypoints] = write_wpl(planned.mission)
    if args.geojson or args.kml:
        from ..formats import geo as fgeo
        if args.geojson:
            files[args.geojson] = fgeo.write_geojson(planned)
        if args.kml:
            files[args.kml] = fgeo.write_kml(planned)
    if args.plot:
        from ..plot import plot_png
        files[args.plot] = plot_png(planned)
    if args.params:
        from ..params import params_text
        files[args.params] = params_text(planned)
    if files:
        from .._io import atomic_write_many
        atomic_write_many(files)

    for w in planned.warnings:
        print(f"uavmission: warning: {w}", file=sys.stderr)
    summary = planned.summary()
    summary["outputs"] = {flag: path for flag, path in outputs.items() if path}
    if args.json:
        from ..pipeline import json_plain
        print(json.dumps(json_plain(summary), indent=2, allow_nan=False))
    else:
        print(_human(summary))
    return 0


def _human(s: dict) -> str:
    v = s["vehicle"]
    rule = {"explicit": "as given", "bank": "bank limit x margin", "L1": "L1 limit x margin"}[v["rule"]]
    if v.get("widened", 1.0) != 1.0:
        rule = f"{rule}, widened x{v['widened']:g} for the flight model"
    lb = s["lower_bound_m"]
    bound = "" if lb is None else f" (lower bound {lb:.1f} m, gap {100 * s['gap']:.2f}%)"
    if s.get("stopped") == "time limit":
        bound += f"; stopped by --time-limit after {s['rounds']} rounds, before the gap was reached"
    elif s.get("stopped") in ("rounds", "nodes"):
        bound += f"; the work budget ({s['rounds']} rounds) ran out before the gap was reached"
    elif s.get("stopped") == "lp failure":
        bound += f"; HiGHS failed on the bound's LP in round {s['rounds']} (the bound shown is what was proved)"
    lines = [f"{s['source']}: {s['targets']} targets, turn radius {s['turn_radius_m']:.1f} m ({rule}), "
             f"{s['method']} path {s['length_m']:.1f} m{bound}",
             f"{s['waypoints']} waypoints within {s['max_deviation_m']:.2f} m of the path, "
             f"{s['items']} items for {s['firmware']}, end {s['end']}"]
    if s.get("order") == "optimize":
        lines.insert(1, f"visiting order chosen: {' '.join(s['visiting_order'])} (the bound holds for every "
                        f"order; the order given: {s['given_order_length_m']:.1f} m, the Euclidean-TSP order: "
                        f"{s['euclidean_order_length_m']:.1f} m, each with optimal headings)")
    if s.get("takeoff_heading_deg") is not None:
        how = ("as given" if s.get("takeoff_heading_given") else
               "chosen towards the lead-in; launch on it, or give the runway's with --takeoff-heading")
        lines.append(f"take-off: climb-out on {s['takeoff_heading_deg']:.0f} deg ({how})")
    lines.extend(aircraft_lines(v))
    pl = s.get("placement")
    if pl and not pl.get("used", True):
        lines.append(f"waypoints kept on the path as sampled: placing them for ArduPlane's L1 was tried and "
                     f"dropped ({pl.get('why')})")
    elif pl:
        lines.append(f"waypoints placed for ArduPlane's L1 (flight model, docs/flight.md): predicted target miss "
                     f"max {pl['after_miss_max_m']:.1f} m (on the path as sampled: {pl['before_miss_max_m']:.1f} m), "
                     f"deviation from the path max {pl['after_deviation_max_m']:.1f} m "
                     f"({pl['before_deviation_max_m']:.1f} m); waypoints moved up to {pl['moved_max_m']:.1f} m")
    from ..pipeline import radius_search_text
    if s.get("radius_search"):
        lines.append(radius_search_text(s["radius_search"]))
    for flag, path in s["outputs"].items():
        lines.append(f"  wrote {path}")
    return "\n".join(lines)


def aircraft_lines(vehicle_summary: dict) -> list[str]:
    """"aircraft: NAME value (source), ..." for a vehicle summary's parameters (empty: none)."""
    ps = vehicle_summary.get("parameters") or []
    if not ps:
        return []
    text = ", ".join(f"{p['name']} {p['value']:g} ({p['source']})" for p in ps)
    wind = vehicle_summary.get("wind_mps") or 0.0
    if wind:
        frm = vehicle_summary.get("wind_from_deg")
        text += f"; wind {wind:g} m/s " + (f"from {frm:g} deg" if frm is not None else "from any direction")
    return [f"aircraft: {text}"]


__all__ = ["register", "run", "add_planning_arguments", "planning_options_from_args", "PlanningOptions",
           "parse_home", "target_number", "parse_wind", "vehicle_params_from_args", "aircraft_lines"]
