"""Upload, download, verify, fence and rally, clear -- on the real firmware (ArduPlane and PX4 SITL).

Run when UAVMISSION_ARDUPLANE / UAVMISSION_PX4 name the simulators (``.ci/run`` sets them when it
finds them), else left out with one summary line. Each firmware runs once per module at real speed,
behind the seeded lossy relay (``uavmission.bench.sitl_link``); the truth about what the vehicle
holds is read by MAVSDK's own MissionRaw client over a clean second way in (ArduPlane's SERIAL1,
PX4's onboard link), never by the code under test.
"""

from __future__ import annotations

import contextlib
import json
import re
import time

import pytest

from conftest import FIXTURES, stress_size
from uavmission.bench.sitl_link import _wait_ready, run_sitl_trial, sitl_link, trial_items
from uavmission.cli import main
from uavmission.errors import LinkError
from uavmission.link.compare import compare_items, matching_prefix
from uavmission.link.connection import Link
from uavmission.link.protocol import MissionClient, MissionResultError, TransferOptions, UploadFailed, upload_mission
from uavmission.link.relay import mavlink_msgid
from uavmission.mavlink import mavlink
from uavmission.mission import FENCE, MISSION, RALLY, Mission

TARGETS = FIXTURES / "mission" / "sitl_flights_targets.csv"


@pytest.fixture(scope="module")
def ap():
    with sitl_link("ardupilot") as v:
        _wait_ready(v)
        yield v


@pytest.fixture(scope="module")
def px4():
    with sitl_link("px4") as v:
        _wait_ready(v)
        yield v


@pytest.fixture(scope="module")
def zigzag(tmp_path_factory):
    """The issue's zig-zag mission (159 items, RTL end), planned once for the module's CLI uploads."""
    plan = tmp_path_factory.mktemp("zigzag") / "zigzag.plan"
    assert main(["plan", str(TARGETS), "--airspeed", "22", "--firmware", "ardupilot", "--placement", "plain",
                 "-o", str(plan)]) == 0
    return plan


def _client(v, link, **options):
    ts, tc = link.wait_vehicle(30)
    return MissionClient(link, ts, tc, TransferOptions(**options), firmware=v.firmware)


def _recorded_lists():
    """The item lists the fixture recordings used (tests/fixtures/link/record_sitl_tlogs.py)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("record_sitl_tlogs", FIXTURES / "link" / "record_sitl_tlogs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _fence_rally(firmware):
    lists = _recorded_lists()
    return (lists.ARDUPILOT_FENCE if firmware == "ardupilot" else lists.PX4_FENCE), lists.RALLY_ITEMS


# --- ArduPlane ---------------------------------------------------------------------------------

@pytest.mark.arduplane
@pytest.mark.parametrize("extra", [[], ["--copies", "2", "--lookahead", "1"]], ids=["defaults", "copies"])
def test_cli_upload_verify_then_download_on_arduplane(ap, zigzag, tmp_path, capsys, extra):
    """The issue's zig-zag mission (159 items, RTL end) with --verify, then a download: both work."""
    ap.set_faults(0.0)
    capsys.readouterr()
    code = main(["upload", str(zigzag), "--connect", ap.url, "--verify", "--json", *extra])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["ok"] and out["verified"] and out["transfers"][0]["count"] == 159, out
    assert out["firmware"] == "ardupilot"
    down = tmp_path / "onboard.plan"
    assert main(["download", "--connect", ap.url, "-o", str(down)]) == 0
    from uavmission.formats import read_mission
    held = read_mission(str(down))
    truth = ap.truth()
    assert len(held.items) == len(truth) == 159
    assert compare_items(truth, list(held.items), "generic") == []  # our download = MAVSDK's
    assert truth[-1].command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH


@pytest.mark.arduplane
def test_a_mission_planned_for_another_firmware_is_refused_before_any_transfer(ap, tmp_path, capsys):
    """A PX4 mission's item 0 is its first waypoint; ArduPlane would take it for its home and never fly it."""
    from uavmission.formats import write_mission
    ap.set_faults(0.0)
    before = ap.truth()
    plan = tmp_path / "px4.plan"
    write_mission(str(plan), Mission(items=trial_items(20, 2), firmware="px4"))
    code = main(["upload", str(plan), "--connect", ap.url])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "vehicle is ArduPilot, which takes item 0 as its home" in err[0]
    assert compare_items(before, ap.truth(), "generic") == []   # nothing was sent


@pytest.mark.arduplane
def test_fence_rally_and_clear_on_arduplane(ap):
    _fence_and_rally_then_clear(ap)


@pytest.mark.arduplane
def test_failed_upload_says_what_arduplane_holds_and_clears_it(ap, zigzag, capsys):
    """Items 80.. never reach the vehicle: ArduPlane keeps the 80 new items it got followed by the
    previous mission's; the one-line error and --json say so, and as the vehicle is not armed the
    list is cleared."""
    ap.set_faults(0.0)
    old = trial_items(120, 1)
    with Link(ap.url) as link:
        upload_mission(_client(ap, link), Mission(items=old, firmware="ardupilot"))
    ap.set_faults(0.0, drop_filter=_drop_items_from(80))
    code = main(["upload", str(zigzag), "--connect", ap.url, "--timeout-ms", "500",
                 "--attempts", "2", "--json"])
    captured = capsys.readouterr()
    out, err = json.loads(captured.out), captured.err.strip().splitlines()
    assert code == 1 and not out["ok"] and len(err) == 1
    assert out["vehicle_holds"] == {"kind": "empty", "sent": 159, "held": out["vehicle_holds"]["held"],
                                    "new_items": 0} and out["vehicle_holds"]["held"] <= 1
    assert ("incomplete: the vehicle holds 80 of 159 new items, followed by 40 items of the previous mission "
            "(checked by download); do not fly; the vehicle's mission list was cleared so that no part of it "
            "can be flown") in err[0]
    ap.set_faults(0.0)
    assert len(ap.truth()) <= 1                                 # nothing but (maybe) its home


@pytest.mark.arduplane
def test_link_dying_half_way_is_reported_as_unknown_and_the_mix_is_real(ap, capsys):
    """The link goes dead in the middle of the transfer: nothing can be read back, so the outcome is
    "unknown -- do not fly"; the vehicle (read over the clean way in) does hold a mixed mission."""
    ap.set_faults(0.0)
    old, new = trial_items(100, 3), trial_items(100, 4)
    with Link(ap.url) as link:
        upload_mission(_client(ap, link), Mission(items=old, firmware="ardupilot"))
    parser = mavlink.MAVLink(None)

    def cut_at_item_50(direction, data):
        if direction == "up" and mavlink_msgid(data) == mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT:
            if any(m.seq >= 50 for m in parser.parse_buffer(data) or []):
                ap.relay.cut = True
        return False

    ap.set_faults(0.0, drop_filter=cut_at_item_50)
    try:
        with Link(ap.url) as link:
            client = _client(ap, link, timeout_s=0.5, attempts=2)
            with pytest.raises(UploadFailed, match="is unknown: it could not be read back either; do not fly"):
                upload_mission(client, Mission(items=new, firmware="ardupilot"))
    finally:
        ap.relay.cut = False
        ap.set_faults(0.0)
    truth = ap.truth()
    k = matching_prefix(new, truth, "ardupilot")
    assert len(truth) == 100 and 40 <= k < 100 and compare_items(old[k:], truth[k:], "ardupilot") == []
    # the link is back: a download shows the mix, and uploading again repairs it
    with Link(ap.url) as link:
        upload_mission(_client(ap, link), Mission(items=new, firmware="ardupilot"), verify=True)
    assert compare_items(new, ap.truth(), "ardupilot") == []


@pytest.mark.arduplane
def test_more_items_than_arduplane_stores_is_refused_before_anything_is_written(ap):
    ap.set_faults(0.0)
    before = trial_items(30, 5)
    with Link(ap.url) as link:
        client = _client(ap, link)
        upload_mission(client, Mission(items=before, firmware="ardupilot"))
        with pytest.raises(MissionResultError, match=r"stores at most \d+ items .*this list has 700; nothing was "
                                                     r"written") as exc:
            upload_mission(client, Mission(items=trial_items(700, 6), firmware="ardupilot"))
    assert 100 < exc.value.capacity < 700
    assert compare_items(before, ap.truth(), "ardupilot") == []  # the previous mission, untouched


@pytest.mark.arduplane
def test_cli_says_before_and_after_that_700_items_do_not_fit_arduplane(ap, tmp_path, capsys):
    """Before: `validate --max-items 655` refuses the list; after: `upload` stops at the vehicle's NO_SPACE
    with one line naming its capacity and that the previous mission stays (it does, read by MAVSDK)."""
    from uavmission.formats import write_mission
    ap.set_faults(0.0)
    before = trial_items(25, 11)
    with Link(ap.url) as link:
        upload_mission(_client(ap, link), Mission(items=before, firmware="ardupilot"))
    plan = tmp_path / "m700.plan"
    write_mission(str(plan), Mission(items=trial_items(700, 12), firmware="ardupilot"))
    assert main(["validate", str(plan), "--firmware", "ardupilot", "--max-items", "655"]) == 1
    assert "too-many-items  700 items; the budget is 655" in capsys.readouterr().out
    code = main(["upload", str(plan), "--connect", ap.url, "--verify"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1, err
    assert ('the vehicle stores at most 655 items ("Only 655 items are supported"), this list has 700; nothing '
            'was written, the vehicle keeps what it held') in err[0]
    assert compare_items(before, ap.truth(), "ardupilot") == []


@contextlib.contextmanager
def _upload_held_open_by_another_system(v, count: int = 20):
    """A second ground station (system 254) on ArduPlane's SERIAL1 sends MISSION_COUNT and never an item.

    ArduPlane then denies every other system's MISSION_COUNT until it gives this upload up, 8 s
    without an item (``upload_timeout_ms``); yields the time its first request for item 0 came.
    ``count`` above the vehicle's list keeps that list whole (a COUNT cuts a longer list to it).
    """
    from uavmission.mavlink import mavutil
    conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{5762 + 10 * v.sitl.instance}", source_system=254,
                                      source_component=190, autoreconnect=False)
    try:
        hb = conn.wait_heartbeat(timeout=10)
        assert hb is not None, "no HEARTBEAT on ArduPlane's SERIAL1"
        deadline = time.monotonic() + 10
        while True:
            assert time.monotonic() < deadline, "ArduPlane never asked the other ground station for an item"
            conn.mav.send(mavlink.MAVLink_mission_count_message(hb.get_srcSystem(), hb.get_srcComponent(),
                                                                count, MISSION))
            req = conn.recv_match(type=["MISSION_REQUEST", "MISSION_REQUEST_INT"], blocking=True, timeout=1.0)
            if req is not None and req.target_system == 254 and req.seq == 0:
                break
        yield time.monotonic()
    finally:
        conn.close()


@pytest.mark.arduplane
def test_upload_waits_while_arduplane_receives_another_ground_stations_upload(ap):
    """DENIED before the first request: another system's upload holds the vehicle; ours is retried
    once a second and goes through when ArduPlane drops the other one (8 s after its COUNT)."""
    ap.set_faults(0.0)
    ours = trial_items(8, 13)
    with Link(ap.url) as link:
        client = _client(ap, link)
        with _upload_held_open_by_another_system(ap) as held_from:
            report = client.upload(ours)
            waited = time.monotonic() - held_from
        assert any("MISSION_COUNT answered MAV_MISSION_DENIED" in note for note in report.notes), report.notes
        assert report.attempts == 1 and 5.0 < waited < 12.0, (waited, report.notes)
        assert compare_items(ours, client.download(), "ardupilot") == []


@pytest.mark.arduplane
def test_upload_denied_for_longer_than_the_ready_timeout_fails_in_one_line(ap, tmp_path, capsys):
    """With --ready-timeout 3 (under ArduPlane's 8 s) the other system's upload outlasts ours: one
    line naming DENIED and the time retried, and the vehicle keeps the mission it had."""
    from uavmission.formats import write_mission
    ap.set_faults(0.0)
    before = trial_items(6, 14)
    plan = tmp_path / "ours.plan"
    write_mission(str(plan), Mission(items=trial_items(8, 15), firmware="ardupilot"))
    with Link(ap.url) as link:
        upload_mission(_client(ap, link), Mission(items=before, firmware="ardupilot"))
    capsys.readouterr()
    with _upload_held_open_by_another_system(ap):
        code = main(["upload", str(plan), "--connect", ap.url, "--ready-timeout", "3"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1, err
    assert "refused by the vehicle: MAV_MISSION_DENIED" in err[0] and "still refused after retrying for" in err[0]
    assert re.search(r"retrying for [34] s: the vehicle may be receiving an upload from another ground station",
                     err[0]), err[0]
    with Link(ap.url) as link:      # the download waits out the other upload's DENIED too
        assert compare_items(before, _client(ap, link).download(), "ardupilot") == []


@pytest.mark.arduplane
def test_denied_to_our_own_download_request_mid_upload_does_not_end_it(ap):
    """A MISSION_REQUEST_LIST of ours reaching ArduPlane while it receives our upload (what a
    settling download after a timed-out attempt does) is answered DENIED; the upload goes on to
    the vehicle's ACCEPTED in the same attempt, and the vehicle holds the list (read by MAVSDK)."""
    ap.set_faults(0.0)
    ours = trial_items(12, 16)
    with Link(ap.url) as link:
        ts, tc = link.wait_vehicle(30)
        sent = []

        def request_list_once(phase, done, total):
            if phase == "upload" and not sent:
                sent.append(done)
                link.send(mavlink.MAVLink_mission_request_list_message(ts, tc, MISSION))

        client = MissionClient(link, ts, tc, TransferOptions(), firmware="ardupilot", progress=request_list_once)
        report = client.upload(ours)
    assert sent == [0] and report.attempts == 1, report.notes
    assert any("MAV_MISSION_DENIED after the vehicle asked for items" in n for n in report.notes), report.notes
    assert compare_items(ours, ap.truth(), "ardupilot") == []


@pytest.mark.arduplane
@pytest.mark.stress
@pytest.mark.parametrize("n_full,n_small,loss", [(650, 150, 0.2), (200, 100, 0.3)], ids=["650@20%", "200@30%"])
def test_lossy_upload_and_verify_on_arduplane(ap, n_full, n_small, loss):
    """Through loss, duplication (5 %) and reordering (5 %): verified nearly always, never a lie.
    (650 items: this SITL stores at most 655, so the 700 of the MAVSDK runs do not fit.)"""
    _stress(ap, n_full, n_small, loss)


# --- PX4 ---------------------------------------------------------------------------------------

@pytest.mark.px4
def test_upload_verify_then_download_on_px4(px4, tmp_path, capsys):
    """PX4's rewriting (take-off pitch dropped, yaw wrapped, *_INT frames ...) passes --verify."""
    PX4_MISSION = _recorded_lists().PX4_MISSION
    px4.set_faults(0.0)
    with Link(px4.url) as link:
        client = _client(px4, link)
        summary = upload_mission(client, Mission(items=tuple(PX4_MISSION), firmware="px4"), verify=True)
        assert summary["verified"] and summary["firmware"] == "px4"
    assert compare_items(PX4_MISSION, px4.truth(), "px4") == []
    code = main(["download", "--connect", px4.url, "-o", str(tmp_path / "px4.plan"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["items"] == len(PX4_MISSION) and out["firmware"] == "px4"


@pytest.mark.px4
def test_lost_parameter_answers_are_asked_for_again_on_px4(px4):
    """The relay loses PX4's first five PARAM_VALUE answers (on a busy link the reader's socket
    drops datagrams too): reading, and setting, MIS_TKO_LAND_REQ still succeed, the request
    repeated within the timeout."""
    from uavmission.link.params import read_param, set_param
    parser = mavlink.MAVLink(None)
    lost = []

    def drop(direction, data):
        if direction != "down" or len(lost) >= 5:
            return False
        if any(m.get_type() == "PARAM_VALUE" for m in parser.parse_buffer(data) or []):
            lost.append(data)
            return True
        return False

    px4.set_faults(0.0, drop_filter=drop)
    try:
        with Link(px4.url) as link:
            ts, tc = link.wait_vehicle(30)
            assert read_param(link, ts, tc, "MIS_TKO_LAND_REQ") == 2.0 and len(lost) == 5
            lost.clear()
            assert set_param(link, ts, tc, "MIS_TKO_LAND_REQ", 2) == 2.0 and len(lost) == 5
    finally:
        px4.set_faults(0.0)


@pytest.mark.px4
def test_fence_rally_and_clear_on_px4(px4):
    _fence_and_rally_then_clear(px4)


@pytest.mark.px4
def test_px4_aborts_a_windowed_download_through_loss_and_the_default_one_does_not(px4):
    """PX4 aborts a download on any request but the expected seq or the one before: several requests
    in flight are fine while none is lost, but a lost one followed by the next aborts the transfer."""
    px4.set_faults(0.0)
    items = trial_items(40, 7)
    with Link(px4.url) as link:
        upload_mission(_client(px4, link), Mission(items=items, firmware="px4"))
        assert compare_items(items, _client(px4, link, window=4).download(), "px4") == []  # clean: fine
    px4.set_faults(0.2, seed=13)
    with Link(px4.url) as link:
        windowed = _client(px4, link, window=4, attempts=1)
        with pytest.raises(LinkError, match="aborted the download: MAV_MISSION_ERROR"):
            windowed.download()
        time.sleep(0.5)
        strict = _client(px4, link)                            # PX4's HEARTBEAT: one request in flight
        assert compare_items(items, strict.download(), "px4") == []
        assert strict.statustext == [] or not any("unexpected" in t for t in strict.statustext[-1:])


@pytest.mark.px4
def test_failed_upload_on_px4_leaves_the_previous_mission(px4):
    """PX4 takes a new mission only once all of it arrived: a failed upload leaves the previous one."""
    px4.set_faults(0.0)
    old, new = trial_items(60, 8), trial_items(90, 9)
    with Link(px4.url) as link:
        upload_mission(_client(px4, link), Mission(items=old, firmware="px4"))
    px4.set_faults(0.0, drop_filter=_drop_items_from(40))
    with Link(px4.url) as link:
        client = _client(px4, link, timeout_s=0.5, attempts=2)
        with pytest.raises(UploadFailed, match="still holds another mission of 60 items, not this one") as exc:
            upload_mission(client, Mission(items=new, firmware="px4"))
    assert exc.value.state.kind == "other"
    px4.set_faults(0.0)
    assert compare_items(old, px4.truth(), "px4") == []


@pytest.mark.px4
@pytest.mark.stress
@pytest.mark.parametrize("n_full,n_small,loss", [(700, 150, 0.2), (200, 100, 0.3)], ids=["700@20%", "200@30%"])
def test_lossy_upload_and_verify_on_px4(px4, n_full, n_small, loss):
    _stress(px4, n_full, n_small, loss)


# --- shared ------------------------------------------------------------------------------------

def _drop_items_from(first_seq):
    """A relay filter dropping every mission MISSION_ITEM_INT with seq >= ``first_seq`` on the way up."""
    parser = mavlink.MAVLink(None)

    def drop(direction, data):
        if direction != "up" or mavlink_msgid(data) != mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT:
            return False
        return any(m.seq >= first_seq and m.mission_type == MISSION for m in parser.parse_buffer(data) or [])
    return drop


def _fence_and_rally_then_clear(v):
    fence, rally = _fence_rally(v.firmware)
    items = trial_items(12, 10)
    v.set_faults(0.2, 0.05, 0.05, seed=12)
    with Link(v.url) as link:
        client = _client(v, link)
        summary = upload_mission(client, Mission(items=items, firmware=v.firmware, fence=tuple(fence),
                                                 rally=tuple(rally)), verify=True)
        assert summary["verified"] and [t["mission_type"] for t in summary["transfers"]][:3] == \
            ["mission", "fence", "rally"]
    v.set_faults(0.0)
    assert compare_items(items, v.truth(MISSION), v.firmware) == []
    assert len(v.truth(RALLY)) == len(rally)
    with Link(v.url) as link:
        client = _client(v, link)
        client.clear()
        assert len(client.download(MISSION)) <= (1 if v.firmware == "ardupilot" else 0)
        assert client.download(FENCE) == [] and client.download(RALLY) == []
    assert len(v.truth(MISSION)) <= 1 and v.truth(RALLY) == []


def _stress(v, n_full, n_small, loss):
    trials = stress_size(1, 100)
    n = stress_size(n_small, n_full)
    results = [run_sitl_trial(v, n, loss, seed=100 + k) for k in range(trials)]
    secs = sorted(r["seconds"] for r in results if r["ok"])
    print(f"\n{v.firmware} stress {n} items @ {loss:.0%}: {sum(r['ok'] for r in results)}/{trials} verified, "
          f"{sum(r['unverified'] for r in results)} unverified, {sum(r['lie'] for r in results)} lies; seconds "
          f"median {secs[len(secs) // 2] if secs else float('nan'):.1f} max {secs[-1] if secs else float('nan'):.1f}"
          f"; errors {[r['error'] for r in results if not r['ok']]}")
    lies = [r for r in results if r["lie"]]
    assert not lies, lies
    ok = sum(r["ok"] for r in results)
    assert ok >= (trials if trials == 1 else int(0.95 * trials)), [r["error"] for r in results if not r["ok"]]
