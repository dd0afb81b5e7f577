"""uavmission.dubins against the textbook word formulas and dense integration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import stress_size
from test_dubins_reference import WORDS as REF_WORDS, integrate, pose_error, textbook_words
from uavmission.dubins import (
    WORDS, DubinsPath, length_matrices, length_matrix, shortest_length, shortest_path, word_length,
)

TWO_PI = 2 * math.pi


def random_pairs(rng, n, rho):
    """Pose pairs whose distances cover 0..8 rho densely (CCC band, the 4 rho edge, CSC)."""
    q0 = np.column_stack([rng.uniform(-50, 50, n), rng.uniform(-50, 50, n), rng.uniform(-7, 7, n)])
    d = rho * rng.uniform(0, 8, n) ** rng.choice([1.0, 0.5, 2.0], n)
    ang = rng.uniform(-np.pi, np.pi, n)
    q1 = np.column_stack([q0[:, 0] + d * np.cos(ang), q0[:, 1] + d * np.sin(ang), rng.uniform(-7, 7, n)])
    return q0, q1


def check_path(path: DubinsPath, q0, q1, rho, tol=2e-6):
    """The path flown by dense integration ends at q1, and never turns tighter than rho."""
    assert path.word in WORDS
    assert np.all(path.segment_lengths >= 0)
    end, trace = integrate(q0, path.word, path.segment_lengths, rho, steps_per_rho=1000)
    assert pose_error(end, q1) < tol * max(rho, 1.0), (path, end)
    # curvature of the sampled path: circumcircles of consecutive sample triples
    pts = path.sample(rho / 20)
    assert np.array_equal(pts[0], np.asarray(q0, float)) and np.array_equal(pts[-1], np.asarray(q1, float))
    a, b, c = pts[:-2, :2], pts[1:-1, :2], pts[2:, :2]
    ab, bc, ca = (np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1), np.linalg.norm(a - c, axis=1))
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    ok = ab * bc * ca > 1e-12 * rho**3
    kappa = 2 * cross[ok] / (ab * bc * ca)[ok]
    assert np.all(kappa <= (1 + 1e-6) / rho)


# --- the 1e5 random pairs: every word against the textbook, the shortest is the min ------

@pytest.mark.parametrize("rho", [1.0, 37.5])
def test_random_pairs_match_textbook_words(rho):
    rng = np.random.default_rng(20261215 + int(rho))
    n = 50_000
    q0, q1 = random_pairs(rng, n, rho)
    _, ref = textbook_words(q0, q1, rho)
    got = shortest_length(q0, q1, rho)
    scale = 1e-9 * (rho + ref.min(axis=0))
    # no word's valid length is below the reported shortest, and the shortest is attained
    assert np.all(ref.min(axis=0) >= got - scale)
    assert np.all(got <= ref.min(axis=0) + scale)
    # each word agrees with its textbook length where it exists
    for i, w in enumerate(REF_WORDS):
        mine = word_length(q0, q1, rho, w)
        fin = np.isfinite(ref[i])
        assert np.array_equal(np.isfinite(mine), fin) or np.mean(np.isfinite(mine) != fin) < 1e-4, w
        both = fin & np.isfinite(mine)
        assert np.allclose(mine[both], ref[i][both], rtol=1e-9, atol=1e-9 * rho), w


@pytest.mark.stress
def test_random_pairs_stress():
    """Like the 10^5 test, sized by ``stress_size`` (``make stress``: 10^7 pairs)."""
    rng = np.random.default_rng(99)
    n_total = stress_size(100_000, 10_000_000)
    for start in range(0, n_total, 500_000):
        n = min(500_000, n_total - start)
        rho = float(rng.uniform(0.5, 80))
        q0, q1 = random_pairs(rng, n, rho)
        _, ref = textbook_words(q0, q1, rho)
        got = shortest_length(q0, q1, rho)
        best = ref.min(axis=0)
        assert np.all(np.abs(got - best) <= 1e-9 * (rho + best))


def test_ccc_words_never_win_beyond_4rho():
    # the kernel skips CCC when d >= 4 rho; the textbook minimum over all six agrees
    rng = np.random.default_rng(7)
    n = 20_000
    q0 = np.column_stack([np.zeros(n), np.zeros(n), rng.uniform(-np.pi, np.pi, n)])
    d = rng.uniform(4.0, 6.0, n)
    ang = rng.uniform(-np.pi, np.pi, n)
    q1 = np.column_stack([d * np.cos(ang), d * np.sin(ang), rng.uniform(-np.pi, np.pi, n)])
    _, ref = textbook_words(q0, q1, 1.0)
    assert np.allclose(shortest_length(q0, q1, 1.0), ref.min(axis=0), rtol=1e-10, atol=1e-10)


def test_shortest_paths_fly_to_the_goal():
    rng = np.random.default_rng(11)
    for rho in (1.0, 25.0):
        q0, q1 = random_pairs(rng, 150, rho)
        lengths = shortest_length(q0, q1, rho)
        words = set()
        for a, b, L in zip(q0, q1, lengths):
            path = shortest_path(a, b, rho)
            assert abs(path.length - L) <= 1e-9 * (rho + L)
            check_path(path, a, b, rho)
            words.add(path.word)
        assert words == set(WORDS), words  # all six words exercised


def test_pose_at_and_segments_follow_the_integrated_path():
    rho = 3.0
    q0, q1 = (1.0, 2.0, 0.4), (4.0, -1.0, 2.9)
    path = shortest_path(q0, q1, rho)
    end, trace = integrate(q0, path.word, path.segment_lengths, rho, steps_per_rho=4000)
    segs = path.segments
    assert [s.kind for s in segs] == list(path.word)
    assert pose_error(segs[-1].end, q1) < 1e-9
    for s_m in np.linspace(0, path.length, 17):
        pose = path.pose_at(s_m)
        # nearest integrated point at the same arc length
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(trace[:, 0]), np.diff(trace[:, 1])))])
        k = int(np.argmin(np.abs(cum - s_m)))
        assert pose_error(pose, trace[k]) < 5e-3
    for seg in segs:
        if seg.kind == "S":
            assert seg.centre is None and seg.turn_angle_rad == 0.0
        else:
            # the centre is rho from both ends, the turn has the word's sign
            assert abs(np.hypot(*(seg.start[:2] - seg.centre)) - rho) < 1e-12
            assert abs(np.hypot(*(seg.end[:2] - seg.centre)) - rho) < 1e-9
            assert math.copysign(1, seg.turn_angle_rad) == (1 if seg.kind == "L" else -1)
            assert abs(seg.end[2] - seg.start[2] - seg.turn_angle_rad) < 1e-12


def test_sample_spacing():
    path = shortest_path((0, 0, 0), (100, 30, 1.0), 20.0)
    pts = path.sample(7.0)
    assert len(pts) == math.ceil(path.length / 7.0) + 1
    steps = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
    assert steps.max() <= 7.0 + 1e-9
    assert np.array_equal(pts[-1], [100, 30, 1.0])
    with pytest.raises(ValueError):
        path.sample(0.0)


# --- degenerate cases -------------------------------------------------------------------

@pytest.mark.parametrize("pose", [(0, 0, 0), (3.5, -2, 1.2), (1e5, 2e5, -3.0), (0, 0, TWO_PI)])
def test_identical_poses_have_length_zero(pose):
    assert shortest_length(pose, pose, 10.0) == 0.0
    path = shortest_path(pose, pose, 10.0)
    assert path.length == 0.0
    assert np.array_equal(path.sample(1.0), [pose])


@pytest.mark.parametrize("rho", [1.0, 50.0])
@pytest.mark.parametrize("dist", [1e-6, 0.3, 3.999, 4.0, 4.001, 10.0, 1e4])
def test_straight_lines(rho, dist):
    h = 0.7
    q0 = (5.0, -3.0, h)
    q1 = (5.0 + dist * rho * math.cos(h), -3.0 + dist * rho * math.sin(h), h)
    assert abs(shortest_length(q0, q1, rho) - dist * rho) <= 1e-9 * rho * max(dist, 1)
    path = shortest_path(q0, q1, rho)
    assert path.segment_lengths[0] == 0.0 and path.segment_lengths[2] == 0.0
    check_path(path, q0, q1, rho)


@pytest.mark.parametrize("h1_offset", [0.0, TWO_PI, -TWO_PI, 4 * np.pi, 1e-13, -1e-13])
def test_no_spurious_loop_from_heading_wrap(h1_offset):
    h = -1.1
    q0 = (0.0, 0.0, h)
    q1 = (20 * math.cos(h), 20 * math.sin(h), h + h1_offset)
    assert abs(shortest_length(q0, q1, 2.0) - 20.0) < 1e-9
    assert abs(shortest_path(q0, q1, 2.0).length - 20.0) < 1e-9


@pytest.mark.parametrize("side", ["L", "R"])
@pytest.mark.parametrize("gamma", [1e-7, 0.2, 1.0, np.pi / 2, 3.0, np.pi, 4.0, 5.5, TWO_PI - 1e-3])
def test_goal_on_the_start_turning_circle(side, gamma):
    rho, h = 5.0, 0.3
    sgn = 1 if side == "L" else -1
    cx, cy = -sgn * rho * math.sin(h), sgn * rho * math.cos(h)
    h1 = h + sgn * gamma
    q1 = (cx + sgn * rho * math.sin(h1), cy - sgn * rho * math.cos(h1), h1)
    q0 = (0.0, 0.0, h)
    # the arc is a valid path (dense integration), so the shortest is at most rho*gamma ...
    got = float(shortest_length(q0, q1, rho))
    assert got <= rho * gamma * (1 + 1e-12) + 1e-9
    # ... and equals the (snapped) textbook minimum; up to a half turn the arc
    # itself is shortest. (The plain textbook formulas add a spurious 2 pi rho loop
    # in several of these cases, the failure this package avoids.)
    _, ref = textbook_words([q0], [q1], rho)
    assert abs(got - ref.min()) < 1e-8
    if gamma <= np.pi:
        assert abs(got - rho * gamma) < 1e-9
    path = shortest_path(q0, q1, rho)
    check_path(path, q0, q1, rho)


def test_full_circle_goal_is_zero_not_a_loop():
    rho = 5.0
    for gamma in (TWO_PI, TWO_PI - 1e-11, TWO_PI + 1e-11):
        q1 = (rho * math.sin(gamma), rho - rho * math.cos(gamma), gamma)
        assert shortest_length((0, 0, 0), q1, rho) < 1e-9


def test_tangent_circles_s_curve():
    # left turn by g, then right turn by g: start-left and goal-right circles touch (|v| = 2 rho)
    rho = 2.0
    for g in (0.1, 0.8, 1.5):
        q0 = np.array([0.0, 0.0, 0.0])
        mid, _ = integrate(q0, "LSL", (rho * g, 0, 0), rho, steps_per_rho=20000)
        q1, _ = integrate(mid, "RSR", (rho * g, 0, 0), rho, steps_per_rho=20000)
        q1[2] = 0.0  # exactly back to the start heading
        got = float(shortest_length(q0, q1, rho))
        assert abs(got - 2 * rho * g) < 1e-6
        assert float(word_length(q0, q1, rho, "LSR")) == pytest.approx(2 * rho * g, abs=1e-6)
        check_path(shortest_path(q0, q1, rho), q0, q1, rho, tol=1e-5)


@pytest.mark.parametrize("q1", [(1.0, 0.0, np.pi), (0.5, 0.2, 2.0), (-0.5, 0.0, 0.0), (0.0, 1.0, 0.0),
                                (2.0, 0.0, np.pi)])
def test_close_goals_ccc(q1):
    q0 = (0.0, 0.0, 0.0)
    _, ref = textbook_words([q0], [q1], 1.0)
    got = float(shortest_length(q0, q1, 1.0))
    assert abs(got - ref.min()) < 1e-9
    check_path(shortest_path(q0, q1, 1.0), q0, q1, 1.0)


def test_a_ccc_word_wins_somewhere():
    q0, q1 = (0.0, 0.0, 0.0), (0.5, 0.0, np.pi)
    path = shortest_path(q0, q1, 1.0)
    assert path.word in ("RLR", "LRL")
    assert path.segment_lengths[1] > np.pi  # middle arc longer than a half turn


# --- batched kernels -----------------------------------------------------------------------

@pytest.mark.parametrize("p1", [(30.0, 10.0), (1.0, -2.0), (0.0, 0.0), (-500.0, 3.0)])
def test_length_matrix_matches_pairs_and_textbook(p1):
    rho = 4.0
    p0 = np.array([2.0, 3.0])
    h0 = np.linspace(-np.pi, np.pi, 37, endpoint=False)
    h1 = np.linspace(0, 2 * np.pi, 29, endpoint=False) + 0.01
    p1 = np.asarray(p1)
    M = length_matrix(p0, p0 + p1, h0, h1, rho)
    assert M.shape == (37, 29)
    H0, H1 = np.meshgrid(h0, h1, indexing="ij")
    Q0 = np.column_stack([np.full(H0.size, p0[0]), np.full(H0.size, p0[1]), H0.ravel()])
    Q1 = np.column_stack([np.full(H0.size, p0[0] + p1[0]), np.full(H0.size, p0[1] + p1[1]), H1.ravel()])
    assert np.allclose(M.ravel(), shortest_length(Q0, Q1, rho), rtol=1e-12, atol=1e-12)
    _, ref = textbook_words(Q0, Q1, rho)
    # (0, 0) offset: identical poses on the diagonal are 0 (the textbook gives 2 pi rho loops there)
    ok = np.hypot(*p1) > 0
    if ok:
        assert np.allclose(M.ravel(), ref.min(axis=0), rtol=1e-9, atol=1e-9)


def test_length_matrices_per_consecutive_pair():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-60, 60, (6, 2))
    pts[3] = pts[2] + [1.0, 0.5]  # one close pair (CCC band)
    h = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    Ms = length_matrices(pts, h, 5.0)
    assert Ms.shape == (5, 24, 24)
    for e in range(5):
        assert np.array_equal(Ms[e], length_matrix(pts[e], pts[e + 1], h, h, 5.0))
    assert length_matrices(pts[:1], h, 5.0).shape == (0, 24, 24)


def test_threads_setting():
    from uavmission.dubins import set_threads, threads
    assert threads() >= 1
    set_threads(3)
    assert threads() == 3
    set_threads(None)
    with pytest.raises(ValueError):
        set_threads(0)


def test_forked_child_can_use_the_kernels():
    import multiprocessing as mp
    h = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    parent = length_matrix((0, 0), (300, 100), h, h, 50.0)  # the thread pool exists now
    ctx = mp.get_context("fork")
    with ctx.Pool(1) as pool:
        child = pool.apply_async(length_matrix, ((0, 0), (300, 100), h, h, 50.0)).get(timeout=60)
    assert np.array_equal(child, parent)


def test_broadcasting_shapes():
    q0 = np.zeros((4, 1, 3))
    q1 = np.random.default_rng(0).uniform(-5, 5, (5, 3))
    out = shortest_length(q0, q1, 1.0)
    assert out.shape == (4, 5)
    assert np.array_equal(out[2], shortest_length(np.zeros(3), q1, 1.0))
    assert shortest_length((0, 0, 0), (1, 0, 0), 1.0).shape == ()


# --- bad input --------------------------------------------------------------------------------

@pytest.mark.parametrize("rho", [0.0, -1.0, np.nan, np.inf, "x"])
def test_bad_rho(rho):
    with pytest.raises(ValueError, match="rho"):
        shortest_length((0, 0, 0), (1, 1, 1), rho)
    with pytest.raises(ValueError, match="rho"):
        shortest_path((0, 0, 0), (1, 1, 1), rho)
    with pytest.raises(ValueError, match="rho"):
        length_matrix((0, 0), (1, 1), [0.0], [0.0], rho)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_poses(bad):
    q1 = np.array([[1.0, 2.0, 0.0], [1.0, bad, 0.0]])
    with pytest.raises(ValueError, match=r"q1\[1\]"):
        shortest_length((0, 0, 0), q1, 1.0)
    with pytest.raises(ValueError, match="q0"):
        shortest_path((0, bad, 0), (1, 1, 1), 1.0)
    with pytest.raises(ValueError, match="headings1"):
        length_matrix((0, 0), (1, 1), [0.0], [0.0, bad], 1.0)
    with pytest.raises(ValueError, match="p0"):
        length_matrix((bad, 0), (1, 1), [0.0], [0.0], 1.0)


def test_bad_shapes_and_words():
    with pytest.raises(ValueError, match="shape"):
        shortest_length((0, 0), (1, 1, 1), 1.0)
    with pytest.raises(ValueError, match="broadcast"):
        shortest_length(np.zeros((2, 3)), np.zeros((3, 3)), 1.0)
    with pytest.raises(ValueError, match="word"):
        word_length((0, 0, 0), (1, 1, 1), 1.0, "SSS")
    with pytest.raises(ValueError, match="one pose pair"):
        shortest_path(np.zeros((2, 3)), np.zeros(3), 1.0)


@pytest.mark.parametrize("p1", [(700.0, -300.0), (3.0, 5.0)])
def test_large_length_matrix_runs_parallel_and_agrees(p1):
    # 130 x 130 >= 2 PARALLEL_MIN_PATHS: rows split over two threads
    from uavmission.dubins import PARALLEL_MIN_PATHS, set_threads
    h = np.linspace(-np.pi, np.pi, 130, endpoint=False)
    assert h.size ** 2 >= 2 * PARALLEL_MIN_PATHS
    set_threads(2)
    try:
        M = length_matrix((0.0, 0.0), p1, h, h, 2.0)
        Ms = length_matrices([(0.0, 0.0), p1, (0.0, 0.0)], h, 2.0)
    finally:
        set_threads(None)
    assert np.array_equal(Ms[0], M)
    H0, H1 = np.meshgrid(h, h, indexing="ij")
    z = np.zeros(H0.size)
    got = shortest_length(np.column_stack([z, z, H0.ravel()]),
                          np.column_stack([z + p1[0], z + p1[1], H1.ravel()]), 2.0)
    assert np.array_equal(M.ravel(), got)
    _, ref = textbook_words(np.column_stack([z, z, H0.ravel()]),
                            np.column_stack([z + p1[0], z + p1[1], H1.ravel()]), 2.0)
    assert np.allclose(M.ravel(), ref.min(axis=0), rtol=1e-9, atol=1e-9)


def test_thread_map_keeps_order_uses_threads_and_runs_nested_calls_in_place():
    import threading

    from uavmission.dubins import set_threads, thread_map
    seen = set()
    barrier = threading.Barrier(2, timeout=10)

    def f(x):
        seen.add(threading.current_thread().name)
        if x < 2:
            barrier.wait()  # two items at once: only when a second thread works
        # a nested call from a pool thread runs in place (no wait on the pool it occupies)
        return x * x + sum(thread_map(lambda y: y, range(3)))

    set_threads(2)
    try:
        got = thread_map(f, range(40))
        assert thread_map(f, []) == []
        with pytest.raises(ZeroDivisionError):
            thread_map(lambda x: 1 / (x - 7), range(20))
    finally:
        set_threads(None)
    assert got == [x * x + 3 for x in range(40)] and len(seen) == 2


@pytest.mark.parametrize("delta_psi", [5e-10, -5e-10, 3e-9, 1e-7])
@pytest.mark.parametrize("dh", [0.0, 1.0, 4.0])
def test_lsl_arcs_agree_with_lsl_length_at_the_sweep_edge(delta_psi, dh):
    # the LSL centre line points delta_psi beside the start heading, 100 rho long:
    # the length and the arcs must make the same loop / no-loop decision
    from uavmission.dubins import kernel as K
    h0, h1 = 0.3, 0.3 + dh
    L0 = np.array([-math.sin(h0), math.cos(h0)])
    L1 = L0 + 100 * np.array([math.cos(h0 - delta_psi), math.sin(h0 - delta_psi)])
    goal = L1 + np.array([math.sin(h1), -math.cos(h1)])
    args = (goal[0], goal[1], h0, h1, math.sin(h0), math.cos(h0), math.sin(h1), math.cos(h1))
    t, p, q = K._word_arcs(0, *args)
    length = float(word_length((0, 0, h0), (goal[0], goal[1], h1), 1.0, "LSL"))
    assert abs(t + p + q - length) < 1e-9
    end, _ = integrate((0, 0, h0), "LSL", (t, p, q), 1.0, steps_per_rho=2000)
    assert pose_error(end, (goal[0], goal[1], h1)) < 1e-6


def test_kernel_sincos_and_atan2_against_libm():
    # the kernels' own branch-free sin/cos and atan2 (vectorisable polynomials)
    from uavmission.dubins import kernel as K
    rng = np.random.default_rng(5)
    x = np.concatenate([rng.uniform(-8, 8, 200_000), rng.uniform(-2e5, 2e5, 50_000),
                        [0.0, -0.0, np.pi / 4, np.pi / 2, np.pi, -np.pi, 2 * np.pi, 1e-300, 1e12]])
    s, c = K._sincos(x)
    assert np.max(np.abs(s - np.sin(x))) <= 4.5e-16
    assert np.max(np.abs(c - np.cos(x))) <= 4.5e-16
    y = np.concatenate([[0.0, 0.0, 1.0, -1.0, 0.0, 1.0, -1.0], rng.normal(size=3000) * 10.0 ** rng.integers(-8, 8, 3000)])
    xx = np.concatenate([[1.0, -1.0, 0.0, 0.0, 0.0, 1.0, -1.0], rng.normal(size=3000) * 10.0 ** rng.integers(-8, 8, 3000)])
    got = np.array([K._atan2(a, b) for a, b in zip(y, xx)])
    assert np.max(np.abs(got - np.arctan2(y, xx))) <= 1e-15


def test_one_implementation_bit_for_bit():
    # the scalar, pairwise, grid and path kernels share the formulas: identical results
    rng = np.random.default_rng(8)
    q0, q1 = random_pairs(rng, 400, 1.7)
    many = shortest_length(q0, q1, 1.7)
    for a, b, L in zip(q0, q1, many):
        ta, tb = tuple(a.tolist()), tuple(b.tolist())
        assert float(shortest_length(ta, tb, 1.7)) == L
        assert length_matrix(ta[:2], tb[:2], [ta[2]], [tb[2]], 1.7)[0, 0] == L
        assert float(word_length(ta, tb, 1.7, shortest_path(ta, tb, 1.7).word)) == L


def test_value_types_validate_and_clamp():
    from uavmission.dubins import Segment
    with pytest.raises(ValueError, match="kind"):
        Segment("X", (0, 0, 0), 1.0, 1.0)
    with pytest.raises(ValueError, match="word"):
        DubinsPath((0, 0, 0), (1, 0, 0), 1.0, "LLL", (0, 1, 0))
    path = shortest_path((0, 0, 0), (30, 40, 2.0), 10.0)
    assert np.array_equal(path.pose_at(-5.0), path.q0)
    assert np.array_equal(path.pose_at(path.length + 5.0), path.q1)
    with pytest.raises(ValueError):
        path.q0[0] = 1.0  # read-only
    seg = Segment("R", (0.0, 0.0, 0.0), math.pi * 2.0, 2.0)  # a right half turn, radius 2
    assert np.allclose(seg.end, (0.0, -4.0, -math.pi), atol=1e-12)
    assert np.allclose(seg.centre, (0.0, -2.0)) and seg.turn_angle_rad == pytest.approx(-math.pi)
    assert np.allclose(seg.pose_at(math.pi), (2.0, -2.0, -math.pi / 2), atol=1e-12)


def test_numba_callable_entry_points():
    from numba import njit
    from uavmission.dubins import kernel as K

    @njit
    def lengths_via_unit(q0, q1, rho):
        out = np.empty(q0.shape[0])
        for i in range(q0.shape[0]):
            s0, c0 = K.sincos1(q0[i, 2])
            s1, c1 = K.sincos1(q1[i, 2])
            out[i] = K.unit_length((q1[i, 0] - q0[i, 0]) / rho, (q1[i, 1] - q0[i, 1]) / rho,
                                   q0[i, 2], q1[i, 2], s0, c0, s1, c1) * rho
        return out

    @njit
    def lengths_via_pose(q0, q1, rho):
        out = np.empty(q0.shape[0])
        for i in range(q0.shape[0]):
            out[i] = K.pose_length(q0[i, 0], q0[i, 1], q0[i, 2], q1[i, 0], q1[i, 1], q1[i, 2], rho)
        return out

    q0, q1 = random_pairs(np.random.default_rng(4), 300, 3.0)
    ref = shortest_length(q0, q1, 3.0)
    assert np.array_equal(lengths_via_pose(q0, q1, 3.0), ref)
    assert np.array_equal(lengths_via_unit(q0, q1, 3.0), ref)
