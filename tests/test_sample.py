"""Sampling a tour into waypoints: sagitta bound, targets, hints, item budget."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavmission.dubins import shortest_path
from uavmission.errors import InputError, MissionTooLargeError
from uavmission.plan.tour import Tour
from uavmission.sample import arc_step_rad, sample_tour


def _tour(points, headings, rho, closed=False):
    pts = np.asarray(points, dtype=float)
    h = np.asarray(headings, dtype=float)
    legs = [shortest_path((*pts[i], h[i]), (*pts[i + 1], h[i + 1]), rho) for i in range(len(pts) - 1)]
    if closed:
        legs.append(shortest_path((*pts[-1], h[-1]), (*pts[0], h[0]), rho))
    return Tour(points=pts, rho=rho, headings=h, legs=tuple(legs), method="test", closed=closed)


ZIGZAG = ([[0, 0], [400, 0], [400, 400], [0, 300], [250, 620]],
          [0.0, math.pi / 2, math.pi, -math.pi / 2, 0.3])


def _seg_dist(p, a, b):
    """Distance from points p (m, 2) to segment a-b."""
    d = b - a
    dd = float(d @ d)
    t = np.clip(((p - a) @ d) / dd, 0, 1) if dd > 0 else np.zeros(len(p))
    return np.hypot(*(p - (a + t[:, None] * d)).T)


def _polyline_dist(p, poly):
    return np.min(np.stack([_seg_dist(p, poly[i], poly[i + 1]) for i in range(len(poly) - 1)]), axis=0)


def test_step_formula():
    # sagitta rho (1 - cos(step/2)) == tolerance at the step
    for rho, tol in ((80.0, 1.0), (23.0, 0.5), (300.0, 2.0)):
        step = arc_step_rad(rho, tol)
        assert rho * (1 - math.cos(step / 2)) == pytest.approx(tol, rel=1e-9)
    assert arc_step_rad(10.0, 50.0) == pytest.approx(math.pi)
    assert arc_step_rad(80.0, 1.0, math.radians(10)) == pytest.approx(math.radians(10))


@pytest.mark.parametrize("rho, tol", [(80.0, 1.0), (60.0, 0.25), (40.0, 3.0)])
def test_chords_within_tolerance_and_minimal(rho, tol):
    tour = _tour(*ZIGZAG, rho=rho)
    w = sample_tour(tour, tolerance_m=tol)
    xy = w.xy
    step = 2 * math.acos(1 - tol / rho)
    s0 = 0.0
    for seg_leg in tour.legs:
        for seg in seg_leg.segments:
            s1 = s0 + seg.length_m
            if seg.kind == "S" or seg.length_m < 1e-6:
                s0 = s1
                continue
            on = np.flatnonzero((w.s > s0 + 1e-9) & (w.s <= s1 + 1e-9))
            s0 = s1
            c = np.asarray(seg.centre)
            assert np.allclose(np.hypot(*(xy[on] - c).T), rho, atol=1e-6)
            theta = seg.length_m / rho
            k = len(on)
            assert k == math.ceil(theta / step - 1e-9)  # as few chords as the bound allows
            # each chord's midpoint leaves the circle by the sagitta rho - sqrt(rho^2 - (c/2)^2)
            pts = np.vstack([np.asarray(seg.start[:2])[None], xy[on]])
            chords = np.hypot(*np.diff(pts, axis=0).T)
            sag = rho - np.sqrt(rho ** 2 - (chords / 2) ** 2)
            assert sag.max() <= tol + 1e-9
    # the whole polyline stays within the tolerance of the path, both ways (dense independent samples)
    dense = np.vstack([leg.sample(1.0)[:, :2] for leg in tour.legs])
    assert _polyline_dist(dense, xy).max() <= tol + 1e-6
    assert w.max_deviation_m <= tol + 1e-12


def test_every_target_in_order_exactly():
    tour = _tour(*ZIGZAG, rho=80.0)
    w = sample_tour(tour)
    assert list(w.target_index[w.is_target]) == list(range(5))
    np.testing.assert_array_equal(w.xy[w.is_target], np.asarray(ZIGZAG[0], dtype=float))
    assert w.s[0] == 0 and np.all(np.diff(w.s) > 0)
    assert w.s[-1] == pytest.approx(sum(leg.length for leg in tour.legs))


def test_hints_sign_and_centre():
    tour = _tour(*ZIGZAG, rho=80.0)
    w = sample_tour(tour, tolerance_m=0.5)
    xy = w.xy
    for i in range(1, len(w)):
        r = w.turn_radius[i]
        if r == 0:
            assert math.isnan(w.centre_x[i])
            continue
        c = np.array([w.centre_x[i], w.centre_y[i]])
        assert abs(r) == 80.0
        assert np.hypot(*(xy[i] - c)) == pytest.approx(80.0, abs=1e-6)
        # turning from the previous waypoint round c: cross(prev - c, cur - c) < 0 is clockwise
        a, b = xy[i - 1] - c, xy[i] - c
        cross = a[0] * b[1] - a[1] * b[0]
        assert (r > 0) == (cross < 0)
        # the heading is the tangent: perpendicular to the radius, in the turning direction
        t = np.array([math.cos(w.heading[i]), math.sin(w.heading[i])])
        assert abs(t @ b) < 1e-6 * 80
        assert (b[0] * t[1] - b[1] * t[0] < 0) == (r > 0)


def test_closed_tour_ends_on_first_target():
    tour = _tour(*ZIGZAG, rho=50.0, closed=True)
    w = sample_tour(tour)
    assert list(w.target_index[w.is_target]) == [0, 1, 2, 3, 4, 0]
    np.testing.assert_array_equal(w.xy[-1], w.xy[0])


def test_max_items_coarsens_then_targets_only_then_fails():
    tour = _tour(*ZIGZAG, rho=80.0)
    full = sample_tour(tour)
    w = sample_tour(tour, max_items=len(full) - 5)
    assert len(w) <= len(full) - 5 and w.warnings
    assert list(w.target_index[w.is_target]) == list(range(5))
    assert w.max_deviation_m > full.max_deviation_m
    # the stated deviation holds
    dense = np.vstack([leg.sample(0.25)[:, :2] for leg in tour.legs])
    assert _polyline_dist(dense, w.xy).max() <= w.max_deviation_m + 1e-6
    only = sample_tour(tour, max_items=5)
    assert len(only) == 5 and bool(np.all(only.is_target))
    assert _polyline_dist(dense, only.xy).max() <= only.max_deviation_m + 1e-6
    with pytest.raises(MissionTooLargeError, match="at least 5 waypoints"):
        sample_tour(tour, max_items=4)


@pytest.mark.parametrize("tol", [0.0, -1.0, float("nan"), float("inf"), "x"])
def test_bad_tolerance(tol):
    with pytest.raises(InputError, match="tolerance"):
        sample_tour(_tour(*ZIGZAG, rho=80.0), tolerance_m=tol)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-600, 600), st.floats(-600, 600), st.floats(-math.pi, math.pi)),
                min_size=2, max_size=5),
       st.floats(10, 150), st.floats(0.05, 5.0))
def test_property_sagitta_and_targets(poses, rho, tol):
    pts = np.array([p[:2] for p in poses])
    if np.min(np.hypot(*np.diff(pts, axis=0).T)) < 1.0:
        return
    tour = _tour(pts, [p[2] for p in poses], rho)
    w = sample_tour(tour, tolerance_m=tol)
    assert list(w.target_index[w.is_target]) == list(range(len(pts)))
    dense = np.vstack([leg.sample(max(tol, 0.5))[:, :2] for leg in tour.legs])
    assert _polyline_dist(dense, w.xy).max() <= tol * 1.0001 + 1e-6


def test_tiny_junction_segment_merged_within_tolerance():
    """A 0.3 m straight between two arcs would give two waypoints 0.3 m apart (a duplicate to
    autopilots and the validator); they are merged and the polyline still keeps the tolerance."""
    from uavmission.dubins.path import DubinsPath

    rho = 50.0
    path = DubinsPath((0.0, 0.0, 0.0), (0, 0, 0), rho, "LSL", [rho * math.pi / 2, 0.3, rho * math.pi / 4])
    end = path.segments[-1].end
    path = DubinsPath((0.0, 0.0, 0.0), end, rho, "LSL", [rho * math.pi / 2, 0.3, rho * math.pi / 4])
    tour = Tour(points=np.array([[0.0, 0.0], end[:2]]), rho=rho, headings=np.array([0.0, end[2]]),
                legs=(path,), method="test")
    w = sample_tour(tour, tolerance_m=1.0)
    gaps = np.hypot(*np.diff(w.xy, axis=0).T)
    assert gaps.min() >= 1.0
    dense = path.sample(0.2)[:, :2]
    assert _polyline_dist(dense, w.xy).max() <= 1.0 + 1e-9
    assert list(w.target_index[w.is_target]) == [0, 1]


def _straights(tour):
    """(start xy, end xy, length) of every straight segment of ``tour``, from the segment's own
    start and end poses."""
    out = []
    for leg in tour.legs:
        for seg in leg.segments:
            if seg.kind == "S" and seg.length_m > 1e-6:
                out.append((np.asarray(seg.start[:2], float), np.asarray(seg.end[:2], float), seg.length_m))
    return out


def test_approach_waypoints_lie_on_the_straights_near_their_ends():
    rho = 80.0
    tour = _tour(*ZIGZAG, rho=rho)
    plain = sample_tour(tour)
    w = sample_tour(tour, approach_m=1.5 * rho)
    assert list(w.target_index[w.is_target]) == list(range(5))
    np.testing.assert_array_equal(w.xy[w.is_target], np.asarray(ZIGZAG[0], dtype=float))
    # the arc waypoints are the plain sampling's; the added ones have no turn hint
    plain_set = {tuple(np.round(p, 9)) for p in plain.xy}
    added = np.array([tuple(np.round(p, 9)) not in plain_set for p in w.xy])
    assert added.sum() == len(w) - len(plain) > 0
    assert np.all(w.turn_radius[added] == 0) and np.all(np.isnan(w.centre_x[added]))
    # each added waypoint is on a straight (to 1e-6 m), within 1.5 rho of one of its ends, and
    # heads along it; consecutive waypoints on a straight are at most rho/3 apart within 1.5 rho
    # of its ends
    straights = _straights(tour)
    for p, h in zip(w.xy[added], w.heading[added]):
        d = [float(_seg_dist(p[None, :], a, b)[0]) for a, b, _ in straights]
        k = int(np.argmin(d))
        a, b, length = straights[k]
        assert d[k] < 1e-6
        along = float(np.hypot(*(p - a)))
        assert min(along, length - along) <= 1.5 * rho + 1e-6
        u = (b - a) / length
        assert math.cos(h) * u[0] + math.sin(h) * u[1] == pytest.approx(1.0, abs=1e-9)
    for a, b, length in straights:
        on = [p for p in w.xy if float(_seg_dist(p[None, :], a, b)[0]) < 1e-6]
        s = np.sort([float(np.hypot(*(p - a))) for p in on] + [0.0, length])
        gaps = np.diff(s)
        mids = 0.5 * (s[1:] + s[:-1])
        near = np.minimum(mids, length - mids) <= 1.5 * rho
        assert np.all(gaps[near] <= rho / 3 + 1e-6), (length, gaps)
    # the polyline still follows the path within the tolerance, in path order
    dense = np.vstack([leg.sample(0.25)[:, :2] for leg in tour.legs])
    assert _polyline_dist(dense, w.xy).max() <= w.max_deviation_m + 1e-6
    assert np.all(np.diff(w.s) > 0)


def test_approach_waypoints_go_first_when_over_budget():
    tour = _tour(*ZIGZAG, rho=80.0)
    plain = sample_tour(tour)
    w = sample_tour(tour, max_items=len(plain), approach_m=120.0)
    assert len(w) == len(plain) and any("near turns were left out" in m for m in w.warnings)
    np.testing.assert_array_equal(w.xy, plain.xy)


def test_approach_waypoints_shrink_to_fit_a_budget_between():
    tour = _tour(*ZIGZAG, rho=80.0)
    plain = sample_tour(tour)
    full = sample_tour(tour, approach_m=120.0)
    budget = (len(plain) + len(full)) // 2
    w = sample_tour(tour, max_items=budget, approach_m=120.0)
    assert len(plain) < len(w) <= budget
    assert 0 < w.approach_m < 120.0 and any("reach" in m and "not 120 m" in m for m in w.warnings)
    # every added waypoint lies on a straight, within the reduced reach of one of its ends
    plain_set = {tuple(np.round(p, 9)) for p in plain.xy}
    added = [p for p in w.xy if tuple(np.round(p, 9)) not in plain_set]
    assert added
    straights = _straights(tour)
    for p in added:
        d = [float(_seg_dist(p[None, :], a, b)[0]) for a, b, _ in straights]
        k = int(np.argmin(d))
        a, _, length = straights[k]
        along = float(np.hypot(*(p - a)))
        assert d[k] < 1e-6 and min(along, length - along) <= w.approach_m + 1e-6


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "x"])
def test_bad_approach_distance(bad):
    with pytest.raises(InputError, match="approach distance"):
        sample_tour(_tour(*ZIGZAG, rho=80.0), approach_m=bad)
