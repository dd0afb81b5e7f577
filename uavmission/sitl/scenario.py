"""Scenario files: one TOML file says what to fly and what to expect.

A scenario names the targets (inline or a targets file), the vehicle, the
firmware, home, take-off and landing, how to plan, and the expectations a run
is judged by. The format (every table but ``[targets]`` is optional; unknown
tables or keys are refused so a typo never passes silently)::

    [scenario]
    name = "survey-line"                 # default: the file name
    description = "..."
    firmware = "ardupilot"               # ardupilot | px4 | generic

    [targets]
    points = [[47.401, 8.550], [47.402, 8.556, 120.0]]   # lat, lon[, alt_m rel. home]
    names = ["T1", "T2"]                 # optional, one per point
    # or: file = "targets/survey.csv"    # any targets file, relative to this file

    [home]                               # planned home; default: the first target, 0 m
    lat = 47.397742
    lon = 8.545594
    alt_amsl_m = 488.0

    [vehicle]
    radius_m = 80.0                      # explicit turn radius, used exactly ... or derived from
    airspeed_mps = 22.0                  # cruise airspeed (also DO_CHANGE_SPEED)
    bank_deg = 45.0                      # bank limit (default: the firmware's)
    wind_mps = 0.0                       # planned for (the radius: the worst direction)
    wind_from_deg = 240.0                # compass, where it blows from: the waypoints are placed for it
    params_file = "plane.parm"           # the aircraft's parameters (relative to this file): fill the
                                         # options not given; a simulator sitl run starts gets them
    l1_period_s = 15.0                   # ArduPlane NAVL1_PERIOD / NAVL1_DAMPING
    l1_damping = 0.75
    altitude_m = 100.0                   # mission altitude relative to home

    [plan]
    method = "optimal"                   # optimal | approx
    tolerance_m = 1.0                    # waypoint polyline vs planned path
    closed = false                       # return to the first target
    order = "keep"                       # keep | optimize (choose the visiting order)
    start_at = "T1"                      # order optimize: the target flown first / last,
    end_at = 5                           #   by name or 1-based number (default: free)
    start_heading_deg = 90.0             # compass degrees at the first / last target
    end_heading_deg = 90.0
    max_items = 700
    lead_in_m = 400.0
    gap = 0.001                          # optimal: the certified gap it stops at (fraction)
    max_rounds = 200                     # optimal: the work budget (bound-refinement rounds)
    time_limit_s = 60.0                  # optimal: opt-in wall-clock cap (default: none)
    keep_radius = false                  # true: no wider radius where the flight model flies wide

    [takeoff]
    altitude_m = 60.0
    pitch_deg = 15.0
    heading_deg = 0.0                    # compass; default: towards the first waypoint

    [landing]
    end = "land"                         # rtl | loiter | land (default: land for PX4, else rtl)
    heading_deg = 270.0                  # final approach, compass
    approach_alt_m = 40.0
    loiter_clockwise = true              # end = "loiter": direction of the final loiter

    [expect]
    max_miss_m = 5.0                     # every target passed within (when flown)
    max_length_excess = 0.05             # flown / planned - 1 (when flown)
    max_upload_s = 10.0                  # upload + verify wall time

    [fly]
    timeout_s = 1200.0                   # vehicle seconds; default: from the mission length and speed

    [params]                             # the vehicle parameters the scenario is flown with:
    RTL_AUTOLAND = 2                     # a simulator sitl run starts gets them; a vehicle given
                                         # by --connect is checked (--set-param sets them)
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..mission import FIRMWARES, Home
from ..targets import Targets

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

_TABLES: dict[str, dict[str, type | tuple]] = {
    "scenario": {"name": str, "description": str, "firmware": str},
    "targets": {"points": list, "names": list, "file": str},
    "home": {"lat": (int, float), "lon": (int, float), "alt_amsl_m": (int, float)},
    "vehicle": {"radius_m": (int, float), "airspeed_mps": (int, float), "bank_deg": (int, float),
                "wind_mps": (int, float), "wind_from_deg": (int, float), "l1_period_s": (int, float),
                "l1_damping": (int, float), "altitude_m": (int, float), "params_file": str},
    "plan": {"method": str, "tolerance_m": (int, float), "closed": bool, "start_heading_deg": (int, float),
             "end_heading_deg": (int, float), "max_items": int, "lead_in_m": (int, float),
             "gap": (int, float), "max_rounds": int, "time_limit_s": (int, float), "order": str,
             "start_at": (str, int), "end_at": (str, int), "keep_radius": bool},
    "takeoff": {"altitude_m": (int, float), "pitch_deg": (int, float), "heading_deg": (int, float)},
    "landing": {"end": str, "heading_deg": (int, float), "approach_alt_m": (int, float),
                "loiter_clockwise": bool},
    "expect": {"max_miss_m": (int, float), "max_length_excess": (int, float), "max_upload_s": (int, float)},
    "fly": {"timeout_s": (int, float)},
    "params": {},   # any parameter name: a number
}


@dataclass(frozen=True)
class Expectations:
    """What a run must show; None: not checked."""

    max_miss_m: float | None = None
    max_length_excess: float | None = None
    max_upload_s: float | None = None


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file (see the module docstring for the format)."""

    name: str
    source: str
    targets: Targets
    firmware: str = "ardupilot"
    description: str = ""
    home: Home | None = None
    vehicle: dict = field(default_factory=dict)
    plan: dict = field(default_factory=dict)
    takeoff: dict = field(default_factory=dict)
    landing: dict = field(default_factory=dict)
    expect: Expectations = Expectations()
    fly_timeout_s: float | None = None
    params: dict = field(default_factory=dict)
    param_files: tuple = ()     # [vehicle] params_file, resolved: the aircraft's parameters

    def planning_options(self):
        """The (vehicle, mission, planner) options :func:`uavmission.pipeline.plan_mission`
        takes after the targets (a :class:`uavmission.cli.plan.PlanningOptions`). Compass
        headings are converted where they apply: the start heading at the first target,
        the end heading at the last, take-off and landing headings at home."""
        from ..cli.plan import PlanningOptions, target_number
        from ..mission import MissionOptions
        from ..pipeline import local_frame
        from ..plan import PlannerOptions
        from ..vehicle import VehicleModel

        from ..vehicle_params import ParamValue, merge, read_param_file

        v, p, t, lnd = self.vehicle, self.plan, self.takeoff, self.landing
        # the aircraft, as the simulator `sitl run` starts has it: ArduPilot's SITL parameters
        # underneath (what ArduPlane SITL flies when nothing else is given), its parameter file,
        # then the scenario's [params]
        base = []
        if self.firmware == "ardupilot":
            from .launch import ARDUPLANE_DEFAULTS
            base.append(read_param_file(ARDUPLANE_DEFAULTS))
        params = merge(*base, *(read_param_file(f) for f in self.param_files),
                       {k: ParamValue(k, val, f"{Path(self.source).name} [params]") for k, val in self.params.items()})
        vehicle = VehicleModel.from_options(self.firmware, radius_m=v.get("radius_m"),
                                            airspeed_mps=v.get("airspeed_mps"), bank_deg=v.get("bank_deg"),
                                            wind_mps=v.get("wind_mps", 0.0), l1_period_s=v.get("l1_period_s"),
                                            l1_damping=v.get("l1_damping"), wind_from_deg=v.get("wind_from_deg"),
                                            params=params)
        frame = local_frame(self.targets)
        tg = self.targets
        optimize = p.get("order", "keep") == "optimize"
        start_at = target_number(tg, p.get("start_at"), f"{self.source}: [plan] start_at") if optimize else None
        end_at = target_number(tg, p.get("end_at"), f"{self.source}: [plan] end_at") if optimize else None
        i0 = start_at or 0
        i1 = i0 if p.get("closed", False) else (end_at if optimize else len(tg) - 1)
        first = (tg.lat_deg[0], tg.lon_deg[0])
        home = first if self.home is None else (self.home.lat_deg, self.home.lon_deg)
        first = (tg.lat_deg[i0], tg.lon_deg[i0])
        last = None if i1 is None else (tg.lat_deg[i1], tg.lon_deg[i1])

        def heading(table: dict, key: str, where):
            return None if key not in table else float(frame.heading_from_compass(table[key], *where))

        mission = MissionOptions(altitude_m=v.get("altitude_m", 100.0), takeoff_alt_m=t.get("altitude_m"),
                                 takeoff_pitch_deg=t.get("pitch_deg", 15.0),
                                 takeoff_heading_rad=heading(t, "heading_deg", home), lead_in_m=p.get("lead_in_m"),
                                 end=lnd.get("end"), land_heading_rad=heading(lnd, "heading_deg", home),
                                 land_approach_alt_m=lnd.get("approach_alt_m", 40.0),
                                 loiter_clockwise=lnd.get("loiter_clockwise"), home=self.home,
                                 tolerance_m=p.get("tolerance_m", 1.0), max_items=p.get("max_items"),
                                 widen_radius=not p.get("keep_radius", False))
        method = p.get("method", "optimal")
        if last is None and "end_heading_deg" in p:
            raise InputError(f"{_where(Path(self.source), 'plan', 'end_heading_deg')}: with order = \"optimize\" "
                             "it needs end_at (the target it applies to)")
        optimal = {} if method != "optimal" else dict(
            gap=p.get("gap"), max_rounds=p.get("max_rounds"), time_limit_s=p.get("time_limit_s"),
            start_heading=heading(p, "start_heading_deg", first), end_heading=heading(p, "end_heading_deg", last),
            closed=p.get("closed", False), order=p.get("order", "keep"), start_at=start_at, end_at=end_at)
        planner = PlannerOptions(method=method, **optimal)
        return PlanningOptions(vehicle, mission, planner)


def _where(path: Path, table: str, key: str | None = None) -> str:
    return f"{path}: [{table}]" + (f" {key}" if key else "")


def _check_types(path: Path, doc: dict) -> None:
    for table, value in doc.items():
        if table not in _TABLES:
            raise InputError(f"{path}: unknown table [{table}]; expected one of "
                             + ", ".join(f"[{t}]" for t in _TABLES))
        if not isinstance(value, dict):
            raise InputError(f"{path}: {table} must be a table ([{table}]), got a {type(value).__name__}")
        for key, v in value.items():
            want = _TABLES[table].get(key)
            if table == "params":   # vehicle parameters: any name, a number
                if not key.replace("_", "").isalnum() or len(key) > 16:
                    raise InputError(f"{_where(path, table, key)}: not a parameter name (up to 16 letters, "
                                     "digits, _)")
                want = (int, float)
            if (table, key) == ("plan", "time_budget_s"):
                raise InputError(f"{_where(path, table, key)}: replaced by max_rounds (the work budget; "
                                 "results do not depend on the machine) and the opt-in time_limit_s")
            if want is None:
                raise InputError(f"{_where(path, table, key)}: unknown key; expected one of "
                                 + ", ".join(_TABLES[table]))
            ok = isinstance(v, want) and not (isinstance(v, bool) and want is not bool and bool not in
                                                (want if isinstance(want, tuple) else (want,)))
            if not ok:
                names = "/".join(t.__name__ for t in (want if isinstance(want, tuple) else (want,)))
                raise InputError(f"{_where(path, table, key)}: expected {names}, got {v!r}")
            if isinstance(v, float) and not math.isfinite(v):
                raise InputError(f"{_where(path, table, key)}: {v} is not a finite number")


def _positive(path: Path, table: str, d: dict, key: str, allow_zero: bool = False) -> None:
    if key in d and not (d[key] > 0 or (allow_zero and d[key] == 0)):
        raise InputError(f"{_where(path, table, key)}: must be {'>= 0' if allow_zero else '> 0'}, got {d[key]}")


def _inline_targets(path: Path, tbl: dict) -> Targets:
    pts = tbl["points"]
    names = tbl.get("names", [])
    lat, lon, alt, locs = [], [], [], []
    for i, p in enumerate(pts):
        where = f"{_where(path, 'targets', 'points')}[{i}]"
        if not isinstance(p, list) or len(p) not in (2, 3) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in p):
            raise InputError(f"{where}: expected [lat, lon] or [lat, lon, alt_m] numbers, got {p!r}")
        la, lo = float(p[0]), float(p[1])
        if not (math.isfinite(la) and math.isfinite(lo)) or abs(la) > 90 or abs(lo) > 180:
            raise InputError(f"{where}: latitude {p[0]} / longitude {p[1]} out of range")
        lat.append(la)
        lon.append(lo)
        alt.append(float(p[2]) if len(p) == 3 else math.nan)
        locs.append(f"[targets] points[{i}]")
    if names and (len(names) != len(pts) or not all(isinstance(n, str) for n in names)):
        raise InputError(f"{_where(path, 'targets', 'names')}: expected {len(pts)} strings, one per point")
    return Targets(np.array(lat), np.array(lon), np.array(alt), tuple(names), str(path), tuple(locs))


def load_scenario(path: str | Path) -> Scenario:
    """Parse and check a scenario file; InputError naming the file, table and key on any problem."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{p}: no such scenario file") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        doc = tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise InputError(f"{p}: not UTF-8 text (offset {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p}: not valid TOML: {exc}") from None
    _check_types(p, doc)
    sc = doc.get("scenario", {})
    firmware = sc.get("firmware", "ardupilot")
    if firmware not in FIRMWARES:
        raise InputError(f"{_where(p, 'scenario', 'firmware')}: {firmware!r}; expected one of {', '.join(FIRMWARES)}")

    tt = doc.get("targets")
    if not tt or ("points" in tt) == ("file" in tt):
        raise InputError(f"{p}: [targets] needs exactly one of points = [[lat, lon], ...] or file = \"PATH\"")
    if "file" in tt:
        if "names" in tt:
            raise InputError(f"{_where(p, 'targets', 'names')}: names go with points, not with a file")
        tfile = (p.parent / tt["file"]) if not Path(tt["file"]).is_absolute() else Path(tt["file"])
        from ..formats import read_targets
        targets = read_targets(tfile)
    else:
        targets = _inline_targets(p, tt)
    if len(targets) < 2:
        raise InputError(f"{p}: [targets] has {len(targets)} target(s); a scenario needs at least 2")

    home = None
    if "home" in doc:
        h = doc["home"]
        if "lat" not in h or "lon" not in h:
            raise InputError(f"{p}: [home] needs lat and lon")
        if abs(h["lat"]) > 90 or abs(h["lon"]) > 180:
            raise InputError(f"{p}: [home] lat {h['lat']} / lon {h['lon']} out of range")
        home = Home(float(h["lat"]), float(h["lon"]), float(h.get("alt_amsl_m", 0.0)))

    vehicle = dict(doc.get("vehicle", {}))
    param_files = ()
    if "params_file" in vehicle:
        pf = (p.parent / vehicle.pop("params_file")).resolve()
        if not pf.is_file():
            raise InputError(f"{_where(p, 'vehicle', 'params_file')}: {pf}: no such parameter file")
        param_files = (str(pf),)
    if "radius_m" not in vehicle and "airspeed_mps" not in vehicle:
        from ..vehicle_params import read_param_file
        if not any("AIRSPEED_CRUISE" in read_param_file(f) for f in param_files) \
                and "AIRSPEED_CRUISE" not in doc.get("params", {}):
            raise InputError(f"{p}: [vehicle] needs radius_m or airspeed_mps (or a params_file / [params] "
                             "with AIRSPEED_CRUISE)")
    for key in ("radius_m", "airspeed_mps", "bank_deg", "l1_period_s", "l1_damping", "altitude_m"):
        _positive(p, "vehicle", vehicle, key)
    _positive(p, "vehicle", vehicle, "wind_mps", allow_zero=True)
    plan = dict(doc.get("plan", {}))
    if plan.get("method", "optimal") not in ("optimal", "approx"):
        raise InputError(f"{_where(p, 'plan', 'method')}: {plan['method']!r}; expected optimal or approx")
    if plan.get("order", "keep") not in ("keep", "optimize"):
        raise InputError(f"{_where(p, 'plan', 'order')}: {plan['order']!r}; expected keep or optimize")
    for key in ("start_at", "end_at"):
        if key in plan and plan.get("order", "keep") != "optimize":
            raise InputError(f"{_where(p, 'plan', key)}: chooses an end of a free visiting order: "
                             "needs order = \"optimize\"")
    if plan.get("closed") and "end_at" in plan:
        raise InputError(f"{_where(p, 'plan', 'end_at')}: a closed tour ends where it starts (start_at)")
    if plan.get("method") == "approx":
        for key in ("gap", "max_rounds", "time_limit_s", "start_heading_deg", "end_heading_deg", "closed",
                    "order"):
            if key in plan and plan[key] not in (False, "keep"):
                raise InputError(f"{_where(p, 'plan', key)}: applies to method \"optimal\" only")
    for key in ("tolerance_m", "max_items", "max_rounds", "time_limit_s"):
        _positive(p, "plan", plan, key)
    _positive(p, "plan", plan, "gap", allow_zero=True)
    _positive(p, "plan", plan, "lead_in_m", allow_zero=True)
    takeoff = dict(doc.get("takeoff", {}))
    _positive(p, "takeoff", takeoff, "altitude_m")
    landing = dict(doc.get("landing", {}))
    if landing.get("end", "rtl") not in ("rtl", "loiter", "land"):
        raise InputError(f"{_where(p, 'landing', 'end')}: {landing['end']!r}; expected rtl, loiter or land")
    if landing.get("end") == "land" and home is None:
        raise InputError(f"{p}: [landing] end = \"land\" needs a [home] (the runway) to land at")
    _positive(p, "landing", landing, "approach_alt_m")
    ex = doc.get("expect", {})
    for key in ex:
        _positive(p, "expect", ex, key, allow_zero=True)
    fly = doc.get("fly", {})
    _positive(p, "fly", fly, "timeout_s")
    return Scenario(name=sc.get("name", p.stem), source=str(p), targets=targets, firmware=firmware,
                    description=sc.get("description", ""), home=home, vehicle=vehicle, plan=plan,
                    takeoff=takeoff, landing=landing,
                    expect=Expectations(**{k: float(v) for k, v in ex.items()}),
                    fly_timeout_s=float(fly["timeout_s"]) if "timeout_s" in fly else None,
                    params={k: float(v) for k, v in doc.get("params", {}).items()}, param_files=param_files)


__all__ = ["Scenario", "Expectations", "load_scenario"]
