"""Start and stop a simulated autopilot (ArduPlane SITL, PX4 SITL with SIH) for a run.

Tests, benchmarks and ``uavmission sitl start`` start the real firmware from here, each
instance in its own working folder, and stop it by its process group when done. Where
the firmware is comes from the environment (never from a path in this project):

* ``UAVMISSION_ARDUPLANE`` -- an ArduPlane SITL binary (ArduPilot's
  ``./waf configure --board sitl && ./waf plane`` gives ``build/sitl/bin/arduplane``).
  It runs ``--model plane`` with ArduPilot's own SITL plane parameters
  (``Tools/autotest/models/plane.parm``, shipped as ``uavmission/data/arduplane_sitl.parm``),
  then any extra parameter files and the parameters given here.
* ``UAVMISSION_PX4`` -- a PX4 SITL build (``make px4_sitl_default`` gives
  ``build/px4_sitl_default`` with ``bin/px4`` and ``etc/``): that folder, its ``bin/px4``,
  or a start script beside ``bin/`` and ``etc/``. It runs the SIH simulator with the
  fixed-wing airframe 10041 (``sihsim_airplane``).

Instances: ArduPlane's ``-I N`` moves its TCP ports to 5760 + 10 N (also 5762/5763 + 10 N);
PX4's ``-i N`` listens for a ground station on UDP 18570 + N. An instance number is taken
under a lock file (``$TMPDIR/uavmission-sitl-<firmware>-<N>.lock``) held for the life of
the run, with its ports checked free, so parallel runs never collide.

How to reach it: ArduPlane on ``tcp:127.0.0.1:5760+10N`` (or over UDP with
``serial0="udpclient:HOST:PORT"``, SITL then sends to that port: the place for a lossy
relay); PX4 on ``udpin:127.0.0.1:24550+N``. PX4's ground-station link sends to the first
address that talks to it and keeps it (measured on PX4 SITL: a second client on another
port hears nothing), so the start-up check talks to it from that fixed port, and every
later ``udpin`` client on the same port is answered.
"""

from __future__ import annotations

import fcntl
import math
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from ..errors import InputError, LinkError

ENV_ARDUPLANE = "UAVMISSION_ARDUPLANE"
ENV_PX4 = "UAVMISSION_PX4"

#: the airfield of ArduPilot's and PX4's default SITL home (Zurich): lat, lon (deg), alt AMSL (m), yaw (deg)
DEFAULT_HOME = (47.397742, 8.545594, 488.0, 0.0)

#: ArduPilot's SITL plane parameters (Tools/autotest/models/plane.parm)
ARDUPLANE_DEFAULTS = Path(__file__).resolve().parent.parent / "data" / "arduplane_sitl.parm"

#: instance numbers tried when none is given (ArduPlane: ports up to 5760 + 10 * 89; PX4 keeps its
#: own port scheme only below 10)
AUTO_INSTANCES = {"ardupilot": range(10, 90), "px4": range(1, 10)}


@dataclass(frozen=True)
class SitlSpec:
    """What to start.

    * ``firmware``: "ardupilot" (ArduPlane SITL) or "px4" (PX4 SITL, SIH fixed wing);
    * ``home``: (lat deg, lon deg, alt m AMSL, yaw deg);
    * ``speedup``: simulated seconds per wall second (ArduPlane ``--speedup``, PX4
      ``PX4_SIM_SPEED_FACTOR``);
    * ``params``: parameters set at start, NAME -> value (ArduPlane: a defaults file after
      the SITL ones; PX4: ``PX4_PARAM_NAME`` at start-up);
    * ``param_files``: more ArduPilot parameter files (``NAME VALUE`` / ``NAME,VALUE`` lines),
      applied before ``params``;
    * ``serial0``: ArduPlane's SERIAL0 instead of its TCP server, e.g.
      ``"udpclient:127.0.0.1:14600"``;
    * ``wind_mps`` / ``wind_from_deg``: simulated steady wind (ArduPlane SIM_WIND_SPD /
      SIM_WIND_DIR: the direction it blows from, compass degrees).
    """

    firmware: str = "ardupilot"
    home: tuple[float, float, float, float] = DEFAULT_HOME
    speedup: float = 10.0
    params: Mapping[str, float] = field(default_factory=dict)
    param_files: tuple[str, ...] = ()
    serial0: str | None = None
    wind_mps: float = 0.0
    wind_from_deg: float = 0.0

    def __post_init__(self):
        if self.firmware not in ("ardupilot", "px4"):
            raise InputError(f"SITL firmware must be ardupilot or px4, got {self.firmware!r}")
        if len(self.home) != 4 or not all(math.isfinite(float(v)) for v in self.home):
            raise InputError(f"SITL home must be (lat, lon, alt_amsl, yaw), got {self.home!r}")
        if not (math.isfinite(self.speedup) and self.speedup > 0):
            raise InputError(f"SITL speed-up must be > 0, got {self.speedup}")
        if not (math.isfinite(self.wind_mps) and self.wind_mps >= 0):
            raise InputError(f"SITL wind must be >= 0 m/s, got {self.wind_mps}")
        if self.firmware == "px4" and (self.serial0 or self.param_files):
            raise InputError("serial0 and param_files are ArduPlane SITL options")
        if self.firmware == "px4" and self.wind_mps:
            raise InputError("PX4's SIH simulator has no steady wind model; wind needs ArduPlane SITL")


def arduplane_binary() -> Path | None:
    """The ArduPlane SITL binary named by ``UAVMISSION_ARDUPLANE`` (None when unset)."""
    value = os.environ.get(ENV_ARDUPLANE, "").strip()
    if not value:
        return None
    p = Path(value).expanduser()
    if not (p.is_file() and os.access(p, os.X_OK)):
        raise InputError(f"{ENV_ARDUPLANE}={value}: not an executable ArduPlane SITL binary")
    return p


def px4_root() -> Path | None:
    """The PX4 SITL build folder (holding ``bin/px4`` and ``etc/``) that ``UAVMISSION_PX4`` names."""
    value = os.environ.get(ENV_PX4, "").strip()
    if not value:
        return None
    p = Path(value).expanduser().resolve()
    for root in (p, p.parent, p.parent.parent):
        if (root / "bin" / "px4").is_file() and (root / "etc").is_dir():
            return root
    raise InputError(f"{ENV_PX4}={value}: not a PX4 SITL build (a folder with bin/px4 and etc/, its bin/px4, "
                     f"or a start script beside them)")


def available(firmware: str) -> bool:
    """Whether the environment names a SITL for ``firmware`` ("ardupilot" / "px4")."""
    try:
        return (arduplane_binary() if firmware == "ardupilot" else px4_root()) is not None
    except InputError:
        return False


def _ports(firmware: str, instance: int) -> list[tuple[str, int]]:
    if firmware == "ardupilot":
        base = 5760 + 10 * instance
        return [("tcp", base), ("tcp", base + 2), ("tcp", base + 3)]
    return [("udp", 18570 + instance), ("udp", 14580 + instance), ("udp", 14280 + instance),
            ("udp", 13030 + instance), ("udp", 19450 + instance), ("udp", px4_client_port(instance))]


def px4_client_port(instance: int) -> int:
    """The UDP port a PX4 instance's ground-station link is tied to (``udpin:127.0.0.1:PORT``)."""
    return 24550 + int(instance)


def _port_free(kind: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM if kind == "tcp" else socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _take_instance(firmware: str, instance: int | None):
    """(instance, open lock file) for the first free instance (or the one asked for)."""
    tries = AUTO_INSTANCES[firmware] if instance is None else [int(instance)]
    for n in tries:
        lock = open(Path(tempfile.gettempdir()) / f"uavmission-sitl-{firmware}-{n}.lock", "w")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.close()
            continue
        if all(_port_free(kind, port) for kind, port in _ports(firmware, n)):
            return n, lock
        lock.close()
    which = "no free instance" if instance is None else f"instance {instance} is in use"
    raise LinkError(f"cannot start {firmware} SITL: {which} (its ports or lock are taken)")


class RunningSitl:
    """A started SITL: ``connect`` is the URL to give ``--connect``; ``stop()`` ends it."""

    def __init__(self, spec: SitlSpec, process: subprocess.Popen, instance: int, workdir: Path,
                 lock, keep_workdir: bool):
        self.spec, self.process, self.instance, self.workdir = spec, process, instance, workdir
        self._lock, self._keep = lock, keep_workdir
        if spec.firmware == "ardupilot":
            self.connect = None if spec.serial0 else f"tcp:127.0.0.1:{5760 + 10 * instance}"
        else:
            self.connect = f"udpin:127.0.0.1:{px4_client_port(instance)}"

    @property
    def pid(self) -> int:
        return self.process.pid

    @property
    def log_path(self) -> Path:
        return self.workdir / "sitl.log"

    def log_tail(self, lines: int = 20) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""

    def alive(self) -> bool:
        return self.process.poll() is None

    def stop(self) -> None:
        """End the process group (TERM, then KILL after 5 s) and remove the working folder."""
        if self.process.poll() is None:
            try:
                os.killpg(self.process.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                self.process.wait(5)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(self.process.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.process.wait(5)
        if self._lock is not None:
            self._lock.close()
            self._lock = None
        if not self._keep:
            shutil.rmtree(self.workdir, ignore_errors=True)

    def __enter__(self) -> "RunningSitl":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def __repr__(self) -> str:
        return (f"RunningSitl({self.spec.firmware}, instance {self.instance}, pid {self.pid}, "
                f"connect {self.connect})")


def _param_lines(params: Mapping[str, float]) -> str:
    out = []
    for name, value in params.items():
        if not str(name).replace("_", "").isalnum():
            raise InputError(f"SITL parameter name {name!r} is not a parameter name")
        out.append(f"{name} {float(value):.9g}")
    return "\n".join(out) + "\n"


def _px4_bin(root: Path, workdir: Path) -> Path:
    """A ``bin`` folder with ``px4`` and its ``px4-<command>`` links.

    PX4's start-up scripts call ``px4-param`` etc., links to ``px4`` found on the PATH PX4
    sets from its own folder. Where those links are not executable (a copy that lost its
    symbolic links) they are made afresh in the working folder.
    """
    src = root / "bin"
    probe = src / "px4-param"
    if probe.exists() and os.access(probe, os.X_OK):
        return src
    own = workdir / "bin"
    own.mkdir(exist_ok=True)
    (own / "px4").symlink_to(src / "px4")
    for f in src.iterdir():
        if f.name.startswith("px4-"):
            target = own / f.name
            if f.suffix == ".sh":
                shutil.copy(f, target)
            else:
                target.symlink_to("px4")
    return own


def start(spec: SitlSpec = SitlSpec(), *, instance: int | None = None, workdir: str | Path | None = None,
          ready_timeout_s: float = 60.0) -> RunningSitl:
    """Start the SITL ``spec`` describes and wait for its first HEARTBEAT.

    ``instance``: None takes the first free one; ``workdir``: None makes (and ``stop``
    removes) a temporary folder. Raises :class:`InputError` when the environment names no
    SITL, :class:`LinkError` when it does not start or never sends a HEARTBEAT.
    """
    if spec.firmware == "ardupilot":
        exe = arduplane_binary()
        if exe is None:
            raise InputError(f"no ArduPlane SITL: set {ENV_ARDUPLANE} to an arduplane SITL binary "
                             f"(docs/sitl.md: building one)")
    else:
        root = px4_root()
        if root is None:
            raise InputError(f"no PX4 SITL: set {ENV_PX4} to a PX4 SITL build folder (docs/sitl.md)")
    n, lock = _take_instance(spec.firmware, instance)
    keep = workdir is not None
    wd = Path(workdir) if keep else Path(tempfile.mkdtemp(prefix=f"uavmission-sitl-{spec.firmware}-{n}-"))
    wd.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    lat, lon, alt, yaw = (float(v) for v in spec.home)
    if spec.firmware == "ardupilot":
        params = dict(spec.params)
        if spec.wind_mps:
            params.setdefault("SIM_WIND_SPD", spec.wind_mps)
            params.setdefault("SIM_WIND_DIR", spec.wind_from_deg)
        files = [str(ARDUPLANE_DEFAULTS), *(str(Path(f).resolve()) for f in spec.param_files)]
        for f in files:
            if not Path(f).is_file():
                lock.close()
                raise InputError(f"SITL parameter file {f}: not found")
        if params:
            extra = wd / "uavmission.parm"
            extra.write_text(_param_lines(params))
            files.append(str(extra))
        cmd = [str(exe), "--model", "plane", "--speedup", f"{spec.speedup:g}", "--defaults", ",".join(files),
               "--home", f"{lat:.7f},{lon:.7f},{alt:g},{yaw:g}", "-w", "-I", str(n)]
        if spec.serial0:
            cmd += ["--serial0", spec.serial0]
    else:
        bindir = _px4_bin(root, wd)
        env.update(PX4_SYS_AUTOSTART="10041", PX4_SIMULATOR="sihsim", PX4_SIM_MODEL="sihsim_airplane",
                   PX4_HOME_LAT=f"{lat:.7f}", PX4_HOME_LON=f"{lon:.7f}", PX4_HOME_ALT=f"{alt:g}")
        if spec.speedup != 1:
            env["PX4_SIM_SPEED_FACTOR"] = f"{spec.speedup:g}"
        for name, value in spec.params.items():
            _param_lines({name: value})
            env[f"PX4_PARAM_{name}"] = f"{float(value):.9g}"
        cmd = [str(bindir / "px4"), "-d", "-s", "etc/init.d-posix/rcS", "-w", str(wd), str(root / "etc"),
               "-i", str(n)]
    log = open(wd / "sitl.log", "wb")
    try:
        proc = subprocess.Popen(cmd, cwd=wd, env=env, stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
    except OSError as exc:
        lock.close()
        raise LinkError(f"cannot start {spec.firmware} SITL ({cmd[0]}): {exc}") from None
    finally:
        log.close()
    sitl = RunningSitl(spec, proc, n, wd, lock, keep)
    try:
        if sitl.connect is not None:
            wait_heartbeat(sitl, ready_timeout_s)
    except BaseException:
        sitl.stop()
        raise
    return sitl


def wait_heartbeat(sitl: RunningSitl, timeout_s: float = 60.0) -> None:
    """Connect once, wait for the autopilot's HEARTBEAT, and disconnect (ArduPlane SITL waits
    for its first TCP client before it runs; PX4 is told, from the client port, where its
    ground station is)."""
    from ..mavlink import mavlink, mavutil

    deadline = time.monotonic() + timeout_s
    conn = None
    try:
        while conn is None:
            if not sitl.alive():
                raise LinkError(f"{sitl.spec.firmware} SITL exited ({sitl.process.returncode}): {sitl.log_tail(5)}")
            try:
                if sitl.spec.firmware == "ardupilot":  # listening yet? (pymavlink would print its retries)
                    socket.create_connection(("127.0.0.1", 5760 + 10 * sitl.instance), timeout=1).close()
                conn = mavutil.mavlink_connection(sitl.connect, source_system=255, source_component=190,
                                                  autoreconnect=False)
            except OSError:
                if time.monotonic() > deadline:
                    raise LinkError(f"{sitl.spec.firmware} SITL: nothing listens on {sitl.connect}") from None
                time.sleep(0.2)
        while time.monotonic() < deadline:
            if not sitl.alive():
                raise LinkError(f"{sitl.spec.firmware} SITL exited ({sitl.process.returncode}): {sitl.log_tail(5)}")
            hb = conn.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            if sitl.spec.firmware == "px4":  # from the client port to PX4's ground-station port
                conn.port.sendto(hb.pack(conn.mav), ("127.0.0.1", 18570 + sitl.instance))
            else:
                conn.mav.send(hb)
            msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if msg is not None and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
                if sitl.spec.firmware == "px4":
                    _wait_px4_startup(sitl, deadline)
                return
        raise LinkError(f"{sitl.spec.firmware} SITL sent no HEARTBEAT on {sitl.connect} in {timeout_s:g} s")
    finally:
        if conn is not None:
            conn.close()


#: what PX4 prints once its startup script (rcS) has run to its end, `mavlink boot_complete` included
PX4_STARTED = "Startup script returned successfully"


def _wait_px4_startup(sitl: RunningSitl, deadline: float) -> None:
    """PX4 sends HEARTBEATs from early in its startup script (its MAVLink instances start before
    the script ends with `mavlink boot_complete`); a parameter read right after the first
    HEARTBEAT of a PX4 started on a loaded machine went unanswered. Wait for the line the
    script's end prints."""
    while True:
        try:
            if PX4_STARTED in sitl.log_path.read_text(errors="replace"):
                return
        except OSError:
            pass
        if not sitl.alive():
            raise LinkError(f"px4 SITL exited ({sitl.process.returncode}): {sitl.log_tail(5)}")
        if time.monotonic() > deadline:
            raise LinkError(f"px4 SITL did not finish its startup script (no '{PX4_STARTED}' in its log): "
                            f"{sitl.log_tail(3)}")
        time.sleep(0.2)


__all__ = ["ENV_ARDUPLANE", "ENV_PX4", "DEFAULT_HOME", "SitlSpec", "RunningSitl", "start", "wait_heartbeat",
           "arduplane_binary", "px4_root", "available"]
