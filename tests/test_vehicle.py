"""Vehicle model: turn-radius formulas against hand-computed values and the radius rule."""

from __future__ import annotations

import math

import pytest

from uavmission.errors import InputError
from uavmission.vehicle import (PROFILES, VehicleModel, bank_turn_radius, l1_distance, l1_min_turn_radius,
                                lookahead_m, profile)


def test_bank_radius_hand_values():
    # 22^2 / (9.80665 * tan 65 deg) = 484 / (9.80665 * 2.1445069) = 23.0143 m
    assert bank_turn_radius(22.0, 65.0) == pytest.approx(23.0143, abs=1e-3)
    # tan 45 = 1: 22^2 / 9.80665 = 49.3542 m
    assert bank_turn_radius(22.0, 45.0) == pytest.approx(49.3542, abs=1e-3)
    # wind adds to the ground speed: (22 + 5)^2 / 9.80665 = 74.3373 m
    assert bank_turn_radius(22.0, 45.0, 5.0) == pytest.approx(74.3373, abs=1e-3)


def test_l1_limit_hand_values_and_saturation():
    # L1 = zeta P V / pi = 0.75 * 15 * 22 / pi = 78.7817 m (flights README: "about 79 m")
    assert l1_distance(22.0, 15.0, 0.75) == pytest.approx(78.7817, abs=1e-3)
    # R_min = L1 / (4 zeta^2) = 78.7817 / 2.25 = 35.0141 m
    r = l1_min_turn_radius(22.0, 15.0, 0.75)
    assert r == pytest.approx(35.0141, abs=1e-3)
    # the L1 law's saturated demand K V^2 / L1 (K = 4 zeta^2, sin Nu = 1) flies exactly that circle
    k = 4 * 0.75 ** 2
    a_max = k * 22.0 ** 2 / 78.78169
    assert 22.0 ** 2 / a_max == pytest.approx(r, rel=1e-5)


def test_ardupilot_defaults_from_airspeed_alone():
    v = VehicleModel.from_options("ardupilot", airspeed_mps=22.0)
    assert (v.bank_deg, v.l1_period_s, v.l1_damping) == (45.0, 17.0, 0.75)
    # bank radius 49.3542 dominates the L1 limit 0.75*17*22/pi/2.25 = 89.2859/2.25 = 39.6826; margin 2.25
    assert v.l1_radius_m == pytest.approx(39.6826, abs=1e-3)
    assert v.limiting == "bank"
    # 2.25 * 49.3542 = 111.047, rounded up to whole metres (Plane stores param2/loiter radii so)
    assert v.turn_radius_m == 112.0


def test_recorded_sitl_parameters_give_the_flown_radius():
    # parameters in force in the recorded flights: ROLL_LIMIT_DEG 65, NAVL1_PERIOD 15, DAMPING 0.75
    v = VehicleModel.from_options("ardupilot", airspeed_mps=22.0, bank_deg=65.0, l1_period_s=15.0,
                                  l1_damping=0.75)
    assert v.limiting == "L1"
    # margin 2.25 on the L1 limit puts rho at the L1 distance 78.78, rounded up: 79 m, next to the
    # 80 m plan that flew within 4.2 m
    assert v.turn_radius_m == 79.0
    assert v.min_turn_radius_m == pytest.approx(35.0141, abs=1e-3)


def test_explicit_radius_is_exact_everywhere():
    for fw in PROFILES:
        v = VehicleModel.from_options(fw, radius_m=37.5, airspeed_mps=22.0)
        assert v.turn_radius_m == 37.5 and v.explicit and v.limiting == "explicit"


def test_px4_and_generic_use_bank_only():
    v = VehicleModel.from_options("px4", airspeed_mps=20.0)
    assert v.bank_deg == 50.0
    assert v.l1_radius_m is None
    assert v.turn_radius_m == pytest.approx(1.2 * 400 / (9.80665 * math.tan(math.radians(50))), rel=1e-9)
    g = VehicleModel.from_options("generic", airspeed_mps=20.0, bank_deg=30.0)
    assert g.turn_radius_m == pytest.approx(1.2 * 400 / (9.80665 * math.tan(math.radians(30))), rel=1e-9)


@pytest.mark.parametrize("kwargs, words", [
    (dict(radius_m=0.0), "turn radius"), (dict(radius_m=-5.0), "turn radius"),
    (dict(radius_m=float("nan")), "turn radius"), (dict(radius_m=float("inf")), "turn radius"),
    (dict(airspeed_mps=0.0), "airspeed"), (dict(airspeed_mps=22.0, bank_deg=90.0), "below 90"),
    (dict(airspeed_mps=22.0, bank_deg=0.0), "bank"), (dict(airspeed_mps=22.0, wind_mps=-1.0), "wind"),
    (dict(airspeed_mps=22.0, l1_damping=0.0), "L1 damping"), (dict(), "--radius"),
])
def test_bad_vehicle_options(kwargs, words):
    with pytest.raises(InputError, match=words):
        VehicleModel.from_options("ardupilot", **kwargs)


def test_unknown_firmware():
    with pytest.raises(InputError, match="unknown firmware"):
        profile("betaflight")


def test_hint_placement_per_firmware():
    # generic: path waypoints are passed through (param3 is a pass radius: 0 = through)
    assert PROFILES["generic"].waypoint_params(-80.0, 80.0) == (0.0, 0.0, 0.0, 0.0)
    # px4: param2 acceptance radius
    assert PROFILES["px4"].waypoint_params(80.0, 80.0) == (0.0, 80.0, 0.0, 0.0)
    # ardupilot: param3 = 0 (Plane reads it as pass-by), param2 = rho in whole metres
    assert PROFILES["ardupilot"].waypoint_params(80.0, 78.78) == (0.0, 79.0, 0.0, 0.0)
    # Plane packs param2 into 0..255 whole metres (recorded: 300 -> 255)
    assert lookahead_m(300.0) == 255.0 and lookahead_m(0.2) == 1.0
    # off-path items (the lead-in) get the firmware's defaults
    assert PROFILES["ardupilot"].waypoint_params(0.0, 80.0, on_path=False) == (0.0, 0.0, 0.0, 0.0)
    assert PROFILES["ardupilot"].loiter_radius(78.6, clockwise=False) == -79.0
    assert PROFILES["generic"].loiter_radius(78.6, clockwise=True) == 78.6


def test_ardupilot_lookahead_is_min_of_rho_and_l1():
    # recorded SITL parameters: rho 79, L1 78.78 -> 79 (the flown param2 = rho regime)
    v = VehicleModel.from_options("ardupilot", airspeed_mps=22.0, bank_deg=65.0, l1_period_s=15.0)
    assert v.lookahead_m == 79.0
    # stock ArduPlane: rho 112 > L1 = 0.75*17*22/pi = 89.29 -> 89
    assert VehicleModel.from_options("ardupilot", airspeed_mps=22.0).lookahead_m == 89.0
    # no airspeed: no L1 distance known -> rho
    assert VehicleModel.from_options("ardupilot", radius_m=150.0).lookahead_m == 150.0
    # an explicit radius below L1 keeps rho
    assert VehicleModel.from_options("ardupilot", radius_m=60.0, airspeed_mps=22.0).lookahead_m == 60.0


def test_explicit_radius_keeps_the_aircraft_parameters():
    # a given radius replaces what airspeed and bank say about rho only: the bank limit and the
    # L1 terms of the parameter file still describe the aircraft (its flight model, the look-ahead)
    from uavmission.vehicle_params import ParamValue

    params = {n: ParamValue(n, v, "test.parm") for n, v in
              (("ROLL_LIMIT_DEG", 65.0), ("NAVL1_PERIOD", 15.0), ("NAVL1_DAMPING", 0.8), ("AIRSPEED_CRUISE", 22.0))}
    v = VehicleModel.from_options("ardupilot", radius_m=80.0, airspeed_mps=22.0, params=params)
    assert (v.turn_radius_m, v.bank_deg, v.l1_period_s, v.l1_damping) == (80.0, 65.0, 15.0, 0.8)
    # L1 = damping * period * V / pi = 0.8 * 15 * 22 / pi = 84.03 > rho: the look-ahead stays rho
    assert v.lookahead_m == 80.0
    # the airspeed is not taken from the file when the radius is given (no speed change written)
    assert VehicleModel.from_options("ardupilot", radius_m=80.0, params=params).airspeed_mps is None
    # the options still win over the file
    w = VehicleModel.from_options("ardupilot", radius_m=80.0, bank_deg=40.0, l1_period_s=18.0, params=params)
    assert (w.bank_deg, w.l1_period_s) == (40.0, 18.0)
