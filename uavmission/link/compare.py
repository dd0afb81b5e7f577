"""Compare the items sent with the items read back, tolerating documented rewriting.

Rules (each one observed on a real ArduPlane SITL, see
``tests/fixtures/link/README.md``; anything else is a difference):

* every firmware: NaN is read back as 0 (autopilots store numbers, not NaN);
  ``current`` is vehicle state and is not compared; the ``*_INT`` frames and
  their float twins are the same frame (GLOBAL_INT 5 = GLOBAL 0,
  GLOBAL_RELATIVE_ALT_INT 6 = GLOBAL_RELATIVE_ALT 3, GLOBAL_TERRAIN_ALT_INT
  11 = GLOBAL_TERRAIN_ALT 10) -- ArduPlane answers frame 3 even in
  MISSION_ITEM_INT; floats agree to float32 precision, altitude to 1 cm
  (ArduPilot stores centimetres); lat/lon (1e-7 deg integers) exactly, or to
  float32 precision when the vehicle answered with legacy MISSION_ITEM.
* ``firmware="ardupilot"``, mission list: item 0 is the vehicle's own home, so
  it is not compared; a command without a position (DO_/CONDITION_, command
  number above MAV_CMD_NAV_LAST) may come back in frame 0, 2 or 3;
  NAV_WAYPOINT param1 (hold) may come back 0, and param2 (acceptance radius)
  and param3 (pass radius) come back truncated to whole metres and clamped to
  0..255 (ArduPlane packs them into a byte each: 15.6 -> 15, 300 -> 255,
  -20 -> 255).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..mavlink import command_name, mavlink
from ..mission import MISSION, MissionItem

_FRAME_CLASS = {
    mavlink.MAV_FRAME_GLOBAL_INT: mavlink.MAV_FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}
_NO_POSITION_FRAMES = {mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_MISSION, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT}


def _f32(v: float) -> float:
    return float(np.float32(v))


def _nan0(v: float) -> float:
    return 0.0 if v is None or not math.isfinite(v) else float(v)


def _close(a: float, b: float, abs_tol: float = 0.0) -> bool:
    a, b = _nan0(a), _nan0(b)
    a32, b32 = _f32(a), _f32(b)
    if a32 == b32:
        return True
    return math.isclose(a32, b32, rel_tol=2e-7, abs_tol=max(abs_tol, 1e-6))


def _ardupilot_byte(v: float) -> set[float]:
    """What ArduPlane may answer for a NAV_WAYPOINT acceptance/pass radius ``v``."""
    v = _nan0(v)
    if v < 0:
        return {255.0, 0.0, float(min(255, int(-v)))}
    return {float(min(255, int(v)))}


def _frame(f: int) -> int:
    return _FRAME_CLASS.get(int(f), int(f))


def compare_item(sent: MissionItem, got: MissionItem, firmware: str = "generic",
                 legacy_float: bool = False) -> list[str]:
    """Differences between one sent item and its read-back copy, as short phrases."""
    out: list[str] = []
    ardu = firmware == "ardupilot"
    where = f"item {sent.seq} ({command_name(sent.command)})"
    if int(sent.command) != int(got.command):
        return [f"{where}: command {command_name(got.command)} on the vehicle"]
    no_position = ardu and int(sent.command) > mavlink.MAV_CMD_NAV_LAST
    fs, fg = _frame(sent.frame), _frame(got.frame)
    if fs != fg and not (no_position and fs in _NO_POSITION_FRAMES and fg in _NO_POSITION_FRAMES):
        out.append(f"{where}: frame {got.frame} on the vehicle, sent {sent.frame}")
    if int(sent.autocontinue) != int(got.autocontinue):
        out.append(f"{where}: autocontinue {got.autocontinue}, sent {sent.autocontinue}")
    is_wp = ardu and int(sent.command) == mavlink.MAV_CMD_NAV_WAYPOINT
    for i, (ps, pg) in enumerate(zip(sent.params, got.params), start=1):
        if is_wp and i == 1 and _nan0(pg) == 0.0:
            continue
        if is_wp and i in (2, 3):
            if _nan0(pg) in _ardupilot_byte(ps):
                continue
        elif _close(ps, pg):
            continue
        out.append(f"{where}: param{i} {pg:g} on the vehicle, sent {ps:g}")
    xy_tol = 0
    if legacy_float:  # float32 degrees: half an ulp at this latitude/longitude, in 1e-7 deg
        xy_tol = max(2, int(math.ceil(abs(np.spacing(np.float32(abs(sent.x) / 1e7 + 1e-9))) * 1e7)),
                     int(math.ceil(abs(np.spacing(np.float32(abs(sent.y) / 1e7 + 1e-9))) * 1e7)))
    if abs(int(sent.x) - int(got.x)) > xy_tol or abs(int(sent.y) - int(got.y)) > xy_tol:
        out.append(f"{where}: position {got.x / 1e7:.7f}, {got.y / 1e7:.7f} on the vehicle, "
                   f"sent {sent.x / 1e7:.7f}, {sent.y / 1e7:.7f}")
    if not _close(sent.z, got.z, abs_tol=0.011 if ardu else 0.0):
        out.append(f"{where}: altitude {got.z:g} m on the vehicle, sent {sent.z:g} m")
    return out


def compare_items(sent: Sequence[MissionItem], got: Sequence[MissionItem], firmware: str = "generic",
                  mission_type: int = MISSION, legacy_float: bool = False) -> list[str]:
    """All differences between two item lists (empty list: they match)."""
    if len(sent) != len(got):
        return [f"{len(got)} items on the vehicle, sent {len(sent)}"]
    out: list[str] = []
    skip_home = firmware == "ardupilot" and mission_type == MISSION
    for i, (s, g) in enumerate(zip(sent, got)):
        if i == 0 and skip_home:
            continue
        out.extend(compare_item(s, g, firmware, legacy_float))
    return out
