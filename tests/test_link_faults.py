"""Uploads through a lossy relay to MAVSDK's autopilot: complete and verified, or a clear error -- never a lie.

The truth is the vehicle's own view (MAVSDK's incoming-mission callback), not
the client's report. ``make test`` runs the stress cases small and seeded;
``make stress`` (UAVMISSION_STRESS=full) runs 100 trials each (results in
BENCHMARKS.md, "mission upload").
"""

from __future__ import annotations

import socket
import threading
import time

import pytest

from conftest import free_udp_port, stress_size
from uavmission.bench.link import run_trial, survey_items
from uavmission.errors import LinkError
from uavmission.link.compare import compare_items
from uavmission.link.connection import Link
from uavmission.link.protocol import MissionClient, TransferOptions, upload_mission
from uavmission.link.relay import LossyRelay, mavlink_msgid
from uavmission.link.vehicle_sim import MavsdkVehicle
from uavmission.mavlink import mavlink
from uavmission.mission import Mission


def _relay_run(seed, n=3000):
    echo = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    echo.bind(("127.0.0.1", 0))
    echo.settimeout(0.5)
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    got = []

    def reader():
        try:
            while True:
                got.append(int.from_bytes(echo.recv(16), "big"))
        except socket.timeout:
            pass

    with LossyRelay(echo.getsockname()[1], loss=0.3, duplicate=0.1, reorder=0.1, seed=seed) as relay:
        t = threading.Thread(target=reader)
        t.start()
        for k in range(n):
            client.sendto(k.to_bytes(4, "big"), ("127.0.0.1", relay.port))
            if k % 20 == 19:
                time.sleep(0.001)
        t.join()
        stats = relay.stats
    echo.close()
    client.close()
    return got, stats


def test_relay_drops_duplicates_reorders_reproducibly():
    got, st = _relay_run(seed=7)
    n = 3000
    assert abs(st.dropped["up"] / n - 0.3) < 0.04
    assert len(got) == st.delivered["up"]
    assert len(set(got)) == n - st.dropped["up"]                      # every survivor arrives
    assert len(got) - len(set(got)) == pytest.approx(st.duplicated["up"], abs=2)
    assert any(b < a for a, b in zip(got, got[1:]))                    # some arrive out of order
    got2, st2 = _relay_run(seed=7)
    assert set(got2) == set(got) and st2.dropped == st.dropped         # same seed, same faults


def test_lost_final_ack_is_settled_by_download_not_reported_as_failure():
    # MAVSDK's own client reported TIMEOUT here although the vehicle held everything
    items = survey_items(60)
    vport = free_udp_port()
    drop_acks = lambda d, data: d == "down" and mavlink_msgid(data) == mavlink.MAVLINK_MSG_ID_MISSION_ACK
    with MavsdkVehicle(vport) as vehicle, LossyRelay(vport, drop_filter=drop_acks) as relay:
        with Link(f"udpout:127.0.0.1:{relay.port}") as link:
            ts, tc = link.wait_vehicle(10)
            rep = MissionClient(link, ts, tc, TransferOptions(timeout_s=0.5)).upload(items)
        assert rep.settled_by_download and rep.attempts == 1
        held = vehicle.wait_mission()
        assert compare_items(items, held, "generic") == []


def test_vehicle_that_cannot_finish_is_a_clear_failure_never_success():
    items = survey_items(80)
    vport = free_udp_port()
    parser = mavlink.MAVLink(None)

    def cut_after_40(d, data):
        if d != "up" or mavlink_msgid(data) != mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT:
            return False
        msgs = parser.parse_buffer(data) or []
        return any(m.seq >= 40 for m in msgs)

    with MavsdkVehicle(vport) as vehicle, LossyRelay(vport, drop_filter=cut_after_40) as relay:
        with Link(f"udpout:127.0.0.1:{relay.port}") as link:
            ts, tc = link.wait_vehicle(10)
            client = MissionClient(link, ts, tc, TransferOptions(timeout_s=0.5, attempts=2))
            with pytest.raises(LinkError, match="failed after 2 attempts.*does not hold the complete mission"):
                upload_mission(client, Mission(items=items, firmware="generic"), verify=True)
        time.sleep(0.2)
        assert vehicle.successful() == []


def test_moderate_loss_with_duplicates_and_reordering():
    r = run_trial(120, 0.1, seed=3, duplicate=0.15, reorder=0.15)
    assert r["ok"] and r["vehicle_holds_all"] and not r["lie"], r


@pytest.mark.stress
@pytest.mark.parametrize("n_full,n_small,loss", [(700, 120, 0.2), (200, 60, 0.3)], ids=["700@20%", "200@30%"])
def test_heavy_loss_completes_and_verifies(n_full, n_small, loss):
    # small form: 2 seeded trials, at least one must verify (thread timing makes a seeded run
    # only nearly reproducible); full form: the goal, >= 95 of 100 (see BENCHMARKS.md, "mission upload")
    trials = stress_size(2, 100)
    n = stress_size(n_small, n_full)
    results = [run_trial(n, loss, seed=100 + k) for k in range(trials)]
    lies = [r for r in results if r["lie"]]
    assert not lies, lies                         # never success for a partial mission, never a false failure
    for r in results:                             # every failure says what is known
        assert r["ok"] or r["unverified"] or "does not hold" in r["error"], r["error"]
    ok = sum(r["ok"] for r in results)
    need = 1 if trials == 2 else int(0.95 * trials)
    assert ok >= need, [r["error"] for r in results if not r["ok"]]


def test_restarted_download_keeps_what_earlier_attempts_received():
    # no single download attempt gets every item: the first loses everything from item 30 on (MAVSDK's
    # vehicle gives up on it), the later ones always lose item 5; only the union of attempts is complete
    items = survey_items(60)
    vport = free_udp_port()
    down_parser = mavlink.MAVLink(None)
    state = {"on": False, "phase": 1, "lost_high": False}
    passed = {1: set(), 2: set()}

    def split_attempts(d, data):
        if not state["on"]:
            return False
        mid = mavlink_msgid(data)
        if d == "up" and mid == mavlink.MAVLINK_MSG_ID_MISSION_REQUEST_LIST and state["lost_high"]:
            state["phase"] = 2
        if d != "down" or mid != mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT:
            return False
        seqs = [m.seq for m in down_parser.parse_buffer(data) or []]
        if state["phase"] == 1 and any(s >= 30 for s in seqs):
            state["lost_high"] = True
            return True
        if state["phase"] == 2 and 5 in seqs:
            return True
        passed[state["phase"]].update(seqs)
        return False

    with MavsdkVehicle(vport) as vehicle, LossyRelay(vport, drop_filter=split_attempts) as relay:
        with Link(f"udpout:127.0.0.1:{relay.port}") as link:
            ts, tc = link.wait_vehicle(10)
            client = MissionClient(link, ts, tc, TransferOptions(timeout_s=0.5))
            client.upload(items)
            assert compare_items(items, vehicle.wait_mission(), "generic") == []
            state["on"] = True
            held = client.download(attempts=4)
    assert state["phase"] == 2                                   # the download was restarted
    assert set(range(60)) - passed[1] and set(range(60)) - passed[2]  # neither attempt alone had all
    assert compare_items(items, held, "generic") == []           # the union is the vehicle's mission
