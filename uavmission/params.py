"""Autopilot parameter files matching a planned mission (``uavmission plan --params FILE``).

* ArduPilot: ``NAME,VALUE`` lines (Mission Planner ``.param``; MAVProxy's
  ``param load`` reads it too): ROLL_LIMIT_DEG (the bank used), NAVL1_PERIOD,
  NAVL1_DAMPING, WP_LOITER_RAD (rho, whole metres), AIRSPEED_CRUISE.
* PX4: QGroundControl's tab-separated parameter file (``vehicle-id component-id
  name value type``): FW_R_LIM, NAV_LOITER_RAD, FW_AIRSPD_TRIM.

Only parameters the plan depends on are written; with an explicit ``--radius``
the bank/L1 values are not (the plan did not derive from them).
"""

from __future__ import annotations

from .errors import InputError
from .mavlink import mavlink


def parameter_values(planned) -> dict[str, float]:
    """Parameter name -> value for the planned mission's firmware."""
    v = planned.vehicle
    names = v.profile.params
    if not names:
        raise InputError(f"no autopilot parameters are defined for firmware {v.firmware!r}")
    rho = planned.rho
    out: dict[str, float] = {}
    if not v.explicit:
        out[names["bank"]] = float(v.bank_deg)
        if "l1_period" in names and v.l1_period_s is not None:
            out[names["l1_period"]] = float(v.l1_period_s)
            out[names["l1_damping"]] = float(v.l1_damping)
    out[names["loiter_radius"]] = float(round(rho)) if v.profile.whole_metre_radii else float(rho)
    if v.airspeed_mps is not None:
        out[names["airspeed"]] = float(v.airspeed_mps)
    return out


def _num(x: float) -> str:
    return f"{x:.6f}".rstrip("0").rstrip(".") if x != int(x) else str(int(x))


def params_text(planned) -> str:
    """The parameter file's text for the planned mission's firmware."""
    values = parameter_values(planned)
    fw = planned.vehicle.firmware
    rho = planned.rho
    if fw == "ardupilot":
        head = [f"# ArduPlane parameters for {planned.targets.source}: planned with turn radius {rho:.1f} m",
                "# load with Mission Planner (Config > Full Parameter List > Load) or MAVProxy 'param load'"]
        return "\n".join(head + [f"{k},{_num(val)}" for k, val in values.items()]) + "\n"
    if fw == "px4":
        real32 = mavlink.MAV_PARAM_TYPE_REAL32
        head = [f"# Onboard parameters for Vehicle 1 (planned with turn radius {rho:.1f} m)", "#",
                "# Vehicle-Id Component-Id Name Value Type"]
        return "\n".join(head + [f"1\t1\t{k}\t{val:.6f}\t{real32}" for k, val in values.items()]) + "\n"
    raise InputError(f"no autopilot parameter file format for firmware {fw!r}")


__all__ = ["parameter_values", "params_text"]
