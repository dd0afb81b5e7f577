"""The Dubins word formulas (numba), shared by every public entry point.

One implementation: the per-word helpers below evaluate a word for one pose pair
in *normalised* units (lengths divided by rho, so every turning circle has
radius 1). The pairwise kernel (``shortest_length``, ``word_length``), the path
builder (``shortest_path``) and the batched grid kernels (``length_matrix``,
``length_matrices``) all call the same helpers.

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
  Evaluated only when the points are < 4 rho apart: beyond that no CCC word is
  shortest (checked against all six words in the tests).

Arc angles within ANGLE_SNAP of 2 pi are snapped to 0 (a near-full turn returns
to the same pose, so dropping it is exact up to ANGLE_SNAP * rho).

Speed: the helpers are branch-free (selects only) and call no libm function
except sqrt: ``_atan2`` and ``_sincos_poly`` are polynomial evaluations (errors
< 1e-15 rad / ~2e-16), so LLVM vectorises the grid kernels' inner loop over the
goal headings; sin/cos are computed once per row and per column. The hot
functions are inlined at numba-IR level (``_HOT``; LLVM alone does not inline them
into the loops), the small leaves by LLVM. ``error_model="numpy"`` removes
Python's division-by-zero checks; no fastmath (no reassociation, no contraction),
so every kernel gives the same result bit for bit. The batched kernels take a
row range and release the GIL; ``uavmission.dubins`` splits big batches over
threads.

For other packages' numba code (one implementation, no copies of the formulas):
``pose_length(x0, y0, h0, x1, y1, h1, rho)`` (metres, the same value as
``shortest_length`` bit for bit), ``unit_length(dx, dy, h0, h1, s0, c0, s1, c1)``
(normalised, for loops that hoist sin/cos; inlined into the caller) and
``sincos1(h)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi
PI = math.pi
HALF_PI = 0.5 * math.pi
QUARTER_PI = 0.25 * math.pi
#: arc angles within this of 2 pi are taken as 0 (radians)
ANGLE_SNAP = 1e-9
#: distance tolerance in units of rho for tangency / sweep tests
DIST_TOL = 1e-9

#: |v|^2 margins below this count as exact tangency (see _tangent_sqrt)
TANGENT_TOL = 1e-10

#: word index -> name; the order breaks ties (first wins)
WORDS = ("LSL", "LSR", "RSL", "RSR", "RLR", "LRL")
WORD_INDEX = {w: i for i, w in enumerate(WORDS)}
INF = math.inf
#: relative margin by which a later word must be shorter to win (stable words in ties)
TIE_TOL = 1e-12

_TAN_PI_8 = math.tan(math.pi / 8)
# atan(x) = x + x z P(z), z = x^2, |x| <= tan(pi/8): P fitted (Chebyshev least squares
# on the series of (atan(x)/x - 1)/z, degree 9); max error 1.2e-16 on that range
_A0 = -0.33333333333333226
_A1 = 0.1999999999989561
_A2 = -0.14285714266011582
_A3 = 0.1111110964054463
_A4 = -0.0909085283916855
_A5 = 0.07691061806892993
_A6 = -0.06649693873491092
_A7 = 0.05736862129713694
_A8 = -0.04485161256341071
_A9 = 0.022776222331137325

# sin(r) = r + r z S(z), cos(r) = 1 - z/2 + z^2 C(z), z = r^2, |r| <= pi/4: S, C fitted
# (Chebyshev least squares on their series, degree 5); max error 1.2e-16 on that range
_S0 = -0.16666666666666663
_S1 = 0.008333333333331302
_S2 = -0.00019841269836963458
_S3 = 2.7557316136926603e-06
_S4 = -2.505113070788145e-08
_S5 = 1.5917669564900322e-10
_C0 = 0.04166666666666665
_C1 = -0.001388888888888312
_C2 = 2.480158729564882e-05
_C3 = -2.7557316403909985e-07
_C4 = 2.0876052017581907e-09
_C5 = -1.137980702388897e-11
# pi/2 = _P1 + _P2 + _P3, _P1 and _P2 with 33 significant bits (k * _P1 exact for |k| < 2^20)
_P1 = 1.5707963267341256
_P2 = 6.077100506303966e-11
_P3 = 2.0222662487959506e-21
_TWO_OVER_PI = 0.6366197723675814
#: |x| beyond this: libm sin/cos (the three-part reduction is exact below)
SINCOS_POLY_MAX = 1.0e5

_OPTS = dict(cache=True, error_model="numpy")
#: small leaves: LLVM inlines them where they are used
_LEAF = dict(cache=True, error_model="numpy")
#: numba-IR inlining (slow to compile): only the hot loops' entry points
_HOT = dict(cache=True, error_model="numpy", inline="always")


@njit(**_LEAF)
def _atan2(y, x):
    """atan2(y, x) in [-pi, pi], branch-free (vectorisable), |error| < 1e-15; atan2(0, 0) = 0."""
    ax = abs(x)
    ay = abs(y)
    mx = max(ax, ay)
    mn = min(ax, ay)
    big = mn > _TAN_PI_8 * mx
    num = mn - mx if big else mn
    den = mn + mx if big else mx
    den = den if den > 0.0 else 1.0
    r = num / den
    z = r * r
    p = _A9
    p = p * z + _A8
    p = p * z + _A7
    p = p * z + _A6
    p = p * z + _A5
    p = p * z + _A4
    p = p * z + _A3
    p = p * z + _A2
    p = p * z + _A1
    p = p * z + _A0
    a = r + r * z * p
    a = a + QUARTER_PI if big else a
    a = HALF_PI - a if ay > ax else a
    a = PI - a if x < 0.0 else a
    return -a if y < 0.0 else a


@njit(**_LEAF)
def _sincos_poly(x):
    """(sin x, cos x) for |x| <= SINCOS_POLY_MAX, branch-free (vectorisable), error ~2e-16."""
    k = np.rint(x * _TWO_OVER_PI)
    r = ((x - k * _P1) - k * _P2) - k * _P3
    z = r * r
    sp = _S5
    sp = sp * z + _S4
    sp = sp * z + _S3
    sp = sp * z + _S2
    sp = sp * z + _S1
    sp = sp * z + _S0
    cp = _C5
    cp = cp * z + _C4
    cp = cp * z + _C3
    cp = cp * z + _C2
    cp = cp * z + _C1
    cp = cp * z + _C0
    sr = r + r * z * sp
    cr = (1.0 - 0.5 * z) + z * z * cp
    q = k - 4.0 * np.floor(k * 0.25)          # quadrant 0..3
    sn = sr if q == 0.0 else (cr if q == 1.0 else (-sr if q == 2.0 else -cr))
    cs = cr if q == 0.0 else (-sr if q == 1.0 else (-cr if q == 2.0 else sr))
    return sn, cs


@njit(**_LEAF)
def _mod2pi(x):
    """x mod 2 pi in [0, 2 pi), values within ANGLE_SNAP of 2 pi snapped to 0."""
    r = x - TWO_PI * np.floor(x / TWO_PI)
    return 0.0 if (r >= TWO_PI - ANGLE_SNAP) | (r < 0.0) else r


@njit(**_LEAF)
def _sweep_contains(c0, s0, c1, s1, delta, vx, vy):
    """Does the direction of v lie on the CCW arc from h0 spanning delta (to h1)?

    Within DIST_TOL measured as |v| * sin(angle outside the arc); True for |v| ~ 0.
    """
    a = c0 * vy - s0 * vx            # |v| sin(psi - h0)
    b = vx * s1 - vy * c1            # |v| sin(h1 - psi)
    na = a < -DIST_TOL
    nb = b < -DIST_TOL
    # delta > pi: the complement arc is shorter than pi, outside iff strictly in it
    big_ok = not (na & nb)
    # delta <= pi: inside iff on the inner side of both ends; for a small arc also
    # not at its antipode (bisector test)
    front = (vx * (c0 + c1) + vy * (s0 + s1) > -DIST_TOL) | (delta > HALF_PI)
    tiny = vx * vx + vy * vy <= DIST_TOL * DIST_TOL
    small_ok = ((not (na | nb)) & front) | tiny
    return big_ok if delta > PI else small_ok


@njit(**_LEAF)
def _tangent_sqrt(x):
    """sqrt(x) for a tangency margin x (|v|^2 - 4 or 16 - |v|^2), 0 below TANGENT_TOL.

    Near tangency sqrt turns rounding noise of 1e-16 in x into 1e-8 in the
    tangent's direction, enough to flip an arc between 0 and a full turn; below
    TANGENT_TOL the circles count as touching (the path moves by < 1e-5 rho).
    """
    return math.sqrt(x) if x > TANGENT_TOL else 0.0


# --- the six words: lengths (branch-free) --------------------------------------------------

@njit(**_LEAF)
def _lsl_v(dx, dy, s0, c0, s1, c1):
    return dx + s0 - s1, dy - c0 + c1


@njit(**_LEAF)
def _rsr_v(dx, dy, s0, c0, s1, c1):
    return dx - s0 + s1, dy + c0 - c1


@njit(**_LEAF)
def _lsr_v(dx, dy, s0, c0, s1, c1):
    return dx + s0 + s1, dy - c0 - c1


@njit(**_LEAF)
def _rsl_v(dx, dy, s0, c0, s1, c1):
    return dx - s0 - s1, dy + c0 + c1


@njit(**_HOT)
def _lsl_len(dx, dy, h0, h1, s0, c0, s1, c1):
    vx, vy = _lsl_v(dx, dy, s0, c0, s1, c1)
    delta = _mod2pi(h1 - h0)
    inside = _sweep_contains(c0, s0, c1, s1, delta, vx, vy)
    return math.sqrt(vx * vx + vy * vy) + delta + (0.0 if inside else TWO_PI)


@njit(**_HOT)
def _rsr_len(dx, dy, h0, h1, s0, c0, s1, c1):
    vx, vy = _rsr_v(dx, dy, s0, c0, s1, c1)
    delta = _mod2pi(h0 - h1)
    # the CW sweep from h0 to h1 is the CCW sweep from h1 to h0
    inside = _sweep_contains(c1, s1, c0, s0, delta, vx, vy)
    return math.sqrt(vx * vx + vy * vy) + delta + (0.0 if inside else TWO_PI)


@njit(**_HOT)
def _lsr_tpq(dx, dy, h0, h1, s0, c0, s1, c1):
    """(feasible, t, p, q) of LSR."""
    vx, vy = _lsr_v(dx, dy, s0, c0, s1, c1)
    d2 = vx * vx + vy * vy
    ell = _tangent_sqrt(d2 - 4.0)
    psi = _atan2(2.0 * vx + ell * vy, ell * vx - 2.0 * vy)
    return d2 >= 4.0 - 4.0 * DIST_TOL, _mod2pi(psi - h0), ell, _mod2pi(psi - h1)


@njit(**_HOT)
def _rsl_tpq(dx, dy, h0, h1, s0, c0, s1, c1):
    """(feasible, t, p, q) of RSL."""
    vx, vy = _rsl_v(dx, dy, s0, c0, s1, c1)
    d2 = vx * vx + vy * vy
    ell = _tangent_sqrt(d2 - 4.0)
    psi = _atan2(-2.0 * vx + ell * vy, ell * vx + 2.0 * vy)
    return d2 >= 4.0 - 4.0 * DIST_TOL, _mod2pi(h0 - psi), ell, _mod2pi(h1 - psi)


@njit(**_HOT)
def _rlr_tpq(dx, dy, h0, h1, s0, c0, s1, c1):
    """(feasible, t, p, q) of RLR (middle arc p > pi)."""
    vx, vy = _rsr_v(dx, dy, s0, c0, s1, c1)
    d2 = vx * vx + vy * vy
    theta = _atan2(_tangent_sqrt(16.0 - d2), math.sqrt(d2))   # acos(|v| / 4)
    p = PI + 2.0 * theta
    t = _mod2pi(h0 - _atan2(vy, vx) + theta + HALF_PI)
    q = _mod2pi(h0 - t + p - h1)
    return d2 <= 16.0 + 8.0 * DIST_TOL, t, p, q


@njit(**_HOT)
def _lrl_tpq(dx, dy, h0, h1, s0, c0, s1, c1):
    """(feasible, t, p, q) of LRL (middle arc p > pi)."""
    vx, vy = _lsl_v(dx, dy, s0, c0, s1, c1)
    d2 = vx * vx + vy * vy
    theta = _atan2(_tangent_sqrt(16.0 - d2), math.sqrt(d2))
    p = PI + 2.0 * theta
    t = _mod2pi(_atan2(vy, vx) - h0 + theta + HALF_PI)
    q = _mod2pi(h1 - h0 - t + p)
    return d2 <= 16.0 + 8.0 * DIST_TOL, t, p, q


@njit(**_LEAF)
def _len_of(r):
    ok, t, p, q = r
    return t + p + q if ok else INF


@njit(**_LEAF)
def _word_len(w, dx, dy, h0, h1, s0, c0, s1, c1):
    """Length of word ``w`` (index into WORDS), inf if infeasible."""
    if w == 0:
        return _lsl_len(dx, dy, h0, h1, s0, c0, s1, c1)
    if w == 1:
        return _len_of(_lsr_tpq(dx, dy, h0, h1, s0, c0, s1, c1))
    if w == 2:
        return _len_of(_rsl_tpq(dx, dy, h0, h1, s0, c0, s1, c1))
    if w == 3:
        return _rsr_len(dx, dy, h0, h1, s0, c0, s1, c1)
    if w == 4:
        return _len_of(_rlr_tpq(dx, dy, h0, h1, s0, c0, s1, c1))
    return _len_of(_lrl_tpq(dx, dy, h0, h1, s0, c0, s1, c1))


@njit(**_HOT)
def _shortest_csc(dx, dy, h0, h1, s0, c0, s1, c1):
    a = _lsl_len(dx, dy, h0, h1, s0, c0, s1, c1)
    b = _len_of(_lsr_tpq(dx, dy, h0, h1, s0, c0, s1, c1))
    c = _len_of(_rsl_tpq(dx, dy, h0, h1, s0, c0, s1, c1))
    d = _rsr_len(dx, dy, h0, h1, s0, c0, s1, c1)
    return min(min(a, b), min(c, d))


@njit(**_HOT)
def _shortest_all(dx, dy, h0, h1, s0, c0, s1, c1):
    e = _len_of(_rlr_tpq(dx, dy, h0, h1, s0, c0, s1, c1))
    f = _len_of(_lrl_tpq(dx, dy, h0, h1, s0, c0, s1, c1))
    return min(_shortest_csc(dx, dy, h0, h1, s0, c0, s1, c1), min(e, f))


# --- path construction: arcs of one word ----------------------------------------------------

@njit(**_LEAF)
def _clamp_arc(t, delta):
    """Split of an arc sum delta at t, t taken into [0, delta] (inside-sweep case)."""
    if t > delta:
        # either just past h1 or just before h0 (t near 2 pi)
        t = delta if t - delta < TWO_PI - t else 0.0
    return t


@njit(**_OPTS)
def _csc_same_arcs(left, dx, dy, h0, h1, s0, c0, s1, c1):
    """(t, p, q) of LSL (left) or RSR, consistent with _lsl_len / _rsr_len."""
    if left:
        vx, vy = _lsl_v(dx, dy, s0, c0, s1, c1)
        delta = _mod2pi(h1 - h0)
        inside = _sweep_contains(c0, s0, c1, s1, delta, vx, vy)
    else:
        vx, vy = _rsr_v(dx, dy, s0, c0, s1, c1)
        delta = _mod2pi(h0 - h1)
        inside = _sweep_contains(c1, s1, c0, s0, delta, vx, vy)
    ell = math.sqrt(vx * vx + vy * vy)
    if ell <= DIST_TOL:
        return 0.0, 0.0, delta
    psi = _atan2(vy, vx)
    x = psi - h0 if left else h0 - psi
    if inside:
        t = _clamp_arc(_mod2pi(x), delta)
        return t, ell, delta - t
    # outside the sweep (by more than the distance tolerance): a full extra turn,
    # split without snapping so that t + q = delta + 2 pi as in the length
    t = min(max(x - TWO_PI * np.floor(x / TWO_PI), 0.0), TWO_PI)
    q = min(max(delta + TWO_PI - t, 0.0), TWO_PI)
    return t, ell, q


@njit(**_OPTS)
def _word_arcs(w, dx, dy, h0, h1, s0, c0, s1, c1):
    """(t, p, q) of word ``w``: arc angles (rad) and the straight length / middle arc."""
    if w == 0 or w == 3:
        return _csc_same_arcs(w == 0, dx, dy, h0, h1, s0, c0, s1, c1)
    if w == 1:
        r = _lsr_tpq(dx, dy, h0, h1, s0, c0, s1, c1)
    elif w == 2:
        r = _rsl_tpq(dx, dy, h0, h1, s0, c0, s1, c1)
    elif w == 4:
        r = _rlr_tpq(dx, dy, h0, h1, s0, c0, s1, c1)
    else:
        r = _lrl_tpq(dx, dy, h0, h1, s0, c0, s1, c1)
    return r[1], r[2], r[3]


# --- kernels ----------------------------------------------------------------------------------

#: pair kernels work in blocks of this many pairs (scratch stays in L1/L2 cache)
_BLOCK = 512


@njit(nogil=True, **_OPTS)
def pair_lengths(x0, y0, h0, x1, y1, h1, rho):
    """Shortest lengths (m) for 1-d arrays of pose pairs.

    Per block: sin/cos, then a vectorised CSC pass over all pairs, then the CCC
    words for the pairs closer than 4 rho.
    """
    n = x0.shape[0]
    out = np.empty(n)
    dx = np.empty(_BLOCK)
    dy = np.empty(_BLOCK)
    for b0 in range(0, n, _BLOCK):
        m = min(_BLOCK, n - b0)
        s0, c0 = _sincos(h0[b0:b0 + m])
        s1, c1 = _sincos(h1[b0:b0 + m])
        for i in range(m):
            dx[i] = (x1[b0 + i] - x0[b0 + i]) / rho
            dy[i] = (y1[b0 + i] - y0[b0 + i]) / rho
        for i in range(m):
            out[b0 + i] = _shortest_csc(dx[i], dy[i], h0[b0 + i], h1[b0 + i], s0[i], c0[i], s1[i], c1[i]) * rho
        for i in range(m):
            if dx[i] * dx[i] + dy[i] * dy[i] < 16.0:
                out[b0 + i] = _shortest_all(dx[i], dy[i], h0[b0 + i], h1[b0 + i],
                                            s0[i], c0[i], s1[i], c1[i]) * rho
    return out


# --- numba-callable entry points (for other packages' njit code) -----------------------------

@njit(**_HOT)
def unit_length(dx, dy, h0, h1, s0, c0, s1, c1):
    """Shortest length in units of rho from (0, 0, h0) to (dx, dy, h1) (dx, dy in rho;
    s*/c* = sin/cos of the headings). Callable from other ``@njit`` code, inlined there."""
    if dx * dx + dy * dy < 16.0:
        return _shortest_all(dx, dy, h0, h1, s0, c0, s1, c1)
    return _shortest_csc(dx, dy, h0, h1, s0, c0, s1, c1)


@njit(nogil=True, **_OPTS)
def pose_length(x0, y0, h0, x1, y1, h1, rho):
    """Shortest length (m) from pose (x0, y0, h0) to (x1, y1, h1); the same value as
    ``shortest_length``, bit for bit. Callable from other ``@njit`` code."""
    dx = (x1 - x0) / rho
    dy = (y1 - y0) / rho
    s0, c0 = _sincos1(h0)
    s1, c1 = _sincos1(h1)
    if dx * dx + dy * dy < 16.0:
        return _shortest_all(dx, dy, h0, h1, s0, c0, s1, c1) * rho
    return _shortest_csc(dx, dy, h0, h1, s0, c0, s1, c1) * rho


@njit(**_LEAF)
def sincos1(h):
    """(sin h, cos h) exactly as the kernels compute them (use with ``unit_length``)."""
    return _sincos1(h)


@njit(nogil=True, **_OPTS)
def pair_word_lengths(x0, y0, h0, x1, y1, h1, rho, word):
    """Lengths (m) of word ``word`` (index into WORDS) for 1-d arrays of pose pairs."""
    n = x0.shape[0]
    out = np.empty(n)
    s0, c0 = _sincos(h0)
    s1, c1 = _sincos(h1)
    for i in range(n):
        out[i] = _word_len(word, (x1[i] - x0[i]) / rho, (y1[i] - y0[i]) / rho, h0[i], h1[i],
                           s0[i], c0[i], s1[i], c1[i]) * rho
    return out


@njit(**_OPTS)
def pair_path(x0, y0, h0, x1, y1, h1, rho):
    """(word index, t, p, q) of the shortest path for one pose pair (arcs in rad, p in rho).

    Ties within TIE_TOL go to the first word in WORDS order.
    """
    dx = (x1 - x0) / rho
    dy = (y1 - y0) / rho
    s0, c0 = _sincos1(h0)
    s1, c1 = _sincos1(h1)
    nw = 6 if dx * dx + dy * dy < 16.0 else 4
    best = INF
    bw = 0
    for w in range(nw):
        length = _word_len(w, dx, dy, h0, h1, s0, c0, s1, c1)
        if w == 0 or length < best - TIE_TOL * (1.0 + best):
            best = length
            bw = w
    t, p, q = _word_arcs(bw, dx, dy, h0, h1, s0, c0, s1, c1)
    return bw, t, p, q


@njit(nogil=True, **_OPTS)
def _grid_row(out_row, ndx, ndy, a, s0, c0, h1, s1, c1, with_ccc, rho):
    k1 = h1.shape[0]
    if with_ccc:
        for j in range(k1):
            out_row[j] = _shortest_all(ndx, ndy, a, h1[j], s0, c0, s1[j], c1[j]) * rho
    else:
        for j in range(k1):
            out_row[j] = _shortest_csc(ndx, ndy, a, h1[j], s0, c0, s1[j], c1[j]) * rho


@njit(**_OPTS)
def all_finite(a):
    """True if every element of the 1-d array a is finite."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    return True


@njit(nogil=True, **_OPTS)
def _sincos(h):
    """sin and cos of every heading (one implementation for every kernel)."""
    n = h.shape[0]
    s = np.empty(n)
    c = np.empty(n)
    for i in range(n):
        s[i], c[i] = _sincos_poly(h[i])
    for i in range(n):
        if not abs(h[i]) <= SINCOS_POLY_MAX:
            s[i] = math.sin(h[i])
            c[i] = math.cos(h[i])
    return s, c


@njit(**_OPTS)
def _sincos1(h):
    if abs(h) <= SINCOS_POLY_MAX:
        return _sincos_poly(h)
    return math.sin(h), math.cos(h)


@njit(nogil=True, **_OPTS)
def sincos(h):
    """(sin h, cos h) arrays for a 1-d array of headings (the kernels' own sin/cos)."""
    return _sincos(h)


@njit(nogil=True, **_OPTS)
def grid_lengths(dx, dy, h0, h1, rho):
    """(k0, k1) shortest lengths (m) from (0, 0, h0[i]) to (dx, dy, h1[j]), dx/dy in metres
    (one thread, one call: the small-grid path)."""
    out = np.empty((h0.shape[0], h1.shape[0]))
    s0, c0 = _sincos(h0)
    s1, c1 = _sincos(h1)
    grid_rows(out, dx, dy, h0, s0, c0, h1, s1, c1, rho, 0, h0.shape[0])
    return out


@njit(nogil=True, **_OPTS)
def grid_rows(out, dx, dy, h0, s0, c0, h1, s1, c1, rho, i0, i1):
    """Rows i0..i1 of the (k0, k1) shortest lengths (m) from (0, 0, h0[i]) to (dx, dy, h1[j]).

    dx, dy in metres; s*/c* the headings' sin/cos. Releases the GIL, so callers
    split the rows over threads.
    """
    ndx = dx / rho
    ndy = dy / rho
    with_ccc = ndx * ndx + ndy * ndy < 16.0
    for i in range(i0, i1):
        _grid_row(out[i], ndx, ndy, h0[i], s0[i], c0[i], h1, s1, c1, with_ccc, rho)


@njit(nogil=True, **_OPTS)
def grids_rows(out, px, py, h, s, c, rho, m0, m1):
    """Flat rows m0..m1 (row m = edge m // k, heading m % k) of the (n-1, k, k) lengths
    between consecutive points (px[e], py[e]) -> (px[e+1], py[e+1])."""
    k = h.shape[0]
    for idx in range(m0, m1):
        e = idx // k
        i = idx - e * k
        ndx = (px[e + 1] - px[e]) / rho
        ndy = (py[e + 1] - py[e]) / rho
        _grid_row(out[e, i], ndx, ndy, h[i], s[i], c[i], h, s, c, ndx * ndx + ndy * ndy < 16.0, rho)


@njit(**_OPTS)
def pose_word(x0, y0, h0, x1, y1, h1, rho, w):
    """(t, p, q) in metres of word ``WORDS[w]`` from (x0, y0, h0) to (x1, y1, h1): arc
    lengths and the straight / middle-arc length; (-1, -1, -1) if the word is infeasible.
    The same formulas as ``word_length`` / ``shortest_path``. Callable from other ``@njit`` code."""
    dx = (x1 - x0) / rho
    dy = (y1 - y0) / rho
    s0, c0 = _sincos1(h0)
    s1, c1 = _sincos1(h1)
    if not _word_len(w, dx, dy, h0, h1, s0, c0, s1, c1) < INF:
        return -1.0, -1.0, -1.0
    t, p, q = _word_arcs(w, dx, dy, h0, h1, s0, c0, s1, c1)
    return t * rho, p * rho, q * rho
