"""Sampling a planned tour into waypoints that carry turn-radius hints.

Straights are represented by their end points; each arc of angle theta is cut
into k = ceil(theta / step) equal chords, where the angular step keeps the chord
inside the tolerance: a chord spanning Delta on a circle of radius rho leaves
the arc by its sagitta rho (1 - cos(Delta / 2)), so

    step = 2 acos(1 - tolerance / rho)     (capped at pi, and at the profile's
                                            max_arc_step when one is given)

Every target is a waypoint (placed exactly on the target), in order. Each
waypoint carries the hint of the segment that ends at it: the signed turn radius
(+ clockwise, as in MAVLink's NAV_WAYPOINT param3 / loiter radii; - counter-
clockwise; 0 on straights), the turn centre (NaN on straights), whether it is a
target and which one.

``max_items`` coarsens the arcs (a larger step, found by bisection; the count is
monotone in the step) until the waypoints fit, then falls back to the targets
alone, and raises :class:`MissionTooLargeError` when even those do not fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError, MissionTooLargeError

#: segments shorter than this (metres) are skipped: they add no geometry
MIN_SEGMENT_M = 1e-6
#: consecutive waypoints closer than this (metres) are merged where the merged chord still
#: stays within the tolerance (a tiny Dubins segment at a junction; autopilots and the
#: validator treat such pairs as duplicates)
MERGE_M = 1.0
#: approach waypoints on a straight are at most this many turn radii apart
APPROACH_STEP_RHO = 1.0 / 3.0


def _frozen(a, dtype=float) -> np.ndarray:
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


def arc_step_rad(rho_m: float, tolerance_m: float, max_step_rad: float | None = None) -> float:
    """Largest angular step whose chord stays within ``tolerance_m`` of an arc of radius ``rho_m``."""
    ratio = float(tolerance_m) / float(rho_m)
    step = math.pi if ratio >= 1.0 else min(math.pi, 2.0 * math.acos(1.0 - ratio))
    if max_step_rad is not None:
        step = min(step, float(max_step_rad))
    return step


def sagitta_m(rho_m: float, step_rad: float) -> float:
    """How far a chord spanning ``step_rad`` on a circle of radius ``rho_m`` leaves the arc."""
    return float(rho_m) * (1.0 - math.cos(0.5 * float(step_rad)))


@dataclass(frozen=True, eq=False)
class Waypoints:
    """Waypoints sampled from a tour, in flying order (arrays of equal length m).

    * ``x``, ``y``: local plane, metres (x east, y north); ``heading``: radians
      CCW from east, the path heading there, wrapped to (-pi, pi].
    * ``turn_radius``: signed radius (m) of the segment ending here: + clockwise
      (right turn), - counter-clockwise, 0 on a straight.
    * ``centre_x``, ``centre_y``: that turn's centre (NaN on straights).
    * ``is_target``; ``target_index`` (the target's index in the input, -1 if
      not a target; a closed tour ends on target 0 again).
    * ``s``: distance along the tour (m) from its start.
    * ``rho``: the planning radius; ``tolerance_m`` asked for; ``step_rad`` the
      arc step used (None in targets-only mode); ``max_deviation_m`` the largest
      distance the waypoint polyline can leave the planned path.
    * ``approach_m``: how far from each turn the straights got waypoints
      (:func:`approach_stations`; 0: a straight's end only); the mission's lead-in gets them too.
      When the budget let only the sharpest turns have them (a warning says so), this is the
      reach those got; the other turn ends have none.
    * ``warnings``: human-readable notes (tolerance relaxed to fit, ...).
    """

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    turn_radius: np.ndarray
    centre_x: np.ndarray
    centre_y: np.ndarray
    is_target: np.ndarray
    target_index: np.ndarray
    s: np.ndarray
    rho: float
    tolerance_m: float
    step_rad: float | None
    max_deviation_m: float
    warnings: tuple[str, ...] = field(default=())
    approach_m: float = 0.0

    def __len__(self) -> int:
        return len(self.x)

    @property
    def xy(self) -> np.ndarray:
        """(m, 2) positions."""
        return np.column_stack([self.x, self.y])

    @property
    def n_targets(self) -> int:
        return int(np.count_nonzero(self.is_target))

    @property
    def clockwise(self) -> np.ndarray:
        """True where the waypoint ends a clockwise (right) turn."""
        return self.turn_radius > 0


def _wrap(h: float) -> float:
    w = math.atan2(math.sin(h), math.cos(h))
    return math.pi if w == -math.pi else w


class _Builder:
    def __init__(self):
        self.rows: list[tuple] = []

    def add(self, x, y, h, r, cx, cy, target, s):
        if self.rows:
            px, py = self.rows[-1][0], self.rows[-1][1]
            if math.hypot(x - px, y - py) < MIN_SEGMENT_M and not (target >= 0 and self.rows[-1][6] >= 0):
                # the same place: keep one waypoint, the later hint and any target flag
                prev = self.rows[-1]
                keep_target = target if target >= 0 else prev[6]
                self.rows[-1] = (x, y, h, r, cx, cy, keep_target, s)
                return
        self.rows.append((x, y, h, r, cx, cy, target, s))

    def mark_target(self, x, y, target):
        x0, y0, h, r, cx, cy, t, s = self.rows[-1]
        if t >= 0 and t != target:  # the leg ended on the previous target: a separate waypoint
            self.rows.append((float(x), float(y), h, r, cx, cy, target, s))
            return
        self.rows[-1] = (float(x), float(y), h, r, cx, cy, target, s)


def _leg_targets(tour) -> list[int]:
    """For each leg of the tour, the index of the target it ends at."""
    n = len(tour.points)
    ends = []
    if tour.start_pose is not None:
        ends.append(0)
    ends.extend(range(1, n))
    if tour.closed:
        ends.append(0)
    if len(ends) != len(tour.legs):
        raise ValueError(f"tour has {len(tour.legs)} legs, expected {len(ends)} for {n} points"
                         f"{' with a start pose' if tour.start_pose is not None else ''}"
                         f"{' (closed)' if tour.closed else ''}")
    return ends


#: no mission holds more waypoints than this (autopilots take hundreds); a request that would
#: sample more is refused before any memory is spent on it
MAX_SAMPLED_WAYPOINTS = 100_000


def _count_estimate(tour, step_rad: float, approach_m: float = 0.0,
                    reaches: list[tuple[float, float]] | None = None) -> int:
    """Waypoints :func:`_build` makes at ``step_rad`` before merging (an upper bound), cheaply."""
    n = 1 + len(tour.legs)
    j = 0
    for seg in _segments(tour):
        if seg.kind == "S":
            ra, rb = reaches[j] if reaches is not None else (approach_m, approach_m)
            j += 1
            n += 1 + len(approach_stations(seg.length_m, ra, float(tour.rho), rb))
        else:
            n += max(1, math.ceil(seg.length_m / seg.rho / step_rad - 1e-9))
    return n


def _segments(tour):
    """The tour's segments in flying order, without the ones too short to add geometry."""
    return (seg for leg in tour.legs for seg in leg.segments if seg.length_m >= MIN_SEGMENT_M)


def approach_stations(length_m: float, approach_m: float, rho_m: float,
                      end_m: float | None = None) -> list[float]:
    """Distances (m) from a straight's start of the waypoints put on it within ``approach_m``
    of its start and ``end_m`` (default ``approach_m``) of its end, at most
    ``APPROACH_STEP_RHO * rho_m`` apart (its end waypoint not included); a straight no longer
    than the two reaches together is split evenly. Empty when both are 0.

    Why: with ArduPilot's look-ahead (param2 = rho) the active waypoint is the first one at
    least rho ahead, so on a straight with only its end waypoint the aircraft turns early for
    the next arc and cuts inside it; waypoints on the straight keep the look-ahead on the path
    and give the waypoint placement something to move where the turn begins and ends."""
    a = max(float(approach_m), 0.0)
    b = a if end_m is None else max(float(end_m), 0.0)
    if (a <= 0 and b <= 0) or length_m <= 0:
        return []
    step = APPROACH_STEP_RHO * rho_m
    if length_m <= a + b or (b <= 0 and length_m <= a) or (a <= 0 and length_m <= b):
        k = int(math.ceil(length_m / step - 1e-9))
        return [length_m * j / k for j in range(1, k)]
    near = []
    if a > 0:
        k = int(math.ceil(a / step - 1e-9))
        near = [a * j / k for j in range(1, k + 1)]
    far = []
    if b > 0:
        k = int(math.ceil(b / step - 1e-9))
        far = [length_m - b * j / k for j in range(k, 0, -1)]
    return near + far


def straight_turns(tour) -> list[tuple[float, float]]:
    """For each straight of ``tour`` (segments longer than MIN_SEGMENT_M, in flying order): the
    turn before it and after it (radians of arc up to the straight before / after, or the tour's
    end), what its approach waypoints serve."""
    out: list[list[float]] = []
    acc = 0.0
    for seg in _segments(tour):
        if seg.kind != "S":
            acc += seg.length_m / seg.rho
            continue
        if out:
            out[-1][1] = acc
        out.append([acc, 0.0])
        acc = 0.0
    if out:
        out[-1][1] = acc
    return [(float(a), float(b)) for a, b in out]


def _build(tour, step_rad: float | None, ends: list[int], tolerance_m: float | None = None,
           approach_m: float = 0.0, reaches: list[tuple[float, float]] | None = None) -> _Builder:
    """Waypoints at angular step ``step_rad`` (and on straights near turns, see
    :func:`approach_stations`: ``approach_m`` from both ends of every straight, or ``reaches``
    (start, end) per straight); None: the targets alone."""
    b = _Builder()
    j_straight = 0
    b.tolerance = tolerance_m
    pts = np.asarray(tour.points, dtype=float)
    s_total = 0.0
    first = tour.legs[0]
    if tour.start_pose is None:
        q0 = first.q0
        b.add(float(pts[0, 0]), float(pts[0, 1]), _wrap(float(q0[2])), 0.0, math.nan, math.nan, 0, 0.0)
    for leg, end in zip(tour.legs, ends):
        if step_rad is None:
            s_total += leg.length
            q1 = leg.q1
            b.add(float(pts[end, 0]), float(pts[end, 1]), _wrap(float(q1[2])), 0.0, math.nan, math.nan,
                  end, s_total)
            continue
        added = False
        for seg in leg.segments:
            length = seg.length_m
            if length < MIN_SEGMENT_M:
                continue
            if seg.kind == "S":
                ra, rb = reaches[j_straight] if reaches is not None else (approach_m, approach_m)
                j_straight += 1
                for d in approach_stations(length, ra, float(tour.rho), rb):
                    p = seg.pose_at(d)
                    b.add(float(p[0]), float(p[1]), _wrap(float(p[2])), 0.0, math.nan, math.nan, -1,
                          s_total + d)
                e = seg.end
                b.add(float(e[0]), float(e[1]), _wrap(float(e[2])), 0.0, math.nan, math.nan, -1,
                      s_total + length)
            else:
                theta = length / seg.rho
                k = max(1, int(math.ceil(theta / step_rad - 1e-9)))
                c = seg.centre
                signed = seg.rho if seg.kind == "R" else -seg.rho
                for j in range(1, k + 1):
                    p = seg.pose_at(length * j / k)
                    b.add(float(p[0]), float(p[1]), _wrap(float(p[2])), signed, float(c[0]), float(c[1]),
                          -1, s_total + length * j / k)
            s_total += length
            added = True
        if not added:  # a zero-length leg (coincident points): the target itself
            q1 = leg.q1
            b.add(float(pts[end, 0]), float(pts[end, 1]), _wrap(float(q1[2])), 0.0, math.nan, math.nan,
                  end, s_total)
        b.mark_target(pts[end, 0], pts[end, 1], end)
    if step_rad is not None:
        _merge_close(b, tour)
    return b


def _tour_pose(tour, s: float):
    """Pose at distance ``s`` along the whole tour."""
    off = 0.0
    for leg in tour.legs:
        if s <= off + leg.length or leg is tour.legs[-1]:
            return leg.pose_at(s - off)
        off += leg.length
    return tour.legs[-1].q1  # pragma: no cover


def _chord_deviation_rows(tour, a, b, tol: float = math.inf) -> float:
    """How far the path between rows a and b leaves the chord between them (m; stops early,
    returning a value above ``tol``, once it exceeds ``tol``)."""
    pa, pb = np.array(a[:2]), np.array(b[:2])
    d = pb - pa
    dd = float(d @ d)
    worst = 0.0
    for s in np.linspace(a[7], b[7], 33)[1:-1]:
        p = np.asarray(_tour_pose(tour, float(s))[:2], dtype=float)
        t = 0.0 if dd == 0 else min(max(float((p - pa) @ d) / dd, 0.0), 1.0)
        worst = max(worst, float(np.hypot(*(p - (pa + t * d)))))
        if worst > tol:
            break
    return worst


def _chord_ok(tour, a, b, tol: float) -> bool:
    """Does the chord between rows a and b stay within ``tol`` of the path between them?"""
    return _chord_deviation_rows(tour, a, b, tol) <= tol


def _clear_targets(b: _Builder, clear_m: float) -> list[tuple]:
    """Drop the non-target waypoints closer than ``clear_m`` to a target (the placement flies a
    target's waypoint through, and a leg that short beside it is below anything L1 resolves);
    the pairs of kept rows whose chord now spans dropped ones."""
    if clear_m <= 0:
        return []
    rows = b.rows
    tgt = np.array([(r[0], r[1]) for r in rows if r[6] >= 0], dtype=float).reshape(-1, 2)
    if not len(tgt):
        return []
    keep: list[tuple] = []
    spans: list[tuple] = []
    gap = False
    for r in rows:
        if r[6] < 0 and float(np.hypot(tgt[:, 0] - r[0], tgt[:, 1] - r[1]).min()) < clear_m:
            gap = True
            continue
        if gap and keep:
            spans.append((keep[-1], r))
        keep.append(r)
        gap = False
    b.rows = keep
    return spans


def _merge_close(b: _Builder, tour) -> None:
    """Drop a non-target waypoint closer than MERGE_M to its successor (or predecessor) when
    the chord that replaces the pair stays within the sampling tolerance."""
    tol = getattr(b, "tolerance", None)
    if tol is None:
        return
    rows = b.rows
    i = 1
    while i < len(rows):
        a, c = rows[i - 1], rows[i]
        if math.hypot(c[0] - a[0], c[1] - a[1]) >= MERGE_M:
            i += 1
            continue
        if a[6] < 0 and i >= 2 and _chord_ok(tour, rows[i - 2], c, tol):
            # drop a; c takes a's hint when a ended a turn (the new chord is mostly that turn)
            if a[3] != 0.0 and c[3] == 0.0:
                rows[i] = (c[0], c[1], c[2], a[3], a[4], a[5], c[6], c[7])
            del rows[i - 1]
            continue
        if c[6] < 0 and i + 1 < len(rows) and _chord_ok(tour, a, rows[i + 1], tol):
            del rows[i]
            continue
        i += 1


def _chord_deviation(tour, ends) -> float:
    """Largest distance of the planned path from the straight target-to-target chords."""
    worst = 0.0
    pts = np.asarray(tour.points, dtype=float)
    for leg, end in zip(tour.legs, ends):
        dense = leg.sample(max(tour.rho / 20.0, 0.5))[:, :2]
        a = np.asarray(leg.q0[:2], dtype=float)
        bpt = pts[end]
        d = bpt - a
        dd = float(d @ d)
        if dd == 0.0:
            dist = np.hypot(*(dense - a).T)
        else:
            t = np.clip(((dense - a) @ d) / dd, 0.0, 1.0)
            dist = np.hypot(*(dense - (a + t[:, None] * d)).T)
        worst = max(worst, float(dist.max()))
    return worst


def _to_waypoints(b: _Builder, tour, tolerance_m, step_rad, max_dev, warnings, approach_m: float = 0.0) -> Waypoints:
    rows = b.rows
    cols = list(zip(*rows))
    tgt = np.array(cols[6], dtype=int)
    return Waypoints(
        x=_frozen(cols[0]), y=_frozen(cols[1]), heading=_frozen(cols[2]), turn_radius=_frozen(cols[3]),
        centre_x=_frozen(cols[4]), centre_y=_frozen(cols[5]), is_target=_frozen(tgt >= 0, bool),
        target_index=_frozen(tgt, int), s=_frozen(cols[7]), rho=float(tour.rho),
        tolerance_m=float(tolerance_m), step_rad=step_rad, max_deviation_m=float(max_dev),
        warnings=tuple(warnings), approach_m=float(approach_m))


def _metres(value, what: str, positive: bool = False) -> float:
    """``value`` as a finite distance (m), >= 0 (> 0 if ``positive``); one-line InputError else."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        raise InputError(f"{what} must be a finite number {'>' if positive else '>='} 0 m, got {value}")
    return v


def sample_tour(tour, tolerance_m: float = 1.0, max_items: int | None = None,
                max_step_rad: float | None = None, approach_m: float = 0.0,
                clear_of_targets_m: float = 0.0) -> Waypoints:
    """Waypoints along ``tour`` within ``tolerance_m`` of it, at most ``max_items`` of them.

    tolerance_m: how far (m) the polyline through the waypoints may leave the path.
    max_items: waypoint budget (None: unlimited); the approach waypoints go first (those
        farthest from the turns before the others; then those of the gentlest turns), then
        the arcs are coarsened, then the targets alone.
    max_step_rad: cap on the arc step (a firmware preference; relaxed first to fit).
    approach_m: waypoints on every straight within this distance (m) of its ends, at most
        ``APPROACH_STEP_RHO`` turn radii apart (:func:`approach_stations`); 0: a straight's
        end only.
    clear_of_targets_m: leave out the path waypoints closer than this (m) to a target (what
        the waypoint placement flies, ``uavmission.flight.place.NEAR_TARGET_M``); the chords
        across them count in ``max_deviation_m``. 0: keep them.
    """
    tol = _metres(tolerance_m, "tolerance", positive=True)
    if max_items is not None:
        if int(max_items) != max_items or max_items < 1:
            raise InputError(f"max items must be a whole number >= 1, got {max_items}")
        max_items = int(max_items)
    if not tour.legs:
        raise InputError("the tour has no legs (need at least 2 targets)")
    ends = _leg_targets(tour)
    rho = float(tour.rho)
    tol_step = arc_step_rad(rho, tol)
    step = arc_step_rad(rho, tol, max_step_rad)
    approach = _metres(approach_m, "approach distance")
    clear = _metres(clear_of_targets_m, "clearance around targets")
    # the clearing drops waypoints the estimates count: they may then overshoot the budget
    slack = 4 if clear > 0 else 1

    def build(step_rad, tolerance, reach=0.0, reaches=None):
        """(builder, the chords across waypoints left out beside targets)."""
        b = _build(tour, step_rad, ends, tolerance, reach, reaches)
        return b, (_clear_targets(b, clear) if step_rad is not None else [])

    def done(b, step_rad, dev, spans, reach=0.0):
        gap = max((_chord_deviation_rows(tour, a, c) for a, c in spans), default=0.0)
        return _to_waypoints(b, tour, tol, step_rad, max(dev, gap), warnings, reach)

    warnings: list[str] = []
    if approach > 0:
        # as far from the turns as fits: whole approach steps less at a time
        budget = max_items if max_items is not None else MAX_SAMPLED_WAYPOINTS
        a_step = APPROACH_STEP_RHO * rho
        k = int(math.ceil(approach / a_step - 1e-9))
        for reach in [approach] + [j * a_step for j in range(k - 1, 0, -1)]:
            if _count_estimate(tour, step, reach) > slack * budget:
                continue
            b, spans = build(step, tol, reach)
            if len(b.rows) <= budget:
                if reach < approach:
                    warnings.append(f"the waypoints on straights reach {reach:.0f} m from the turns (not "
                                    f"{approach:.0f} m) to fit {budget} waypoints")
                return done(b, step, sagitta_m(rho, step), spans, reach)
        # not even one approach step at every turn: the full reach at the sharpest turns that fit
        turns = straight_turns(tour)
        order = sorted(((t, j, side) for j, pair in enumerate(turns) for side, t in enumerate(pair) if t > 0),
                       key=lambda e: (-e[0], e[1], e[2]))

        def reaches_for(n_ends):
            r = [[0.0, 0.0] for _ in turns]
            for _, j, side in order[:n_ends]:
                r[j][side] = approach
            return [tuple(x) for x in r]

        # the largest number of ends that fits: n = lo fits (0: nothing tried yet), n = hi does not
        lo, hi, best = 0, len(order) + 1, None
        while hi - lo > 1:
            mid = (lo + hi) // 2
            trial = build(step, tol, reaches=reaches_for(mid))
            if len(trial[0].rows) <= budget:
                lo, best = mid, trial
            else:
                hi = mid
        if best is not None:
            warnings.append(f"the waypoints on straights are at the {lo} sharpest of {len(order)} turn ends "
                            f"only, to fit {budget} waypoints")
            return done(best[0], step, sagitta_m(rho, step), best[1], approach)
        warnings.append(f"the waypoints on straights near turns were left out to fit {budget} waypoints")
    estimate = _count_estimate(tour, step)
    if max_items is None and estimate > MAX_SAMPLED_WAYPOINTS:
        raise InputError(f"a tolerance of {tol:g} m on turns of radius {rho:g} m needs about {estimate} "
                         f"waypoints (more than {MAX_SAMPLED_WAYPOINTS}); use a larger tolerance")
    if estimate <= 4 * (max_items if max_items is not None else MAX_SAMPLED_WAYPOINTS):
        b, spans = build(step, tol)
        if max_items is None or len(b.rows) <= max_items:
            return done(b, step, sagitta_m(rho, step), spans)

    coarsest, spans_c = build(math.pi, sagitta_m(rho, math.pi))
    if len(coarsest.rows) <= max_items:
        lo, hi = step, math.pi          # count(lo) > max_items >= count(hi)
        best, best_spans = coarsest, spans_c
        for _ in range(60):
            if hi - lo < 1e-6:
                break
            mid = 0.5 * (lo + hi)
            trial, spans = build(mid, max(tol, sagitta_m(rho, mid)))
            if len(trial.rows) <= max_items:
                hi, best, best_spans = mid, trial, spans
            else:
                lo = mid
        dev = sagitta_m(rho, hi)
        if hi > tol_step * (1 + 1e-12):
            warnings.append(f"arc sampling coarsened to {math.degrees(hi):.1f} deg steps to fit "
                            f"{max_items} waypoints: the path may be left by up to {dev:.2f} m "
                            f"(tolerance {tol:g} m)")
        return done(best, hi, dev, best_spans)

    only, _ = build(None, None)
    if len(only.rows) > max_items:
        raise MissionTooLargeError(
            f"the mission needs at least {len(only.rows)} waypoints (one per target) but only "
            f"{max_items} fit; raise --max-items or split the targets")
    dev = _chord_deviation(tour, ends)
    warnings.append(f"only the {len(only.rows)} targets fit in {max_items} waypoints: the turns are "
                    f"not sampled and the path may be left by up to {dev:.1f} m")
    return done(only, None, dev, [])


def min_waypoints(tour) -> int:
    """The fewest waypoints a tour can be written with (its targets)."""
    return len(_leg_targets(tour)) + (1 if tour.start_pose is None else 0)


__all__ = ["Waypoints", "sample_tour", "arc_step_rad", "sagitta_m", "min_waypoints", "approach_stations",
           "MIN_SEGMENT_M", "APPROACH_STEP_RHO"]
