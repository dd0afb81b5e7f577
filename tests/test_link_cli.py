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
