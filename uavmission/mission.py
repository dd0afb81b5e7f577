"""Mission: the list of MAVLink mission items that every writer and the link share.

Conventions (kept everywhere):

* ``Mission.items`` is exactly what goes on the wire as MISSION_ITEM_INT, seq
  0..N-1. For ``firmware="ardupilot"`` item 0 is the home position (ArduPilot
  expects home at 0 and replaces it with its own); for ``px4``/``generic`` item 0
  is the first real item.
* ``Mission.home`` is the planned home (lat/lon degrees, alt metres AMSL) kept
  apart as well, for QGC's ``plannedHomePosition``.
* ``fence`` and ``rally`` are the MAV_MISSION_TYPE_FENCE / _RALLY item lists
  (their own seq 0..), as uploaded.
* x/y are latitude/longitude × 1e7 as int32 for global frames (MISSION_ITEM_INT),
  z is metres in the item's frame.

All MAVLink numbers come from pymavlink's definitions (``uavmission.mavlink``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from .mavlink import mavlink

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY

FIRMWARES = ("ardupilot", "px4", "generic")


@dataclass(frozen=True)
class MissionItem:
    """One MISSION_ITEM_INT, field for field (lat/lon as 1e7-scaled ints in x/y)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = MISSION

    @property
    def lat_deg(self) -> float:
        return self.x / 1e7

    @property
    def lon_deg(self) -> float:
        return self.y / 1e7

    @property
    def params(self) -> tuple[float, float, float, float]:
        return (self.param1, self.param2, self.param3, self.param4)

    @classmethod
    def at(cls, seq: int, command: int, lat_deg: float, lon_deg: float, alt_m: float,
           frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, params=(0.0, 0.0, 0.0, 0.0),
           mission_type: int = MISSION, current: int = 0, autocontinue: int = 1) -> "MissionItem":
        """Build an item from degrees; lat/lon are rounded to the 1e-7° wire resolution."""
        return cls(seq=seq, frame=frame, command=command, current=current, autocontinue=autocontinue,
                   param1=float(params[0]), param2=float(params[1]), param3=float(params[2]),
                   param4=float(params[3]), x=degrees_to_int(lat_deg), y=degrees_to_int(lon_deg),
                   z=float(alt_m), mission_type=mission_type)

    def to_message(self, target_system: int = 1, target_component: int = 1):
        """This item as a pymavlink MISSION_ITEM_INT message."""
        return mavlink.MAVLink_mission_item_int_message(
            target_system, target_component, self.seq, self.frame, self.command, self.current,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4,
            self.x, self.y, self.z, self.mission_type)

    @classmethod
    def from_message(cls, msg) -> "MissionItem":
        """From a MISSION_ITEM_INT, or a legacy MISSION_ITEM (float degrees)."""
        if msg.get_type() == "MISSION_ITEM":
            x, y = degrees_to_int(msg.x), degrees_to_int(msg.y)
        else:
            x, y = int(msg.x), int(msg.y)
        return cls(seq=msg.seq, frame=msg.frame, command=msg.command, current=msg.current,
                   autocontinue=msg.autocontinue, param1=msg.param1, param2=msg.param2,
                   param3=msg.param3, param4=msg.param4, x=x, y=y, z=msg.z,
                   mission_type=getattr(msg, "mission_type", MISSION))


def degrees_to_int(value_deg: float) -> int:
    """Degrees to the MISSION_ITEM_INT 1e7 integer (0 for NaN, as autopilots do)."""
    if value_deg is None or not math.isfinite(value_deg):
        return 0
    return int(round(value_deg * 1e7))


@dataclass(frozen=True)
class Home:
    """Planned home: WGS84 degrees and metres above mean sea level."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float = 0.0


@dataclass(frozen=True)
class Mission:
    """A complete mission: items (wire order), fence, rally, and file metadata."""

    items: tuple[MissionItem, ...]
    firmware: str = "ardupilot"
    home: Home | None = None
    fence: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()
    vehicle_type: int = mavlink.MAV_TYPE_FIXED_WING
    cruise_speed_mps: float | None = None
    hover_speed_mps: float | None = None
    #: free-form notes about how the mission was made (method, rho, lengths)
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if self.firmware not in FIRMWARES:
            raise ValueError(f"unknown firmware {self.firmware!r}; expected one of {', '.join(FIRMWARES)}")

    def renumbered(self) -> "Mission":
        """The same mission with seq 0..N-1 in each list (and current=1 on item 0 only for ArduPilot home)."""
        def renum(items, mtype):
            return tuple(replace(it, seq=i, mission_type=mtype) for i, it in enumerate(items))
        return replace(self, items=renum(self.items, MISSION), fence=renum(self.fence, FENCE),
                       rally=renum(self.rally, RALLY))

    def of_type(self, mission_type: int) -> tuple[MissionItem, ...]:
        return {MISSION: self.items, FENCE: self.fence, RALLY: self.rally}[mission_type]

    @property
    def firmware_autopilot(self) -> int:
        """MAV_AUTOPILOT number for this mission's firmware (QGC ``firmwareType``)."""
        return {"ardupilot": mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                "px4": mavlink.MAV_AUTOPILOT_PX4,
                "generic": mavlink.MAV_AUTOPILOT_GENERIC}[self.firmware]
