"""The MAVLink mission micro-service, ground-station side: upload, download, clear.

Upload (https://mavlink.io/en/services/mission.html): we send MISSION_COUNT;
the vehicle asks for each item with MISSION_REQUEST_INT (or the legacy
MISSION_REQUEST, as ArduPlane does) and we answer with MISSION_ITEM_INT; it
ends with the vehicle's MISSION_ACK. Requests may come in any order and
repeatedly; we answer each one from the list being sent.

What the client does so that a lossy link costs little and never lies (the
rules are docs/upload.md's; the firmware behaviour behind each one is in
docs/firmware.md, measured on ArduPlane and PX4 SITL):

* One answer per request, nothing unrequested: ArduPlane answers every item it
  did not ask for with MISSION_ACK INVALID_SEQUENCE, and one that arrives after
  the transfer ended with MAV_MISSION_ERROR. ``copies`` / ``lookahead`` > 0
  send more (measured to pay off with MAVSDK's autopilot over a slow link).
* When the vehicle is silent for a resend interval (measured round trip,
  RFC 6298 style, capped at ``item_timeout_s``) the answer to its last request
  goes again with the item after it (the vehicle may hold the last one and wait
  for the next, its request lost), one item further per silent interval;
  MISSION_COUNT is resent until the first request; ``retries`` silent intervals
  in a row (and at least ``timeout_s``) end the attempt.
* MISSION_ACKs that are not this transfer's answer never end or derail it
  (INVALID_SEQUENCE; a late ACCEPTED / ERROR / OPERATION_CANCELLED answering an
  earlier transfer's copy).
* An attempt that ends without an ACK is settled by downloading: if the
  vehicle holds exactly our items (within what the firmware rewrites, see
  :mod:`.compare`) the upload succeeded (the final ACK was lost); otherwise the
  transfer is restarted, up to ``attempts`` times, then it fails with
  :class:`UploadFailed` saying what the vehicle holds, read back. Success is
  never reported for a partial mission.
* NO_SPACE and DENIED before the first request are retried every second for
  ``ready_timeout_s``: ArduPlane right after boot says NO_SPACE ("Only 0 items
  are supported"), ArduPilot receiving another system's upload says DENIED
  (until it gives that one up, 8 s without an item). NO_SPACE with "Only N
  items are supported", N > 0, is the vehicle's capacity and is reported at
  once. DENIED once the vehicle asks us for items is not this transfer's answer
  (the vehicle took our COUNT, and items come from the system that sent it): it
  answers a download request of ours sent while the vehicle was still receiving
  (a settling download after an attempt that timed out), so it is ignored and
  named if the attempt fails.
* Messages that waited on the link before a transfer (a ground station busy
  planning for a minute leaves a backlog of telemetry behind which the
  vehicle's answers queue) are read and dropped first, for up to
  ``DRAIN_MAX_S``: the transfer's timers then measure the vehicle, not the
  backlog.
* Any other MAV_MISSION_RESULT is a :class:`MissionResultError` naming it.
* Ctrl-C sends MISSION_ACK OPERATION_CANCELLED before the interrupt goes on.

Download: MISSION_REQUEST_LIST -> MISSION_COUNT -> rounds of up to ``window``
MISSION_REQUEST_INT for consecutive seqs, from where the vehicle can answer
(see :meth:`MissionClient._download_once`) -> MISSION_ITEM_INT (or
MISSION_ITEM) -> our MISSION_ACK ACCEPTED.
"""

from __future__ import annotations

import re
from dataclasses import astuple, dataclass, field, replace
from typing import Callable, Sequence

from ..errors import LinkError, VerifyError
from ..mavlink import mavlink
from ..mission import FENCE, MISSION, RALLY, Mission, MissionItem
from .compare import compare_items, matching_prefix

MISSION_TYPE_NAMES = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}
#: longest a transfer spends reading messages that waited on the link before it (s)
DRAIN_MAX_S = 3.0
ALL_TYPES = mavlink.MAV_MISSION_TYPE_ALL

#: what each MAV_MISSION_RESULT means to a user (names come from pymavlink)
RESULT_HINTS = {
    mavlink.MAV_MISSION_ACCEPTED: "accepted",
    mavlink.MAV_MISSION_ERROR: "the vehicle refused the mission (unspecified error)",
    mavlink.MAV_MISSION_UNSUPPORTED_FRAME: "an item uses a coordinate frame the vehicle does not support",
    mavlink.MAV_MISSION_UNSUPPORTED: "an item's command is not supported by the vehicle",
    mavlink.MAV_MISSION_NO_SPACE: "the vehicle has no space for this many items",
    mavlink.MAV_MISSION_INVALID: "an item's parameters are invalid",
    mavlink.MAV_MISSION_INVALID_PARAM1: "an item's param1 is invalid",
    mavlink.MAV_MISSION_INVALID_PARAM2: "an item's param2 is invalid",
    mavlink.MAV_MISSION_INVALID_PARAM3: "an item's param3 is invalid",
    mavlink.MAV_MISSION_INVALID_PARAM4: "an item's param4 is invalid",
    mavlink.MAV_MISSION_INVALID_PARAM5_X: "an item's x (latitude) is invalid",
    mavlink.MAV_MISSION_INVALID_PARAM6_Y: "an item's y (longitude) is invalid",
    mavlink.MAV_MISSION_INVALID_PARAM7: "an item's z (altitude) is invalid",
    mavlink.MAV_MISSION_INVALID_SEQUENCE: "an item arrived out of sequence",
    mavlink.MAV_MISSION_DENIED: "the vehicle is not accepting missions now (denied)",
    mavlink.MAV_MISSION_OPERATION_CANCELLED: "the transfer was cancelled",
}


#: refusals of MISSION_COUNT that only mean "not now" before the first request (retried for
#: ``ready_timeout_s``), with what a refusal that lasts says about the vehicle
_NOT_READY = {
    mavlink.MAV_MISSION_NO_SPACE: "",
    mavlink.MAV_MISSION_DENIED: ": the vehicle may be receiving an upload from another ground station",
}


def result_name(result: int) -> str:
    entry = mavlink.enums["MAV_MISSION_RESULT"].get(int(result))
    return entry.name if entry is not None and not entry.name.endswith("ENUM_END") else f"MAV_MISSION_RESULT {result}"


class MissionResultError(LinkError):
    """The vehicle ended a transfer with a MAV_MISSION_RESULT other than ACCEPTED."""

    def __init__(self, result: int, mission_type: int, what: str, extra: str = ""):
        self.result = int(result)
        self.mission_type = mission_type
        hint = RESULT_HINTS.get(self.result, "refused")
        #: True when the vehicle refused after asking for items (some may be written already)
        self.items_requested = False
        #: what the vehicle holds afterwards, when read back (:class:`VehicleHolding`)
        self.vehicle_state: VehicleHolding | None = None
        #: the vehicle's capacity in items, when it said (ArduPilot's "Only N items are supported")
        self.capacity: int | None = None
        super().__init__(f"{what} refused by the vehicle: {result_name(self.result)} ({hint}){extra}")


@dataclass(frozen=True)
class VehicleHolding:
    """What a vehicle holds of a list after a failed upload, as read back.

    ``kind``: "complete" (all of it), "partial" (the first ``new_items`` of ``sent`` and
    nothing else), "mixed" (the first ``new_items`` followed by other items: ArduPilot writes
    in place, so these are the previous mission's), "other" (none of ours: e.g. PX4, which
    switches to a new mission only when all of it arrived, keeps the previous one), "empty",
    or "unknown" (it could not be read back).
    """

    kind: str
    sent: int
    held: int | None = None
    new_items: int = 0

    @property
    def flyable_as_sent(self) -> bool:
        return self.kind == "complete"

    @property
    def text(self) -> str:
        if self.kind == "complete":
            return f"the vehicle holds all {self.sent} items (checked by download)"
        if self.kind == "partial":
            return (f"incomplete: the vehicle holds only the first {self.new_items} of the {self.sent} new items "
                    f"(checked by download); do not fly")
        if self.kind == "mixed":
            return (f"incomplete: the vehicle holds {self.new_items} of {self.sent} new items, followed by "
                    f"{self.held - self.new_items} items of the previous mission (checked by download); do not fly")
        if self.kind == "other":
            return (f"the vehicle still holds another mission of {self.held} items, not this one "
                    f"(checked by download)")
        if self.kind == "empty":
            return "the vehicle holds no mission (checked by download)"
        return ("whether the vehicle holds the complete mission is unknown: it could not be read back "
                "either; do not fly it before a successful download")

    def as_dict(self) -> dict:
        return {"kind": self.kind, "sent": self.sent, "held": self.held, "new_items": self.new_items}


def holding_state(sent: Sequence[MissionItem], held: Sequence[MissionItem] | None, firmware: str,
                  mission_type: int = MISSION) -> VehicleHolding:
    """Classify what a vehicle holds (``held``, None if unread) against the list ``sent``."""
    n = len(sent)
    if held is None:
        return VehicleHolding("unknown", n)
    if not compare_items(sent, held, firmware, mission_type):
        return VehicleHolding("complete", n, len(held), n)
    home = 1 if firmware == "ardupilot" and mission_type == MISSION else 0  # its own home: never ours
    if len(held) <= home:
        return VehicleHolding("empty", n, len(held))
    k = matching_prefix(sent, held, firmware, mission_type)
    if k <= home:
        return VehicleHolding("other", n, len(held))
    return VehicleHolding("partial" if k == len(held) else "mixed", n, len(held), k)


class UploadFailed(LinkError):
    """An upload that did not complete; ``state`` says what the vehicle holds (read back)."""

    def __init__(self, message: str, state: VehicleHolding, report: "TransferReport | None" = None):
        super().__init__(message)
        self.state, self.report = state, report


@dataclass(frozen=True)
class TransferOptions:
    """Timing and redundancy of transfers (defaults: the MAVLink spec's, measured on ArduPlane and PX4)."""

    timeout_s: float = 1.5         #: least silence that ends an attempt
    item_timeout_s: float = 0.25   #: resend interval for COUNT / items / requests
    retries: int = 5               #: silent resend intervals in a row before an attempt ends
    #: copies of each requested item sent (1: one answer per request, what every autopilot expects)
    copies: int = 1
    #: unrequested items after the requested one sent with it (0: none; see docs/upload.md for when more pays)
    lookahead: int = 0
    attempts: int = 3              #: whole transfers tried before giving up
    #: how long NO_SPACE / DENIED before an upload's first request, and DENIED to a download, are retried
    ready_timeout_s: float = 30.0
    #: download requests per round: consecutive seqs, at least 2 (MAVSDK, ArduPilot); 1 = only the
    #: wanted seq (PX4 aborts a download on any request but the expected seq or the one before);
    #: None = 1 for a PX4 vehicle (its HEARTBEAT, else firmware "px4"), else 8
    window: int | None = None

    def __post_init__(self):
        if self.timeout_s <= 0 or self.item_timeout_s <= 0:
            raise ValueError("timeouts must be positive")
        if (self.retries < 0 or self.copies < 1 or self.lookahead < 0 or self.attempts < 1
                or (self.window is not None and self.window < 1)):
            raise ValueError("retries >= 0, copies >= 1, lookahead >= 0, attempts >= 1, window >= 1 required")


@dataclass
class TransferReport:
    """What one upload or download did (for --json and the benchmark)."""

    direction: str
    mission_type: int
    count: int
    attempts: int = 0
    duration_s: float = 0.0
    settled_by_download: bool = False
    requests_seen: int = 0
    items_sent: int = 0
    notes: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"direction": self.direction, "mission_type": MISSION_TYPE_NAMES.get(self.mission_type, self.mission_type),
                "count": self.count, "attempts": self.attempts, "duration_s": round(self.duration_s, 3),
                "settled_by_download": self.settled_by_download, "requests_seen": self.requests_seen,
                "items_sent": self.items_sent, "notes": list(self.notes)}


class _Rto:
    """Resend interval from measured round trips (RFC 6298 style), capped by ``item_timeout_s``.

    Only first answers are sampled (Karn's rule). On loopback this brings the
    resend interval down to ``min_s`` instead of waiting 250 ms per loss; on a
    slow radio link it stays at the configured item timeout.
    """

    def __init__(self, cap_s: float, min_s: float = 0.02):
        self.cap, self.min = cap_s, min(min_s, cap_s)
        self.srtt: float | None = None
        self.rttvar = 0.0

    def sample(self, rtt_s: float) -> None:
        if rtt_s < 0:
            return
        if self.srtt is None:
            self.srtt, self.rttvar = rtt_s, rtt_s / 2
        else:
            self.rttvar = 0.75 * self.rttvar + 0.25 * abs(self.srtt - rtt_s)
            self.srtt = 0.875 * self.srtt + 0.125 * rtt_s

    @property
    def rto(self) -> float:
        if self.srtt is None:
            return self.cap
        return min(self.cap, max(self.min, self.srtt + 4 * self.rttvar))


def _same_item(a: MissionItem, b: MissionItem) -> bool:
    """Field-for-field equality of two reads of one item (NaN equals NaN; ``current`` is vehicle state)."""
    fa, fb = astuple(replace(a, current=0)), astuple(replace(b, current=0))
    return all(u == v or (u != u and v != v) for u, v in zip(fa, fb))


class _AttemptFailed(Exception):
    def __init__(self, why: str, all_sent: bool):
        super().__init__(why)
        self.why, self.all_sent = why, all_sent


ProgressFn = Callable[[str, int, int], None]


class MissionClient:
    """Mission transfers with one vehicle over a :class:`~uavmission.link.connection.Link`.

    ``link`` needs ``send(msg)``, ``recv(timeout_s)`` and ``clock()``; its
    ``conn.mav`` supplies our own system/component ids. ``firmware`` selects
    the tolerance used when a download settles an upload (see
    :mod:`uavmission.link.compare`).
    """

    def __init__(self, link, target_system: int, target_component: int,
                 options: TransferOptions = TransferOptions(), *, firmware: str = "generic",
                 progress: ProgressFn | None = None):
        self.link = link
        self.ts, self.tc = int(target_system), int(target_component)
        self.opt = options
        self.firmware = firmware
        self.progress = progress
        self.statustext: list[str] = []
        self._serving: dict[int, list] = {}  # mission_type -> MISSION_ITEM_INT messages being offered

    # -- helpers
    def _own(self) -> tuple[int, int]:
        mav = getattr(getattr(self.link, "conn", None), "mav", None)
        if mav is None:
            return 255, 190
        return mav.srcSystem, mav.srcComponent

    def _from_vehicle(self, msg) -> bool:
        if msg.get_srcSystem() != self.ts:
            return False
        if self.tc and msg.get_srcComponent() != self.tc:
            return False
        target = getattr(msg, "target_system", None)
        if target is not None and target not in (0, self._own()[0]):
            return False
        return True

    def _note_status(self, msg) -> None:
        if msg.get_type() == "STATUSTEXT" and msg.get_srcSystem() == self.ts:
            text = msg.text if isinstance(msg.text, str) else msg.text.decode("utf-8", "replace")
            self.statustext.append(text.rstrip("\x00"))
            del self.statustext[:-10]

    @property
    def vehicle_firmware(self) -> str:
        """The vehicle's firmware by its HEARTBEAT ("ardupilot", "px4", "generic"), else ``firmware``.

        What the vehicle *is* decides how it stores items (and so what ``--verify``
        tolerates), whatever profile the mission was planned for.
        """
        autopilot = getattr(self.link, "autopilot", None)
        if autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
            return "ardupilot"
        if autopilot == mavlink.MAV_AUTOPILOT_PX4:
            return "px4"
        if autopilot is not None:
            return "generic"
        return self.firmware

    def _vehicle_is_px4(self) -> bool:
        """PX4 by the vehicle's HEARTBEAT when the link heard one, else by ``firmware``."""
        return self.vehicle_firmware == "px4"

    def _send_n(self, msg, n: int) -> None:
        for _ in range(n):
            self.link.send(msg)

    def _report_progress(self, phase: str, done: int, total: int) -> None:
        if self.progress is not None:
            self.progress(phase, done, total)

    def _serve_request(self, msg) -> bool:
        """Answer a MISSION_REQUEST(_INT) for a list we are offering; True if it was one."""
        if msg.get_type() not in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return False
        msgs = self._serving.get(getattr(msg, "mission_type", MISSION))
        if msgs is not None and 0 <= msg.seq < len(msgs):
            self._send_n(msgs[msg.seq], self.opt.copies)
        return True

    def serve_for(self, seconds: float) -> None:
        """Answer requests for the lists we offered (a vehicle restarting a transfer) for ``seconds``."""
        deadline = self.link.clock() + seconds
        while True:
            left = deadline - self.link.clock()
            if left <= 0:
                return
            msg = self.link.recv(left)
            if msg is not None and self._from_vehicle(msg):
                self._note_status(msg)
                self._serve_request(msg)

    def drain(self, max_s: float = DRAIN_MAX_S) -> int:
        """Read and drop what waits on the link (status texts are kept), for up to ``max_s``;
        the number of messages read. Called before each transfer."""
        deadline = self.link.clock() + max_s
        n = 0
        while self.link.clock() < deadline:
            msg = self.link.recv(0.0)
            if msg is None:
                break
            n += 1
            self._note_status(msg)
        return n

    def _cancel(self, mission_type: int) -> None:
        ack = mavlink.MAVLink_mission_ack_message(self.ts, self.tc, mavlink.MAV_MISSION_OPERATION_CANCELLED,
                                                  mission_type)
        try:
            self._send_n(ack, max(2, self.opt.copies))
        except Exception:
            pass

    # -- upload
    def upload(self, items: Sequence[MissionItem], mission_type: int = MISSION) -> TransferReport:
        """Upload ``items`` (seq renumbered 0..n-1) as ``mission_type``; raises on failure.

        A failure (:class:`UploadFailed`, or :class:`MissionResultError` once the vehicle
        had asked for items) says what the vehicle holds afterwards, read back:
        ArduPilot writes an upload in place, so a transfer that dies half way leaves the
        new items followed by the previous mission's.
        """
        what = f"{MISSION_TYPE_NAMES.get(mission_type, mission_type)} upload ({len(items)} items)"
        items = [replace(it, seq=i, mission_type=mission_type) for i, it in enumerate(items)]
        msgs = [it.to_message(self.ts, self.tc) for it in items]
        report = TransferReport("upload", mission_type, len(items))
        t0 = self.link.clock()
        self.drain()
        self._serving[mission_type] = msgs
        firmware = self.vehicle_firmware
        try:
            last_why = ""
            held = None  # the vehicle's list as last read back (None: not read)
            for attempt in range(1, self.opt.attempts + 1):
                report.attempts = attempt
                try:
                    self._upload_once(msgs, mission_type, report, what)
                    report.duration_s = self.link.clock() - t0
                    return report
                except _AttemptFailed as failed:
                    last_why = failed.why
                    report.notes.append(f"attempt {attempt}: {failed.why}")
                except MissionResultError as refused:
                    if not getattr(refused, "items_requested", False):
                        raise
                    # refused part way: the items before it may be written already
                    state = self.describe_holding(items, mission_type, reads=2)
                    refused.vehicle_state = state
                    refused.args = (f"{refused.args[0]}; {state.text}",)
                    raise
                # settle by download: does the vehicle hold our mission anyway?
                try:  # one try while a restart is left (an upload is quicker than a download)
                    held = self.download(mission_type, _settling=attempt < self.opt.attempts)
                except LinkError as exc:
                    report.notes.append(f"attempt {attempt}: settling download failed: {exc}")
                    held = None
                    continue
                if not compare_items(items, held, firmware, mission_type):
                    report.settled_by_download = True
                    report.notes.append(f"attempt {attempt}: no ACK, but the vehicle holds all "
                                        f"{len(items)} items (checked by download)")
                    report.duration_s = self.link.clock() - t0
                    return report
                report.notes.append(f"attempt {attempt}: the vehicle holds {len(held)} items that differ; restarting")
            state = (holding_state(items, held, firmware, mission_type) if held is not None
                     else self.describe_holding(items, mission_type, reads=self.opt.attempts))
            raise UploadFailed(f"{what} failed after {self.opt.attempts} attempts: {last_why}; {state.text}",
                               state, report)
        except KeyboardInterrupt:
            self._cancel(mission_type)
            raise
        finally:
            report.duration_s = self.link.clock() - t0

    def describe_holding(self, items: Sequence[MissionItem], mission_type: int = MISSION,
                         reads: int = 2) -> "VehicleHolding":
        """What the vehicle holds of ``items`` after a failed upload, read back (``reads`` attempts)."""
        self.serve_for(min(self.opt.timeout_s, 0.5))  # let a vehicle still in the transfer go quiet
        try:
            held = self.download(mission_type, attempts=reads)
        except LinkError:
            held = None
        return holding_state(items, held, self.vehicle_firmware, mission_type)

    def _capacity_refusal(self, n: int, mission_type: int, what: str) -> MissionResultError | None:
        """NO_SPACE with "Only N items are supported", N > 0: the vehicle's real capacity (ArduPilot)."""
        for text in reversed(self.statustext[-3:]):
            m = re.search(r"Only (\d+) items are supported", text)
            if m and 0 < int(m.group(1)) < n:
                cap = int(m.group(1))
                err = MissionResultError(mavlink.MAV_MISSION_NO_SPACE, mission_type, what,
                                         f': the vehicle stores at most {cap} items ("{text}"), this list has {n}; '
                                         f'nothing was written, the vehicle keeps what it held')
                err.capacity = cap
                return err
        return None

    def _upload_once(self, msgs: list, mission_type: int, report: TransferReport, what: str) -> None:
        """One transfer: COUNT, then one answer per request, until the vehicle's ACK.

        MISSION_ACKs that are not this transfer's answer never end it: INVALID_SEQUENCE
        (ArduPilot's answer to an item it did not ask for), and ACCEPTED / ERROR /
        OPERATION_CANCELLED before the first request or while the vehicle still asks
        (answers to a late copy from an earlier transfer: ArduPilot answers an item that
        arrives after a transfer ended with MAV_MISSION_ERROR). An ERROR or CANCELLED
        after which the vehicle stops asking ends the attempt (then settled by download).
        """
        n = len(msgs)
        opt = self.opt
        count_msg = mavlink.MAVLink_mission_count_message(self.ts, self.tc, n, mission_type)
        self.link.send(count_msg)
        now = self.link.clock()
        last_heard = now
        silent = 0
        next_timer = now + opt.item_timeout_s
        last_req = -1
        highest_sent = -1
        refused_at: dict[int, float] = {}  # NO_SPACE / DENIED -> when it first answered our COUNT
        soft_end = None  # (time, result) of an ERROR / CANCELLED the vehicle may have ended the transfer with
        busy_since = None  # when the vehicle first answered our COUNT with ERROR
        rto = self._rto_upload = getattr(self, "_rto_upload", None) or _Rto(opt.item_timeout_s)
        burst_t, resent = now, False  # when we last answered, and whether we resent since

        def send_window(seq: int) -> None:
            nonlocal highest_sent, burst_t, resent
            burst_t, resent = self.link.clock(), False
            self._send_n(msgs[seq], opt.copies)
            report.items_sent += opt.copies
            end = min(n, seq + 1 + opt.lookahead)
            for j in range(seq + 1, end):
                self.link.send(msgs[j])
                report.items_sent += 1
            highest_sent = max(highest_sent, end - 1)

        stale_denied = False  # a DENIED came after the vehicle asked for items (not this transfer's answer)

        def said() -> str:
            text = f' (vehicle says: "{self.statustext[-1]}")' if self.statustext else ""
            if stale_denied:
                text += "; it also answered MAV_MISSION_DENIED, taken as a late answer to a download request"
            return text

        while True:
            now = self.link.clock()
            msg = self.link.recv(max(0.0, next_timer - now))
            now = self.link.clock()
            if msg is not None:
                self._note_status(msg)
                mtype = msg.get_type()
                if not self._from_vehicle(msg):
                    pass
                elif mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                    rtype = getattr(msg, "mission_type", MISSION)
                    if rtype != mission_type:
                        self._serve_request(msg)
                    elif 0 <= msg.seq < n:
                        report.requests_seen += 1
                        if not resent and msg.seq > last_req >= 0:
                            # (not the first request: its delay includes the vehicle preparing the transfer)
                            rto.sample(now - burst_t)
                        silent, last_heard, soft_end = 0, now, None
                        last_req = max(last_req, msg.seq)  # a reordered old request is stale
                        send_window(msg.seq)
                        self._report_progress("upload", msg.seq, n)
                        next_timer = now + (rto.rto if last_req >= 0 else opt.item_timeout_s)
                elif mtype == "MISSION_ACK" and getattr(msg, "mission_type", MISSION) == mission_type:
                    r = msg.type
                    if r == mavlink.MAV_MISSION_ACCEPTED:
                        if n == 0 or highest_sent >= n - 1:
                            self._report_progress("upload", n, n)
                            return
                        # else: an earlier transfer's answer
                    elif r == mavlink.MAV_MISSION_INVALID_SEQUENCE:
                        pass  # ArduPilot's answer to an item it did not ask for (a copy); it asks again
                    elif r == mavlink.MAV_MISSION_DENIED and last_req >= 0:
                        # the vehicle asks us for items, so it took our COUNT: this DENIED answers a
                        # download request of ours that came while it was receiving (ArduPilot denies
                        # MISSION_REQUEST_LIST then), e.g. the settling download of a timed-out attempt
                        if not stale_denied:
                            stale_denied = True
                            report.notes.append(f"attempt {report.attempts}: MAV_MISSION_DENIED after the vehicle "
                                                f"asked for items (a late answer to a download request); ignored")
                    elif r in _NOT_READY and last_req < 0 and n > 0:
                        # the vehicle cannot take a mission yet: ArduPlane right after boot (NO_SPACE,
                        # "Only 0 items are supported"), or ArduPilot receiving another system's or
                        # component's upload (DENIED until it gives that up: 8 s without an item from it)
                        if r == mavlink.MAV_MISSION_NO_SPACE:
                            capacity = self._capacity_refusal(n, mission_type, what)
                            if capacity is not None:
                                raise capacity
                        if r not in refused_at:
                            refused_at[r] = now
                            report.notes.append(f"attempt {report.attempts}: MISSION_COUNT answered "
                                                f"{result_name(r)}; retrying once a second for up to "
                                                f"{opt.ready_timeout_s:g} s")
                        waited = now - min(refused_at.values())
                        if waited >= opt.ready_timeout_s:
                            raise MissionResultError(r, mission_type, what, f"; still refused after retrying for "
                                                     f"{waited:.0f} s{_NOT_READY[r]}{said()}")
                        silent, last_heard = 0, now
                        next_timer = now + 1.0  # not ready yet: ask again in a second
                    elif r in (mavlink.MAV_MISSION_ERROR, mavlink.MAV_MISSION_OPERATION_CANCELLED):
                        if last_req < 0:
                            # before the first request: an echo of an earlier transfer, or the vehicle is
                            # busy (PX4 answers COUNT with ERROR, "IGN MISSION_COUNT: Busy", while a
                            # download of ours is still open on it -- its final ACK lost -- for up to 5 s).
                            # End such a download (PX4 leaves it on any MISSION_ACK from us) and ask again
                            # once a second, for up to --ready-timeout.
                            if r == mavlink.MAV_MISSION_ERROR:
                                if busy_since is None:
                                    busy_since = now
                                if now - busy_since >= opt.ready_timeout_s:
                                    raise MissionResultError(r, mission_type, what, f"; still refused after "
                                                             f"{now - busy_since:.0f} s{said()}")
                                self._cancel(mission_type)
                                silent, last_heard = 0, now
                                next_timer = now + min(1.0, opt.timeout_s / 2)
                        elif highest_sent >= n - 1 and n > 0 and soft_end is None:
                            # every item is out: the vehicle's transfer is over (its ACCEPTED may be the lost
                            # one, or it gave up); a download says which
                            raise _AttemptFailed(f"the vehicle answered {result_name(r)} after the last item{said()}",
                                                 True)
                        elif soft_end is None:
                            soft_end = (now, r)  # stale, or the vehicle ended the transfer: it stops asking if so
                    else:
                        err = MissionResultError(r, mission_type, what, said())
                        err.items_requested = last_req >= 1
                        raise err
                if now < next_timer:
                    continue
            # resend interval expired without progress
            silent += 1
            if soft_end is not None and now - soft_end[0] >= opt.timeout_s:
                raise _AttemptFailed(f"the vehicle answered {result_name(soft_end[1])} and stopped requesting "
                                     f"items{said()}", highest_sent >= n - 1)
            if silent > opt.retries and now - last_heard >= opt.timeout_s:
                if highest_sent >= n - 1 and n > 0:
                    raise _AttemptFailed(f"no MISSION_ACK after the last item ({now - last_heard:.1f} s)", True)
                if last_req < 0:
                    raise _AttemptFailed(f"no answer to MISSION_COUNT ({now - last_heard:.1f} s)", False)
                raise _AttemptFailed(f"the vehicle stopped requesting items at item {last_req} "
                                     f"({now - last_heard:.1f} s)", False)
            if last_req < 0:
                self.link.send(count_msg)
            else:
                # our answer or the vehicle's next request was lost: the item it waits for is between
                # the highest it asked for and one past the highest we sent (its request may be the
                # lost one), so send that run again, one item further per silent interval. Vehicles
                # take the item they expect whenever it comes (ArduPlane answers the others with
                # INVALID_SEQUENCE, PX4 ignores them); MAVSDK's restarts its own re-request timer on
                # any item, so resending only the stale one would keep it silent for ever.
                top = highest_sent + 1
                for j in range(last_req, min(n, top + 1)):
                    self.link.send(msgs[j])
                    report.items_sent += 1
                highest_sent = max(highest_sent, min(n - 1, top))
                resent = True
            next_timer = now + (rto.rto if last_req >= 0 else opt.item_timeout_s)

    # -- download
    def download(self, mission_type: int = MISSION, _settling: bool = False,
                 attempts: int | None = None) -> list[MissionItem]:
        """Read the vehicle's list of ``mission_type`` items (retrying the whole read ``attempts`` times).

        Items received in a failed attempt are kept for the next one (while the
        vehicle announces the same count and re-sends them unchanged), so a
        restarted read only has to receive the items still missing.
        """
        last = None
        if attempts is None:
            attempts = 1 if _settling else self.opt.attempts
        if not _settling:
            self.drain()
        keep: dict = {}
        try:
            for _ in range(attempts):
                try:
                    return self._download_once(mission_type, keep,
                                               0.0 if _settling else self.opt.ready_timeout_s)
                except _AttemptFailed as failed:
                    last = failed.why
                    # end the vehicle's side too: MAVSDK's ignores MISSION_REQUEST_LIST until a living
                    # transfer ends (2.5 s without requests), but ends it at once on a cancel
                    self._cancel(mission_type)
        except KeyboardInterrupt:
            self._cancel(mission_type)
            raise
        raise LinkError(f"{MISSION_TYPE_NAMES.get(mission_type, mission_type)} download failed after "
                        f"{attempts} attempt{'s' if attempts > 1 else ''}: {last}")

    def _download_once(self, mission_type: int, keep: dict | None = None,
                       denied_patience_s: float = 0.0) -> list[MissionItem]:
        """One download: rounds of ``window`` consecutive requests from where the vehicle can answer.

        What MAVSDK 4.1's vehicle does (probed; docs/upload.md, "The protocol"): it
        answers a request for any seq at or below its position, and each answer
        moves its position to seq + 1; requests beyond it are ignored; the sixth
        request in a row for one seq ends its transfer; an idle transfer ends
        2.5 s after the last request, and until then it ignores
        MISSION_REQUEST_LIST. ArduPilot answers any seq. PX4 aborts the
        download on any seq but the one it expects or the one before, so with
        ``window`` 1 (the default for a PX4 vehicle) a round is that one seq,
        and MISSION_REQUEST_LIST is sent only by a new attempt (PX4 restarts a
        living transfer on it). Otherwise a round asks, in
        order, for the seqs from ``start = min(lowest missing, position)`` --
        the position being one past the last item heard, 0 after a COUNT: after
        a restart the vehicle must walk past items we already hold -- up to the
        ``window``-th missing seq from there (held ones in between, at most 4
        windows of requests), and always two different seqs (no run of one
        seq). The vehicle answers the in-order run up to the
        first lost request, several items per round trip. A round that is
        answered, in full or in part, is followed at once (when its last seq
        arrives) or one resend interval after the last answer; a silent round
        starts one seq lower per silent round (a late duplicate request can set
        the vehicle back), sends MISSION_REQUEST_LIST too from the second one
        (ignored while the vehicle's transfer lives, it restarts a dead one at
        position 0), and doubles the interval. The attempt ends after
        ``retries`` rounds and ``timeout_s`` without progress (a new item, or
        the vehicle further on than before in this transfer). ``keep`` carries
        the items received so far from one attempt to the next (same count).
        """
        opt = self.opt
        keep = {} if keep is None else keep
        what = f"{MISSION_TYPE_NAMES.get(mission_type, mission_type)} download"
        list_msg = mavlink.MAVLink_mission_request_list_message(self.ts, self.tc, mission_type)
        self.link.send(list_msg)
        now = self.link.clock()
        last_heard, silent = now, 0
        next_timer = now + opt.item_timeout_s
        count = None
        denied_since = None
        got: dict[int, MissionItem] = {}
        position = 0     # the vehicle's position as far as we know: one past the last item heard
        window = opt.window if opt.window is not None else (1 if self._vehicle_is_px4() else 8)
        # silent rounds before MISSION_REQUEST_LIST goes too; never for PX4, which restarts a living
        # transfer on it (a new attempt does; PX4 itself ends a transfer only after 5 s without requests)
        list_after = 2 if window > 1 else None
        rto = self._rto_download = getattr(self, "_rto_download", None) or _Rto(opt.item_timeout_s)
        sent = {"top": -1, "t": 0.0, "timed": False, "answered": False}  # the round in flight
        # progress: a new item, or the vehicle past its furthest position in this transfer; an attempt
        # ends after `retries` rounds and `timeout_s` without it (silent or not: a vehicle that answers
        # everything but one item must not keep us asking for ever)
        prog = {"t": now, "rounds": 0, "furthest": 0}

        def send_round(back: int = 0, timed: bool = False) -> None:
            now = self.link.clock()
            missing = [q for q in range(count) if q not in got]
            if prog["rounds"] > opt.retries and now - prog["t"] >= opt.timeout_s:
                raise _AttemptFailed(f"no item {missing[0]} from the vehicle ({now - prog['t']:.1f} s)", False)
            if window == 1:  # strict: the wanted seq only (PX4 also accepts it once more)
                lo = min(missing[0], position)
                hi = lo + 1
            else:
                # up to the window-th missing seq from lo, with the held ones in between (MAVSDK's
                # vehicle answers only in order), at most 4 windows of requests
                lo = max(0, min(missing[0], position) - back)
                wanted = [q for q in missing if q >= lo][:window]
                hi = min(count, wanted[-1] + 1, lo + 4 * window)
                if hi - lo < 2:
                    lo = max(0, hi - 2)
            for q in range(lo, hi):
                self.link.send(mavlink.MAVLink_mission_request_int_message(self.ts, self.tc, q, mission_type))
            sent.update(top=hi - 1, t=self.link.clock(), timed=timed, answered=False)
            prog["rounds"] += 1

        def finish():
            # twice: nothing re-requests it, and PX4 keeps the transfer open (refusing uploads) until it
            # comes or 5 s pass
            ack = mavlink.MAVLink_mission_ack_message(self.ts, self.tc, mavlink.MAV_MISSION_ACCEPTED, mission_type)
            self._send_n(ack, max(2, opt.copies))
            self._report_progress("download", count, count)
            return [got[q] for q in range(count)]

        while True:
            now = self.link.clock()
            msg = self.link.recv(max(0.0, next_timer - now))
            now = self.link.clock()
            if msg is not None:
                self._note_status(msg)
                mtype = msg.get_type()
                if not self._from_vehicle(msg):
                    pass
                elif mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                    self._serve_request(msg)
                elif getattr(msg, "mission_type", MISSION) != mission_type:
                    pass
                elif mtype == "MISSION_COUNT":
                    if count is None or msg.count != count:
                        count = int(msg.count)
                        if keep.get("count") != count:
                            keep.clear()
                            keep.update(count=count, items={})
                        got = keep["items"]  # items of an earlier attempt at the same count
                        if count == 0 or len(got) == count:
                            return finish()
                    # a first COUNT, or the same count again: the vehicle (re)started its side at position 0
                    position, silent = 0, 0
                    prog.update(t=now, rounds=0, furthest=0)
                    send_round()
                    next_timer = now + rto.rto
                elif mtype in ("MISSION_ITEM_INT", "MISSION_ITEM") and count is not None:
                    if 0 <= msg.seq < count:
                        item = MissionItem.from_message(msg)
                        fresh = msg.seq not in got
                        if not fresh and not _same_item(got[msg.seq], item):
                            # the vehicle's list changed since that item was read: start over
                            got.clear()
                            fresh = True
                        if not sent["answered"] and not sent["timed"]:
                            rto.sample(now - sent["t"])  # Karn: first answer to a round sent once
                        sent["answered"] = True
                        if fresh:
                            got[msg.seq] = item
                            self._report_progress("download", len(got), count)
                        if len(got) == count:
                            return finish()
                        position, silent = msg.seq + 1, 0
                        if fresh or position > prog["furthest"]:
                            prog.update(t=now, rounds=0, furthest=max(prog["furthest"], position))
                        if msg.seq >= sent["top"]:
                            send_round()  # the round is answered to its end: the next one at once
                        next_timer = now + rto.rto     # else more answers of this round may follow
                elif mtype == "MISSION_ACK" and msg.type != mavlink.MAV_MISSION_ACCEPTED:
                    r = msg.type
                    if r == mavlink.MAV_MISSION_DENIED:
                        # busy with another transfer (ArduPilot while it receives an upload, also one of
                        # ours that died: it gives up 8 s after the last item): wait, up to the patience
                        if denied_since is None:
                            denied_since = now
                        if now - denied_since >= denied_patience_s:
                            if denied_patience_s <= 0:
                                raise _AttemptFailed("the vehicle denied the download (busy with a transfer)", False)
                            raise MissionResultError(r, mission_type, what, f"; still denied after {now - denied_since:.0f}"
                                                     f" s: the vehicle is busy with another transfer")
                        last_heard, silent = now, 0
                        if count is not None:
                            raise _AttemptFailed("the vehicle denied the download (busy with a transfer)", False)
                    elif r == mavlink.MAV_MISSION_INVALID_SEQUENCE:
                        pass  # an answer to an upload's copy, not to us
                    elif r == mavlink.MAV_MISSION_ERROR:
                        if count is not None and self._vehicle_is_px4():
                            # PX4 ends a download so when a request was not the one it expected: read again
                            said = f" ({self.statustext[-1]})" if self.statustext else ""
                            raise _AttemptFailed(f"the vehicle aborted the download: MAV_MISSION_ERROR{said}", False)
                        # ArduPilot answers an upload's item that came after its transfer ended so: stale
                    elif r == mavlink.MAV_MISSION_OPERATION_CANCELLED:
                        if count is not None:
                            raise _AttemptFailed("the vehicle cancelled the download", False)
                        # before our COUNT: the end of an earlier transfer (ArduPilot's upload timeout)
                    else:
                        raise MissionResultError(r, mission_type, what)
                if now < next_timer:
                    continue
            if count is None:
                silent += 1
                if silent > opt.retries and now - last_heard >= opt.timeout_s:
                    raise _AttemptFailed(f"no MISSION_COUNT from the vehicle ({now - last_heard:.1f} s)", False)
                if silent >= 2:  # still in an earlier transfer (its cancel lost)? end it, then ask again
                    self.link.send(mavlink.MAVLink_mission_ack_message(
                        self.ts, self.tc, mavlink.MAV_MISSION_OPERATION_CANCELLED, mission_type))
                self.link.send(list_msg)
                next_timer = now + opt.item_timeout_s
                continue
            if sent["answered"]:
                send_round()  # a partly answered round: the rest was lost, ask again from the vehicle's position
                next_timer = now + rto.rto
            else:
                silent += 1
                if list_after is not None and silent >= list_after:
                    self.link.send(list_msg)  # restarts a vehicle whose transfer ended; ignored by a live one
                send_round(back=min(silent - 1, window), timed=True)
                # back off while silent (a late answer on a loaded machine must not be taken for a lost
                # one, and MAVSDK's vehicle ends its transfer on the sixth request in a row for one seq);
                # not for one request in flight: PX4 answers the wanted seq again and again (measured: a
                # 200-item read through 30 % loss took 18 s with the back-off, 4.4 s without)
                backoff = 2 ** min(silent, 4) if window > 1 else 1
                next_timer = now + min(opt.item_timeout_s, rto.rto * backoff)

    # -- clear
    def clear(self, mission_type: int = ALL_TYPES) -> None:
        """MISSION_CLEAR_ALL for ``mission_type`` (default: all types), waiting for the ACK.

        ArduPilot answers MAV_MISSION_TYPE_ALL with UNSUPPORTED (measured on ArduPlane SITL: it
        clears one list per MISSION_CLEAR_ALL), so "all" is then cleared list by list.
        """
        self.drain()
        if mission_type != ALL_TYPES:
            return self._clear_one(mission_type)
        try:
            return self._clear_one(ALL_TYPES)
        except MissionResultError as exc:
            if exc.result != mavlink.MAV_MISSION_UNSUPPORTED:
                raise
        for mtype in (MISSION, FENCE, RALLY):
            self._clear_one(mtype)

    def _clear_one(self, mission_type: int) -> None:
        opt = self.opt
        what = f"clearing {MISSION_TYPE_NAMES.get(mission_type, 'all mission types')}"
        clear_msg = mavlink.MAVLink_mission_clear_all_message(self.ts, self.tc, mission_type)
        tries = errors = 0
        while tries <= opt.retries * max(1, opt.attempts):
            self.link.send(clear_msg)
            tries += 1
            deadline = self.link.clock() + opt.item_timeout_s * 2
            while True:
                left = deadline - self.link.clock()
                if left <= 0:
                    break
                msg = self.link.recv(left)
                if msg is None:
                    break
                self._note_status(msg)
                if not self._from_vehicle(msg):
                    continue
                if self._serve_request(msg):
                    continue
                if msg.get_type() == "MISSION_ACK" and getattr(msg, "mission_type", MISSION) in (mission_type, ALL_TYPES):
                    if msg.type == mavlink.MAV_MISSION_ACCEPTED:
                        return
                    if msg.type in (mavlink.MAV_MISSION_INVALID_SEQUENCE, mavlink.MAV_MISSION_OPERATION_CANCELLED):
                        continue  # answers to an earlier transfer
                    if msg.type == mavlink.MAV_MISSION_ERROR and errors < 2:
                        errors += 1  # maybe the answer to a late item of an upload: ask again
                        break
                    raise MissionResultError(msg.type, mission_type, what)
        raise LinkError(f"{what}: no MISSION_ACK after {tries} MISSION_CLEAR_ALL")


def mission_lists(mission: Mission) -> list[tuple[int, tuple[MissionItem, ...]]]:
    """The (mission_type, items) lists an upload sends: the mission always, fence/rally when present."""
    out = [(MISSION, mission.items)]
    if mission.fence:
        out.append((FENCE, mission.fence))
    if mission.rally:
        out.append((RALLY, mission.rally))
    return out


def verify_read_attempts(options: TransferOptions, n_items: int) -> int:
    """Whole downloads tried by ``--verify`` for a list of ``n_items``: attempts + 2, plus one per 50 items."""
    return options.attempts + 2 + n_items // 50


#: what ``upload_mission`` does with the vehicle's list when an upload fails part way
ON_FAILURE = ("auto", "clear", "keep")


def _armed(client: MissionClient) -> bool | None:
    return getattr(client.link, "vehicle_armed", None)


def _after_failure(client: MissionClient, mtype: int, exc: LinkError, on_failure: str) -> LinkError:
    """Apply the ``on_failure`` policy to a failed upload; returns the error to raise (message extended).

    A vehicle left holding part of the new list ("partial" / "mixed") is cleared with
    "clear", and with "auto" when it is not armed (on the ground a cleared vehicle cannot
    fly a mixed mission; an armed one may be flying the list, so it is left to the pilot).
    """
    state = getattr(exc, "state", None) or getattr(exc, "vehicle_state", None)
    if state is None or state.kind not in ("partial", "mixed") or on_failure == "keep":
        return exc
    armed = _armed(client)
    name = MISSION_TYPE_NAMES.get(mtype, mtype)
    if on_failure == "auto" and armed is not False:
        why = "the vehicle is armed" if armed else "whether the vehicle is armed is unknown"
        extra = f"; left as it is because {why} (--on-failure clear clears it)"
    else:
        try:
            client.clear(mtype)
            left = client.download(mtype, attempts=client.opt.attempts)
            home = 1 if client.vehicle_firmware == "ardupilot" and mtype == MISSION else 0
            if len(left) <= home:
                extra = f"; the vehicle's {name} list was cleared so that no part of it can be flown"
                state = VehicleHolding("empty", state.sent, len(left))
            else:
                extra = f"; clearing the {name} list did not take: the vehicle still holds {len(left)} items"
        except LinkError as cexc:
            extra = f"; clearing the {name} list failed: {cexc}"
    exc.args = (f"{exc.args[0]}{extra}",)
    if isinstance(exc, UploadFailed):
        exc.state = state
    else:
        exc.vehicle_state = state
    return exc


def check_mission_fits_vehicle(mission: Mission, vehicle_firmware: str) -> None:
    """Refuse (InputError) a mission whose item 0 the vehicle would read otherwise than it was planned.

    ArduPilot takes item 0 as its home and never flies it; PX4 and generic autopilots fly it. A mission
    planned for one sent to the other would silently lose its first item, or fly to its home.
    """
    from ..errors import InputError
    if vehicle_firmware not in ("ardupilot", "px4") or not mission.items:
        return
    planned = mission.firmware
    if vehicle_firmware == "ardupilot" and planned != "ardupilot":
        raise InputError(f"the mission was made for {planned} (item 0 is its first item), but the vehicle is "
                         f"ArduPilot, which takes item 0 as its home and never flies it; plan it again with "
                         f"--firmware ardupilot")
    if vehicle_firmware == "px4" and planned == "ardupilot":
        raise InputError("the mission was made for ardupilot (item 0 is the home), but the vehicle is PX4, "
                         "which would fly item 0 as a waypoint; plan it again with --firmware px4")


def upload_mission(client: MissionClient, mission: Mission, *, verify: bool = False,
                   clear_first: bool = False, on_failure: str = "auto") -> dict:
    """Upload a Mission's lists (mission, fence, rally); with ``verify`` download and compare each.

    ``on_failure`` ("auto", "clear", "keep"): what to do when an upload fails part way and
    the vehicle holds part of the new list (see :func:`_after_failure`). The comparison
    follows the vehicle's firmware (its HEARTBEAT), see :mod:`uavmission.link.compare`.
    Returns a summary dict; raises UploadFailed / LinkError / MissionResultError / VerifyError.
    """
    if on_failure not in ON_FAILURE:
        raise ValueError(f"on_failure must be one of {ON_FAILURE}, got {on_failure!r}")
    t0 = client.link.clock()
    firmware = client.vehicle_firmware
    check_mission_fits_vehicle(mission, firmware)
    summary = {"target": {"system": client.ts, "component": client.tc}, "firmware": firmware,
               "transfers": [], "verified": False}
    if clear_first:
        client.clear(ALL_TYPES)
    for mtype, items in mission_lists(mission):
        try:
            rep = client.upload(items, mtype)
        except (UploadFailed, MissionResultError) as exc:
            raise _after_failure(client, mtype, exc, on_failure) from None
        summary["transfers"].append(rep.as_dict())
    if verify:
        for mtype, items in mission_lists(mission):
            # patience in proportion to the list: a longer read meets more bad stretches of the link
            reads = verify_read_attempts(client.opt, len(items))
            try:  # a failed read is not a failed upload: say which one it was
                held = client.download(mtype, attempts=reads)
            except LinkError as exc:
                raise LinkError(f"the vehicle accepted the {MISSION_TYPE_NAMES[mtype]} upload, but it could not be "
                                f"verified: {exc}") from None
            diffs = compare_items(items, held, firmware, mtype)
            for _ in range(2):
                if not diffs or len(held) == len(items):
                    break
                # a different count right after an accepted upload (MAVSDK's vehicle answered 0 once
                # under heavy loss): let the vehicle settle, serving any requests, then read again
                client.serve_for(client.opt.timeout_s)
                held = client.download(mtype, attempts=reads)
                diffs = compare_items(items, held, firmware, mtype)
            if diffs:
                more = f" (and {len(diffs) - 3} more)" if len(diffs) > 3 else ""
                raise VerifyError(f"verify: the {MISSION_TYPE_NAMES[mtype]} read back from the vehicle differs: "
                                  + "; ".join(diffs[:3]) + more)
            summary["transfers"].append({"direction": "verify", "mission_type": MISSION_TYPE_NAMES[mtype],
                                         "count": len(held), "identical": True})
        summary["verified"] = True
    summary["duration_s"] = round(client.link.clock() - t0, 3)
    return summary
