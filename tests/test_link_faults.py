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


def _relay_decisions(seed, n=3000):
    """The relay's own fault decisions for ``n`` datagrams, fed to it one after another (no sockets,
    so no thread timing): the order in which it would send them on."""
    import heapq
    relay = LossyRelay(None, loss=0.3, duplicate=0.1, reorder=0.1, seed=seed)
    try:
        for k in range(n):
            relay._incoming("up", k.to_bytes(4, "big"), 0.0)
        out = [int.from_bytes(heapq.heappop(relay._queue)[3], "big") for _ in range(len(relay._queue))]
        held = relay._held["up"]
        return out, relay.stats, None if held is None else (int.from_bytes(held[0], "big"), held[1])
    finally:
        relay.close()


def test_relay_fault_decisions_are_seeded_and_at_the_asked_rates():
    out, st, held = _relay_decisions(seed=7)                           # held: (datagram, copies) not yet sent
    survivors = set(out) | ({held[0]} if held is not None else set())
    assert st.received["up"] == 3000
    assert abs(st.dropped["up"] / 3000 - 0.3) < 0.04
    assert len(survivors) == 3000 - st.dropped["up"]
    assert abs(st.duplicated["up"] / len(survivors) - 0.1) < 0.03
    assert len(out) - len(set(out)) == st.duplicated["up"] - (held is not None and held[1] == 2)
    assert abs(st.reordered["up"] / len(survivors) - 0.1) < 0.03
    late = [b for a, b in zip(out, out[1:]) if b < a]                  # held back one, sent after the next
    assert len(late) == st.reordered["up"] - (held is not None)
    again = _relay_decisions(seed=7)
    assert again[0] == out and again[2] == held                        # same seed, same faults
    assert _relay_decisions(seed=8)[0] != out


def _relay_run(seed, n=600, batch=50):
    """``n`` datagrams through the relay's sockets and thread, in batches the receiver keeps up with."""
    echo = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    echo.bind(("127.0.0.1", 0))
    echo.settimeout(3.0)  # the relay may stall on a loaded machine: wait well past the last datagram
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
            if k % batch == batch - 1:   # wait until the relay has them all and the reader has caught up
                deadline = time.monotonic() + 10.0
                while time.monotonic() < deadline and (relay.stats.received["up"] < k + 1
                                                       or len(got) < relay.stats.delivered["up"]):
                    time.sleep(0.002)
        t.join()
        stats = relay.stats
    echo.close()
    client.close()
    return got, stats


def test_relay_delivers_what_it_decided_through_its_sockets():
    got, st = _relay_run(seed=7)
    assert st.received["up"] == 600 and 0.15 < st.dropped["up"] / 600 < 0.45
    assert len(got) == st.delivered["up"]
    assert len(set(got)) == 600 - st.dropped["up"]                    # every survivor arrives
    assert len(got) - len(set(got)) == st.duplicated["up"]            # each duplicate twice
    assert st.reordered["up"] and any(b < a for a, b in zip(got, got[1:]))  # some arrive out of order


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
            # MAVSDK's vehicle keeps (and serves) the items it got: the read-back says so, and the
            # vehicle (not armed) is cleared so that the half mission cannot be flown
            with pytest.raises(LinkError, match="failed after 2 attempts.*incomplete: the vehicle holds only the "
                                                "first 40 of the 80 new items.*list was cleared") as exc:
                upload_mission(client, Mission(items=items, firmware="generic"), verify=True)
            assert exc.value.state.kind == "empty"
            assert client.download() == []
        time.sleep(0.2)
        assert vehicle.successful() == []


def test_moderate_loss_with_duplicates_and_reordering():
    r = run_trial(120, 0.1, seed=3, duplicate=0.15, reorder=0.15)
    assert r["ok"] and r["vehicle_holds_all"] and not r["lie"], r


@pytest.mark.stress
@pytest.mark.parametrize("n_full,n_small,loss", [(700, 120, 0.2), (200, 60, 0.3)], ids=["700@20%", "200@30%"])
def test_heavy_loss_completes_and_verifies(n_full, n_small, loss):
    # small form: 2 seeded trials, both must verify; full form: the goal, >= 95 of 100 (thread timing
    # makes a seeded run only nearly reproducible; BENCHMARKS.md, "Link", "Faults": 100 of 100 each)
    trials = stress_size(2, 100)
    n = stress_size(n_small, n_full)
    results = [run_trial(n, loss, seed=100 + k) for k in range(trials)]
    secs = sorted(r["seconds"] for r in results if r["ok"])
    print(f"\nstress {n} items @ {loss:.0%}: {sum(r['ok'] for r in results)}/{trials} verified, "
          f"{sum(r['unverified'] for r in results)} unverified, {sum(r['lie'] for r in results)} lies, "
          f"{sum(bool(r.get('settled')) for r in results)} settled by download; seconds median "
          f"{secs[len(secs) // 2] if secs else float('nan'):.1f} max {secs[-1] if secs else float('nan'):.1f}; "
          f"errors {[r['error'] for r in results if not r['ok']]}")
    lies = [r for r in results if r["lie"]]
    assert not lies, lies                         # never success for a partial mission, never a false failure
    for r in results:                             # every failure says what is known
        assert r["ok"] or r["unverified"] or any(w in r["error"] for w in (
            "incomplete:", "still holds another mission", "holds no mission")), r["error"]
    ok = sum(r["ok"] for r in results)
    need = trials if trials == 2 else int(0.95 * trials)
    assert ok >= need, [r["error"] for r in results if not r["ok"]]


def _upload_then_read(items, drop_filter, state, options, attempts, read_loss=None):
    """Upload ``items`` to MAVSDK's vehicle through a clean relay, then read them back.

    For the read, ``state["on"]`` is set (the ``drop_filter`` starts acting) and
    the relay's random loss becomes ``read_loss`` (up, down) when given.
    """
    vport = free_udp_port()
    with MavsdkVehicle(vport) as vehicle, LossyRelay(vport, drop_filter=drop_filter, seed=11) as relay:
        with Link(f"udpout:127.0.0.1:{relay.port}") as link:
            ts, tc = link.wait_vehicle(10)
            client = MissionClient(link, ts, tc, options)
            client.upload(items)
            assert compare_items(items, vehicle.wait_mission(), "generic") == []
            if read_loss is not None:
                relay.loss = {"up": read_loss[0], "down": read_loss[1]}
            state["on"] = True
            return client.download(attempts=attempts)


def test_restarted_download_keeps_what_earlier_attempts_received():
    # no single download attempt gets every item: the first loses everything from item 30 on (MAVSDK's
    # vehicle gives up on it), the later ones always lose item 5; only the union of attempts is complete
    items = survey_items(60)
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

    held = _upload_then_read(items, split_attempts, state, TransferOptions(timeout_s=0.5), attempts=4)
    assert state["phase"] == 2                                   # the download was restarted
    assert set(range(60)) - passed[1] and set(range(60)) - passed[2]  # neither attempt alone had all
    assert compare_items(items, held, "generic") == []           # the union is the vehicle's mission


def _requests(data: bytes, parser) -> list[int]:
    return [m.seq for m in parser.parse_buffer(data) or [] if m.get_type() == "MISSION_REQUEST_INT"]


def test_mavsdk_vehicle_download_rules_the_client_relies_on():
    # the counterpart's behaviour the windowed download is built on (docs/upload.md, "The protocol"): it answers
    # any seq at or below its position, ignores seqs beyond it, and ends the transfer on the sixth request
    # in a row for one seq, after which only MISSION_REQUEST_LIST starts a new one
    items = survey_items(20)
    vport = free_udp_port()
    with MavsdkVehicle(vport) as vehicle, Link(f"udpout:127.0.0.1:{vport}") as link:
        ts, tc = link.wait_vehicle(10)
        MissionClient(link, ts, tc, TransferOptions()).upload(items)
        vehicle.wait_mission()

        def answers(wait):
            got, end = [], time.monotonic() + wait
            while time.monotonic() < end:
                m = link.recv(max(0.0, end - time.monotonic()))
                if m is not None and m.get_type() in ("MISSION_ITEM_INT", "MISSION_COUNT"):
                    got.append(m.seq if m.get_type() == "MISSION_ITEM_INT" else "COUNT")
            return got

        def ask(*seqs, wait=0.3):  # the items answered (the vehicle also repeats its COUNT until a request)
            for s in seqs:
                link.send(mavlink.MAVLink_mission_request_int_message(ts, tc, s, 0))
            return [a for a in answers(wait) if a != "COUNT"]

        link.send(mavlink.MAVLink_mission_request_list_message(ts, tc, 0))
        assert "COUNT" in answers(0.3)
        assert ask(0, 1, 2, 3, 4, 5, 6, 7) == list(range(8))   # a burst, answered in order
        assert ask(10) == []                                    # beyond its position (8)
        assert ask(3, 4) == [3, 4]                              # at or below it, and it moves back
        assert ask(7) == []                                     # now beyond (5)
        assert ask(5, 5, 5, 5, 5) == [5] * 5                   # five in a row are answered
        assert ask(5) == [] and ask(6) == []                    # the sixth ends the transfer
        link.send(mavlink.MAVLink_mission_request_list_message(ts, tc, 0))
        assert "COUNT" in answers(0.3)


def test_lossy_download_never_makes_the_vehicle_end_its_transfer():
    # MAVSDK's vehicle ends a download on the sixth request in a row for one seq (test above). Every
    # round of the client asks for at least two different seqs, so even at 30 % loss the requests that
    # reach the vehicle never repeat one seq six times in a row, and the read gets all 150 items. (One
    # attempt nearly always does; when a single item is left, each round gets it with odds 0.7 x 0.7,
    # so a few reads in a hundred end that attempt after six rounds -- the second keeps the items.)
    import random
    items = survey_items(150)
    up_parser = mavlink.MAVLink(None)
    rng = random.Random(5)
    state = {"on": False}
    arrived: list[int] = []

    def lossy_up(d, data):
        if not state["on"] or d != "up":
            return False
        if rng.random() < 0.3:
            up_parser.parse_buffer(data)
            return True
        arrived.extend(_requests(data, up_parser))
        return False

    held = _upload_then_read(items, lossy_up, state, TransferOptions(), attempts=2, read_loss=(0.0, 0.3))
    assert compare_items(items, held, "generic") == []
    runs, longest = 1, 1
    for a, b in zip(arrived, arrived[1:]):
        runs = runs + 1 if a == b else 1
        longest = max(longest, runs)
    assert len(arrived) > len(items) and longest < 6, longest


def test_download_restarts_a_vehicle_whose_transfer_ended_within_one_attempt():
    # everything we send is lost for 3 s after item 40 arrives: MAVSDK's vehicle ends its idle transfer
    # (2.5 s) and then answers no request; one attempt must see that, restart it with
    # MISSION_REQUEST_LIST and finish with the items it already holds
    items = survey_items(80)
    down_parser, up_parser = mavlink.MAVLink(None), mavlink.MAVLink(None)
    state = {"on": False, "cut_until": None, "counts": 0}

    def outage(d, data):
        if not state["on"]:
            return False
        now = time.monotonic()
        if d == "down":
            msgs = down_parser.parse_buffer(data) or []
            if state["cut_until"] is None and any(m.get_type() == "MISSION_ITEM_INT" and m.seq == 40 for m in msgs):
                state["cut_until"] = now + 3.0
            state["counts"] += sum(m.get_type() == "MISSION_COUNT" for m in msgs)
            return False
        up_parser.parse_buffer(data)
        return state["cut_until"] is not None and now < state["cut_until"]

    held = _upload_then_read(items, outage, state, TransferOptions(timeout_s=5.0), attempts=1)
    assert state["cut_until"] is not None and state["counts"] >= 2  # the vehicle started a second transfer
    assert compare_items(items, held, "generic") == []


def test_download_that_never_gets_one_item_ends_with_that_item_named():
    # every answer for item 7 is lost while the vehicle answers all the others: rounds keep getting
    # answers, but no progress -- the attempt must still end, naming the item (and not hang)
    import signal
    items = survey_items(30)
    down_parser = mavlink.MAVLink(None)
    state = {"on": False}

    def lose_item_7(d, data):
        if not state["on"] or d != "down" or mavlink_msgid(data) != mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT:
            return False
        return any(m.seq == 7 for m in down_parser.parse_buffer(data) or [])

    def hung(*_):
        raise TimeoutError("the download did not end")

    old = signal.signal(signal.SIGALRM, hung)
    signal.alarm(60)
    try:
        with pytest.raises(LinkError, match="download failed after 2 attempts: no item 7 from the vehicle"):
            _upload_then_read(items, lose_item_7, state, TransferOptions(timeout_s=0.5), attempts=2)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
