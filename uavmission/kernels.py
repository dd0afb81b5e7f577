"""The compiled (numba) kernels: compile them once, say so, and never run a stale cache.

numba compiles each ``@njit(cache=True)`` function on its first call and keeps the machine
code on disk (``__pycache__/*.nbi`` / ``*.nbc`` beside the module, or under
``NUMBA_CACHE_DIR``). Two things about that cache matter to a user:

* the first run compiles for a while (15-20 s of CPU here for the default planner):
  :func:`warm_up` compiles the kernels a planning run needs up front, reporting progress;
  the CLI runs it -- with a notice on stderr -- on the first planning command after an
  install or a change, and ``make`` runs it for every group when it sets up ``.venv``;
* numba checks only the defining file of each function: a caller that inlined a kernel from
  another module keeps its old machine code when only that kernel's file changes, so a
  stale cache can give wrong answers. :func:`check_cache` (run when ``uavmission.dubins`` is
  imported, before any kernel is loaded) keys the cache to a hash of every kernel module's
  source plus the numba and Python versions, and deletes the package's cached machine code
  when the key changed.

``uavmission cache info | warm | clear`` does the same by hand.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
#: the stamp that records the cache key (and whether every kernel was compiled under it)
STAMP_NAME = "uavmission-kernels.json"
_checked = False


def kernel_modules() -> list[Path]:
    """The package's source files that define numba kernels."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path == Path(__file__).resolve():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except OSError:  # pragma: no cover - unreadable install
            continue
        if "@njit" in text or "numba.njit" in text:
            out.append(path)
    return out


def cache_key() -> str:
    """A hash of every kernel module's source, the numba version and the Python version."""
    from importlib.metadata import version

    h = hashlib.sha256()
    h.update(f"numba {version('numba')} python {sys.version_info[:2]}".encode())
    for path in kernel_modules():
        h.update(str(path.relative_to(PACKAGE)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK)


def _cache_dirs_of(module: Path) -> list[Path]:
    """The folders numba keeps ``module``'s machine code in: under ``NUMBA_CACHE_DIR`` when it
    is set (then numba uses nothing else, and another process's cache beside the sources is
    left alone), else beside it (``__pycache__``) and numba's user-wide folder (read-only
    installs)."""
    from numba.core.caching import UserProvidedCacheLocator
    from numba.misc.appdirs import AppDirs

    sub = UserProvidedCacheLocator.get_suitable_cache_subpath(str(module))
    if os.environ.get("NUMBA_CACHE_DIR"):
        return [Path(os.environ["NUMBA_CACHE_DIR"]) / sub]
    return [module.parent / "__pycache__", Path(AppDirs(appname="numba", appauthor=False).user_cache_dir) / sub]


def _stamp_path() -> Path:
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env) / STAMP_NAME
    own = PACKAGE / "__pycache__"
    if _writable(own):
        return own / STAMP_NAME
    return Path(os.path.expanduser("~")) / ".cache" / "uavmission" / STAMP_NAME


def _read_stamp() -> dict:
    try:
        return json.loads(_stamp_path().read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def _write_stamp(doc: dict) -> None:
    path = _stamp_path()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(doc), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:  # a read-only install without a home folder: no stamp, the guard re-checks
        pass


def cached_files() -> list[Path]:
    """This package's cached machine code (numba's ``MODULE.FUNCTION-LINE.pyXY*.nbi`` index and
    ``.nbc`` data files), wherever numba put it."""
    out = set()
    for module in kernel_modules():
        for d in _cache_dirs_of(module):
            if d.is_dir():
                out.update(d.glob(f"{module.stem}.*.nb[ic]"))
    return sorted(out)


def clear() -> int:
    """Delete the package's cached machine code (and the stamp); the number of files removed."""
    n = 0
    for f in cached_files():
        try:
            f.unlink()
            n += 1
        except OSError:
            pass
    try:
        _stamp_path().unlink()
    except OSError:
        pass
    return n


def check_cache() -> bool:
    """Make sure the cached machine code belongs to the current sources (once per process).

    When the cache key recorded beside the cache differs from :func:`cache_key` (a kernel
    module, numba or Python changed) every cached kernel of the package is deleted, so each
    is compiled again from the current sources. Returns True when it cleared the cache.
    """
    global _checked
    if _checked:
        return False
    _checked = True
    key = cache_key()
    stamp = _read_stamp()
    if stamp.get("key") == key:
        return False
    stale = bool(stamp) or bool(cached_files())
    if stale:
        clear()
    _write_stamp({"key": key, "warm": []})
    return stale


def _groups() -> dict:
    """Kernel groups -> (what, call): each call compiles the group's kernels with the argument
    types the package uses (tiny inputs: the cost is the compilation)."""
    import numpy as np

    pts = np.array([[0.0, 0.0], [400.0, 100.0], [700.0, -200.0], [1000.0, 150.0], [1300.0, 0.0]])

    def dubins():
        from . import dubins as D
        D.shortest_length((0.0, 0.0, 0.0), (300.0, 40.0, 1.0), 50.0)
        D.shortest_length(np.zeros((2, 3)), np.array([[300.0, 40.0, 1.0], [30.0, 4.0, 2.0]]), 50.0)
        D.shortest_path((0.0, 0.0, 0.0), (300.0, 40.0, 1.0), 50.0).sample(10.0)

    def optimal():   # the default method; it seeds itself with the approx tour
        from .plan import PlannerOptions, plan_tour
        plan_tour(pts, 100.0, PlannerOptions(max_rounds=3))

    def approx():    # --method approx: the tour and its interval lower bound
        from .plan import PlannerOptions, plan_tour
        plan_tour(pts, 100.0, PlannerOptions(method="approx"))

    def variants():  # start pose, batched grids, single intervals (library calls, benchmarks)
        from . import dubins as D
        from .dubins.interval import interval_length
        from .plan import PlannerOptions, plan_tour
        plan_tour(pts, 100.0, PlannerOptions(max_rounds=2, closed=True), start_pose=(-300.0, 0.0, 0.0))
        h = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
        D.length_matrix((0.0, 0.0), (300.0, 40.0), h, h, 50.0)
        D.length_matrices(pts, h, 50.0)
        D.word_length((0.0, 0.0, 0.0), (300.0, 40.0, 1.0), 50.0, "LSL")
        interval_length(np.zeros(2), 0.0, 1.0, np.array([300.0, 40.0]), 0.5, 2.0, 50.0)

    def order():     # --order optimize: the order search (heading grids, local search) and its bound
        from .plan import PlannerOptions, plan_tour
        rng = np.random.default_rng(0)
        plan_tour(rng.uniform(0.0, 600.0, (9, 2)), 100.0, PlannerOptions(order="optimize", max_rounds=2))

    def flight():    # ArduPilot with an airspeed: waypoints placed for the flight model; --predict
        from .pipeline import plan_mission
        from .targets import Targets
        from .vehicle import VehicleModel
        lat, lon = 47.0 + pts[:, 1] / 111_000.0, 8.0 + pts[:, 0] / 76_000.0
        t = Targets(lat, lon, np.full(len(pts), np.nan), tuple(f"T{i}" for i in range(len(pts))), "warm-up",
                    tuple("" for _ in pts))
        plan_mission(t, VehicleModel.from_options("ardupilot", airspeed_mps=22.0), planner=PlannerOptions(max_rounds=1))

    def survey():    # survey line order (exact and heuristic) and its bound
        from .survey.area import Ring, area_from_rings
        from .survey.plan import SurveyOptions, plan_survey
        ring = np.array([[47.0, 8.0], [47.0, 8.012], [47.004, 8.012], [47.004, 8.0]])
        area = area_from_rings([Ring(ring, (), False, "warm-up")], "warm-up")
        for spacing in (40.0, 10.0):      # few lines: exact order; many: the heuristic
            plan_survey(area, SurveyOptions(spacing_m=spacing, angle_rad=0.0), 80.0)

    def score():     # SITL flight scoring (closest approach, deviation from the path)
        from .sitl.score import distance_to_polyline, match_in_order
        distance_to_polyline(pts[:2], pts)
        match_in_order(pts[:2], pts)

    from .plan import PlannerOptions

    return {"dubins": ("Dubins paths", dubins), "optimal": ("the optimal planner", optimal),
            "flight": ("ArduPilot's flight model (waypoint placement, --predict)", flight),
            "survey": ("the survey line order", survey),
            "score": ("SITL flight scoring", score),
            "order": ("the visiting-order search and its bound", order),
            "approx": ("the paper's approximation and its bound", approx),
            "variants": ("start poses and batched lengths", variants)}


#: what a planning run with each method needs compiled
NEEDS = {"optimal": ("dubins", "optimal", "flight"), "approx": ("dubins", "approx", "flight"),
         "survey": ("dubins", "survey", "flight"), "order": ("dubins", "optimal", "flight", "order"),
         "predict": ("dubins", "optimal", "flight"), "score": ("score",)}


def _warm_groups(stamp: dict) -> set:
    warm = stamp.get("warm")
    if stamp.get("key") != cache_key() or not isinstance(warm, list):
        return set()
    return {g for g in warm if isinstance(g, str)}


def is_warm(groups=None) -> bool:
    """True when the kernel ``groups`` (default: all) were compiled under the current cache key."""
    want = set(_groups()) if groups is None else set(groups)
    return want <= _warm_groups(_read_stamp())


def warm_up(groups=None, progress=None) -> float:
    """Compile (or load from the cache) the kernel ``groups`` (default: all); seconds taken.

    progress: optional callable(done, total, what) called before each group and at the end.
    Records the groups as compiled for :func:`is_warm`.
    """
    check_cache()
    t0 = time.perf_counter()
    table = _groups()
    names = list(table) if groups is None else [g for g in table if g in set(groups)]
    for i, name in enumerate(names):
        if progress is not None:
            progress(i, len(names), table[name][0])
        table[name][1]()
    if progress is not None:
        progress(len(names), len(names), "done")
    done = _warm_groups(_read_stamp()) | set(names)
    _write_stamp({"key": cache_key(), "warm": sorted(done)})
    return time.perf_counter() - t0


def ensure_compiled(method: str = "optimal", stream=None, *, flight: bool = True) -> None:
    """For the CLI: when the kernels planning with ``method`` needs are not compiled yet,
    compile them now and say so on ``stream`` (stderr), with progress; silent when cached.
    ``flight=False``: the mission's waypoints are not placed for the flight model (its kernels
    are left to whatever needs them later)."""
    check_cache()
    groups = NEEDS.get(method, tuple(_groups()))
    if not flight:
        groups = tuple(g for g in groups if g != "flight")
    if is_warm(groups):
        return
    out = sys.stderr if stream is None else stream
    tty = hasattr(out, "isatty") and out.isatty()
    out.write("uavmission: compiling the planning kernels (once after an install or an update; "
              "cached afterwards)\n")
    out.flush()
    t0 = time.perf_counter()

    def show(done, total, what):
        if done == total:
            text = f"uavmission: compiled in {time.perf_counter() - t0:.0f} s"
        else:
            text = f"uavmission: compiling {done + 1}/{total}: {what} ({time.perf_counter() - t0:.0f} s)"
        out.write(("\r\033[K" + text + ("\n" if done == total else "")) if tty else text + "\n")
        out.flush()

    warm_up(groups, show)


def info() -> dict:
    """What ``uavmission cache info`` prints."""
    stamp = _read_stamp()
    files = cached_files()
    return {"cache_key": cache_key(), "stamp": str(_stamp_path()), "stamp_key": stamp.get("key"),
            "warm": is_warm(), "cached_files": len(files),
            "cache_dirs": sorted({str(f.parent) for f in files}), "kernel_modules": [str(p.relative_to(PACKAGE))
                                                                              for p in kernel_modules()]}


__all__ = ["warm_up", "ensure_compiled", "check_cache", "clear", "is_warm", "cache_key", "info",
           "cached_files", "kernel_modules"]
