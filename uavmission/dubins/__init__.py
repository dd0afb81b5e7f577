# API stable: shortest_length, shortest_path, DubinsPath, Segment, word_length,
# length_matrix, length_matrices, WORDS, threads, set_threads (signatures below
# will not change).
"""Dubins geometry: shortest curvature-bounded paths between two poses.

Conventions: metres, x east, y north, headings in radians counter-clockwise from
east; a pose is (x, y, heading_rad); ``rho`` is the minimum turn radius (m).

    shortest_length(q0, q1, rho) -> ndarray       poses (..., 3), broadcasting
    shortest_path(q0, q1, rho) -> DubinsPath      one pair
    word_length(q0, q1, rho, word) -> ndarray     one word ("LSL"...), inf if infeasible
    length_matrix(p0, p1, headings0, headings1, rho) -> (k0, k1)
        shortest lengths from point p0 with each heading in headings0 to point p1
        with each heading in headings1 (the batched numba kernel)
    length_matrices(points, headings, rho) -> (n-1, k, k)
        the same for every consecutive pair points[e] -> points[e+1], one call
    threads() / set_threads(n)                    threads the batched kernels use

Degenerate cases: identical poses give length 0 (not a loop); a goal on the
start's turning circle is a single arc; no path carries a spurious 2 pi rho loop
(arc angles within 1e-9 rad of 2 pi count as 0). Ties between words go to the
first in ``WORDS`` order. The first call of each kernel compiles (numba, cached
on disk for later processes).
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..kernels import check_cache

check_cache()  # before any kernel is loaded: never run machine code compiled from older sources

from . import kernel as _k  # noqa: E402
from .kernel import WORDS  # noqa: E402
from .path import DubinsPath, Segment  # noqa: E402

__all__ = ["shortest_length", "shortest_path", "word_length", "length_matrix", "length_matrices",
           "DubinsPath", "Segment", "WORDS", "threads", "set_threads", "thread_map"]


#: batched kernels use one more thread per this many paths (below it, handing
#: work to a thread costs more than it saves)
PARALLEL_MIN_PATHS = 8192


def _check_rho(rho) -> float:
    try:
        r = float(rho)
    except (TypeError, ValueError):
        raise ValueError(f"turn radius rho must be a number, got {rho!r}") from None
    if not math.isfinite(r) or r <= 0.0:
        raise ValueError(f"turn radius rho must be finite and > 0, got {r}")
    return r


def _check_finite(name: str, a: np.ndarray, width: int) -> None:
    ok = np.isfinite(a)
    if not ok.all():
        if a.ndim == 0 or width == 0:
            raise ValueError(f"{name} is not finite: {a.tolist()}")
        flat = a.reshape(-1, width) if width > 1 else a.reshape(-1)
        rows = ~np.isfinite(flat).all(axis=1) if width > 1 else ~np.isfinite(flat)
        bad = int(np.flatnonzero(rows)[0])
        idx = [int(i) for i in np.unravel_index(bad, a.shape[:-1] if width > 1 else a.shape)]
        where = f"{name}{idx}" if idx else name
        raise ValueError(f"{where} is not finite: {flat[bad].tolist()}")


def _poses(name: str, q) -> np.ndarray:
    a = np.asarray(q, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"{name} must be pose(s) of shape (..., 3) = (x, y, heading_rad), got shape {a.shape}")
    _check_finite(name, a, 3)
    return a


def _pair_call(q0, q1, rho, word: int) -> np.ndarray:
    r = _check_rho(rho)
    if word < 0 and not isinstance(q0, np.ndarray) and not isinstance(q1, np.ndarray):
        a, b = _pose3(q0), _pose3(q1)
        if a is not None and b is not None:  # one pair of plain tuples: the scalar kernel
            return np.array(_k.pose_length(a[0], a[1], a[2], b[0], b[1], b[2], r))
    a = _poses("q0", q0)
    b = _poses("q1", q1)
    try:
        shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    except ValueError:
        raise ValueError(f"q0 shape {a.shape} and q1 shape {b.shape} do not broadcast") from None
    a = np.broadcast_to(a, shape + (3,)).reshape(-1, 3)
    b = np.broadcast_to(b, shape + (3,)).reshape(-1, 3)
    cols = [np.ascontiguousarray(c) for c in (a[:, 0], a[:, 1], a[:, 2], b[:, 0], b[:, 1], b[:, 2])]
    out = _k.pair_lengths(*cols, r) if word < 0 else _k.pair_word_lengths(*cols, r, word)
    return out.reshape(shape)


def shortest_length(q0, q1, rho: float) -> np.ndarray:
    """Shortest Dubins length (m) from poses ``q0`` to ``q1`` ((..., 3), broadcasting).

    Returns an array of the broadcast shape (0-d for two single poses).
    """
    return _pair_call(q0, q1, rho, -1)


def word_length(q0, q1, rho: float, word: str) -> np.ndarray:
    """Length (m) of the path of one ``word`` ("LSL", ..., "LRL"); inf where it does not exist."""
    if word not in _k.WORD_INDEX:
        raise ValueError(f"unknown Dubins word {word!r}; expected one of {', '.join(WORDS)}")
    return _pair_call(q0, q1, rho, _k.WORD_INDEX[word])


def shortest_path(q0, q1, rho: float) -> DubinsPath:
    """The shortest Dubins path from pose ``q0`` to pose ``q1`` (each (x, y, heading_rad))."""
    r = _check_rho(rho)
    a = _pose3(q0)
    b = _pose3(q1)
    if a is None or b is None:  # the slow path: precise error messages
        a2 = _poses("q0", q0)
        b2 = _poses("q1", q1)
        if a2.shape != (3,) or b2.shape != (3,):
            raise ValueError(f"shortest_path takes one pose pair, got shapes {a2.shape} and {b2.shape}")
        a, b = tuple(a2.tolist()), tuple(b2.tolist())
    w, t, p, q = _k.pair_path(a[0], a[1], a[2], b[0], b[1], b[2], r)
    return DubinsPath(a, b, r, WORDS[w], (t * r, p * r, q * r))


def _pose3(q):
    """(x, y, h) floats if q is one finite pose, else None."""
    try:
        x, y, h = q
        x, y, h = float(x), float(y), float(h)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(h)):
        return None
    return x, y, h


def _point(name: str, p) -> tuple[float, float]:
    try:
        if isinstance(p, np.ndarray) and p.shape != (2,):
            raise ValueError
        x, y = p
        x, y = float(x), float(y)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a point (x, y), got shape {np.shape(p)}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name} is not finite: {[x, y]}")
    return x, y


def _headings(name: str, h) -> np.ndarray:
    a = np.asarray(h, dtype=float)
    if a.ndim == 0:
        a = a.reshape(1)
    if a.ndim != 1:
        raise ValueError(f"{name} must be a 1-d array of headings (rad), got shape {a.shape}")
    if not a.flags.c_contiguous:
        a = np.ascontiguousarray(a)
    if not _k.all_finite(a):
        _check_finite(name, a, 1)
    return a


def length_matrix(p0, p1, headings0, headings1, rho: float) -> np.ndarray:
    """(k0, k1) shortest lengths (m) from (p0, headings0[i]) to (p1, headings1[j]).

    The inner loop of every planner: one numba kernel, vectorised over headings1;
    large grids split their rows over ``threads()`` threads.
    """
    r = _check_rho(rho)
    x0, y0 = _point("p0", p0)
    x1, y1 = _point("p1", p1)
    h0 = _headings("headings0", headings0)
    h1 = _headings("headings1", headings1)
    if h0.size * h1.size < 2 * PARALLEL_MIN_PATHS or threads() < 2:
        return _k.grid_lengths(x1 - x0, y1 - y0, h0, h1, r)
    out = np.empty((h0.size, h1.size))
    s0, c0 = _k.sincos(h0)
    s1, c1 = _k.sincos(h1)
    _split(_k.grid_rows, h0.size, h1.size, (out, x1 - x0, y1 - y0, h0, s0, c0, h1, s1, c1, r))
    return out


def length_matrices(points, headings, rho: float) -> np.ndarray:
    """(n-1, k, k): ``length_matrix(points[e], points[e+1], headings, headings, rho)`` for all e.

    One call for a whole tour's consecutive pairs (the planners' inner loop), rows
    split over ``threads()`` threads.
    """
    r = _check_rho(rho)
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (n, 2), got {pts.shape}")
    _check_finite("points", pts, 2)
    h = _headings("headings", headings)
    m = max(len(pts) - 1, 0)
    out = np.empty((m, h.size, h.size))
    s, c = _k.sincos(h)
    _split(_k.grids_rows, m * h.size, h.size,
           (out, np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]), h, s, c, r))
    return out


# --- threads -----------------------------------------------------------------------------------
# The kernels release the GIL; big batches split their rows over a small pool of
# Python threads (the caller works on one share). Unlike numba's parallel=True
# (GNU OpenMP here) this is fork-safe (a forked child starts a new pool), safe to
# call from several threads at once, and never spins idle workers on a shared machine.

_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()
_threads: int | None = None


def _default_threads() -> int:
    env = os.environ.get("UAVMISSION_THREADS", "")
    if env.strip().isdigit() and int(env) > 0:
        return int(env)
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # pragma: no cover - not Linux
        return max(os.cpu_count() or 1, 1)


_default: list[int] = []  # cached _default_threads()


def threads() -> int:
    """Threads the batched kernels use (default: the CPUs this process may run on,
    or ``UAVMISSION_THREADS``)."""
    if _threads is not None:
        return _threads
    if not _default:
        _default.append(_default_threads())
    return _default[0]


def set_threads(n: int | None) -> None:
    """Use ``n`` threads for the batched kernels (None: back to the default)."""
    global _threads
    if n is not None and (int(n) != n or n < 1):
        raise ValueError(f"threads must be a positive integer, got {n!r}")
    _threads = None if n is None else int(n)


_pool_workers = 0


def _get_pool(workers: int) -> ThreadPoolExecutor:
    global _pool, _pool_workers
    with _pool_lock:
        if _pool is None or _pool_workers < workers:
            old, _pool, _pool_workers = _pool, ThreadPoolExecutor(
                max_workers=workers, thread_name_prefix="uavmission-dubins"), workers
            if old is not None:
                old.shutdown(wait=False)
        return _pool


def _after_fork_in_child() -> None:
    global _pool, _pool_workers
    _pool, _pool_workers = None, 0  # its threads do not exist in the child
    _default.clear()  # the child may run on other CPUs


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


_in_pool = threading.local()  # set in the pool's threads: work they hand out runs in place


def _run_in_pool(fn, *args):
    _in_pool.active = True
    try:
        return fn(*args)
    finally:
        _in_pool.active = False


def thread_map(fn, items, workers: int | None = None) -> list:
    """``[fn(x) for x in items]`` on at most ``workers`` threads (default :func:`threads`;
    the caller is one of them, the others come from the shared pool). For functions that
    spend their time in the GIL-free kernels; called from a pool thread it runs in place."""
    items = list(items)
    t = min(threads() if workers is None else max(int(workers), 1), len(items))
    if t <= 1 or getattr(_in_pool, "active", False):
        return [fn(x) for x in items]
    out: list = [None] * len(items)
    order = iter(range(len(items)))
    lock = threading.Lock()

    def work() -> None:
        while True:
            with lock:
                i = next(order, None)
            if i is None:
                return
            out[i] = fn(items[i])

    pool = _get_pool(t - 1)
    futures = [pool.submit(_run_in_pool, work) for _ in range(t - 1)]
    try:
        work()
    finally:
        for f in futures:
            if not f.cancel():  # one not started yet would find nothing left to do
                f.result()
    return out


def _split(kernel, rows: int, row_size: int, args: tuple) -> None:
    """Run ``kernel(*args, i0, i1)`` over rows 0..rows, split over threads when big."""
    t = min(threads(), max(rows * row_size // PARALLEL_MIN_PATHS, 1), max(rows, 1))
    if getattr(_in_pool, "active", False):
        t = 1
    if t <= 1:
        kernel(*args, 0, rows)
        return
    bounds = [rows * j // t for j in range(t + 1)]
    pool = _get_pool(t - 1)
    futures = [pool.submit(kernel, *args, bounds[j], bounds[j + 1]) for j in range(1, t)]
    kernel(*args, bounds[0], bounds[1])
    for f in futures:
        f.result()
