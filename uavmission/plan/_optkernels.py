"""Numba kernels of the optimal planner: leg tables, layered-graph DP, heading refinement,
and the Dubins *interval* length used by the certified lower bound.

All lengths here are in metres. ``_dubins`` is this module's own evaluation of the
six Dubins words (standard circle-centre geometry, written so that rounding can
only make a length *shorter*: arcs within 1e-9 rad of a full turn count as none),
so it is safe inside the lower bound; the tests check it against
``uavmission.dubins.shortest_length``, which the returned legs use.

Layered graph: layer i is target i, carrying ``m_i`` states -- headings (upper
bound) or heading intervals (lower bound), stored flat: layer i owns entries
``offs[i]:offs[i+1]``. Leg l joins layer l to layer l+1 (for a closed tour leg
n-1 joins layer n-1 back to layer 0); its (m_l, m_{l+1}) table is stored flat
row-major at ``toffs[l]``. ``init`` (m_0) is the cost of reaching layer 0
(zero, or the leg from a fixed start pose).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi
INF = math.inf
#: containment tolerance of an angle in an interval (rad): generous on purpose,
#: accepting a candidate slightly outside can only lower the bound
ANG_TOL = 1e-9
#: arcs within this of 2 pi count as 0 (a lower length, so still a valid bound)
ARC_SNAP = 1e-9


@njit(cache=True, inline="always")
def _mod(x):
    r = x - TWO_PI * math.floor(x / TWO_PI)
    if r >= TWO_PI - ARC_SNAP or r < 0.0:
        r = 0.0
    return r


@njit(cache=True)
def _dubins(dx, dy, h0, h1, s0, c0, s1, c1):
    """Shortest unit-radius Dubins length from (0, 0, h0) to (dx, dy, h1), six words."""
    best = INF
    # LSL: left circles L0 = (-s0, c0), L1 = (dx - s1, dy + c1), straight along L1 - L0
    vx = dx - s1 + s0
    vy = dy + c1 - c0
    e = math.sqrt(vx * vx + vy * vy)
    if e <= 1e-9:
        v = e + _mod(h1 - h0)
    else:
        psi = math.atan2(vy, vx)
        v = _mod(psi - h0) + e + _mod(h1 - psi)
    if v < best:
        best = v
    # RSR: right circles R0 = (s0, -c0), R1 = (dx + s1, dy - c1)
    vx = dx + s1 - s0
    vy = dy - c1 + c0
    e = math.sqrt(vx * vx + vy * vy)
    if e <= 1e-9:
        v = e + _mod(h0 - h1)
    else:
        psi = math.atan2(vy, vx)
        v = _mod(h0 - psi) + e + _mod(psi - h1)
    if v < best:
        best = v
    # LSR: L0 -> R1 inner tangent, straight heading angle(v) + atan2(2, l)
    vx = dx + s1 + s0
    vy = dy - c1 - c0
    D2 = vx * vx + vy * vy
    if D2 >= 4.0 - 1e-12:
        ell = math.sqrt(max(D2 - 4.0, 0.0))
        psi = math.atan2(vy, vx) + math.atan2(2.0, ell)
        v = _mod(psi - h0) + ell + _mod(psi - h1)
        if v < best:
            best = v
    # RSL: R0 -> L1, straight heading angle(v) - atan2(2, l)
    vx = dx - s1 - s0
    vy = dy + c1 + c0
    D2 = vx * vx + vy * vy
    if D2 >= 4.0 - 1e-12:
        ell = math.sqrt(max(D2 - 4.0, 0.0))
        psi = math.atan2(vy, vx) - math.atan2(2.0, ell)
        v = _mod(h0 - psi) + ell + _mod(h1 - psi)
        if v < best:
            best = v
    # RLR: middle left circle 2 from both right circles, middle arc pi + 2 acos(D / 4)
    vx = dx + s1 - s0
    vy = dy - c1 + c0
    D2 = vx * vx + vy * vy
    if D2 <= 16.0 + 1e-12:
        th = math.acos(min(math.sqrt(D2) * 0.25, 1.0))
        phi = math.atan2(vy, vx) - th
        p = math.pi + 2.0 * th
        v = _mod(h0 + HALF_PI - phi) + p + _mod(phi + p - h1 - HALF_PI)
        if v < best:
            best = v
    # LRL
    vx = dx - s1 + s0
    vy = dy + c1 - c0
    D2 = vx * vx + vy * vy
    if D2 <= 16.0 + 1e-12:
        th = math.acos(min(math.sqrt(D2) * 0.25, 1.0))
        phi = math.atan2(vy, vx) + th
        p = math.pi + 2.0 * th
        v = _mod(phi - h0 + HALF_PI) + p + _mod(h1 - HALF_PI - phi + p)
        if v < best:
            best = v
    return best


@njit(cache=True)
def dubins_length(x0, y0, h0, x1, y1, h1, rho):
    """Shortest Dubins length (m) from (x0, y0, h0) to (x1, y1, h1)."""
    return _dubins((x1 - x0) / rho, (y1 - y0) / rho, h0, h1, math.sin(h0), math.cos(h0),
                   math.sin(h1), math.cos(h1)) * rho


@njit(cache=True, inline="always")
def leg_length(x0, y0, h0, x1, y1, h1, rho):
    return dubins_length(x0, y0, h0, x1, y1, h1, rho)


@njit(cache=True)
def dubins_lengths(x0, y0, h0, x1, y1, h1, rho):
    """``dubins_length`` over 1-d arrays (elementwise)."""
    n = x0.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = dubins_length(x0[i], y0[i], h0[i], x1[i], y1[i], h1[i], rho)
    return out


@njit(cache=True, inline="always")
def _in_iv(h, lo, w):
    """Is heading h in the closed interval [lo, lo + w] (mod 2 pi), with ANG_TOL slack?"""
    if w >= TWO_PI - ANG_TOL:
        return True
    r = h - lo
    r = r - TWO_PI * math.floor(r / TWO_PI)
    return r <= w + ANG_TOL or r >= TWO_PI - ANG_TOL


@njit(cache=True, inline="always")
def _in_cone(tx, ty, clo, slo, chi, shi, w):
    """Is the unit direction t in the interval from (clo, slo) CCW to (chi, shi), width w?

    Cross products with a tolerance of ANG_TOL (erring towards "inside"); the
    same test as ``_in_iv`` without an atan2.
    """
    if w >= TWO_PI - ANG_TOL:
        return True
    a = clo * ty - slo * tx          # sin(t - lo)
    b = tx * shi - ty * chi          # sin(hi - t)
    if w <= math.pi:
        if a < -ANG_TOL or b < -ANG_TOL:
            return False
        if w <= HALF_PI:             # exclude the antipode of a narrow interval
            return tx * (clo + chi) + ty * (slo + shi) >= 0.0
        return True
    return not (a < -ANG_TOL and b < -ANG_TOL)


@njit(cache=True)
def _free_end(dx, dy, h0, clo, slo, chi, shi, w1):
    """Shortest unit-radius path from (0, 0, h0) to (dx, dy) whose final heading lies in
    the interval (clo, slo) -> (chi, shi) of width w1: the free-terminal-heading
    candidates LS, RS, LR, RL (Bui et al.: a shortest path to a point with free final
    heading is CS or CC). Returns (length, final heading)."""
    best = INF
    bterm = 0.0
    s0 = math.sin(h0)
    c0 = math.cos(h0)
    for side in range(2):            # 0: left circle, 1: right circle
        if side == 0:
            cx = -s0
            cy = c0
        else:
            cx = s0
            cy = -c0
        vx = dx - cx
        vy = dy - cy
        D2 = vx * vx + vy * vy
        if D2 < 1.0 - 1e-12:
            # the point is inside this circle: no tangent, and no CC (needs D >= 1)
            continue
        D = math.sqrt(D2)
        ux = vx / D
        uy = vy / D
        # C S: tangent from the first circle to the point; e = radius direction at the
        # tangent point (v's direction turned by -/+ g, cos g = 1/D, sin g = s/D)
        s = math.sqrt(max(D2 - 1.0, 0.0))
        cg = 1.0 / D
        sg = s / D
        if side == 0:
            ex = ux * cg + uy * sg
            ey = uy * cg - ux * sg
            tx = -ey
            ty = ex
        else:
            ex = ux * cg - uy * sg
            ey = uy * cg + ux * sg
            tx = ey
            ty = -ex
        if _in_cone(tx, ty, clo, slo, chi, shi, w1):
            aT = math.atan2(ey, ex)
            if side == 0:
                arc = _mod(aT - (h0 - HALF_PI))
                term = aT + HALF_PI
            else:
                arc = _mod((h0 + HALF_PI) - aT)
                term = aT - HALF_PI
            ell = arc + s
            if ell < best:
                best = ell
                bterm = term
        # C C: second circle (opposite turn) tangent to the first, through the point
        if D <= 3.0 + 1e-12:
            a = (3.0 + D2) / (2.0 * D)
            hh = math.sqrt(max(4.0 - a * a, 0.0))
            for sgi in range(2):
                sgn = 1.0 if sgi == 0 else -1.0
                c2x = cx + a * ux - sgn * hh * uy
                c2y = cy + a * uy + sgn * hh * ux
                qx = dx - c2x
                qy = dy - c2y
                qn = math.sqrt(qx * qx + qy * qy)
                if qn <= 0.0:
                    continue
                qx /= qn
                qy /= qn
                if side == 0:
                    tx = qy
                    ty = -qx
                else:
                    tx = -qy
                    ty = qx
                if not _in_cone(tx, ty, clo, slo, chi, shi, w1):
                    continue
                a12 = math.atan2(c2y - cy, c2x - cx)
                a21 = a12 + math.pi
                ap = math.atan2(qy, qx)
                if side == 0:
                    arc1 = _mod(a12 - (h0 - HALF_PI))
                    arc2 = _mod(a21 - ap)
                    term = ap - HALF_PI
                else:
                    arc1 = _mod((h0 + HALF_PI) - a12)
                    arc2 = _mod(ap - a21)
                    term = ap + HALF_PI
                ell = arc1 + arc2
                if ell < best:
                    best = ell
                    bterm = term
    return best, bterm


@njit(cache=True)
def interval_solve(x0, y0, lo0, w0, x1, y1, lo1, w1, rho):
    """(length_m, h0, h1): the interval length and headings attaining it. The length: a lower bound (exact value, up to rounding) of the shortest Dubins path from point
    (x0, y0) with heading in [lo0, lo0 + w0] to (x1, y1) with heading in [lo1, lo1 + w1].

    Candidates (Manyam, Rathinam et al., the Dubins interval problem): both headings at
    interval ends (the six words); one end at an interval end and the other free
    (CS / CC, and the reverse); both free: the straight segment, the single arcs when
    the points are < 2 rho apart, zero for coincident points whose intervals meet.
    """
    dx = (x1 - x0) / rho
    dy = (y1 - y0) / rho
    d2 = dx * dx + dy * dy
    best = INF
    b0 = lo0
    b1 = lo1
    cl0 = math.cos(lo0)
    sl0 = math.sin(lo0)
    ch0 = math.cos(lo0 + w0)
    sh0 = math.sin(lo0 + w0)
    cl1 = math.cos(lo1)
    sl1 = math.sin(lo1)
    ch1 = math.cos(lo1 + w1)
    sh1 = math.sin(lo1 + w1)
    # both at interval ends
    for i in range(2):
        a = lo0 + (w0 if i == 1 else 0.0)
        sa = sh0 if i == 1 else sl0
        ca = ch0 if i == 1 else cl0
        for j in range(2):
            b = lo1 + (w1 if j == 1 else 0.0)
            v = _dubins(dx, dy, a, b, sa, ca, sh1 if j == 1 else sl1, ch1 if j == 1 else cl1)
            if v < best:
                best = v
                b0 = a
                b1 = b
            if w1 == 0.0:
                break
        if w0 == 0.0:
            break
    # start at an end, final heading free
    if w1 > 0.0:
        for i in range(2):
            a = lo0 + (w0 if i == 1 else 0.0)
            v, tm = _free_end(dx, dy, a, cl1, sl1, ch1, sh1, w1)
            if v < best:
                best = v
                b0 = a
                b1 = tm
            if w0 == 0.0:
                break
    # final at an end, start free: the reversed path from (p1, b + pi) to p0
    if w0 > 0.0:
        for j in range(2):
            b = lo1 + (w1 if j == 1 else 0.0)
            v, tm = _free_end(-dx, -dy, b + math.pi, -cl0, -sl0, -ch0, -sh0, w0)
            if v < best:
                best = v
                b0 = tm - math.pi
                b1 = b
            if w1 == 0.0:
                break
    # both free
    d = math.sqrt(d2)
    if d <= 1e-12:
        if _in_iv(lo1, lo0, w0):
            best = 0.0
            b0 = lo1
            b1 = lo1
        elif _in_iv(lo0, lo1, w1):
            best = 0.0
            b0 = lo0
            b1 = lo0
    else:
        phi = math.atan2(dy, dx)
        if _in_iv(phi, lo0, w0) and _in_iv(phi, lo1, w1):
            if d < best:
                best = d
                b0 = phi
                b1 = phi
        if d <= 2.0 + 1e-12:
            hh = math.sqrt(max(1.0 - 0.25 * d2, 0.0))
            nx = -dy / d
            ny = dx / d
            for sg in range(2):
                sgn = 1.0 if sg == 0 else -1.0
                cx = 0.5 * dx + sgn * hh * nx
                cy = 0.5 * dy + sgn * hh * ny
                a0 = math.atan2(-cy, -cx)
                a1 = math.atan2(dy - cy, dx - cx)
                # counter-clockwise
                if _in_iv(a0 + HALF_PI, lo0, w0) and _in_iv(a1 + HALF_PI, lo1, w1):
                    v = _mod(a1 - a0)
                    if v < best:
                        best = v
                        b0 = a0 + HALF_PI
                        b1 = a1 + HALF_PI
                if _in_iv(a0 - HALF_PI, lo0, w0) and _in_iv(a1 - HALF_PI, lo1, w1):
                    v = _mod(a0 - a1)
                    if v < best:
                        best = v
                        b0 = a0 - HALF_PI
                        b1 = a1 - HALF_PI
    return best * rho, b0, b1


@njit(cache=True)
def interval_length(x0, y0, lo0, w0, x1, y1, lo1, w1, rho):
    """Shortest Dubins length (m) from (x0, y0), heading in [lo0, lo0 + w0], to (x1, y1),
    heading in [lo1, lo1 + w1] (see ``interval_solve``)."""
    return interval_solve(x0, y0, lo0, w0, x1, y1, lo1, w1, rho)[0]


@njit(cache=True)
def interval_lengths(x0, y0, lo0, w0, x1, y1, lo1, w1, rho):
    """``interval_length`` over 1-d arrays (elementwise)."""
    n = x0.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = interval_length(x0[i], y0[i], lo0[i], w0[i], x1[i], y1[i], lo1[i], w1[i], rho)
    return out


# ----------------------------------------------------------------- tables ----

@njit(cache=True)
def table_offsets(offs, n_legs, n):
    toffs = np.empty(n_legs + 1, dtype=np.int64)
    toffs[0] = 0
    for l in range(n_legs):
        a = l
        b = (l + 1) % n
        toffs[l + 1] = toffs[l] + (offs[a + 1] - offs[a]) * (offs[b + 1] - offs[b])
    return toffs


@njit(cache=True)
def heading_tables(xs, ys, h, offs, n_legs, rho):
    """Dubins length tables between the heading sets of consecutive layers."""
    n = xs.shape[0]
    toffs = table_offsets(offs, n_legs, n)
    tab = np.empty(toffs[n_legs])
    for l in range(n_legs):
        a = l
        b = (l + 1) % n
        ma = offs[a + 1] - offs[a]
        mb = offs[b + 1] - offs[b]
        dx = (xs[b] - xs[a]) / rho
        dy = (ys[b] - ys[a]) / rho
        base = toffs[l]
        for i in range(ma):
            ha = h[offs[a] + i]
            sa = math.sin(ha)
            ca = math.cos(ha)
            for j in range(mb):
                hb = h[offs[b] + j]
                tab[base + i * mb + j] = _dubins(dx, dy, ha, hb, sa, ca, math.sin(hb),
                                                 math.cos(hb)) * rho
    return tab, toffs


@njit(cache=True)
def interval_tables(xs, ys, lo, w, offs, n_legs, rho, old_local, old_offs, old_tab, old_toffs,
                    old_exact, parent, F_old, B_old, target):
    """Interval-length tables; entries whose both intervals existed before (``old_local``
    >= 0, their index inside the old layer) are copied from the old tables.

    Lazy entries: with the previous round's forward / backward values ``F_old``,
    ``B_old`` (indexed by ``parent``, the old flat index each interval descends from;
    empty arrays disable this), a new entry whose cheapest possible use
    F_old + (parents' old entry) + B_old already reaches ``target`` keeps its parents'
    entry (the interval length of the two enclosing intervals, a lower bound of its own)
    instead of being computed. Every entry stays <= the exact interval length (the bound
    stays valid), and since F and B only grow under refinement and the target only
    falls, no path below the target can ever use such an entry. With a ``target``
    below the bound's target the rule is a heuristic (which entries to compute now);
    ``exact`` flags the computed entries and ``fix_path`` computes any inexact entry the
    bound's path uses, so the path's value is always exact.
    """
    n = xs.shape[0]
    toffs = table_offsets(offs, n_legs, n)
    tab = np.empty(toffs[n_legs])
    exact = np.ones(toffs[n_legs], dtype=np.uint8)
    have_old = old_tab.shape[0] > 0
    lazy = F_old.shape[0] > 0
    n_exact = 0
    for l in range(n_legs):
        a = l
        b = (l + 1) % n
        ma = offs[a + 1] - offs[a]
        mb = offs[b + 1] - offs[b]
        omb = old_offs[b + 1] - old_offs[b] if have_old else 0
        base = toffs[l]
        for i in range(ma):
            ia = offs[a] + i
            oi = old_local[ia] if have_old else -1
            pa = parent[ia] if lazy else 0
            fa = F_old[pa] if lazy else 0.0
            pi = pa - old_offs[a] if lazy else 0
            for j in range(mb):
                jb = offs[b] + j
                oj = old_local[jb] if have_old else -1
                if oi >= 0 and oj >= 0:
                    tab[base + i * mb + j] = old_tab[old_toffs[l] + oi * omb + oj]
                    exact[base + i * mb + j] = old_exact[old_toffs[l] + oi * omb + oj]
                    continue
                if lazy:
                    pb = parent[jb]
                    pe = old_tab[old_toffs[l] + pi * omb + (pb - old_offs[b])]
                    if fa + pe + B_old[pb] >= target:
                        tab[base + i * mb + j] = pe
                        exact[base + i * mb + j] = 0
                        continue
                n_exact += 1
                tab[base + i * mb + j] = interval_length(xs[a], ys[a], lo[ia], w[ia], xs[b], ys[b],
                                                         lo[jb], w[jb], rho)
    return tab, toffs, exact, n_exact


@njit(cache=True)
def fix_path(tab, exact, toffs, offs, path, xs, ys, lo, w, n_legs, rho):
    """Compute the inexact entries on ``path``; returns how many were computed."""
    n = xs.shape[0]
    cnt = 0
    for l in range(n_legs):
        a = l
        b = (l + 1) % n
        mb = offs[b + 1] - offs[b]
        e = toffs[l] + path[a] * mb + path[b]
        if exact[e] == 0:
            ia = offs[a] + path[a]
            jb = offs[b] + path[b]
            tab[e] = interval_length(xs[a], ys[a], lo[ia], w[ia], xs[b], ys[b], lo[jb], w[jb], rho)
            exact[e] = 1
            cnt += 1
    return cnt


# --------------------------------------------------------------------- DP ----

@njit(cache=True)
def _forward(tab, toffs, offs, n_last_leg, F):
    """F (flat, layer 0 filled) forward through legs 0 .. n_last_leg-1 (open chain)."""
    for l in range(n_last_leg):
        ma = offs[l + 1] - offs[l]
        mb = offs[l + 2] - offs[l + 1]
        base = toffs[l]
        for j in range(mb):
            F[offs[l + 1] + j] = INF
        for i in range(ma):
            fi = F[offs[l] + i]
            if fi == INF:
                continue
            row = base + i * mb
            for j in range(mb):
                v = fi + tab[row + j]
                if v < F[offs[l + 1] + j]:
                    F[offs[l + 1] + j] = v


@njit(cache=True)
def _backward(tab, toffs, offs, n_last_leg, B):
    """B (flat, last layer n_last_leg filled) backward to layer 0."""
    for l in range(n_last_leg - 1, -1, -1):
        ma = offs[l + 1] - offs[l]
        mb = offs[l + 2] - offs[l + 1]
        base = toffs[l]
        for i in range(ma):
            row = base + i * mb
            best = INF
            for j in range(mb):
                v = tab[row + j] + B[offs[l + 1] + j]
                if v < best:
                    best = v
            B[offs[l] + i] = best


@njit(cache=True)
def solve_layers(tab, toffs, offs, init, closed, need_through):
    """Shortest path through the layered graph.

    Returns (value, through, path, F, B): ``through[j]`` is the cheapest path using
    state j (only if ``need_through``), ``path[i]`` the chosen local state index at
    layer i; F / B the forward / backward values (open chains only, else empty).
    """
    n = offs.shape[0] - 1
    tot = offs[n]
    m0 = offs[1] - offs[0]
    through = np.full(tot, INF)
    path = np.zeros(n, dtype=np.int64)
    F = np.empty(tot)
    B = np.empty(tot)
    if not closed:
        for i in range(m0):
            F[i] = init[i]
        _forward(tab, toffs, offs, n - 1, F)
        best = INF
        bj = 0
        ml = offs[n] - offs[n - 1]
        for j in range(ml):
            if F[offs[n - 1] + j] < best:
                best = F[offs[n - 1] + j]
                bj = j
        if need_through:
            for j in range(ml):
                B[offs[n - 1] + j] = 0.0
            _backward(tab, toffs, offs, n - 1, B)
            for k in range(tot):
                through[k] = F[k] + B[k]
        # trace back
        path[n - 1] = bj
        for l in range(n - 2, -1, -1):
            ma = offs[l + 1] - offs[l]
            mb = offs[l + 2] - offs[l + 1]
            j = path[l + 1]
            target = F[offs[l + 1] + j]
            bi = 0
            bv = INF
            for i in range(ma):
                v = F[offs[l] + i] + tab[toffs[l] + i * mb + j]
                if v < bv:
                    bv = v
                    bi = i
            path[l] = bi
        return best, through, path, F, B
    # closed: the heading at layer 0 is shared by the first and the closing leg
    best = INF
    bs = 0
    lc = n - 1                    # closing leg index
    mlast = offs[n] - offs[n - 1]
    for s in range(m0):
        if init[s] == INF:
            continue
        for i in range(m0):
            F[i] = INF
        F[s] = init[s]
        _forward(tab, toffs, offs, n - 1, F)
        cyc = INF
        for a in range(mlast):
            v = F[offs[n - 1] + a] + tab[toffs[lc] + a * m0 + s]
            if v < cyc:
                cyc = v
        if cyc < best:
            best = cyc
            bs = s
        if need_through:
            for a in range(mlast):
                B[offs[n - 1] + a] = tab[toffs[lc] + a * m0 + s]
            _backward(tab, toffs, offs, n - 1, B)
            if n == 1:
                through[s] = min(through[s], init[s] + tab[toffs[lc] + s * m0 + s])
            else:
                for k in range(tot):
                    v = F[k] + B[k]
                    if v < through[k]:
                        through[k] = v
    # trace the best cycle again
    if n == 1:
        path[0] = bs
        return best, through, path, np.empty(0), np.empty(0)
    for i in range(m0):
        F[i] = INF
    F[bs] = init[bs]
    _forward(tab, toffs, offs, n - 1, F)
    bv = INF
    ba = 0
    for a in range(mlast):
        v = F[offs[n - 1] + a] + tab[toffs[lc] + a * m0 + bs]
        if v < bv:
            bv = v
            ba = a
    path[n - 1] = ba
    for l in range(n - 2, -1, -1):
        ma = offs[l + 1] - offs[l]
        mb = offs[l + 2] - offs[l + 1]
        j = path[l + 1]
        bi = 0
        bv = INF
        for i in range(ma):
            v = F[offs[l] + i] + tab[toffs[l] + i * mb + j]
            if v < bv:
                bv = v
                bi = i
        path[l] = bi
    path[0] = bs
    return best, through, path, np.empty(0), np.empty(0)


# ------------------------------------------------------------- refinement ----

@njit(cache=True)
def tour_length(xs, ys, th, rho, closed, has_start, sx, sy, sh):
    n = xs.shape[0]
    tot = 0.0
    if has_start:
        tot += leg_length(sx, sy, sh, xs[0], ys[0], th[0], rho)
    for l in range(n - 1):
        tot += leg_length(xs[l], ys[l], th[l], xs[l + 1], ys[l + 1], th[l + 1], rho)
    if closed:
        tot += leg_length(xs[n - 1], ys[n - 1], th[n - 1], xs[0], ys[0], th[0], rho)
    return tot


@njit(cache=True)
def _local_cost(g0, g1, t, gs, ge, xs, ys, th, rho, closed, has_start, sx, sy, sh, shift):
    """Cost of the legs touching groups g0..g1 when their headings are moved.

    ``shift`` True: every member heading gets +t relative to th (joint shift);
    False: every member heading is set to t (one group).
    """
    n = xs.shape[0]
    a = gs[g0]
    b = ge[g1]
    nlegs = n - 1 if not closed else n
    tot = 0.0
    lo_l = a - 1
    hi_l = b
    cnt = hi_l - lo_l + 1
    if closed and cnt >= n:
        lo_l = 0
        hi_l = n - 1
    for ll in range(lo_l, hi_l + 1):
        l = ll
        if closed:
            l = ll % n
        elif l < 0 or l >= nlegs:
            continue
        i = l
        j = (l + 1) % n
        hi = th[i]
        hj = th[j]
        if _member(i, a, b, n, closed):
            hi = hi + t if shift else t
        if _member(j, a, b, n, closed):
            hj = hj + t if shift else t
        tot += leg_length(xs[i], ys[i], hi, xs[j], ys[j], hj, rho)
    if has_start and a == 0:
        h0 = th[0] + t if shift else t
        tot += leg_length(sx, sy, sh, xs[0], ys[0], h0, rho)
    return tot


@njit(cache=True, inline="always")
def _member(i, a, b, n, closed):
    return a <= i <= b


@njit(cache=True)
def refine(xs, ys, th, gfixed, gs, ge, rho, closed, has_start, sx, sy, sh, delta0, max_sweeps,
           rel_tol):
    """Coordinate descent on the headings of heading groups (runs of coincident points move
    together), neighbours fixed, Gauss-Seidel sweeps; then joint shifts of neighbouring
    group pairs (strongly coupled close points). Per group: a pattern step +-delta and a
    parabolic step through the three values; delta grows on success, shrinks otherwise.
    Returns the number of sweeps; ``th`` is updated in place (never made worse).
    """
    ng = gs.shape[0]
    dl = np.full(ng, delta0)
    dp = np.full(ng, delta0)
    sweeps = 0
    total = tour_length(xs, ys, th, rho, closed, has_start, sx, sy, sh)
    for it in range(max_sweeps):
        sweeps += 1
        improved = 0.0
        active = False
        for g in range(ng):
            if gfixed[g] or dl[g] < 1e-11:
                continue
            active = True
            t0 = th[gs[g]]
            f0 = _local_cost(g, g, t0, gs, ge, xs, ys, th, rho, closed, has_start, sx, sy, sh, False)
            d = dl[g]
            fp = _local_cost(g, g, t0 + d, gs, ge, xs, ys, th, rho, closed, has_start, sx, sy, sh, False)
            fm = _local_cost(g, g, t0 - d, gs, ge, xs, ys, th, rho, closed, has_start, sx, sy, sh, False)
            bt = t0
            bf = f0
            if fp < bf:
                bt = t0 + d
                bf = fp
            if fm < bf:
                bt = t0 - d
                bf = fm
            den = fp - 2.0 * f0 + fm
            if den > 0.0:
                tq = t0 - 0.5 * d * (fp - fm) / den
                if abs(tq - t0) <= 2.0 * d:
                    fq = _local_cost(g, g, tq, gs, ge, xs, ys, th, rho, closed, has_start, sx, sy, sh,
                                     False)
                    if fq < bf:
                        bt = tq
                        bf = fq
            if bf < f0 - 1e-13 * (1.0 + abs(f0)):
                improved += f0 - bf
                step = abs(bt - t0)
                for k in range(gs[g], ge[g] + 1):
                    th[k] = bt
                if step >= 0.99 * d:
                    dl[g] = min(2.0 * d, 1.0)
                else:
                    dl[g] = max(step, 0.25 * d)
            else:
                dl[g] = 0.25 * d
        # joint shifts of neighbouring groups
        for g in range(ng - 1 if not closed else ng):
            h = (g + 1) % ng
            if h == g or gfixed[g] or gfixed[h] or dp[g] < 1e-11:
                continue
            active = True
            d = dp[g]
            g1 = g + 1
            if g1 >= ng:
                continue
            f0 = _local_cost(g, g1, 0.0, gs, ge, xs, ys, th, rho, closed, has_start, sx, sy, sh, True)
            fp = _local_cost(g, g1, d, gs, ge, xs, ys, th, rho, closed, has_start, sx, sy, sh, True)
            fm = _local_cost(g, g1, -d, gs, ge, xs, ys, th, rho, closed, has_start, sx, sy, sh, True)
            bt = 0.0
            bf = f0
            if fp < bf:
                bt = d
                bf = fp
            if fm < bf:
                bt = -d
                bf = fm
            den = fp - 2.0 * f0 + fm
            if den > 0.0:
                tq = -0.5 * d * (fp - fm) / den
                if abs(tq) <= 2.0 * d:
                    fq = _local_cost(g, g1, tq, gs, ge, xs, ys, th, rho, closed, has_start, sx, sy, sh,
                                     True)
                    if fq < bf:
                        bt = tq
                        bf = fq
            if bf < f0 - 1e-13 * (1.0 + abs(f0)):
                improved += f0 - bf
                for k in range(gs[g], ge[g1] + 1):
                    th[k] += bt
                if abs(bt) >= 0.99 * d:
                    dp[g] = min(2.0 * d, 1.0)
                else:
                    dp[g] = max(abs(bt), 0.25 * d)
                dl[g] = max(dl[g], 1e-6)
                dl[g1] = max(dl[g1], 1e-6)
            else:
                dp[g] = 0.25 * d
        total -= improved
        if not active:
            break
        if improved <= rel_tol * total and it > 2:
            mx = 0.0
            for g in range(ng):
                if not gfixed[g]:
                    mx = max(mx, dl[g])
            if mx < 1e-7:
                break
    return sweeps
