"""Connection URLs, the progress bar, and transfer options from the command line."""

from __future__ import annotations

import io

import pytest

from conftest import FIXTURES, free_udp_port
from uavmission.cli.link import ProgressBar
from uavmission.errors import InputError
from uavmission.link.connection import pymavlink_device
from uavmission.mavlink import mavutil


@pytest.mark.parametrize("url,device,baud", [
    ("udpin://0.0.0.0:14550", "udpin:0.0.0.0:14550", 57600),
    ("udp://:14540", "udpin::14540", 57600),
    ("udpout:10.0.0.2:14550", "udpout:10.0.0.2:14550", 57600),
    ("tcp://127.0.0.1:5760", "tcp:127.0.0.1:5760", 57600),
    ("serial:///dev/ttyUSB0:921600", "/dev/ttyUSB0", 921600),
    ("/dev/ttyACM0,115200", "/dev/ttyACM0", 115200),
    ("COM3", "COM3", 57600),
])
def test_urls(url, device, baud):
    assert pymavlink_device(url) == (device, baud)


def test_udp_devices_open_with_pymavlink():
    port = free_udp_port()
    for url in (f"udpin://127.0.0.1:{port}", f"udpout://127.0.0.1:{port + 1}"):
        dev, _ = pymavlink_device(url)
        conn = mavutil.mavlink_connection(dev)
        conn.close()


@pytest.mark.parametrize("bad", ["", "udpin://nohost", "tcp:127.0.0.1"])
def test_bad_urls(bad):
    with pytest.raises(InputError):
        pymavlink_device(bad)


def test_progress_bar_draws_only_when_enabled():
    s = io.StringIO()
    bar = ProgressBar(True, s)
    bar("upload", 0, 4)
    bar("upload", 4, 4)
    out = s.getvalue()
    assert out.startswith("\r  upload [") and out.endswith("] 4/4\n") and "#" * 30 in out
    quiet = io.StringIO()
    ProgressBar(False, quiet)("upload", 2, 4)
    assert quiet.getvalue() == ""


def test_bad_transfer_options_are_input_errors(capsys):
    from uavmission.cli import main
    plan = FIXTURES / "link" / "ArduPilotSITL-ArduPlane.plan"
    assert main(["upload", str(plan), "--connect", "udpout:127.0.0.1:9", "--copies", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "copies >= 1" in err[0]
    assert main(["download", "--connect", "udpout:127.0.0.1:9", "-o", "x.plan", "--window", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "window >= 1" in err[0]


# --- bad input on the command line: exit code, one stderr line naming the problem, no file written


def _one_error_line(capsys) -> str:
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1, cap.err
    assert "Traceback" not in cap.err and "Traceback" not in cap.out
    assert err[0].startswith("uavmission: error: ")
    return err[0]


def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


PLAN = FIXTURES / "link" / "ArduPilotSITL-ArduPlane.plan"


@pytest.mark.parametrize("url", ["bogus:zzz", "udpin:127.0.0.1:zz", "tcp://localhost", "ws://x:1",
                                 "udpout:127.0.0.1:70000", "/dev/ttyUSB0:fast"])
def test_malformed_connect_url_is_bad_input(capsys, tmp_path, url):
    from uavmission.cli import main
    log = tmp_path / "log.tlog"
    assert main(["upload", str(PLAN), "--connect", url, "--tlog", str(log)]) == 2
    line = _one_error_line(capsys)
    assert f"--connect {url}" in line and "udpin:HOST:PORT" in line and "tcp:HOST:PORT" in line
    assert "DEVICE" in line and "int()" not in line
    assert _listing(tmp_path) == []


@pytest.mark.parametrize("cmd", [["download", "-o", "OUT/x.plan"], ["clear"]])
def test_malformed_connect_url_download_and_clear(capsys, tmp_path, cmd):
    from uavmission.cli import main
    cmd = [c.replace("OUT", str(tmp_path)) for c in cmd]
    assert main(cmd + ["--connect", "bogus:zzz"]) == 2
    assert "--connect bogus:zzz" in _one_error_line(capsys)
    assert _listing(tmp_path) == []


def test_ordinary_file_as_serial_device_is_refused(capsys, tmp_path):
    """pymavlink would replay an existing file as a log instead of opening a port."""
    from uavmission.cli import main
    assert main(["clear", "--connect", str(PLAN)]) == 2
    assert "ordinary file, not a serial device" in _one_error_line(capsys)


def test_upload_of_a_directory_says_so(capsys, tmp_path):
    from uavmission.cli import main
    (tmp_path / "mission.plan").mkdir()
    assert main(["upload", str(tmp_path / "mission.plan"), "--connect", f"udpin:127.0.0.1:{free_udp_port()}",
                 "--heartbeat-timeout", "0.2"]) == 2
    line = _one_error_line(capsys)
    assert "is a directory" in line and "no such file" not in line


@pytest.mark.parametrize("cmd", [
    ["upload", str(PLAN), "--tlog", "DIR"],
    ["download", "-o", "DIR/onboard.plan", "--tlog", "DIR"],
    ["download", "-o", "DIR", "--tlog", "DIR/x.tlog"],
    ["clear", "--tlog", "DIR"],
    ["upload", str(PLAN), "--tlog", "DIR/missing/x.tlog"],
])
def test_output_paths_are_checked_before_the_link_opens(capsys, tmp_path, cmd):
    """A directory (or a missing folder) as --tlog / -o: exit 2 at once, no link opened, nothing written.

    The vehicle side is absent and the heartbeat timeout long: reaching the link
    would fail differently (exit 1, after the timeout).
    """
    from uavmission.cli import main
    out = tmp_path / "out"
    out.mkdir()
    cmd = [c.replace("DIR", str(out)) for c in cmd]
    rc = main(cmd + ["--connect", f"udpin:127.0.0.1:{free_udp_port()}", "--heartbeat-timeout", "30"])
    assert rc == 2
    line = _one_error_line(capsys)
    assert str(out) in line and ("is a directory" in line or "does not exist" in line)
    assert _listing(out) == [] and _listing(tmp_path) == ["out"]


def test_heartbeat_timeout_is_one_clear_line(capsys, tmp_path):
    from uavmission.cli import main
    port = free_udp_port()
    assert main(["upload", str(PLAN), "--connect", f"udpin:127.0.0.1:{port}", "--heartbeat-timeout", "0.3"]) == 1
    line = _one_error_line(capsys)
    assert f"udpin:127.0.0.1:{port}" in line and "no autopilot HEARTBEAT within 0.3 s" in line
    assert _listing(tmp_path) == []
