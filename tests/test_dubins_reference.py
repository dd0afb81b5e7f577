"""Independent Dubins references for the tests (not used by the package).

* ``textbook_words``: the six word formulas in the normalised (alpha, beta, d)
  form of Shkel & Lumelsky (2001) / LaValle, Planning Algorithms sec. 15.3.1,
  written out here from the formulas, vectorised with numpy.
* ``integrate``: dense numerical integration of x' = cos h, y' = sin h,
  h' = kappa along a word's segments (midpoint rule), independent of the
  package's closed-form arc geometry.
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2 * np.pi
WORDS = ("LSL", "LSR", "RSL", "RSR", "RLR", "LRL")


#: angles within this of 0 / 2 pi are taken as 0 (without it the formulas add a
#: spurious 2 pi loop whenever an arc is ~0, e.g. a goal on the start circle)
SNAP = 1e-9
_snap = True


def _mod(x):
    r = np.mod(x, TWO_PI)
    if _snap:
        r = np.where((r < SNAP) | (r > TWO_PI - SNAP), 0.0, r)
    return r


#: p^2 below this (|p| < 1e-6 rho) counts as 0: the textbook p^2 suffers cancellation
P2_TOL = 1e-12


def _sqrt(p2):
    if _snap:
        p2 = np.where(np.abs(p2) < P2_TOL, 0.0, p2)
    return np.sqrt(p2)


def textbook_words(q0, q1, rho, snap=True):
    """dict word -> (t, p, q) arrays in units of rho/rad (nan where infeasible), and
    the lengths (6, n) in metres (inf where infeasible). ``snap``: wrap angles with
    the SNAP tolerance, accept p^2 >= -P2_TOL and take t = 0 when an LSL/RSR's two
    circles coincide (False: the plain formulas)."""
    global _snap
    _snap = snap
    q0 = np.atleast_2d(np.asarray(q0, float))
    q1 = np.atleast_2d(np.asarray(q1, float))
    dx = (q1[:, 0] - q0[:, 0]) / rho
    dy = (q1[:, 1] - q0[:, 1]) / rho
    d = np.hypot(dx, dy)
    phi = np.arctan2(dy, dx)
    a = _mod(q0[:, 2] - phi)
    b = _mod(q1[:, 2] - phi)
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    cab = np.cos(a - b)
    out = {}
    with np.errstate(invalid="ignore"):
        # LSL (p2 >= -tol accepted; with p ~ 0 the two circles coincide and the
        # tangent direction atan2(~0, ~0) is noise: the path is one arc, t = 0)
        p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
        th = np.arctan2(cb - ca, d + sa - sb)
        if _snap:
            th = np.where(p2 < P2_TOL, a, th)
        out["LSL"] = (_mod(th - a), _sqrt(p2), _mod(b - th))
        # RSR
        p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
        th = np.arctan2(ca - cb, d - sa + sb)
        if _snap:
            th = np.where(p2 < P2_TOL, a, th)
        out["RSR"] = (_mod(a - th), _sqrt(p2), _mod(th - b))
        # LSR
        p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
        p = _sqrt(p2)
        th = np.arctan2(-ca - cb, d + sa + sb) - np.arctan2(-2.0, p)
        out["LSR"] = (_mod(th - a), p, _mod(th - b))
        # RSL
        p2 = d * d - 2 + 2 * cab - 2 * d * (sa + sb)
        p = _sqrt(p2)
        th = np.arctan2(ca + cb, d - sa - sb) - np.arctan2(2.0, p)
        out["RSL"] = (_mod(a - th), p, _mod(b - th))
        # RLR
        tmp = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
        p = _mod(TWO_PI - np.arccos(tmp))
        t = _mod(a - np.arctan2(ca - cb, d - sa + sb) + p / 2)
        out["RLR"] = (t, p, _mod(a - b - t + p))
        # LRL
        tmp = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
        p = _mod(TWO_PI - np.arccos(tmp))
        t = _mod(-a - np.arctan2(ca - cb, d + sa - sb) + p / 2)
        out["LRL"] = (t, p, _mod(b - a - t + p))
    lengths = np.empty((6, len(d)))
    for i, w in enumerate(WORDS):
        t, p, q = out[w]
        s = (t + p + q) * rho
        lengths[i] = np.where(np.isfinite(s), s, np.inf)
    return out, lengths


def integrate(q0, word, segment_lengths, rho, steps_per_rho=2000):
    """End pose and the dense (x, y, h) trace of flying ``word`` with the given lengths."""
    x, y, h = (float(v) for v in q0)
    trace = [(x, y, h)]
    for kind, length in zip(word, segment_lengths):
        kappa = {"L": 1.0 / rho, "S": 0.0, "R": -1.0 / rho}[kind]
        n = 1 if kind == "S" else max(int(np.ceil(length / rho * steps_per_rho)), 1)
        ds = length / n
        k = np.arange(n)
        hm = h + kappa * (k + 0.5) * ds
        xs = x + np.cumsum(ds * np.cos(hm))
        ys = y + np.cumsum(ds * np.sin(hm))
        hs = h + kappa * (k + 1) * ds
        trace.extend(zip(xs, ys, hs))
        x, y, h = float(xs[-1]), float(ys[-1]), float(hs[-1])
    return np.array([x, y, h]), np.array(trace)


def pose_error(a, b):
    """max(|position difference|, |heading difference mod 2 pi|)."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    dh = np.abs((a[..., 2] - b[..., 2] + np.pi) % TWO_PI - np.pi)
    return np.maximum(np.hypot(a[..., 0] - b[..., 0], a[..., 1] - b[..., 1]), dh)


# --- checks of the reference itself (hand-computable cases) -------------------------

def test_reference_straight_line_and_half_turn():
    _, L = textbook_words([[0, 0, 0.3]], [[5 * np.cos(0.3), 5 * np.sin(0.3), 0.3]], 2.0)
    assert abs(L.min() - 5.0) < 1e-12
    # U-turn onto the parallel lane 2 rho to the left: half a circle, pi rho
    _, L = textbook_words([[0, 0, 0]], [[0, 4, np.pi]], 2.0)
    assert abs(L.min() - 2 * np.pi) < 1e-12


def test_reference_integration_of_a_circle():
    end, trace = integrate((1.0, 0.0, np.pi / 2), "LSL", (2 * np.pi, 0.0, 0.0), 1.0)
    assert pose_error(end, (1.0, 0.0, np.pi / 2)) < 1e-6
    assert np.allclose(np.hypot(trace[:, 0], trace[:, 1]), 1.0, atol=1e-6)
