"""The Dubins Interval Problem: shortest path between heading *intervals* (a lower-bound kernel).

Given points p0, p1, a CCW heading range I0 = [lo0, hi0] at p0 and I1 = [lo1, hi1]
at p1, the shortest curvature-bounded path leaving p0 with a heading in I0 and
arriving at p1 with a heading in I1 (Manyam, Rathinam, Casbeer & Garcia, "Shortest
paths of bounded curvature for the Dubins interval problem").  Its value is
<= the Dubins length for every heading pair inside the intervals, so chaining
interval values through a layered graph bounds a tour from below
(``uavmission.plan.bound``).

The minimum is attained either with both headings on interval edges, or with one
or both in an interval's interior, where the path is stationary in that heading.
Every candidate is a *feasible* path whose end headings lie in the intervals,
and the candidate set contains every stationary type, so the minimum over it is
the exact interval value (a missing candidate would make it too high and the
bound invalid; extra feasible candidates cannot make it too low):

* both headings at edges (4 corner pairs): the six Dubins words
  LSL RSR LSR RSL RLR LRL;
* one heading at an edge, the other free inside its interval: LS, RS (SL, SR
  when the start is free) and both solutions of LR, RL (second arc of any
  length; the stationary ones have an arc > pi);
* both free: the straight segment S, and the four single arcs (L or R, the two
  radius-rho circles through both points) when d <= 2 rho.

Conventions: metres, headings radians CCW from east.  An interval is given by
``lo`` and ``hi`` (CCW from lo to hi; ``hi - lo`` is taken modulo 2 pi unless it
is exactly in [0, 2 pi], so ``hi = lo + 2 pi`` is the whole circle);
``lo == hi`` is a fixed heading.

The module also holds this package's own scalar kernels (numba, cached): the six
words and the free-end CS / CC lengths, used by ``plan.approx`` and
``plan.bound``.  Note: numba's disk cache of ``plan/approx.py`` embeds these
kernels and is not invalidated when only this file changes -- after editing
here, delete ``uavmission/plan/__pycache__/approx.*.nb[ic]`` (a fresh checkout
compiles everything anyway).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi
#: headings within this of an interval's edge count as inside (radians)
HEADING_TOL = 1e-9
#: Dubins words in the order ``_word`` numbers them
WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")


@njit(cache=True, inline="always")
def _mod2pi(x):
    r = x - TWO_PI * math.floor(x / TWO_PI)
    if r >= TWO_PI:
        r -= TWO_PI
    return r


@njit(cache=True)
def _word_norm(w, alpha, beta, d, sa, ca, sb, cb):
    """Normalised (rho = 1) segment lengths (t, p, q) of word w, or (-1, -1, -1) if infeasible.

    alpha, beta: start/end heading minus the bearing p0 -> p1; d = |p1 - p0| / rho
    (Shkel & Lumelsky's closed forms).
    """
    cab = ca * cb + sa * sb
    if w == 0:  # LSL
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
        if p2 < 0.0:
            return -1.0, -1.0, -1.0
        tmp = math.atan2(cb - ca, d + sa - sb)
        return _mod2pi(tmp - alpha), math.sqrt(p2), _mod2pi(beta - tmp)
    if w == 1:  # RSR
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
        if p2 < 0.0:
            return -1.0, -1.0, -1.0
        tmp = math.atan2(ca - cb, d - sa + sb)
        return _mod2pi(alpha - tmp), math.sqrt(p2), _mod2pi(tmp - beta)
    if w == 2:  # LSR
        p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
        if p2 < -1e-9:
            return -1.0, -1.0, -1.0
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        return _mod2pi(tmp - alpha), p, _mod2pi(tmp - beta)
    if w == 3:  # RSL
        p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
        if p2 < -1e-9:
            return -1.0, -1.0, -1.0
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        return _mod2pi(alpha - tmp), p, _mod2pi(beta - tmp)
    if w == 4:  # RLR
        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
        if c > 1.0 or c < -1.0:
            return -1.0, -1.0, -1.0
        p = _mod2pi(TWO_PI - math.acos(c))
        t = _mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + 0.5 * p)
        return t, p, _mod2pi(alpha - beta - t + p)
    # LRL
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if c > 1.0 or c < -1.0:
        return -1.0, -1.0, -1.0
    p = _mod2pi(TWO_PI - math.acos(c))
    t = _mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + 0.5 * p)
    return t, p, _mod2pi(_mod2pi(beta) - alpha - t + p)


@njit(cache=True)
def word_segments(x0, y0, h0, x1, y1, h1, rho, w):
    """Segment lengths in metres (t, p, q) of word ``WORDS[w]``; (-1, -1, -1) if infeasible."""
    dx = x1 - x0
    dy = y1 - y0
    d = math.sqrt(dx * dx + dy * dy) / rho
    phi = math.atan2(dy, dx) if d > 0.0 else 0.0
    a = _mod2pi(h0 - phi)
    b = _mod2pi(h1 - phi)
    t, p, q = _word_norm(w, a, b, d, math.sin(a), math.cos(a), math.sin(b), math.cos(b))
    if t < 0.0:
        return -1.0, -1.0, -1.0
    return t * rho, p * rho, q * rho


@njit(cache=True)
def dubins_length(x0, y0, h0, x1, y1, h1, rho):
    """Shortest Dubins length between two poses (min over the six words), metres."""
    dx = x1 - x0
    dy = y1 - y0
    d = math.sqrt(dx * dx + dy * dy) / rho
    phi = math.atan2(dy, dx) if d > 0.0 else 0.0
    a = _mod2pi(h0 - phi)
    b = _mod2pi(h1 - phi)
    sa = math.sin(a)
    ca = math.cos(a)
    sb = math.sin(b)
    cb = math.cos(b)
    best = np.inf
    for w in range(6):
        t, p, q = _word_norm(w, a, b, d, sa, ca, sb, cb)
        if t >= 0.0:
            s = t + p + q
            if s < best:
                best = s
    return best * rho


@njit(cache=True)
def cs_free(x0, y0, h0, x1, y1, rho, side):
    """Turn-then-straight from pose (x0, y0, h0) to the point (x1, y1), end heading free.

    side = +1: LS, -1: RS.  Returns (length_m, turn_rad >= 0, end_heading_rad);
    length inf if the point is strictly inside the turning circle.
    """
    # centre: to the left (side=+1) or right (side=-1) of the heading
    cx = x0 - side * rho * math.sin(h0)
    cy = y0 + side * rho * math.cos(h0)
    ex = x1 - cx
    ey = y1 - cy
    dd = ex * ex + ey * ey - rho * rho
    if dd < -1e-9 * rho * rho:
        return np.inf, 0.0, 0.0
    ell = math.sqrt(max(dd, 0.0))
    ang = math.atan2(ey, ex)
    h = ang + side * math.atan2(rho, ell)
    turn = _mod2pi(side * (h - h0))
    if turn > TWO_PI - 1e-12:
        turn = 0.0
    return rho * turn + ell, turn, _mod2pi(h)


@njit(cache=True)
def sc_free(x0, y0, x1, y1, h1, rho, side):
    """Straight-then-turn from the point (x0, y0), start heading free, to pose (x1, y1, h1).

    side = +1: SL, -1: SR.  Returns (length_m, turn_rad >= 0, start_heading_rad).
    (The reverse of a CS path from (x1, y1, h1 + pi) to (x0, y0) turning the other way.)
    """
    ln, turn, h = cs_free(x1, y1, h1 + math.pi, x0, y0, rho, -side)
    return ln, turn, _mod2pi(h + math.pi)


@njit(cache=True)
def cc_free(x0, y0, h0, x1, y1, rho, side, branch):
    """Two arcs, opposite turns, from pose (x0, y0, h0) to the point (x1, y1), end heading free.

    side = +1: LR, -1: RL; branch 0 / 1 picks one of the (up to) two second circles.
    Returns (length_m, end_heading_rad); length inf when there is no such path.
    """
    c1x = x0 - side * rho * math.sin(h0)
    c1y = y0 + side * rho * math.cos(h0)
    ex = x1 - c1x
    ey = y1 - c1y
    dist = math.sqrt(ex * ex + ey * ey)
    # second centre c2: |c2 - c1| = 2 rho, |c2 - p1| = rho
    if dist < rho * (1.0 - 1e-12) or dist > 3.0 * rho * (1.0 + 1e-12) or dist == 0.0:
        return np.inf, 0.0
    a = (4.0 * rho * rho - rho * rho + dist * dist) / (2.0 * dist)  # from c1 along c1->p1
    hh = 4.0 * rho * rho - a * a
    hgt = math.sqrt(max(hh, 0.0))
    ux = ex / dist
    uy = ey / dist
    sgn = 1.0 if branch == 0 else -1.0
    c2x = c1x + a * ux - sgn * hgt * uy
    c2y = c1y + a * uy + sgn * hgt * ux
    mx = 0.5 * (c1x + c2x)
    my = 0.5 * (c1y + c2y)
    a_start = math.atan2(y0 - c1y, x0 - c1x)
    a_mid1 = math.atan2(my - c1y, mx - c1x)
    t1 = _mod2pi(side * (a_mid1 - a_start))
    a_mid2 = math.atan2(my - c2y, mx - c2x)
    a_end = math.atan2(y1 - c2y, x1 - c2x)
    t2 = _mod2pi(-side * (a_end - a_mid2))
    # second arc turns the other way (-side): heading = radius angle - side * pi/2
    h_end = a_end - side * 0.5 * math.pi
    return rho * (t1 + t2), _mod2pi(h_end)


@njit(cache=True)
def cc_free_start(x0, y0, x1, y1, h1, rho, side, branch):
    """Two opposite arcs from the point (x0, y0), start heading free, to pose (x1, y1, h1).

    side = +1: LR, -1: RL (as flown).  Returns (length_m, start_heading_rad).
    """
    ln, h = cc_free(x1, y1, h1 + math.pi, x0, y0, rho, side, branch)
    return ln, _mod2pi(h + math.pi)


@njit(cache=True, inline="always")
def _width(lo, hi):
    w = hi - lo
    if w < 0.0 or w > TWO_PI + 1e-12:
        w = _mod2pi(w)
    return min(w, TWO_PI)


@njit(cache=True, inline="always")
def _inside(h, lo, w):
    r = _mod2pi(h - lo)
    return r <= w + HEADING_TOL or r >= TWO_PI - HEADING_TOL


@njit(cache=True)
def _interval_one(x0, y0, lo0, hi0, x1, y1, lo1, hi1, rho):
    """The interval value and an optimal heading pair (length_m, h0, h1)."""
    w0 = _width(lo0, hi0)
    w1 = _width(lo1, hi1)
    free0 = w0 > 0.0
    free1 = w1 > 0.0
    best = np.inf
    bh0 = lo0
    bh1 = lo1
    e0 = (lo0, lo0 + w0)
    e1 = (lo1, lo1 + w1)
    n0 = 2 if free0 else 1
    n1 = 2 if free1 else 1
    # both at edges: the six words
    for i in range(n0):
        for j in range(n1):
            v = dubins_length(x0, y0, e0[i], x1, y1, e1[j], rho)
            if v < best:
                best = v
                bh0 = e0[i]
                bh1 = e1[j]
    # start at an edge, end free inside I1
    if free1:
        for i in range(n0):
            for side in (1.0, -1.0):
                v, _, h = cs_free(x0, y0, e0[i], x1, y1, rho, side)
                if v < best and _inside(h, lo1, w1):
                    best = v
                    bh0 = e0[i]
                    bh1 = h
                for br in range(2):
                    v, h = cc_free(x0, y0, e0[i], x1, y1, rho, side, br)
                    if v < best and _inside(h, lo1, w1):
                        best = v
                        bh0 = e0[i]
                        bh1 = h
    # start free inside I0, end at an edge
    if free0:
        for j in range(n1):
            for side in (1.0, -1.0):
                v, _, h = sc_free(x0, y0, x1, y1, e1[j], rho, side)
                if v < best and _inside(h, lo0, w0):
                    best = v
                    bh0 = h
                    bh1 = e1[j]
                for br in range(2):
                    v, h = cc_free_start(x0, y0, x1, y1, e1[j], rho, side, br)
                    if v < best and _inside(h, lo0, w0):
                        best = v
                        bh0 = h
                        bh1 = e1[j]
    # both free: straight segment and single arcs
    if free0 and free1:
        dx = x1 - x0
        dy = y1 - y0
        d = math.sqrt(dx * dx + dy * dy)
        b = math.atan2(dy, dx)
        if d < best and _inside(b, lo0, w0) and _inside(b, lo1, w1):
            best = d
            bh0 = b
            bh1 = b
        if 0.0 < d <= 2.0 * rho:
            hgt = math.sqrt(max(rho * rho - 0.25 * d * d, 0.0))
            for sg in (1.0, -1.0):
                cx = 0.5 * (x0 + x1) - sg * hgt * dy / d
                cy = 0.5 * (y0 + y1) + sg * hgt * dx / d
                a0 = math.atan2(y0 - cy, x0 - cx)
                a1 = math.atan2(y1 - cy, x1 - cx)
                for side in (1.0, -1.0):
                    v = rho * _mod2pi(side * (a1 - a0))
                    ha = _mod2pi(a0 + side * 0.5 * math.pi)
                    hb = _mod2pi(a1 + side * 0.5 * math.pi)
                    if v < best and _inside(ha, lo0, w0) and _inside(hb, lo1, w1):
                        best = v
                        bh0 = ha
                        bh1 = hb
    return best, _mod2pi(bh0), _mod2pi(bh1)


@njit(cache=True)
def _interval_many(x0, y0, lo0, hi0, x1, y1, lo1, hi1, rho, out, h0, h1):
    for i in range(out.shape[0]):
        v, a, b = _interval_one(x0[i], y0[i], lo0[i], hi0[i], x1[i], y1[i], lo1[i], hi1[i], rho)
        out[i] = v
        h0[i] = a
        h1[i] = b


def _broadcast(p0, lo0, hi0, p1, lo1, hi1):
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    if p0.shape[-1:] != (2,) or p1.shape[-1:] != (2,):
        raise ValueError("points must have a last axis of length 2 (x, y)")
    arrs = np.broadcast_arrays(p0[..., 0], p0[..., 1], np.asarray(lo0, float), np.asarray(hi0, float),
                               p1[..., 0], p1[..., 1], np.asarray(lo1, float), np.asarray(hi1, float))
    shape = arrs[0].shape
    return shape, [np.ascontiguousarray(a, dtype=float).ravel() for a in arrs]


def interval_solve(p0, lo0, hi0, p1, lo1, hi1, rho: float):
    """Interval values and optimal headings: (length_m, heading0_rad, heading1_rad), broadcast."""
    shape, a = _broadcast(p0, lo0, hi0, p1, lo1, hi1)
    out = np.empty(a[0].size)
    h0 = np.empty_like(out)
    h1 = np.empty_like(out)
    _interval_many(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], float(rho), out, h0, h1)
    return out.reshape(shape), h0.reshape(shape), h1.reshape(shape)


def interval_length(p0, lo0, hi0, p1, lo1, hi1, rho: float) -> np.ndarray:
    """Shortest length (metres) from p0 with heading in [lo0, hi0] to p1 with heading in [lo1, hi1].

    p0, p1: (..., 2) points; lo/hi: headings (radians CCW from east), CCW ranges,
    lo == hi a fixed heading; everything broadcasts.
    """
    return interval_solve(p0, lo0, hi0, p1, lo1, hi1, rho)[0]


# --------------------------------------------------------------------------- layer tables
@njit(cache=True, inline="always")
def _locate(edges, h):
    """Index of the partition interval [edges[m], edges[m+1]) containing heading h."""
    k = edges.shape[0]
    hm = _mod2pi(h)
    m = np.searchsorted(edges, hm, side="right") - 1
    if m < 0:
        m = k - 1
    return m


@njit(cache=True)
def layer_table(x0, y0, edges0, fixed0, x1, y1, edges1, fixed1, rho):
    """(k0, k1) interval values between every interval of two partitioned points.

    edges: sorted headings in [0, 2 pi); interval m is [edges[m], edges[m+1]]
    (the last wraps to edges[0] + 2 pi; a single edge and not fixed = the whole
    circle).  fixed: the point has the single fixed heading edges[0].  Equal to
    ``_interval_one`` per pair, computed with shared edge-to-edge Dubins lengths.
    """
    k0 = edges0.shape[0]
    k1 = edges1.shape[0]
    dx = x1 - x0
    dy = y1 - y0
    dist = math.sqrt(dx * dx + dy * dy)
    d = dist / rho
    phi = math.atan2(dy, dx) if d > 0.0 else 0.0
    sa = np.empty(k0)
    ca = np.empty(k0)
    al = np.empty(k0)
    for i in range(k0):
        al[i] = _mod2pi(edges0[i] - phi)
        sa[i] = math.sin(al[i])
        ca[i] = math.cos(al[i])
    sb = np.empty(k1)
    cb = np.empty(k1)
    be = np.empty(k1)
    for j in range(k1):
        be[j] = _mod2pi(edges1[j] - phi)
        sb[j] = math.sin(be[j])
        cb[j] = math.cos(be[j])
    E = np.empty((k0, k1))
    for i in range(k0):
        for j in range(k1):
            best = np.inf
            for w in range(6):
                t, p, q = _word_norm(w, al[i], be[j], d, sa[i], ca[i], sb[j], cb[j])
                if t >= 0.0:
                    s = t + p + q
                    if s < best:
                        best = s
            E[i, j] = best * rho
    T = np.empty((k0, k1))
    for i in range(k0):
        i2 = (i + 1) % k0 if not fixed0 else i
        for j in range(k1):
            j2 = (j + 1) % k1 if not fixed1 else j
            T[i, j] = min(min(E[i, j], E[i2, j]), min(E[i, j2], E[i2, j2]))
    if not fixed1:
        for i in range(k0):
            ia = i
            ib = (i - 1) % k0 if not fixed0 else i
            for side in (1.0, -1.0):
                v, _, h = cs_free(x0, y0, edges0[i], x1, y1, rho, side)
                if v < np.inf:
                    m = _locate(edges1, h)
                    T[ia, m] = min(T[ia, m], v)
                    T[ib, m] = min(T[ib, m], v)
                for br in range(2):
                    v, h = cc_free(x0, y0, edges0[i], x1, y1, rho, side, br)
                    if v < np.inf:
                        m = _locate(edges1, h)
                        T[ia, m] = min(T[ia, m], v)
                        T[ib, m] = min(T[ib, m], v)
    if not fixed0:
        for j in range(k1):
            ja = j
            jb = (j - 1) % k1 if not fixed1 else j
            for side in (1.0, -1.0):
                v, _, h = sc_free(x0, y0, x1, y1, edges1[j], rho, side)
                if v < np.inf:
                    m = _locate(edges0, h)
                    T[m, ja] = min(T[m, ja], v)
                    T[m, jb] = min(T[m, jb], v)
                for br in range(2):
                    v, h = cc_free_start(x0, y0, x1, y1, edges1[j], rho, side, br)
                    if v < np.inf:
                        m = _locate(edges0, h)
                        T[m, ja] = min(T[m, ja], v)
                        T[m, jb] = min(T[m, jb], v)
    if not fixed0 and not fixed1:
        if dist > 0.0:
            b = math.atan2(dy, dx)
            i = _locate(edges0, b)
            j = _locate(edges1, b)
            T[i, j] = min(T[i, j], dist)
        if 0.0 < dist <= 2.0 * rho:
            hgt = math.sqrt(max(rho * rho - 0.25 * dist * dist, 0.0))
            for sg in (1.0, -1.0):
                cx = 0.5 * (x0 + x1) - sg * hgt * dy / dist
                cy = 0.5 * (y0 + y1) + sg * hgt * dx / dist
                a0 = math.atan2(y0 - cy, x0 - cx)
                a1 = math.atan2(y1 - cy, x1 - cx)
                for side in (1.0, -1.0):
                    v = rho * _mod2pi(side * (a1 - a0))
                    i = _locate(edges0, a0 + side * 0.5 * math.pi)
                    j = _locate(edges1, a1 + side * 0.5 * math.pi)
                    T[i, j] = min(T[i, j], v)
    return T


__all__ = ["interval_length", "interval_solve", "layer_table", "dubins_length", "word_segments",
           "cs_free", "sc_free", "cc_free", "cc_free_start", "WORDS", "TWO_PI"]
