"""The numbers the flight model flies with: the autopilot's guidance parameters, the wind,
and the airframe's response (:class:`FlightModel`).

Guidance parameters are ArduPlane's own (ROLL_LIMIT_DEG, NAVL1_PERIOD, NAVL1_DAMPING,
NAVL1_XTRACK_I, WP_RADIUS, WP_LOITER_RAD, AIRSPEED_CRUISE) and come from the
:class:`uavmission.vehicle.VehicleModel` -- its options, a parameter file or the vehicle
(:mod:`uavmission.vehicle_params`).

The airframe response (:class:`Airframe`) is what the aircraft does with a roll demand.
Its defaults were measured on ArduPlane SITL's ``plane`` model (ArduPilot commit
90700977c5, plane.parm: RLL2SRV_TCONST 0.25, RLL2SRV_RMAX 90) from the SITL's own
dataflash log of a flight (ATT.DesRoll -> SIM.Roll, SIM2 velocities; docs/flight.md):

* roll: rate demand ``(phi_d - phi) / 0.15 s`` within +-110 deg/s, the roll rate following
  with a 0.22 s lag (0.45 deg rms over a 180 s flight);
* turn: the course turns at ``k g tan(phi) / V`` -- a quarter less than a coordinated
  turn; measured 0.74-0.76 in steady loiters of 70-220 m radius at 19-47 deg of bank, and
  fitted as k = 0.76 from 45 deg of bank up, 0.05 less per unit of (1 - tan phi) below it
  (0.744 at 34 deg): with a constant 0.76 the 30 calm and windy ``bench flight`` missions of
  2026-12-24 flew every steady arc 0.8 m wider than predicted at the 34 deg of ArduPlane's
  stock parameters, and 0.0-0.3 m at the 42-45 deg of plane.parm (docs/flight.md);
* speed: the true airspeed flown is 1.027 x AIRSPEED_CRUISE x EAS2TAS (SITL's airspeed
  sensor reads 2.7 % low: 23.25 m/s flown for 22 m/s at 588 m AMSL).

A real aircraft has its own constants; they are plain fields, so a user can fit them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from . import kernel as K

#: ISA sea-level temperature (K), lapse rate (K/m), gas constant for air, g (the values
#: ArduPilot's AP_Baro uses for EAS2TAS)
_T0, _LAPSE, _R_AIR, _G = 288.15, 0.0065, 287.26, 9.80665


def eas2tas(altitude_amsl_m: float) -> float:
    """True / equivalent airspeed in the ISA atmosphere at ``altitude_amsl_m`` (ArduPilot's
    EAS2TAS: sqrt(rho0 / rho); 1.0289 at 588 m, what ArduPlane SITL logged as CTUN.E2T)."""
    h = max(-500.0, min(float(altitude_amsl_m), 11000.0))
    t = _T0 - _LAPSE * h
    ratio = (t / _T0) ** (_G / (_R_AIR * _LAPSE) - 1.0)      # rho / rho0
    return 1.0 / math.sqrt(ratio)


@dataclass(frozen=True)
class Airframe:
    """How the aircraft answers a roll demand (defaults: ArduPlane SITL's plane model)."""

    tau_att_s: float = 0.15        #: roll angle error -> rate demand time constant
    tau_rate_s: float = 0.22       #: roll-rate response lag
    rate_max_dps: float = 110.0    #: roll-rate limit
    k_turn: float = 0.76           #: course rate / (g tan(phi) / V) in a steady turn at 45 deg of bank
    k_turn_steep: float = 0.0      #: extra per unit of tan(phi) beyond 45 deg of bank
    k_turn_shallow: float = 0.05   #: k_turn less this per unit of (1 - tan(phi)) below 45 deg of bank
    turn_wn: float = 0.0           #: rad/s; > 0: second-order course-rate response
    turn_zeta: float = 0.26
    turn_tz_s: float = 0.31
    speed_scale: float = 1.027     #: true airspeed flown / (AIRSPEED_CRUISE x EAS2TAS)


#: after NAV_TAKEOFF ArduPlane climbs straight on the launch heading; SITL levelled off at 60 m
#: 194-212 m from home after a 15 deg take-off: a climb gradient of 1.13 tan(pitch)
TAKEOFF_GRADIENT_FACTOR = 1.13


@dataclass(frozen=True)
class FlightModel:
    """Everything the flight model needs (metres, seconds, degrees where the name says).

    ``airspeed_mps`` is the commanded airspeed (EAS, AIRSPEED_CRUISE or the mission's
    DO_CHANGE_SPEED), ``altitude_amsl_m`` sets EAS2TAS; ``wind_mps`` / ``wind_from_deg`` the
    steady wind (compass degrees it blows from, true north).
    """

    airspeed_mps: float
    roll_limit_deg: float = 45.0
    l1_period_s: float = 17.0
    l1_damping: float = 0.75
    xtrack_i: float = 0.02
    wp_radius_m: float = 90.0
    loiter_radius_m: float = 60.0
    altitude_amsl_m: float = 100.0
    wind_mps: float = 0.0
    wind_from_deg: float = 0.0
    airframe: Airframe = field(default_factory=Airframe)
    nav_hz: float = 10.0
    dt_s: float = 0.01
    sample_dt_s: float = 0.04
    nav_phase_s: float = 0.0

    def __post_init__(self):
        for name in ("airspeed_mps", "roll_limit_deg", "l1_period_s", "l1_damping", "nav_hz", "dt_s",
                     "sample_dt_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"flight model: {name} must be a finite number > 0, got {v}")
        if not 0 < self.roll_limit_deg < 90:
            raise InputError(f"flight model: roll limit must be between 0 and 90 degrees, got {self.roll_limit_deg}")
        if not (math.isfinite(self.wind_mps) and 0 <= self.wind_mps < self.true_airspeed_mps):
            raise InputError(f"flight model: wind {self.wind_mps:g} m/s must be >= 0 and below the true airspeed "
                             f"{self.true_airspeed_mps:.1f} m/s")

    @property
    def eas2tas(self) -> float:
        return eas2tas(self.altitude_amsl_m)

    @property
    def true_airspeed_mps(self) -> float:
        return self.airspeed_mps * self.eas2tas * self.airframe.speed_scale

    def wind_ne(self) -> tuple[float, float]:
        """The air's velocity over the ground (m/s north, east): from ``wind_from_deg``."""
        to = math.radians(self.wind_from_deg + 180.0)
        return self.wind_mps * math.cos(to), self.wind_mps * math.sin(to)

    def with_wind(self, speed_mps: float, from_deg: float) -> "FlightModel":
        return replace(self, wind_mps=float(speed_mps), wind_from_deg=float(from_deg))

    def cfg(self) -> np.ndarray:
        """The kernel's configuration array."""
        a = self.airframe
        c = np.zeros(K.N_CFG)
        wn, we = self.wind_ne()
        c[K.C_TAS] = self.true_airspeed_mps
        c[K.C_ROLL_LIMIT] = math.radians(self.roll_limit_deg)
        c[K.C_PERIOD] = self.l1_period_s
        c[K.C_DAMPING] = self.l1_damping
        c[K.C_XTRACK_I] = self.xtrack_i
        c[K.C_WP_RADIUS] = self.wp_radius_m
        c[K.C_EAS2TAS] = self.eas2tas
        c[K.C_TAU_ATT] = a.tau_att_s
        c[K.C_TAU_RATE] = a.tau_rate_s
        c[K.C_RATE_MAX] = math.radians(a.rate_max_dps)
        c[K.C_K_TURN] = a.k_turn
        c[K.C_K_TURN3] = a.k_turn_steep
        c[K.C_K_TURN_SHALLOW] = a.k_turn_shallow
        c[K.C_TURN_WN] = a.turn_wn
        c[K.C_TURN_ZETA] = a.turn_zeta
        c[K.C_TURN_TZ] = a.turn_tz_s
        c[K.C_NAV_DT] = 1.0 / self.nav_hz
        c[K.C_DT] = self.dt_s
        c[K.C_SAMPLE_DT] = self.sample_dt_s
        c[K.C_LOITER_RAD] = self.loiter_radius_m
        c[K.C_WIND_N] = wn
        c[K.C_WIND_E] = we
        c[K.C_NAV_PHASE] = self.nav_phase_s
        return c

    @classmethod
    def from_vehicle(cls, vehicle, *, altitude_amsl_m: float = 100.0, airspeed_mps: float | None = None,
                     wind_mps: float | None = None, wind_from_deg: float | None = None,
                     airframe: Airframe | None = None) -> "FlightModel":
        """The model of an ArduPlane :class:`uavmission.vehicle.VehicleModel` (its airspeed,
        bank limit, L1 terms, wind, and the autopilot parameters it carries)."""
        speed = airspeed_mps if airspeed_mps is not None else vehicle.airspeed_mps
        if speed is None:
            speed = vehicle.param("AIRSPEED_CRUISE")
        if speed is None:
            raise InputError("the flight prediction needs the airspeed: give --airspeed, AIRSPEED_CRUISE in "
                             "--vehicle-params, or a mission with DO_CHANGE_SPEED")
        period = vehicle.l1_period_s if vehicle.l1_period_s is not None else vehicle.param("NAVL1_PERIOD")
        damping = vehicle.l1_damping if vehicle.l1_damping is not None else vehicle.param("NAVL1_DAMPING")
        w = vehicle.wind_mps if wind_mps is None else wind_mps
        wf = vehicle.wind_from_deg if wind_from_deg is None else wind_from_deg
        return cls(airspeed_mps=float(speed), roll_limit_deg=float(vehicle.bank_deg),
                   l1_period_s=float(period), l1_damping=float(damping),
                   xtrack_i=float(vehicle.param("NAVL1_XTRACK_I")), wp_radius_m=float(vehicle.param("WP_RADIUS")),
                   loiter_radius_m=float(vehicle.param("WP_LOITER_RAD")), altitude_amsl_m=float(altitude_amsl_m),
                   wind_mps=float(w or 0.0), wind_from_deg=float(wf or 0.0),
                   airframe=airframe or Airframe())


__all__ = ["Airframe", "FlightModel", "eas2tas", "TAKEOFF_GRADIENT_FACTOR"]
