"""Fly an uploaded mission on a real autopilot and recognise how it ended.

The sequence, each step as ArduPlane SITL (ArduPilot 90700977c5) and PX4 SITL with
SIH (PX4 02e73e3b6f) answered it (docs/sitl.md, docs/firmware.md):

1. **streams**: ``MAV_CMD_SET_MESSAGE_INTERVAL`` for GLOBAL_POSITION_INT
   (``position_rate_hz``; on ArduPilot ATTITUDE at the same rate),
   MISSION_CURRENT, GPS_RAW_INT and HOME_POSITION, plus the
   legacy REQUEST_DATA_STREAM for autopilots that ignore the command. PX4 SITL streams
   attitude, targets and servo outputs at hundreds of messages per second on its
   ground-station link; those are turned off for this link (:data:`PX4_QUIET`), which
   keeps a recording small and the two cores of a laptop free.
2. **ready** (:meth:`Flight.wait_ready`): a position near the mission (right after boot
   an autopilot reports 0, 0), a 3D GPS fix (GPS_RAW_INT), a home position, and where
   the autopilot reports them, an EKF using GPS (ArduPilot EKF_STATUS_REPORT: absolute
   horizontal position, not constant-position mode -- the moment ArduPlane says "EKF3
   IMU0 is using GPS", 10--15 s after boot). ArduPlane also refuses a mission upload
   before it is ready (MISSION_COUNT answered with NO_SPACE); the upload waits that out.
3. **current item**: ``MAV_CMD_DO_SET_MISSION_CURRENT`` (PX4 02e73e3b6f answers it
   UNSUPPORTED), then the MISSION_SET_CURRENT message; item 1 on ArduPilot (item 0 is
   its home), 0 otherwise.
4. **arm and mission mode**: ``MAV_CMD_COMPONENT_ARM_DISARM`` retried while the
   autopilot refuses (pre-arm checks), the last "PreArm:" / "Preflight Fail" /
   "Arming denied" text in the error, confirmed by the HEARTBEAT; the mode by
   ``MAV_CMD_DO_SET_MODE`` (ArduPlane AUTO = 10; PX4 AUTO/MISSION, main mode 4 sub
   mode 4), falling back to SET_MODE, confirmed by the HEARTBEAT. ArduPlane is armed
   first, then switched to AUTO, which starts its NAV_TAKEOFF; PX4 is put in MISSION
   mode first, then armed (as QGroundControl does), and starts its runway take-off.
   ``generic`` autopilots get ``MAV_CMD_MISSION_START`` after arming.
5. **follow**: every message is recorded; :class:`EndWatch` decides from them when the
   mission is over (below). A link that goes quiet is waited for (the vehicle flies its
   mission on its own): gaps are reported, and only ``link_lost_s`` without a
   message from the vehicle ends the run.

How a mission ends, by its last navigation item after the last target
(:func:`expected_end`):

* NAV_LAND -> **landed**: the vehicle touched down and disarmed (ArduPlane disarms
  LAND_DISARMDELAY, 20 s, after touch-down; PX4 reports the NAV_LAND item reached on
  touch-down, "Landing detected", then "Disarmed by landing");
* NAV_LOITER_UNLIM -> **loiter**: the loiter item is current (it never ends by itself);
  recording goes on for about a circle so the loiter can be scored;
* NAV_RETURN_TO_LAUNCH -> **rtl**: the RTL item is current or the vehicle switched to
  its RTL mode after the last target (ArduPlane switches to RTL the moment it leaves
  the last waypoint, before it reports that waypoint reached);
* anything else -> **complete**: the last item reached (ArduPlane then switches to
  RTL, PX4 to AUTO_LOITER).

Leaving the mission mode before the last target, disarming before the mission's end, a
lost link and the timeout are :class:`~uavmission.errors.FlightError`. The aircraft is
never disarmed or switched away from what the mission does (a fixed wing in the air
must not be disarmed): the mission's own end looks after it.

Timeouts are in the vehicle's own seconds (``time_boot_ms``; simulated time under a
SITL speed-up, so a loaded machine that runs the simulation slower does not fail a
flight), each with a wall-clock backstop of ``WALL_FACTOR`` times as long.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import FlightError, LinkError
from ..mavlink import mavlink, mavutil
from ..mission import Mission
from .flightlog import FlightLog

C = mavlink
_RETRY_RESULTS = frozenset({C.MAV_RESULT_TEMPORARILY_REJECTED, C.MAV_RESULT_FAILED, C.MAV_RESULT_DENIED})
#: the wall-clock backstop of a vehicle-time limit (a real vehicle runs at 1x, SITL faster)
WALL_FACTOR = 2.0
#: PX4 ground-station streams turned off while flying (message ids); hundreds per second each
#: on PX4 SITL at speed-up 10, none of them needed to follow or score a flight
PX4_QUIET = (C.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, C.MAVLINK_MSG_ID_ATTITUDE_TARGET,
             C.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, C.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
             C.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
#: text prefixes that say why an autopilot refused to arm (ArduPilot, PX4)
ARM_TEXTS = ("PreArm", "Arm", "Preflight", "Arming denied", "Arming")
#: PX4 custom modes (main << 16 | sub << 24)
PX4_MISSION = (4 << 16) | (4 << 24)
PX4_RTL = (4 << 16) | (5 << 24)


@dataclass(frozen=True)
class FlyOptions:
    """Patience and rates of a flight (seconds are the vehicle's unless they say wall)."""

    ready_timeout_s: float = 180.0      #: wait this long for position, GPS fix, home, EKF
    arm_timeout_s: float = 90.0         #: keep trying to arm this long (pre-arm checks after boot)
    arm_retry_s: float = 2.0            #: wall: wait between arming attempts
    command_timeout_s: float = 2.0      #: wall: wait for a COMMAND_ACK this long per attempt
    command_attempts: int = 3           #: attempts per command (other than arming)
    confirm_timeout_s: float = 5.0      #: wall: wait for the HEARTBEAT to show armed / the mode
    position_rate_hz: float = 10.0      #: GLOBAL_POSITION_INT rate asked for (vehicle Hz)
    timeout_s: float = 1800.0           #: the whole flight, from arming
    settle_s: float = 20.0              #: keep recording this long after the end is seen
    grace_s: float = 1.5                #: wall: after a mode change, wait for the item reports
    landed_wait_s: float = 60.0         #: after touch-down (NAV_LAND reached): wait for the disarm
    link_gap_s: float = 3.0             #: wall: nothing from the vehicle this long is a link gap (reported)
    link_lost_s: float = 60.0           #: wall: nothing from the vehicle this long: it is lost


@dataclass(frozen=True)
class FlightEnd:
    """How a flight ended: ``kind`` is landed / loiter / rtl / complete; ``t_s`` vehicle time."""

    kind: str
    reason: str
    seq: int | None = None
    t_s: float | None = None
    wall_s: float | None = None


def _last_nav_after(mission: Mission, seq: int):
    """The last navigation command after item ``seq`` (None: there is none)."""
    for it in reversed(mission.items[seq + 1:]):
        if it.command <= C.MAV_CMD_NAV_LAST:
            return it
    return None


def expected_end(mission: Mission, last_target_seq: int) -> tuple[str, int | None]:
    """(kind, seq) of the end the mission's items after its last target make (module docstring)."""
    it = _last_nav_after(mission, last_target_seq)
    if it is None:
        return "complete", last_target_seq
    return {C.MAV_CMD_NAV_LAND: "landed", C.MAV_CMD_NAV_LOITER_UNLIM: "loiter",
            C.MAV_CMD_NAV_RETURN_TO_LAUNCH: "rtl"}.get(it.command, "complete"), it.seq


def mode_name(firmware: str, base_mode: int, custom_mode: int, vehicle_type: int | None = None) -> str:
    """The autopilot's name of a HEARTBEAT mode (pymavlink's tables), e.g. AUTO, RTL, MISSION."""
    autopilot = {"px4": C.MAV_AUTOPILOT_PX4}.get(firmware, C.MAV_AUTOPILOT_ARDUPILOTMEGA)
    hb = C.MAVLink_heartbeat_message(C.MAV_TYPE_FIXED_WING if vehicle_type is None else vehicle_type,
                                     autopilot, base_mode, custom_mode, 0, 3)
    try:
        return str(mavutil.mode_string_v10(hb))
    except Exception:  # an unknown mode number
        return f"mode {custom_mode}"


def is_mission_mode(firmware: str, custom_mode: int | None, vehicle_type: int | None = None) -> bool:
    """Whether ``custom_mode`` is the firmware's mission mode (ArduPilot AUTO, PX4 AUTO/MISSION)."""
    if custom_mode is None:
        return False
    if firmware == "px4":
        return custom_mode & 0xFFFF0000 == PX4_MISSION
    modes = mavutil.mode_mapping_byname(C.MAV_TYPE_FIXED_WING if vehicle_type is None else vehicle_type) or {}
    return custom_mode == modes.get("AUTO", C.PLANE_MODE_AUTO)


class EndWatch:
    """Decides from the vehicle's messages when a mission is over, or that it failed.

    No input or output of its own: :meth:`feed` takes each message of the vehicle as it
    arrives (live, or read back from a tlog) with its receive time, :meth:`tick` the
    passing of time; ``end`` (a :class:`FlightEnd`) or ``failure`` (a sentence) is set
    once decided. The rules are the module docstring's.
    """

    def __init__(self, mission: Mission, last_target_seq: int, firmware: str, sysid: int,
                 compid: int | None = None, *, grace_s: float = 1.5, landed_wait_s: float = 60.0,
                 vehicle_type: int | None = None):
        self.mission, self.last_target, self.firmware = mission, int(last_target_seq), firmware
        self.sysid, self.compid, self.vehicle_type = sysid, compid, vehicle_type
        self.grace_s, self.landed_wait_s = grace_s, landed_wait_s
        self.kind, self.end_seq = expected_end(mission, last_target_seq)
        land_items = [it.seq for it in mission.items
                      if it.command in (C.MAV_CMD_DO_LAND_START, C.MAV_CMD_NAV_LAND)
                      or (it.command == C.MAV_CMD_NAV_LOITER_TO_ALT and it.seq > last_target_seq)]
        self.landing_from = min(land_items) if land_items else None
        self.current: int | None = None
        self.reached: set[int] = set()
        self.armed = False
        self.was_armed = False
        self.in_mission_mode = False
        self.mode = ""
        self.vt: float | None = None           # latest vehicle time, s
        self.left: tuple[float, str, int | None] | None = None   # (wall, mode, current) on leaving
        self.touchdown: float | None = None    # vehicle time the NAV_LAND item was reached
        self.last_text = ""
        self.end: FlightEnd | None = None
        self.failure: str | None = None

    @property
    def done(self) -> bool:
        return self.end is not None or self.failure is not None

    def past_last_target(self) -> bool:
        return (self.current is not None and self.current > self.last_target) or any(
            s >= self.last_target for s in self.reached)

    def _finish(self, reason: str, wall: float, kind: str | None = None) -> None:
        if not self.done:
            self.end = FlightEnd(kind or self.kind, reason, self.current, self.vt, wall)

    def _fail(self, why: str) -> None:
        if not self.done:
            text = f" (last message: {self.last_text})" if self.last_text else ""
            self.failure = why + text

    def _is_autopilot(self, msg) -> bool:
        return ((self.compid is None or msg.get_srcComponent() == self.compid)
                and msg.type != C.MAV_TYPE_GCS and msg.autopilot != C.MAV_AUTOPILOT_INVALID)

    def feed(self, msg, wall: float) -> None:
        """One message as it arrived (any source: others are ignored)."""
        if msg.get_srcSystem() != self.sysid or self.done:
            return
        typ = msg.get_type()
        if hasattr(msg, "time_boot_ms") and typ in ("GLOBAL_POSITION_INT", "SYSTEM_TIME", "ATTITUDE"):
            self.vt = msg.time_boot_ms / 1000.0
        if typ == "STATUSTEXT":
            self.last_text = str(msg.text).strip()
        elif typ == "MISSION_CURRENT":
            self.current = int(msg.seq)
            if self.kind in ("loiter", "rtl") and self.current == self.end_seq and self.armed:
                what = "the final loiter, which never ends by itself" if self.kind == "loiter" else "RTL"
                self._finish(f"item {self.current} ({what}) is current after the last target", wall)
        elif typ == "MISSION_ITEM_REACHED":
            seq = int(msg.seq)
            self.reached.add(seq)
            if self.kind == "landed" and seq == self.end_seq and self.touchdown is None:
                self.touchdown = self.vt
            elif self.kind == "complete" and seq >= self.end_seq:
                self._finish(f"the last item ({seq}) reached", wall)
        elif typ == "HEARTBEAT" and self._is_autopilot(msg):
            if self.vehicle_type is None:
                self.vehicle_type = int(msg.type)
            armed = bool(msg.base_mode & C.MAV_MODE_FLAG_SAFETY_ARMED)
            mission_mode = is_mission_mode(self.firmware, int(msg.custom_mode), self.vehicle_type)
            self.mode = mode_name(self.firmware, int(msg.base_mode), int(msg.custom_mode), self.vehicle_type)
            if armed:
                self.was_armed = True
            if self.was_armed and self.armed and not armed:
                self._disarmed(wall)
            self.armed = armed
            if self.was_armed and armed:
                if self.in_mission_mode and not mission_mode and self.left is None:
                    self.left = (wall, self.mode, self.current)
                elif mission_mode:
                    self.left = None
                self.in_mission_mode = mission_mode
        self.tick(wall)

    def _disarmed(self, wall: float) -> None:
        if self.kind == "landed" and self.landing_from is not None and (
                (self.current is not None and self.current >= self.landing_from) or self.past_last_target()):
            self._finish(f"landed and disarmed (item {self.current})", wall)
        else:
            self._fail(f"the vehicle disarmed at item {self.current}, before the mission's end "
                       f"({'landing' if self.kind == 'landed' else self.kind} after item {self.last_target})")

    def tick(self, wall: float) -> None:
        """Decisions that wait: a mode change (``grace_s`` for the item reports), a landing."""
        if self.done:
            return
        if self.left is not None and wall - self.left[0] >= self.grace_s:
            _w, mode, at = self.left
            if self.past_last_target() and self.kind in ("rtl", "complete"):
                how = "returning to launch" if self.kind == "rtl" else "the mission complete"
                self._finish(f"{how}: after the last target the vehicle switched to {mode}", wall)
            elif self.past_last_target():
                self._fail(f"the vehicle left the mission (now {mode}) at item {at}, during its end "
                           f"({'landing' if self.kind == 'landed' else self.kind})")
            else:
                self._fail(f"the vehicle left the mission (now {mode}) at item {at}, before the last "
                           f"target (item {self.last_target})")
        if (self.touchdown is not None and self.vt is not None
                and self.vt - self.touchdown >= self.landed_wait_s):
            self._finish(f"landed (item {self.end_seq} reached), still armed {self.landed_wait_s:g} s later", wall)


@dataclass
class _Recorder:
    """What the flight produced, in the shape :class:`FlightLog` needs, plus readiness state."""

    sysid: int
    compid: int | None = None
    gpi: list = field(default_factory=list)
    current: list = field(default_factory=list)
    reached: list = field(default_factory=list)
    texts: list = field(default_factory=list)
    modes: list = field(default_factory=list)
    photos: list = field(default_factory=list)
    home: tuple | None = None
    autopilot: int | None = None
    fix_type: int | None = None
    ekf_flags: int | None = None
    prearm_ok: bool | None = None      # SYS_STATUS's pre-arm bit, where the autopilot reports it
    vt: float | None = None
    _text_id: int = 0

    def take(self, msg, wall: float) -> None:
        if msg.get_srcSystem() != self.sysid:
            return
        typ = msg.get_type()
        if typ == "GLOBAL_POSITION_INT":
            self.gpi.append((wall, msg.time_boot_ms, msg.lat, msg.lon, msg.relative_alt, msg.vx, msg.vy))
            self.vt = msg.time_boot_ms / 1000.0
        elif typ == "MISSION_CURRENT":
            self.current.append((wall, int(msg.seq)))
        elif typ == "MISSION_ITEM_REACHED":
            self.reached.append((wall, int(msg.seq)))
        elif typ == "STATUSTEXT":
            text = str(msg.text)
            # MAVLink 2 splits a long text into chunks of one id (chunk_seq 1, 2 ... follow 0)
            if getattr(msg, "id", 0) and getattr(msg, "chunk_seq", 0) and self.texts \
                    and self._text_id == msg.id:
                self.texts[-1] = (self.texts[-1][0], self.texts[-1][1] + text.strip())
            else:
                self.texts.append((wall, text.strip()))
            self._text_id = getattr(msg, "id", 0)
        elif typ == "HOME_POSITION":
            self.home = (msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0)
        elif typ == "CAMERA_FEEDBACK":
            self.photos.append((wall, msg.lat / 1e7, msg.lng / 1e7, int(msg.img_idx)))
        elif typ == "GPS_RAW_INT":
            self.fix_type = int(msg.fix_type)
        elif typ == "EKF_STATUS_REPORT":
            self.ekf_flags = int(msg.flags)
        elif typ == "SYS_STATUS":
            bit = C.MAV_SYS_STATUS_PREARM_CHECK
            if msg.onboard_control_sensors_present & bit:
                self.prearm_ok = bool(msg.onboard_control_sensors_health & bit)
        elif typ in ("SYSTEM_TIME", "ATTITUDE"):
            self.vt = msg.time_boot_ms / 1000.0
        elif (typ == "HEARTBEAT" and msg.type != C.MAV_TYPE_GCS and msg.autopilot != C.MAV_AUTOPILOT_INVALID
              and (self.compid is None or msg.get_srcComponent() == self.compid)):
            self.autopilot = int(msg.autopilot)
            key = (int(msg.base_mode), int(msg.custom_mode))
            if not self.modes or self.modes[-1][1:] != key:
                self.modes.append((wall, *key))

    def ekf_ok(self) -> bool | None:
        """ArduPilot's EKF has an absolute horizontal position and is not in constant-position mode."""
        if self.ekf_flags is None:
            return None
        return bool(self.ekf_flags & C.EKF_POS_HORIZ_ABS) and not self.ekf_flags & C.EKF_CONST_POS_MODE

    def flight_log(self, mission: Mission, source: str) -> FlightLog:
        """The recording as a FlightLog (vehicle time from time_boot_ms; see flightlog.py)."""
        from .flightlog import _longest_plausible_piece
        if not self.gpi:
            raise LinkError(f"{source}: the vehicle sent no GLOBAL_POSITION_INT during the flight; "
                            "nothing to score (does it stream positions?)")
        arr = np.array(self.gpi, dtype=float)
        arr = arr[np.argsort(arr[:, 1], kind="stable")]
        arr = arr[np.concatenate([[True], np.diff(arr[:, 1]) > 0])]
        arr = _longest_plausible_piece(arr)
        wall, t = arr[:, 0], arr[:, 1] / 1000.0

        def vt(w):
            return float(np.interp(w, wall, t)) if len(wall) > 1 else float(t[0])

        return FlightLog(
            source=source, sysid=self.sysid, t_s=t, wall_s=wall, lat_deg=arr[:, 2] / 1e7,
            lon_deg=arr[:, 3] / 1e7, rel_alt_m=arr[:, 4] / 1000.0, vn_mps=arr[:, 5] / 100.0,
            ve_mps=arr[:, 6] / 100.0,
            mission_current=tuple((vt(w), s, w) for w, s in self.current),
            item_reached=tuple((vt(w), s, w) for w, s in self.reached),
            mission=tuple(mission.items), home=self.home, autopilot=self.autopilot,
            statustext=tuple((vt(w), s) for w, s in self.texts),
            modes=tuple((vt(w), b, c) for w, b, c in self.modes),
            photos=tuple((vt(w), la, lo, i) for w, la, lo, i in self.photos))


class _Deadline:
    """A limit in vehicle seconds with a wall-clock backstop (``WALL_FACTOR`` times as long)."""

    def __init__(self, rec: _Recorder, seconds: float):
        self.rec, self.seconds = rec, float(seconds)
        self.wall0, self.vt0 = time.monotonic(), rec.vt

    def vehicle_elapsed(self) -> float | None:
        if self.rec.vt is None:
            return None
        if self.vt0 is None:
            self.vt0 = self.rec.vt
        return self.rec.vt - self.vt0

    def expired(self) -> bool:
        v = self.vehicle_elapsed()
        return (v is not None and v > self.seconds) or time.monotonic() - self.wall0 > WALL_FACTOR * self.seconds


class Flight:
    """One vehicle over a :class:`uavmission.link.connection.Link` (``send``/``recv``)."""

    def __init__(self, link, target_system: int, target_component: int, firmware: str,
                 options: FlyOptions = FlyOptions(), progress=None, vehicle_type: int | None = None):
        self.link = link
        self.ts, self.tc = int(target_system), int(target_component)
        self.firmware = firmware
        self.opt = options
        self.progress = progress or (lambda text: None)
        self.rec = _Recorder(sysid=self.ts, compid=self.tc)
        self.vehicle_type = vehicle_type
        self.last_heartbeat = time.monotonic()
        self.last_heard = self.last_heartbeat    # any message from the vehicle
        self.armed = False
        self.custom_mode: int | None = None
        self.base_mode = 0
        self.watch: EndWatch | None = None
        self.gaps: list[tuple[float, float, int | None]] = []   # (wall start, seconds, item) without HEARTBEAT
        self.events: list[tuple[str, float | None, float]] = []  # (what, vehicle s, wall) milestones
        self._streams_asked = False

    # -- plumbing
    def _recv(self, timeout_s: float):
        msg = self.link.recv(timeout_s)
        if msg is None:
            return None
        now = time.time()
        if msg.get_srcSystem() == self.ts:
            self.last_heard = time.monotonic()
        self.rec.take(msg, now)
        if self.watch is not None:
            self.watch.feed(msg, now)
        if self._is_autopilot_heartbeat(msg):
            self.last_heartbeat = time.monotonic()
            self.base_mode, self.custom_mode = int(msg.base_mode), int(msg.custom_mode)
            self.armed = bool(msg.base_mode & C.MAV_MODE_FLAG_SAFETY_ARMED)
            if self.vehicle_type is None:
                self.vehicle_type = int(msg.type)
        return msg

    def _is_autopilot_heartbeat(self, msg) -> bool:
        """The autopilot's own HEARTBEAT (not a camera, gimbal or GCS on the same system id)."""
        return (msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == self.ts
                and msg.get_srcComponent() == self.tc and msg.type != C.MAV_TYPE_GCS
                and msg.autopilot != C.MAV_AUTOPILOT_INVALID)

    def _pump(self, seconds: float, until=None):
        """Receive for ``seconds`` wall (or until ``until(msg)`` is true); returns that message or None."""
        deadline = time.monotonic() + seconds
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self._recv(min(left, 0.2))
            if msg is not None and until is not None and until(msg):
                return msg

    def _last_text(self, prefixes: tuple[str, ...] = ("",)) -> str:
        for _w, text in reversed(self.rec.texts):
            if text.startswith(prefixes):
                return text
        return ""

    def _event(self, what: str) -> None:
        self.events.append((what, self.rec.vt, time.time()))
        self.progress(what)

    def command(self, command: int, params=(0, 0, 0, 0, 0, 0, 0), *, attempts: int | None = None,
                what: str = "") -> int | None:
        """COMMAND_LONG until a final COMMAND_ACK; returns its result (None: never acknowledged)."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        for k in range(attempts or self.opt.command_attempts):
            self.link.send(C.MAVLink_command_long_message(self.ts, self.tc, command, k, *p))
            deadline = time.monotonic() + self.opt.command_timeout_s
            while time.monotonic() < deadline:
                msg = self._pump(deadline - time.monotonic(), lambda m: m.get_type() == "COMMAND_ACK"
                                 and m.command == command and m.get_srcSystem() == self.ts)
                if msg is None:
                    break
                if msg.result == C.MAV_RESULT_IN_PROGRESS:
                    deadline = time.monotonic() + self.opt.command_timeout_s
                    continue
                return int(msg.result)
        return None

    # -- the steps
    def request_streams(self) -> None:
        """Ask for the messages a flight needs (and, on PX4, for quiet on the heavy ones)."""
        interval = int(1e6 / self.opt.position_rate_hz)
        asks = [(C.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, interval), (C.MAVLINK_MSG_ID_MISSION_CURRENT, 500_000),
                (C.MAVLINK_MSG_ID_GPS_RAW_INT, 1_000_000), (C.MAVLINK_MSG_ID_HOME_POSITION, 2_000_000)]
        if self.firmware == "px4":
            asks += [(msgid, -1) for msgid in PX4_QUIET]
        elif self.firmware == "ardupilot":
            # the roll at the position's rate: a recording then shows where the aircraft and the
            # flight model part (ArduPlane streams it at 1 Hz by default)
            asks.append((C.MAVLINK_MSG_ID_ATTITUDE, interval))
        for msgid, us in asks:
            self.command(C.MAV_CMD_SET_MESSAGE_INTERVAL, (msgid, us), attempts=1)
        rate = max(1, int(round(self.opt.position_rate_hz)))
        for stream, hz in ((C.MAV_DATA_STREAM_POSITION, rate), (C.MAV_DATA_STREAM_EXTENDED_STATUS, 2)):
            self.link.send(C.MAVLink_request_data_stream_message(self.ts, self.tc, stream, hz, 1))
        self._streams_asked = True

    def _missing(self, near, max_distance_m) -> list[str]:
        """What the vehicle still lacks to be flown (empty: ready)."""
        rec, out = self.rec, []
        if not rec.gpi or not (rec.gpi[-1][2] or rec.gpi[-1][3]):
            out.append("a position (GLOBAL_POSITION_INT)")
        elif near is not None and max_distance_m is not None:
            lat, lon = rec.gpi[-1][2] / 1e7, rec.gpi[-1][3] / 1e7
            d = _distance_m(lat, lon, near[0], near[1])
            if d > max_distance_m:
                out.append(f"a position near the mission (it is at {lat:.6f}, {lon:.6f}, {d / 1000:.0f} km "
                           f"from its first target)")
        if rec.fix_type is None or rec.fix_type < 3:
            out.append(f"a 3D GPS fix (GPS_RAW_INT fix_type {rec.fix_type})")
        if rec.home is None:
            out.append("a home position (HOME_POSITION)")
        if rec.ekf_ok() is False:
            out.append(f"its EKF using GPS (EKF_STATUS_REPORT flags {rec.ekf_flags:#x})")
        return out

    def wait_ready(self, near: tuple[float, float] | None = None, max_distance_m: float | None = None) -> None:
        """Wait until the vehicle can be flown: position (near ``near``, within ``max_distance_m``),
        3D fix, home, EKF (module docstring). FlightError naming what is missing after
        ``ready_timeout_s``."""
        if self._pump(self.opt.link_lost_s, self._is_autopilot_heartbeat) is None and self.custom_mode is None:
            raise FlightError(f"no HEARTBEAT from system {self.ts} within {self.opt.link_lost_s:g} s")
        if not self._streams_asked:
            self.request_streams()
        limit = _Deadline(self.rec, self.opt.ready_timeout_s)
        said = None
        asked_home = False
        while True:
            missing = self._missing(near, max_distance_m)
            if not missing:
                self._event("ready: " + ", ".join(
                    p for p in (f"GPS fix {self.rec.fix_type}", "home set",
                                "EKF using GPS" if self.rec.ekf_ok() else "") if p))
                return
            far = next((m for m in missing if m.startswith("a position near")), None)
            if far is not None and self.rec.fix_type is not None and self.rec.fix_type >= 3 \
                    and self.rec.home is not None:
                raise FlightError(f"the vehicle is not near the mission {far[len('a position near the mission '):]}"
                                  "; start the simulator at the scenario's home (see sitl_scenarios/README.md)")
            if limit.expired():
                why = self._last_text(ARM_TEXTS)
                raise FlightError(f"the vehicle was not ready within {self.opt.ready_timeout_s:g} s: it lacks "
                                  + "; ".join(missing) + (f" (last message: {why})" if why else ""))
            if missing != said:
                self.progress("waiting for " + "; ".join(missing))
                said = missing
            if self.rec.home is None and not asked_home and self.rec.fix_type is not None and self.rec.fix_type >= 3:
                self.command(C.MAV_CMD_REQUEST_MESSAGE, (C.MAVLINK_MSG_ID_HOME_POSITION,), attempts=1)
                asked_home = True
            self._pump(0.5)

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current item; True once MISSION_CURRENT confirms it."""
        result = self.command(C.MAV_CMD_DO_SET_MISSION_CURRENT, (seq,), attempts=1)
        if result != C.MAV_RESULT_ACCEPTED:
            self.link.send(C.MAVLink_mission_set_current_message(self.ts, self.tc, seq))
        got = self._pump(self.opt.confirm_timeout_s, lambda m: m.get_type() == "MISSION_CURRENT"
                         and m.get_srcSystem() == self.ts and m.seq == seq)
        return got is not None

    def arm(self) -> None:
        limit = _Deadline(self.rec, self.opt.arm_timeout_s)
        last = None
        while True:
            t_asked = time.time()
            result = self.command(C.MAV_CMD_COMPONENT_ARM_DISARM, (1,), attempts=1, what="arm")
            if result == C.MAV_RESULT_ACCEPTED:
                if self.armed or self._pump(self.opt.confirm_timeout_s, lambda m: self.armed) is not None:
                    self._event("armed")
                    return
                last = "the autopilot accepted the arm command but its HEARTBEAT never showed armed"
            elif result == C.MAV_RESULT_UNSUPPORTED:
                raise FlightError("arming refused: MAV_CMD_COMPONENT_ARM_DISARM unsupported by the vehicle")
            else:
                self._pump(0.3)   # the reason comes as a STATUSTEXT right after the refusal
                why = next((t for w, t in reversed(self.rec.texts) if w >= t_asked - 0.5
                            and t.startswith(ARM_TEXTS)), "") or self._last_text(ARM_TEXTS)
                last = (f"arming refused ({C.enums['MAV_RESULT'][result].name})" if result is not None
                        else "no COMMAND_ACK to the arm command") + (f": {why}" if why else "")
            if limit.expired():
                hint = ("; PX4 gives the failing checks as events (QGroundControl lists them) -- e.g. a "
                        "fixed-wing mission without a landing while MIS_TKO_LAND_REQ is 2"
                        if self.firmware == "px4" else "")
                raise FlightError(f"could not arm within {self.opt.arm_timeout_s:g} s: {last}{hint}")
            self.progress(f"waiting to arm: {last}")
            self._pump(self.opt.arm_retry_s)

    def _mode_params(self) -> tuple[int, int, int]:
        """DO_SET_MODE (base_mode, param2, param3) of the firmware's mission mode."""
        if self.firmware == "px4":
            base, main, sub = mavutil.px4_map["MISSION"]
            return base, main, sub
        vtype = self.vehicle_type if self.vehicle_type is not None else C.MAV_TYPE_FIXED_WING
        modes = mavutil.mode_mapping_byname(vtype) or {}
        return C.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, modes.get("AUTO", C.PLANE_MODE_AUTO), 0

    def is_auto(self) -> bool:
        """Whether the vehicle is in its mission mode (ArduPilot AUTO, PX4 AUTO/MISSION)."""
        return is_mission_mode(self.firmware, self.custom_mode, self.vehicle_type)

    def set_auto(self) -> None:
        base, p2, p3 = self._mode_params()
        name = "MISSION" if self.firmware == "px4" else "AUTO"
        result = self.command(C.MAV_CMD_DO_SET_MODE, (base, p2, p3), what=f"set mode {name}")
        if result != C.MAV_RESULT_ACCEPTED:
            custom = p2 if self.firmware != "px4" else (p2 << 16) | (p3 << 24)
            self.link.send(C.MAVLink_set_mode_message(self.ts, base, custom))
        if not self.is_auto() and self._pump(self.opt.confirm_timeout_s, lambda m: self.is_auto()) is None:
            why = self._last_text()
            raise FlightError(f"the vehicle did not switch to {name}"
                              + (f" (DO_SET_MODE: {C.enums['MAV_RESULT'][result].name})" if result is not None
                                 else " (no COMMAND_ACK)") + (f"; last message: {why}" if why else ""))
        self._event(f"mode {name}")

    def start(self, mission: Mission, near: tuple[float, float] | None = None,
              max_distance_m: float | None = None) -> None:
        """Ready, current item, arm and mission mode in the order the firmware wants."""
        self.wait_ready(near, max_distance_m)
        first = 1 if self.firmware == "ardupilot" else 0
        if len(mission.items) > first and not self.set_current(first):
            self.progress(f"note: MISSION_CURRENT did not confirm item {first}")
        if self.firmware == "px4":
            self.set_auto()
            self.arm()
        else:
            self.arm()
            if self.firmware == "ardupilot":
                self.set_auto()
            else:
                result = self.command(C.MAV_CMD_MISSION_START, (first, len(mission.items) - 1))
                if result != C.MAV_RESULT_ACCEPTED:
                    raise FlightError("MAV_CMD_MISSION_START refused: "
                                      + (C.enums["MAV_RESULT"][result].name if result is not None else "no ACK"))

    def resume(self, mission: Mission, seq: int) -> None:
        """In the air, with ``mission`` just uploaded: make ``seq`` current and (re)enter the mission mode."""
        if self._pump(self.opt.link_lost_s, self._is_autopilot_heartbeat) is None:
            raise FlightError(f"no HEARTBEAT from system {self.ts} within {self.opt.link_lost_s:g} s")
        if not self.armed:
            raise FlightError("the vehicle is no longer armed (landed?); the second mission is flown from the air")
        self.request_streams()
        if not self.set_current(seq):
            raise FlightError(f"the vehicle did not make item {seq} current (MISSION_CURRENT never showed it)")
        if not self.is_auto():
            self.set_auto()

    def follow(self, mission: Mission, last_target_seq: int, on_item=None) -> FlightEnd:
        """Record until the mission is over (see the module docstring); returns how it ended.

        ``on_item(seq)`` is called each time the current item changes (for live reports)."""
        last_seq = len(mission.items) - 1
        watch = self.watch = EndWatch(mission, last_target_seq, self.firmware, self.ts, self.tc,
                                      grace_s=self.opt.grace_s, landed_wait_s=self.opt.landed_wait_s,
                                      vehicle_type=self.vehicle_type)
        watch.armed = watch.was_armed = self.armed
        watch.in_mission_mode = self.is_auto()
        limit = _Deadline(self.rec, self.opt.timeout_s)
        current = None
        gap_start, gap_item = None, None
        try:
            while True:
                now = time.monotonic()
                if watch.failure is not None:
                    raise FlightError(watch.failure)
                if watch.end is not None:
                    return self._settle(watch.end, mission)
                if limit.expired():
                    raise FlightError(f"flight timeout after {self.opt.timeout_s:g} s at item {current} of "
                                      f"{last_seq} (the recording so far is scored)")
                quiet = now - self.last_heard
                if quiet > self.opt.link_gap_s and gap_start is None:
                    gap_start, gap_item = self.last_heard, current
                    self.progress(f"link lost at item {current}: waiting (the vehicle flies its mission on its own)")
                if quiet > self.opt.link_lost_s:
                    self.gaps.append((time.time() - quiet, quiet, gap_item))
                    raise FlightError(f"lost the vehicle: nothing heard for {self.opt.link_lost_s:g} s at item "
                                      f"{current}; it flies its mission on its own (what was recorded is scored)")
                msg = self._recv(0.2)
                if gap_start is not None and self.last_heard > gap_start:
                    seconds = self.last_heard - gap_start
                    self.gaps.append((time.time() - (time.monotonic() - gap_start), seconds, gap_item))
                    self.progress(f"link back after {seconds:.1f} s without a message")
                    gap_start = None
                if msg is None:
                    watch.tick(time.time())
                    continue
                if msg.get_type() == "MISSION_CURRENT" and msg.get_srcSystem() == self.ts and msg.seq != current:
                    current = int(msg.seq)
                    self.progress(f"item {current}/{last_seq}")
                    if on_item is not None:
                        on_item(current)
        finally:
            self.watch = None

    def _settle(self, end: FlightEnd, mission: Mission) -> FlightEnd:
        """Keep recording after the end: ``settle_s`` (a loiter: about one circle) in vehicle time."""
        self._event(f"end: {end.reason}")
        seconds = self.opt.settle_s
        if end.kind == "landed":
            seconds = min(seconds, 2.0)
        elif end.kind == "loiter" and end.seq is not None and mission.cruise_speed_mps:
            r = abs(float(mission.items[min(end.seq, len(mission.items) - 1)].param3)) or 80.0
            seconds = max(seconds, min(1.2 * 2 * math.pi * r / mission.cruise_speed_mps, 300.0))
        limit = _Deadline(self.rec, seconds)
        while not limit.expired():
            self._recv(0.2)
            if time.monotonic() - self.last_heard > self.opt.link_gap_s:
                break
        return end


def _distance_m(lat1, lon1, lat2, lon2) -> float:
    from pyproj import Geod
    return float(Geod(ellps="WGS84").inv(lon1, lat1, lon2, lat2)[2])


def fly_mission(link, target_system: int, target_component: int, mission: Mission, *, last_target_seq: int,
                options: FlyOptions = FlyOptions(), progress=None, source: str = "<flight>"
                ) -> tuple[FlightLog, FlightEnd]:
    """Arm, mission mode, follow ``mission`` (already on the vehicle); the recording and its end."""
    fl = Flight(link, target_system, target_component, mission.firmware, options, progress)
    try:
        fl.start(mission)
        end = fl.follow(mission, last_target_seq)
    except LinkError as exc:
        raise FlightError(f"{source}: {exc}") from None
    return fl.rec.flight_log(mission, source), end


__all__ = ["FlyOptions", "FlightEnd", "EndWatch", "Flight", "fly_mission", "expected_end", "mode_name",
           "is_mission_mode", "PX4_QUIET"]
