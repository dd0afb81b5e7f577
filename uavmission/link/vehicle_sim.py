"""MAVSDK 4.x as an in-process autopilot: the real vehicle side for tests and benchmarks.

``MavsdkVehicle`` runs ``Mavsdk(ComponentType.AUTOPILOT)`` listening on a UDP
port with a ``MissionRawServer``; the missions it receives are kept in
``received`` (MAVSDK's own decoding of the items), and it also serves
downloads of the last mission it accepted::

    with MavsdkVehicle(port) as vehicle:
        ...  # a ground station connects udpout:127.0.0.1:port
        items = vehicle.wait_mission(timeout_s=5)
"""

from __future__ import annotations

import os
import threading
import time

from ..mission import MissionItem

_quiet_done = False


def _quiet_mavsdk() -> None:
    """Route MAVSDK's console logging away unless UAVMISSION_MAVSDK_LOG is set."""
    global _quiet_done
    if _quiet_done or os.environ.get("UAVMISSION_MAVSDK_LOG"):
        return
    try:
        from mavsdk import LogLevel, log_subscribe
        log_subscribe(lambda level, message, file, line: True if level != LogLevel.ERROR else False)
    except Exception:
        pass
    _quiet_done = True


def mavsdk_item_to_ours(it) -> MissionItem:
    """A MAVSDK MissionRaw(Server).MissionItem as our MissionItem, field for field."""
    return MissionItem(seq=it.seq, frame=it.frame, command=it.command, current=it.current,
                       autocontinue=it.autocontinue, param1=it.param1, param2=it.param2, param3=it.param3,
                       param4=it.param4, x=it.x, y=it.y, z=it.z, mission_type=it.mission_type)


class MavsdkVehicle:
    """A MAVSDK autopilot on ``udpin://127.0.0.1:port`` receiving missions."""

    def __init__(self, port: int, host: str = "127.0.0.1"):
        self.port, self.host = port, host
        self.received: list[tuple[str, list[MissionItem]]] = []  # (result name, items)
        self.clears: list[int] = []
        self._cond = threading.Condition()
        self._mavsdk = None
        self._server = None

    def start(self) -> "MavsdkVehicle":
        _quiet_mavsdk()
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw_server import MissionRawServer
        self._mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        result = self._mavsdk.add_any_connection(f"udpin://{self.host}:{self.port}")
        if int(result) != 0:  # ConnectionResult.SUCCESS
            self._mavsdk.destroy()
            raise RuntimeError(f"MAVSDK could not listen on udp {self.host}:{self.port}: {result!r}")
        self._server = MissionRawServer(self._mavsdk.server_component())
        self._server.subscribe_incoming_mission(self._on_mission)
        self._server.subscribe_clear_all(self._on_clear)
        return self

    def _on_mission(self, result, plan, _ud) -> None:
        items = [mavsdk_item_to_ours(it) for it in plan.mission_items]
        with self._cond:
            self.received.append((result.name, items))
            self._cond.notify_all()

    def _on_clear(self, mission_type, _ud) -> None:
        with self._cond:
            self.clears.append(int(mission_type))
            self._cond.notify_all()

    def successful(self) -> list[list[MissionItem]]:
        with self._cond:
            return [items for name, items in self.received if name == "SUCCESS"]

    def wait_mission(self, timeout_s: float = 5.0, count: int = 1) -> list[MissionItem]:
        """The items of the ``count``-th successfully received mission (waits up to ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                ok = [items for name, items in self.received if name == "SUCCESS"]
                if len(ok) >= count:
                    return ok[count - 1]
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"MAVSDK vehicle received {len(ok)} missions, expected {count}: "
                                       f"{[n for n, _ in self.received]}")
                self._cond.wait(left)

    def wait_lists(self, mission_types, timeout_s: float = 10.0) -> dict[int, list[MissionItem]]:
        """``{mission_type: items}`` of the last successful list of each type, once all have arrived.

        MAVSDK delivers the incoming-mission callback on its own thread, possibly
        after the MISSION_ACK went out, so a caller that has just finished an
        upload waits here (up to ``timeout_s``) rather than reading once.
        """
        wanted = {int(t) for t in mission_types}
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                got = {lst[0].mission_type: lst for name, lst in self.received if name == "SUCCESS" and lst}
                if wanted <= set(got):
                    return {t: got[t] for t in sorted(wanted)}
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"MAVSDK vehicle received lists of types {sorted(got)} within "
                                       f"{timeout_s:g} s, expected {sorted(wanted)}: {[n for n, _ in self.received]}")
                self._cond.wait(left)

    def close(self) -> None:
        if self._mavsdk is not None:
            self._mavsdk.destroy()
            self._mavsdk = None
            self._server = None

    def __enter__(self) -> "MavsdkVehicle":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()
