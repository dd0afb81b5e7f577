"""Test set-up: the fixtures folder, stress sizing, free ports, real-firmware (SITL) tests."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest


os.environ.setdefault("MAVLINK20", "1")
if os.environ.get("PYTEST_XDIST_WORKER"):
    # the xdist workers already fill the cores, and the simulators the SITL tests start need theirs
    # (PX4 SITL runs in real time): each worker computes on one thread
    os.environ.setdefault("UAVMISSION_THREADS", "1")

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = Path(__file__).resolve().parent / "fixtures"

#: ``make test`` runs stress tests small and seeded; ``make stress`` runs them full
FULL_STRESS = os.environ.get("UAVMISSION_STRESS", "") == "full"


def stress_size(small: int, full: int) -> int:
    """The number of trials/instances a stress test runs."""
    return full if FULL_STRESS else small


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- real firmware: ArduPlane SITL (UAVMISSION_ARDUPLANE) and PX4 SITL (UAVMISSION_PX4) ----------
# Tests marked ``arduplane`` / ``px4`` run against the real autopilot when the environment names
# one (``.ci/run`` does when it finds them), and are otherwise left out with one summary line.

_FIRMWARE_MARKS = {"arduplane": ("ardupilot", "UAVMISSION_ARDUPLANE"), "px4": ("px4", "UAVMISSION_PX4")}
_left_out: dict[str, int] = {}


def pytest_configure(config):
    config.addinivalue_line("markers", "arduplane: needs ArduPlane SITL (UAVMISSION_ARDUPLANE)")
    config.addinivalue_line("markers", "px4: needs PX4 SITL (UAVMISSION_PX4)")


def pytest_collection_modifyitems(config, items):
    from uavmission.sitl import launch

    keep, drop = [], []
    for item in items:
        missing = [env for mark, (fw, env) in _FIRMWARE_MARKS.items()
                   if item.get_closest_marker(mark) is not None and not launch.available(fw)]
        if missing:
            drop.append(item)
            for env in missing:
                _left_out[env] = _left_out.get(env, 0) + 1
        else:
            keep.append(item)
            if any(item.get_closest_marker(mark) is not None for mark in _FIRMWARE_MARKS):
                # one xdist worker runs every SITL test, one at a time: PX4 SITL has fixed ports,
                # and the link tests time the vehicle's protocol on a machine that is not also
                # running another simulator
                item.add_marker(pytest.mark.xdist_group("sitl"))
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep


def pytest_terminal_summary(terminalreporter):
    from uavmission.sitl import launch

    if _left_out:
        what = ", ".join(f"{n} need {env}" for env, n in sorted(_left_out.items()))
        terminalreporter.write_line(f"real-firmware tests not run ({what}; see docs/sitl.md)")
    elif terminalreporter.config.getoption("numprocesses", None):
        # under pytest-xdist the workers collect: say which firmware is missing, without a count
        unset = [env for fw, env in _FIRMWARE_MARKS.values() if not launch.available(fw)]
        if unset:
            terminalreporter.write_line(f"real-firmware tests not run ({', '.join(unset)} not set; see docs/sitl.md)")


@pytest.fixture
def sitl_factory():
    """Start SITLs (``sitl_factory(SitlSpec(...))``); every one started is stopped after the test."""
    from uavmission.sitl import launch

    started = []

    def make(spec=None, **kw):
        s = launch.start(spec or launch.SitlSpec(), **kw)
        started.append(s)
        return s

    yield make
    for s in started:
        s.stop()
