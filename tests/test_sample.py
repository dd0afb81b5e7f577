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


def test_approach_stations_with_a_reach_per_end():
    from uavmission.sample import approach_stations
    # rho 90: at most 30 m apart; 60 m from the start only, from the end only, both unequal
    assert approach_stations(300.0, 60.0, 90.0, 0.0) == pytest.approx([30.0, 60.0])
    assert approach_stations(300.0, 0.0, 90.0, 60.0) == pytest.approx([240.0, 270.0])
    assert approach_stations(300.0, 60.0, 90.0, 30.0) == pytest.approx([30.0, 60.0, 270.0])
    # the one reach as before: both ends alike
    assert approach_stations(300.0, 60.0, 90.0) == pytest.approx([30.0, 60.0, 240.0, 270.0])
    # a straight within the reaches together is split evenly (ceil(50 / 30) = 2 parts)
    assert approach_stations(50.0, 60.0, 90.0, 0.0) == pytest.approx([25.0])
    assert approach_stations(100.0, 60.0, 90.0, 45.0) == pytest.approx([25.0, 50.0, 75.0])
    assert approach_stations(300.0, 0.0, 90.0, 0.0) == []


def _heading_change(tour, step=0.25):
    """Total |heading change| along the tour, from dense samples (rad)."""
    total = 0.0
    for leg in tour.legs:
        xy = leg.sample(step)[:, :2]
        d = np.diff(xy, axis=0)
        h = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        total += float(np.abs(np.diff(h)).sum())
    hs = [leg.q0[2] for leg in tour.legs] + [tour.legs[-1].q1[2]]
    return total, hs


def test_straight_turns_add_up_to_the_path_s_turning():
    from uavmission.sample import straight_turns
    tour = _tour(*ZIGZAG, rho=80.0)
    turns = straight_turns(tour)
    n_straights = sum(1 for leg in tour.legs for seg in leg.segments if seg.kind == "S" and seg.length_m > 1e-6)
    assert len(turns) == n_straights > 0
    # the turn after a straight is the turn before the next one
    for (_, after), (before, _) in zip(turns[:-1], turns[1:]):
        assert after == pytest.approx(before)
    # every arc is counted once: before the first straight, then after each
    total, _ = _heading_change(tour)
    counted = turns[0][0] + sum(after for _, after in turns)
    assert counted == pytest.approx(total, rel=2e-3, abs=2e-3)


def _row_and_u_turn():
    """Six targets on an eastward row with gentle S-curves between them, a U-turn 500 m north, and
    three targets back west (rho 80 m); the U-turn is leg 5."""
    pts = [[0, 0], [400, 30], [800, 0], [1200, 30], [1600, 0], [2000, 30], [2000, 530], [1600, 500], [1200, 530]]
    hs = [0.0] * 6 + [math.pi] * 3
    return _tour(pts, hs, rho=80.0)


def test_a_tight_budget_gives_the_approach_waypoints_to_the_sharpest_turn():
    tour = _row_and_u_turn()
    approach = 120.0
    plain = sample_tour(tour)
    budget = len(plain) + 10     # fewer than one waypoint at each of the route's straight ends
    w = sample_tour(tour, max_items=budget, approach_m=approach)
    assert len(plain) < len(w) <= budget
    assert any("sharpest" in m for m in w.warnings), w.warnings
    plain_set = {tuple(np.round(p, 9)) for p in plain.xy}
    added = np.array([p for p in w.xy if tuple(np.round(p, 9)) not in plain_set])
    assert len(added)
    # each on the U-turn's leg (its middle straight) or on the straight before / after it, within
    # the approach reach of that straight's end (+ the 6.1 m S-curve arc to the U-turn's target)
    u_turn = tour.legs[5].sample(0.5)[:, :2]
    on_leg = _polyline_dist(added, u_turn) < 1e-6
    assert on_leg.any() and not on_leg.all()
    ends = np.array([u_turn[0], u_turn[-1]])
    d_end = np.min(np.hypot(added[:, None, 0] - ends[None, :, 0], added[:, None, 1] - ends[None, :, 1]), axis=1)
    assert np.all(d_end[~on_leg] <= approach + 6.2), d_end[~on_leg]
    dense = np.vstack([leg.sample(0.25)[:, :2] for leg in tour.legs])
    assert _polyline_dist(dense, w.xy).max() <= w.max_deviation_m + 1e-6


def test_clearing_the_targets_drops_exactly_the_waypoints_near_them():
    tour = _tour(*ZIGZAG, rho=80.0)
    clear = 15.0
    plain = sample_tour(tour, tolerance_m=0.3)
    w = sample_tour(tour, tolerance_m=0.3, clear_of_targets_m=clear)
    tgt = plain.xy[plain.is_target]
    d = np.min(np.hypot(plain.x[:, None] - tgt[None, :, 0], plain.y[:, None] - tgt[None, :, 1]), axis=1)
    expect = plain.xy[plain.is_target | (d >= clear)]
    np.testing.assert_array_equal(w.xy, expect)
    assert len(w) < len(plain)
    # the chords across the dropped ones are in the reported deviation, which is honest
    dense = np.vstack([leg.sample(0.25)[:, :2] for leg in tour.legs])
    worst = _polyline_dist(dense, w.xy).max()
    assert plain.max_deviation_m < worst <= w.max_deviation_m + 1e-6
    assert w.max_deviation_m <= worst + 0.05


def test_the_budget_counts_the_waypoints_left_after_clearing():
    tour = _tour(*ZIGZAG, rho=80.0)
    full = sample_tour(tour, tolerance_m=0.3, approach_m=120.0, clear_of_targets_m=15.0)
    w = sample_tour(tour, tolerance_m=0.3, max_items=len(full), approach_m=120.0, clear_of_targets_m=15.0)
    unclear = sample_tour(tour, tolerance_m=0.3, approach_m=120.0)
    assert len(unclear) > len(full) == len(w) and not w.warnings
    np.testing.assert_array_equal(w.xy, full.xy)


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "x"])
def test_bad_clearance_around_targets(bad):
    with pytest.raises(InputError, match="clearance around targets"):
        sample_tour(_tour(*ZIGZAG, rho=80.0), clear_of_targets_m=bad)
