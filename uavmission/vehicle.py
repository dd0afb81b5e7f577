"""Vehicle model: the planning turn radius from airspeed, bank, wind and the autopilot's guidance law.

The rule (documented in docs/plan.md, "Vehicle options and the radius rule"):

* An explicit radius (``radius_m`` / ``--radius``) is used exactly as given.
* Otherwise the radius is derived, and only a derived radius gets a margin::

      bank radius   rho_bank = (V + W)^2 / (g * tan(phi))          (coordinated turn at the
                                                                    bank limit phi, worst-case
                                                                    ground speed V + W downwind)
      L1 limit      rho_L1   = L1 / (4 zeta^2),  L1 = zeta * P * V / pi
                                                                   (ArduPlane's L1 lateral demand
                                                                    K V^2/L1 * sin(Nu), K = 4 zeta^2,
                                                                    saturates at |Nu| = 90 deg)
      planning radius rho = margin * max(rho_bank, rho_L1)        (rho_L1 only for an L1 autopilot;
                                                                   ArduPilot: rounded up to whole
                                                                   metres, as Plane stores radii)

  with P = NAVL1_PERIOD, zeta = NAVL1_DAMPING. Bank limit, L1 period/damping and
  the margin default to the firmware profile's own values, so ``--airspeed``
  alone is enough.

Why ArduPilot's margin is 4 zeta^2 (= 2.25 at the default damping 0.75): it puts
the planning radius at the L1 distance itself (rho = 4 zeta^2 * L1/(4 zeta^2) = L1
whenever the L1 limit dominates). The recorded ArduPlane SITL flights
(``tests/fixtures/sitl/flights``, ArduPlane SITL built from ArduPilot commit 90700977c5)
flew a rho = 80 m plan (L1 = 79 m there) with every target within 4.2 m, while a
rho = 23 m (bank-only) plan missed by up to 5.6 m and deviated 54 m from the plan; see
BENCHMARKS.md ("Mission defaults for ArduPlane").

Planar conventions: metres, seconds, degrees only where a name says ``_deg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .errors import InputError

#: standard gravity, m/s^2 (the value ArduPilot's GRAVITY_MSS uses)
G = 9.80665


def bank_turn_radius(airspeed_mps: float, bank_deg: float, wind_mps: float = 0.0) -> float:
    """Radius (m) of a level coordinated turn at ``bank_deg``: (V + W)^2 / (g tan(phi)).

    Ground speed V + W is the worst case (downwind), where the turn is widest.
    """
    v = float(airspeed_mps) + float(wind_mps)
    return v * v / (G * math.tan(math.radians(float(bank_deg))))


def l1_distance(airspeed_mps: float, l1_period_s: float, l1_damping: float) -> float:
    """ArduPlane's L1 look-ahead distance (m): zeta * P * V / pi."""
    return float(l1_damping) * float(l1_period_s) * float(airspeed_mps) / math.pi


def l1_min_turn_radius(airspeed_mps: float, l1_period_s: float, l1_damping: float) -> float:
    """Tightest turn (m) ArduPlane's L1 controller can command: L1 / (4 zeta^2).

    Its lateral demand is 4 zeta^2 V^2 / L1 * sin(Nu) with |Nu| <= 90 deg, so the
    largest demand 4 zeta^2 V^2 / L1 equals V^2 / R at R = L1 / (4 zeta^2).
    """
    zeta = float(l1_damping)
    return l1_distance(airspeed_mps, l1_period_s, zeta) / (4.0 * zeta * zeta)


@dataclass(frozen=True)
class FirmwareProfile:
    """What one autopilot family needs from a mission.

    * ``max_items``: default mission size limit (items incl. home for ArduPilot).
    * ``bank_deg``, ``l1_period_s``, ``l1_damping``: the firmware's own defaults
      (None for the L1 terms: no L1 turn limit applies).
    * ``margin``: factor on a derived radius (never on an explicit one).
    * ``hint``: where a waypoint's turn hint goes --
      ``"pass_through"`` (generic: param2 = param3 = 0; by the MAVLink definition
      NAV_WAYPOINT param3 is a pass radius -- "0 to pass through the WP, if > 0 radius to
      pass by WP" -- and every sampled waypoint lies on the planned path, so it is passed
      through; the dense sampling carries the turn), ``"param2_acceptance"`` (px4:
      param2 acceptance radius = rho on path waypoints; PX4 reads it for multicopters only, a
      fixed wing completes its waypoints at NAV_ACC_RAD or the switch distance) or ``"param2_lookahead"``
      (ardupilot: param3 = 0 because Plane reads it as pass-by distance; param2 =
      min(rho, L1 distance) in whole metres, capped at 255, which makes Plane
      steer at a point about that far ahead on the path).
    * ``max_arc_step_deg``: cap on the arc sampling step (ArduPilot: 10 deg, the
      step of the recorded flights that flew the plan within 4.2 m).
    * ``params``: names of the autopilot parameters ``--params`` writes.
    """

    name: str
    max_items: int
    bank_deg: float
    l1_period_s: float | None
    l1_damping: float | None
    margin: float
    hint: str
    max_arc_step_deg: float | None = None
    whole_metre_radii: bool = False
    #: param2 of a target's own waypoint (ArduPilot: 1 m, so Plane completes it -- reports it
    #: reached and runs the DO_ items after it -- at its finish line, i.e. at the target, not
    #: one look-ahead before it); None: the path waypoints' hint
    target_acceptance_m: float | None = None
    #: a straight run-out after the last target (PX4): its fixed-wing navigator completes a
    #: waypoint up to its acceptance radius before it (param2 is read for multicopters only) and
    #: then steers for the next item, so the last target gets a next item on its own course
    #: (:func:`uavmission.mission.last_target_run_out_m`)
    last_target_run_out: bool = False
    params: dict = field(default_factory=dict, compare=False)
    description: str = ""

    def waypoint_params(self, turn_radius_m: float, rho_m: float, on_path: bool = True,
                        lookahead: float | None = None) -> tuple[float, float, float, float]:
        """NAV_WAYPOINT (param1 hold, param2 acceptance, param3 pass radius, param4 yaw).

        ``turn_radius_m``: the waypoint's signed hint (+ clockwise, 0 on straights);
        ``rho_m``: planning radius; ``on_path``: False for items that are not
        samples of the planned path (the lead-in), which get firmware defaults;
        ``lookahead``: ArduPilot's param2 (m; default rho, see
        :attr:`VehicleModel.lookahead_m`).
        """
        if not on_path:
            return (0.0, 0.0, 0.0, 0.0)
        if self.hint == "pass_through":
            return (0.0, 0.0, 0.0, 0.0)
        if self.hint == "param2_acceptance":
            return (0.0, float(rho_m), 0.0, 0.0)
        if self.hint == "param2_lookahead":
            return (0.0, lookahead_m(rho_m if lookahead is None else lookahead), 0.0, 0.0)
        raise ValueError(f"unknown hint placement {self.hint!r}")

    def loiter_radius(self, rho_m: float, clockwise: bool) -> float:
        """Signed loiter radius for LOITER items: + clockwise, - counter-clockwise."""
        r = float(round(rho_m)) if self.whole_metre_radii else float(rho_m)
        return r if clockwise else -r


def lookahead_m(rho_m: float) -> float:
    """ArduPilot param2 for path waypoints: rho in whole metres, 1..255 (Plane packs it so)."""
    return float(min(255, max(1, int(round(rho_m)))))


PROFILES: dict[str, FirmwareProfile] = {
    # ArduPlane defaults (ArduPilot master): ROLL_LIMIT_DEG 45, NAVL1_PERIOD 17,
    # NAVL1_DAMPING 0.75; 724 mission items fit a 16 KB-storage board (700 kept).
    "ardupilot": FirmwareProfile(
        name="ardupilot", max_items=700, bank_deg=45.0, l1_period_s=17.0, l1_damping=0.75,
        margin=4 * 0.75 ** 2, hint="param2_lookahead", max_arc_step_deg=10.0,
        whole_metre_radii=True, target_acceptance_m=1.0,
        params={"bank": "ROLL_LIMIT_DEG", "loiter_radius": "WP_LOITER_RAD",
                "l1_period": "NAVL1_PERIOD", "l1_damping": "NAVL1_DAMPING",
                "airspeed": "AIRSPEED_CRUISE"},
        description="ArduPlane: home is item 0; param3 = 0, param2 = rho as look-ahead"),
    # PX4 defaults: FW_R_LIM 50; NPFG path following has curvature feed-forward,
    # so no L1 limit; dataman holds 2000 items on NuttX boards.
    "px4": FirmwareProfile(
        name="px4", max_items=2000, bank_deg=50.0, l1_period_s=None, l1_damping=None,
        margin=1.2, hint="param2_acceptance", last_target_run_out=True,
        params={"bank": "FW_R_LIM", "loiter_radius": "NAV_LOITER_RAD",
                "airspeed": "FW_AIRSPD_TRIM"},
        description="PX4: no home item; param2 acceptance radius = rho on path waypoints"),
    "generic": FirmwareProfile(
        name="generic", max_items=1000, bank_deg=45.0, l1_period_s=None, l1_damping=None,
        margin=1.2, hint="pass_through",
        description="MAVLink spec: waypoints on the path are passed through (param3 = 0), no hints"),
}


def profile(firmware: str) -> FirmwareProfile:
    """The profile for ``firmware`` ("ardupilot", "px4", "generic")."""
    try:
        return PROFILES[firmware]
    except KeyError:
        raise InputError(f"unknown firmware {firmware!r}; expected one of {', '.join(PROFILES)}") from None


#: turn radii outside this range (m) are no fixed wing's: below 1 m the autopilots' whole-metre
#: radii read 0 ("use the default"), beyond 20 km the local plane and the lead-in leave the map
MIN_TURN_RADIUS_M = 1.0
MAX_TURN_RADIUS_M = 20_000.0
#: airspeeds above this (m/s, the speed of sound at sea level) are refused
MAX_AIRSPEED_MPS = 340.0


def _positive(name: str, value, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InputError(f"{name} must be a finite number {'>=' if allow_zero else '>'} 0, got {value}")
    return v


@dataclass(frozen=True)
class VehicleModel:
    """The vehicle options and the planning radius derived from them (see the module rule).

    Build with :meth:`from_options`; ``turn_radius_m`` is the radius to plan with,
    ``min_turn_radius_m`` the tightest turn the vehicle can fly (no margin).
    """

    firmware: str
    radius_m: float | None = None          # explicit radius, used exactly
    airspeed_mps: float | None = None
    bank_deg: float | None = None
    wind_mps: float = 0.0
    l1_period_s: float | None = None
    l1_damping: float | None = None
    margin: float = 1.0
    #: compass degrees the wind blows from (true north); None: not known -- the radius rule
    #: plans for the worst direction, the flight model for the one given
    wind_from_deg: float | None = None
    #: the autopilot parameters known (:class:`uavmission.vehicle_params.ParamValue`, with their
    #: sources: options, the vehicle, a file, firmware defaults)
    params: tuple = ()
    #: factor on the planning radius set by the flight-model radius search of
    #: :func:`uavmission.pipeline.plan_mission` (1: none); never on ``min_turn_radius_m``
    widened: float = 1.0

    @classmethod
    def from_options(cls, firmware: str = "ardupilot", *, radius_m: float | None = None,
                     airspeed_mps: float | None = None, bank_deg: float | None = None,
                     wind_mps: float | None = 0.0, l1_period_s: float | None = None,
                     l1_damping: float | None = None, margin: float | None = None,
                     wind_from_deg: float | None = None, params=None) -> "VehicleModel":
        """Check the options and fill the firmware defaults (bank, L1, margin).

        ``params``: the aircraft's autopilot parameters (NAME -> :class:`ParamValue`, from
        :func:`uavmission.vehicle_params.read_param_file` / ``read_vehicle_params``); they fill
        the options not given (AIRSPEED_CRUISE, ROLL_LIMIT_DEG, NAVL1_PERIOD, NAVL1_DAMPING; PX4:
        FW_AIRSPD_TRIM, FW_R_LIM), the options win. ``wind_from_deg``: where the wind blows from
        (compass degrees; None: unknown).
        """
        from .vehicle_params import OPTION_OF, ParamValue, firmware_defaults, flight_params, merge

        prof = profile(firmware)
        given = dict(params or {})
        for pv in given.values():
            if not isinstance(pv, ParamValue):
                raise InputError(f"vehicle parameters must be ParamValue (uavmission.vehicle_params), got {pv!r}")
        flags = {"airspeed_mps": "--airspeed", "bank_deg": "--bank", "l1_period_s": "--l1-period",
                 "l1_damping": "--l1-damping"}
        opts = {"airspeed_mps": airspeed_mps, "bank_deg": bank_deg, "l1_period_s": l1_period_s,
                "l1_damping": l1_damping}
        chosen: dict[str, ParamValue] = {}
        for name in flight_params(prof.name):
            opt = OPTION_OF.get(name)
            if opt is not None and opts.get(opt) is not None:
                chosen[name] = ParamValue(name, float(opts[opt]), flags[opt])
            elif opt is not None and name in given and (radius_m is None or opt != "airspeed_mps"):
                # a given radius replaces only what the airspeed and bank would say about rho:
                # the bank limit and L1 terms still describe the aircraft (its flight model)
                opts[opt] = given[name].value
        airspeed_mps, bank_deg = opts["airspeed_mps"], opts["bank_deg"]
        l1_period_s, l1_damping = opts["l1_period_s"], opts["l1_damping"]
        if wind_from_deg is not None:
            try:
                wind_from_deg = float(wind_from_deg)
            except (TypeError, ValueError):
                raise InputError(f"wind direction must be a number of compass degrees, got {wind_from_deg!r}") from None
            if not math.isfinite(wind_from_deg):
                raise InputError(f"wind direction must be finite, got {wind_from_deg}")
            wind_from_deg %= 360.0
        known = merge(firmware_defaults(prof.name), given, chosen)
        if radius_m is not None:
            radius_m = _positive("turn radius", radius_m)
            if not MIN_TURN_RADIUS_M <= radius_m <= MAX_TURN_RADIUS_M:
                raise InputError(f"turn radius must be between {MIN_TURN_RADIUS_M:g} and "
                                 f"{MAX_TURN_RADIUS_M:g} m, got {radius_m:g}")
        if airspeed_mps is not None:
            airspeed_mps = _positive("airspeed", airspeed_mps)
            if airspeed_mps > MAX_AIRSPEED_MPS:
                raise InputError(f"airspeed must be at most {MAX_AIRSPEED_MPS:g} m/s, got {airspeed_mps:g}")
        if radius_m is None and airspeed_mps is None:
            raise InputError("give the turn radius (--radius M) or the airspeed (--airspeed M/S)")
        wind = _positive("wind", 0.0 if wind_mps is None else wind_mps, allow_zero=True)
        if airspeed_mps is not None and wind >= airspeed_mps:
            raise InputError(f"wind {wind:g} m/s is not below the airspeed {airspeed_mps:g} m/s: the aircraft "
                             f"cannot make headway into it")
        if bank_deg is None:
            bank = prof.bank_deg
        else:
            bank = _positive("bank angle", bank_deg)
            if bank >= 90:
                raise InputError(f"bank angle must be below 90 degrees, got {bank_deg}")
        period = prof.l1_period_s if l1_period_s is None else _positive("L1 period", l1_period_s)
        damping = prof.l1_damping if l1_damping is None else _positive("L1 damping", l1_damping)
        if l1_damping is not None and prof.l1_period_s is None and l1_period_s is None:
            period = PROFILES["ardupilot"].l1_period_s
        if l1_period_s is not None and damping is None:
            damping = PROFILES["ardupilot"].l1_damping
        m = prof.margin if margin is None else _positive("radius margin", margin)
        model = cls(firmware=prof.name, radius_m=radius_m, airspeed_mps=airspeed_mps, bank_deg=bank,
                    wind_mps=wind, l1_period_s=period, l1_damping=damping, margin=m,
                    wind_from_deg=wind_from_deg if wind else None,
                    params=tuple(known[k] for k in sorted(known)))
        if radius_m is None and not MIN_TURN_RADIUS_M <= model.turn_radius_m <= MAX_TURN_RADIUS_M:
            raise InputError(f"airspeed {airspeed_mps:g} m/s with bank {bank:g} deg gives a turn radius of "
                             f"{model.turn_radius_m:.4g} m, outside {MIN_TURN_RADIUS_M:g}..{MAX_TURN_RADIUS_M:g} m")
        return model

    @property
    def profile(self) -> FirmwareProfile:
        return PROFILES[self.firmware]

    def param(self, name: str) -> float | None:
        """An autopilot parameter's value: given (option, vehicle, file) or the firmware's
        default; None when neither is known."""
        for pv in self.params:
            if pv.name == name:
                return pv.value
        return None

    def param_sources(self) -> list:
        """The flight parameters as used (:class:`ParamValue`, with their sources): the options'
        values where given (``--bank`` ...), else the aircraft's, else the firmware's defaults."""
        from .vehicle_params import ParamValue, flight_params

        used = {"ROLL_LIMIT_DEG": self.bank_deg, "NAVL1_PERIOD": self.l1_period_s,
                "NAVL1_DAMPING": self.l1_damping, "AIRSPEED_CRUISE": self.airspeed_mps,
                "FW_R_LIM": self.bank_deg, "FW_AIRSPD_TRIM": self.airspeed_mps}
        known = {pv.name: pv for pv in self.params}
        out = []
        for name in flight_params(self.firmware):
            pv = known.get(name)
            value = used.get(name, pv.value if pv is not None else None)
            if value is None:
                continue
            if pv is None or not math.isclose(pv.value, value):
                src = "firmware profile" if pv is None else f"{pv.source}, overridden"
                pv = ParamValue(name, float(value), src)
            out.append(pv)
        return out

    @property
    def explicit(self) -> bool:
        return self.radius_m is not None

    @property
    def bank_radius_m(self) -> float | None:
        if self.airspeed_mps is None or self.bank_deg is None:
            return None
        return bank_turn_radius(self.airspeed_mps, self.bank_deg, self.wind_mps)

    @property
    def l1_distance_m(self) -> float | None:
        if self.airspeed_mps is None or self.l1_period_s is None or self.l1_damping is None:
            return None
        return l1_distance(self.airspeed_mps + self.wind_mps, self.l1_period_s, self.l1_damping)

    @property
    def l1_radius_m(self) -> float | None:
        """The L1 limit L1/(4 zeta^2) at the worst-case ground speed V + W (None: no L1)."""
        if self.airspeed_mps is None or self.l1_period_s is None or self.l1_damping is None:
            return None
        return l1_min_turn_radius(self.airspeed_mps + self.wind_mps, self.l1_period_s, self.l1_damping)

    @property
    def min_turn_radius_m(self) -> float:
        """The tightest turn the vehicle can fly (no margin); the explicit radius if given."""
        if self.explicit:
            return float(self.radius_m)
        return max(r for r in (self.bank_radius_m, self.l1_radius_m) if r is not None)

    @property
    def turn_radius_m(self) -> float:
        """The planning radius rho: explicit, or margin * max(bank radius, L1 limit), times
        ``widened`` (for ArduPilot rounded up to whole metres, the unit Plane stores radii in,
        except an explicit radius used as given)."""
        if self.explicit and self.widened == 1.0:
            return float(self.radius_m)
        rho = self.widened * (float(self.radius_m) if self.explicit else self.margin * self.min_turn_radius_m)
        if self.profile.whole_metre_radii:  # ArduPilot stores param2 / loiter radii in whole metres
            rho = float(math.ceil(rho - 1e-9))
        return rho

    @property
    def lookahead_m(self) -> float:
        """ArduPilot's path-waypoint param2: min(rho, L1 distance) in whole metres (1..255).

        param2 = rho flew the recorded rho = 80 m mission within 4.2 m (there rho ~ L1);
        a look-ahead beyond the L1 distance makes L1 cut inside the turns (the flights'
        recording notes: "too large cuts inside"), so larger radii keep param2 at L1. Without
        an airspeed (or for an autopilot without L1) it is rho.
        """
        rho = self.turn_radius_m
        l1 = self.l1_distance_m
        return lookahead_m(rho if l1 is None else min(rho, l1))

    @property
    def limiting(self) -> str:
        """Which term set the radius: "explicit", "bank" or "L1"."""
        if self.explicit:
            return "explicit"
        b, l1 = self.bank_radius_m, self.l1_radius_m
        return "L1" if l1 is not None and l1 > b else "bank"

    def summary(self) -> dict:
        """Plain numbers for reports and ``--json``."""
        return {"firmware": self.firmware, "turn_radius_m": self.turn_radius_m,
                "rule": self.limiting, "explicit_radius_m": self.radius_m,
                "airspeed_mps": self.airspeed_mps, "bank_deg": self.bank_deg,
                "wind_mps": self.wind_mps, "bank_radius_m": self.bank_radius_m,
                "l1_period_s": self.l1_period_s, "l1_damping": self.l1_damping,
                "l1_distance_m": self.l1_distance_m, "l1_radius_m": self.l1_radius_m,
                "lookahead_m": self.lookahead_m if self.profile.hint == "param2_lookahead" else None,
                "margin": None if self.explicit else self.margin, "wind_from_deg": self.wind_from_deg,
                "widened": self.widened,
                "parameters": [{"name": pv.name, "value": pv.value, "source": pv.source}
                               for pv in self.param_sources()]}


__all__ = ["G", "MIN_TURN_RADIUS_M", "MAX_TURN_RADIUS_M", "MAX_AIRSPEED_MPS", "bank_turn_radius", "l1_distance",
           "l1_min_turn_radius", "FirmwareProfile",
           "PROFILES", "profile", "VehicleModel", "lookahead_m"]
