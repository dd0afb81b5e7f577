"""Read and set vehicle parameters over MAVLink (PARAM_REQUEST_READ / PARAM_SET -> PARAM_VALUE).

Used where a mission needs a parameter before the autopilot arms with it
(:func:`uavmission.params.mission_needs`): ``upload`` and ``sitl run`` read it from the
vehicle and say so; ``--set-param NAME=VALUE`` sets it, confirmed by the PARAM_VALUE the
vehicle answers.

Encoding: ArduPilot sends every value as a float (an integer parameter cast to float);
PX4 sends an integer parameter's bytes in the float field (MAVLink's "bytewise"
encoding, MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE), and expects PARAM_SET so --
measured on PX4 SITL 02e73e3b6f with MIS_TKO_LAND_REQ (an INT32).
"""

from __future__ import annotations

import math
import struct
import time

from ..errors import InputError, LinkError
from ..mavlink import mavlink

C = mavlink
_INT_TYPES = {C.MAV_PARAM_TYPE_UINT8, C.MAV_PARAM_TYPE_INT8, C.MAV_PARAM_TYPE_UINT16, C.MAV_PARAM_TYPE_INT16,
              C.MAV_PARAM_TYPE_UINT32, C.MAV_PARAM_TYPE_INT32}
_INT_FORMAT = {C.MAV_PARAM_TYPE_UINT8: "<B", C.MAV_PARAM_TYPE_INT8: "<b", C.MAV_PARAM_TYPE_UINT16: "<H",
               C.MAV_PARAM_TYPE_INT16: "<h", C.MAV_PARAM_TYPE_UINT32: "<I", C.MAV_PARAM_TYPE_INT32: "<i"}


def _bytewise(link) -> bool:
    return getattr(link, "autopilot", None) == C.MAV_AUTOPILOT_PX4


def _decode(value: float, ptype: int, bytewise: bool) -> float:
    if bytewise and ptype in _INT_TYPES:
        raw = struct.pack("<f", value)
        size = struct.calcsize(_INT_FORMAT[ptype])
        return float(struct.unpack(_INT_FORMAT[ptype], raw[:size])[0])
    return float(value)


def _encode(value: float, ptype: int, bytewise: bool) -> float:
    if bytewise and ptype in _INT_TYPES:
        fmt = _INT_FORMAT[ptype]
        raw = struct.pack(fmt, int(round(value))).ljust(4, b"\0")
        return struct.unpack("<f", raw)[0]
    return float(value)


def _name(msg) -> str:
    pid = msg.param_id
    return (pid.decode("ascii", "replace") if isinstance(pid, bytes) else str(pid)).rstrip("\0")


def _wait_value(link, ts: int, name: str, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        msg = link.recv(min(left, 0.2))
        if (msg is not None and msg.get_type() == "PARAM_VALUE" and msg.get_srcSystem() == ts
                and _name(msg) == name):
            return msg


#: how often a parameter request is sent again while no PARAM_VALUE has answered it (s): an
#: answer is lost with the datagram carrying it, and on a busy link that is common -- PX4 SITL at
#: speed-up 10 streams about 5000 messages/s to its ground station, of which this Python reader
#: took 1340/s and the socket dropped the rest (measured 2026-12-24) -- so a request is repeated
#: often within the timeout rather than waited on; a late answer still counts
RESEND_S = 0.5


def _ask(link, ts: int, name: str, send, timeout_s: float):
    """``send()`` every RESEND_S until a PARAM_VALUE of ``name`` comes (the message) or
    ``timeout_s`` is over (None)."""
    deadline = time.monotonic() + timeout_s
    while True:
        send()
        msg = _wait_value(link, ts, name, min(RESEND_S, max(deadline - time.monotonic(), 0.0)))
        if msg is not None or time.monotonic() >= deadline:
            return msg


def _read(link, ts: int, tc: int, name: str, timeout_s: float):
    """The PARAM_VALUE answering a PARAM_REQUEST_READ of ``name`` (None: none in ``timeout_s``)."""
    return _ask(link, ts, name, lambda: link.send(C.MAVLink_param_request_read_message(
        ts, tc, name.encode("ascii"), -1)), timeout_s)


def read_param(link, ts: int, tc: int, name: str, *, timeout_s: float = 6.0) -> float | None:
    """The vehicle's value of ``name`` (None: it has no such parameter, or never answered in
    ``timeout_s``)."""
    msg = _read(link, ts, tc, name, timeout_s)
    return None if msg is None else _decode(msg.param_value, int(msg.param_type), _bytewise(link))


def set_param(link, ts: int, tc: int, name: str, value: float, *, timeout_s: float = 6.0) -> float:
    """Set ``name`` to ``value``; returns the value the vehicle confirms. LinkError when the vehicle
    has no such parameter or does not take the value (within ``timeout_s`` for each: its type,
    then the value)."""
    if not math.isfinite(value):
        raise InputError(f"--set-param {name}: {value} is not a finite number")
    # its type first: PX4 wants integers in their own encoding
    msg = _read(link, ts, tc, name, timeout_s)
    if msg is None:
        raise LinkError(f"the vehicle has no parameter {name} (no PARAM_VALUE answered PARAM_REQUEST_READ)")
    ptype = int(msg.param_type)
    bytewise = _bytewise(link)
    got = None
    deadline = time.monotonic() + timeout_s
    for _ in range(3):       # an answer with another value: the vehicle did not take it, asked 3 times
        msg = _ask(link, ts, name, lambda: link.send(C.MAVLink_param_set_message(
            ts, tc, name.encode("ascii"), _encode(value, ptype, bytewise), ptype)),
            max(deadline - time.monotonic(), 0.0))
        if msg is None:
            break
        got = _decode(msg.param_value, int(msg.param_type), bytewise)
        if math.isclose(got, value, rel_tol=1e-6, abs_tol=1e-6):
            return got
    raise LinkError(f"the vehicle did not take {name} = {value:g}"
                    + (f" (it answers {got:g})" if got is not None else " (no PARAM_VALUE answered PARAM_SET)"))


def parse_assignments(texts) -> dict[str, float]:
    """``["NAME=VALUE", ...]`` (the ``--set-param`` flags) -> {NAME: value}; InputError on a bad one."""
    out: dict[str, float] = {}
    for text in texts or ():
        name, sep, value = str(text).partition("=")
        name = name.strip()
        try:
            v = float(value)
        except ValueError:
            sep = ""
        if not sep or not name or not name.replace("_", "").isalnum() or len(name) > 16 or not math.isfinite(v):
            raise InputError(f"--set-param {text!r}: expected NAME=VALUE with a parameter name (up to 16 "
                             f"letters, digits, _) and a finite number")
        out[name] = v
    return out


def check_mission_params(link, ts: int, tc: int, mission, set_params: dict[str, float] | None = None,
                         progress=None) -> list[str]:
    """Set ``set_params`` on the vehicle, then read the parameters ``mission`` needs to be armed
    (:func:`uavmission.params.mission_needs`); the problems found, as sentences (empty: none)."""
    from ..params import mission_needs

    say = progress or (lambda text: None)
    for name, value in (set_params or {}).items():
        got = set_param(link, ts, tc, name, value)
        say(f"set {name} = {got:g} on the vehicle")
    problems = []
    for need in mission_needs(mission):
        value = read_param(link, ts, tc, need.name)
        if value is None:
            problems.append(f"could not read {need.name} from the vehicle; {need.sentence()}")
        elif not need.ok(value):
            problems.append(f"{need.name} is {value:g} on the vehicle; {need.sentence()}")
    return problems


__all__ = ["read_param", "set_param", "parse_assignments", "check_mission_params"]
