"""The one place pymavlink is imported: MAVLink 2, ardupilotmega dialect.

pymavlink speaks MAVLink 1 unless ``MAVLINK20=1`` is set before its first
import, so every module takes MAVLink definitions from here.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")
os.environ.setdefault("MAVLINK_DIALECT", "ardupilotmega")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

#: ``mavlink.enums`` by name, e.g. ``ENUMS["MAV_CMD"][16].name``.
ENUMS = mavlink.enums


def command_name(command: int) -> str:
    """``MAV_CMD_NAV_WAYPOINT`` for 16; ``MAV_CMD_<n>`` for an unknown number."""
    entry = ENUMS["MAV_CMD"].get(int(command))
    return entry.name if entry is not None and not entry.name.endswith("ENUM_END") else f"MAV_CMD_{int(command)}"


def frame_name(frame: int) -> str:
    entry = ENUMS["MAV_FRAME"].get(int(frame))
    return entry.name if entry is not None and not entry.name.endswith("ENUM_END") else f"MAV_FRAME_{int(frame)}"


__all__ = ["mavutil", "mavlink", "ENUMS", "command_name", "frame_name"]
