"""The Dubins word formulas (numba), shared by every public entry point.

One implementation: ``_word`` evaluates one of the six words for one pose pair in
*normalised* units (lengths divided by rho, so every turning circle has radius 1)
and returns ``(length, t, p, q)``; the pairwise kernel (``shortest_length``,
``word_length``), the path builder (``shortest_path``) and the batched grid
kernels (``length_matrix``, ``length_matrices``) all call it.

Geometry (world frame, no rotation): the start pose (0, 0, h0) has turning
circles centred at L0 = (-sin h0, cos h0) and R0 = (sin h0, -cos h0); the goal
(dx, dy, h1) at L1 = (dx - sin h1, dy + cos h1), R1 = (dx + sin h1, dy - cos h1).

* LSL / RSR: the straight part joins equal circles along their centre line v, so
  its length is |v| and the two arcs add up to the heading change
  Delta = (h1 - h0) mod 2 pi (CCW for L, CW for R), plus a full turn exactly when
  v points outside the swept arc. That test is done with cross products and a
  *distance* tolerance, which is what makes the "goal on the start circle",
  straight-line and coincident cases exact: no atan2, no spurious 2 pi loop.
* LSR / RSL: inner tangent, |v| >= 2, straight part sqrt(|v|^2 - 4), its heading
  psi from one atan2; arcs (psi - h0) and (psi - h1) mod 2 pi (signs per word).
* RLR / LRL: only when the goal circles are within 4 of each other; the middle arc
  p = pi + 2 acos(|v| / 4) (> pi, Dubins' necessary condition for optimality).

Arc angles within ANGLE_SNAP of 2 pi are snapped to 0 (a near-full turn returns
to the same pose, so dropping it is exact up to ANGLE_SNAP * rho).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

TWO_PI = 2.0 * math.pi
#: arc angles within this of 2 pi are taken as 0 (radians)
ANGLE_SNAP = 1e-9
#: distance tolerance in units of rho for tangency / sweep tests
DIST_TOL = 1e-9

#: word index -> name; the order breaks ties (first wins)
WORDS = ("LSL", "LSR", "RSL", "RSR", "RLR", "LRL")
WORD_INDEX = {w: i for i, w in enumerate(WORDS)}
INF = math.inf
#: relative margin by which a later word must be shorter to win (stable words in ties)
TIE_TOL = 1e-12


@njit(cache=True, inline="always")
def _mod2pi(x):
    """x mod 2 pi in [0, 2 pi), values within ANGLE_SNAP of 2 pi snapped to 0."""
    r = x - TWO_PI * math.floor(x / TWO_PI)
    if r >= TWO_PI - ANGLE_SNAP or r < 0.0:
        r = 0.0
    return r


@njit(cache=True, inline="always")
def _sweep_contains(c0, s0, c1, s1, delta, vx, vy):
    """Does the direction of v lie on the CCW arc from h0 spanning delta (to h1)?

    Within DIST_TOL measured as |v| * sin(angle outside the arc); True for |v| ~ 0.
    """
    a = c0 * vy - s0 * vx            # |v| sin(psi - h0)
    b = vx * s1 - vy * c1            # |v| sin(h1 - psi)
    if delta > math.pi:
        # the complement arc is shorter than pi: outside iff strictly inside it
        return not (a < -DIST_TOL and b < -DIST_TOL)
    if a < -DIST_TOL or b < -DIST_TOL:
        return vx * vx + vy * vy <= DIST_TOL * DIST_TOL
    if delta <= 0.5 * math.pi:
        # exclude the antipode of a tiny arc
        return vx * (c0 + c1) + vy * (s0 + s1) > -DIST_TOL
    return True


@njit(cache=True, inline="always")
def _clamp_arc(t, delta):
    """Split of an arc sum delta at t, t taken into [0, delta] (inside-sweep case)."""
    if t > delta:
        # either just past h1 or just before h0 (t near 2 pi)
        t = delta if t - delta < TWO_PI - t else 0.0
    return t


@njit(cache=True, inline="always")
def _word(w, dx, dy, h0, h1, s0, c0, s1, c1, need_arcs):
    """Word ``w`` from (0, 0, h0) to (dx, dy, h1), unit radius.

    Returns (length, t, p, q): length inf if infeasible. t, p, q (arc angles and
    straight length, all >= 0) are only computed when ``need_arcs``.
    """
    t = 0.0
    p = 0.0
    q = 0.0
    if w == 0 or w == 3:                       # LSL, RSR
        if w == 0:
            vx = dx - s1 + s0
            vy = dy + c1 - c0
            delta = _mod2pi(h1 - h0)
            inside = _sweep_contains(c0, s0, c1, s1, delta, vx, vy)
        else:
            vx = dx + s1 - s0
            vy = dy - c1 + c0
            delta = _mod2pi(h0 - h1)
            # the CW sweep from h0 to h1 is the CCW sweep from h1 to h0
            inside = _sweep_contains(c1, s1, c0, s0, delta, vx, vy)
        ell = math.sqrt(vx * vx + vy * vy)
        length = ell + delta + (0.0 if inside else TWO_PI)
        if need_arcs:
            p = ell
            if ell <= DIST_TOL:
                t = 0.0
                p = 0.0
                q = delta
            else:
                psi = math.atan2(vy, vx)
                if w == 0:
                    t = _mod2pi(psi - h0)
                    if inside:
                        t = _clamp_arc(t, delta)
                        q = delta - t
                    else:
                        q = _mod2pi(h1 - psi)
                else:
                    t = _mod2pi(h0 - psi)
                    if inside:
                        t = _clamp_arc(t, delta)
                        q = delta - t
                    else:
                        q = _mod2pi(psi - h1)
        return length, t, p, q
    if w == 1 or w == 2:                       # LSR, RSL
        if w == 1:
            vx = dx + s1 + s0
            vy = dy - c1 - c0
        else:
            vx = dx - s1 - s0
            vy = dy + c1 + c0
        d2 = vx * vx + vy * vy
        if d2 < 4.0 - 4.0 * DIST_TOL:
            return INF, t, p, q
        ell = math.sqrt(max(d2 - 4.0, 0.0))
        if w == 1:
            psi = math.atan2(2.0 * vx + ell * vy, ell * vx - 2.0 * vy)
            t = _mod2pi(psi - h0)
            q = _mod2pi(psi - h1)
        else:
            psi = math.atan2(-2.0 * vx + ell * vy, ell * vx + 2.0 * vy)
            t = _mod2pi(h0 - psi)
            q = _mod2pi(h1 - psi)
        return t + ell + q, t, ell, q
    # RLR (4), LRL (5)
    if w == 4:
        vx = dx + s1 - s0
        vy = dy - c1 + c0
    else:
        vx = dx - s1 + s0
        vy = dy + c1 - c0
    d2 = vx * vx + vy * vy
    if d2 > 16.0 + 8.0 * DIST_TOL:
        return INF, t, p, q
    dd = math.sqrt(d2)
    theta = math.acos(min(dd * 0.25, 1.0))
    p = math.pi + 2.0 * theta
    psi = math.atan2(vy, vx)
    if w == 4:
        t = _mod2pi(h0 - psi + theta + 0.5 * math.pi)
        q = _mod2pi(h0 - t + p - h1)
    else:
        t = _mod2pi(psi - h0 + theta + 0.5 * math.pi)
        q = _mod2pi(h1 - h0 - t + p)
    return t + p + q, t, p, q


@njit(cache=True, inline="always")
def _best(dx, dy, h0, h1, s0, c0, s1, c1, with_ccc):
    """Shortest length over the six words (CCC only if ``with_ccc``) and its word."""
    best = INF
    bw = -1
    nw = 6 if with_ccc else 4
    for w in range(nw):
        length = _word(w, dx, dy, h0, h1, s0, c0, s1, c1, False)[0]
        if bw < 0 or length < best - TIE_TOL * (1.0 + best):
            best = length
            bw = w
    return best, bw


@njit(cache=True)
def pair_lengths(x0, y0, h0, x1, y1, h1, rho, word):
    """Lengths for 1-d arrays of pose pairs; ``word`` -1 = shortest, else that word."""
    n = x0.shape[0]
    out = np.empty(n)
    inv = 1.0 / rho
    for i in range(n):
        dx = (x1[i] - x0[i]) * inv
        dy = (y1[i] - y0[i]) * inv
        a = h0[i]
        b = h1[i]
        s0 = math.sin(a)
        c0 = math.cos(a)
        s1 = math.sin(b)
        c1 = math.cos(b)
        if word < 0:
            length = _best(dx, dy, a, b, s0, c0, s1, c1, dx * dx + dy * dy < 16.0)[0]
        else:
            length = _word(word, dx, dy, a, b, s0, c0, s1, c1, False)[0]
        out[i] = length * rho
    return out


@njit(cache=True)
def pair_path(x0, y0, h0, x1, y1, h1, rho):
    """(word index, t, p, q) of the shortest path for one pose pair (arcs in rad, p in rho)."""
    dx = (x1 - x0) / rho
    dy = (y1 - y0) / rho
    s0 = math.sin(h0)
    c0 = math.cos(h0)
    s1 = math.sin(h1)
    c1 = math.cos(h1)
    bw = _best(dx, dy, h0, h1, s0, c0, s1, c1, dx * dx + dy * dy < 16.0)[1]
    r = _word(bw, dx, dy, h0, h1, s0, c0, s1, c1, True)
    return bw, r[1], r[2], r[3]


@njit(cache=True, parallel=True)
def grid_lengths(dx, dy, h0, h1, rho):
    """(k0, k1) shortest lengths from (0, 0, h0[i]) to (dx, dy, h1[j]) (metres).

    dx, dy are in metres; sin/cos computed once per row and column.
    """
    k0 = h0.shape[0]
    k1 = h1.shape[0]
    out = np.empty((k0, k1))
    ndx = dx / rho
    ndy = dy / rho
    with_ccc = ndx * ndx + ndy * ndy < 16.0
    s1 = np.sin(h1)
    c1 = np.cos(h1)
    for i in prange(k0):
        a = h0[i]
        s0 = math.sin(a)
        c0 = math.cos(a)
        for j in range(k1):
            out[i, j] = _best(ndx, ndy, a, h1[j], s0, c0, s1[j], c1[j], with_ccc)[0] * rho
    return out


@njit(cache=True, parallel=True)
def grids_lengths(px, py, h, rho):
    """(n-1, k, k) shortest lengths between consecutive points over all heading pairs."""
    n = px.shape[0]
    k = h.shape[0]
    out = np.empty((max(n - 1, 0), k, k))
    s = np.sin(h)
    c = np.cos(h)
    for m in prange((n - 1) * k):
        e = m // k
        i = m - e * k
        ndx = (px[e + 1] - px[e]) / rho
        ndy = (py[e + 1] - py[e]) / rho
        with_ccc = ndx * ndx + ndy * ndy < 16.0
        a = h[i]
        s0 = s[i]
        c0 = c[i]
        for j in range(k):
            out[e, i, j] = _best(ndx, ndy, a, h[j], s0, c0, s[j], c[j], with_ccc)[0] * rho
    return out
