"""plan.order: the chosen order's tour and the certified bound over all orders.

References are written here, on top of the plain Dubins length function only:
exhaustive search over every order x a fine heading grid (a DP over the grid per
order, exact for the grid), whose minimum is the length of a real tour, so no
valid lower bound may exceed it; tours' lengths are recomputed leg by leg.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import stress_size
from uavmission.dubins import shortest_length
from uavmission.errors import PlanningError
from uavmission.plan import PlannerOptions
from uavmission.plan.order import OrderBudget, plan_order

TWO_PI = 2 * math.pi
SMALL = OrderBudget(restarts=1)


def _opts(**kw) -> PlannerOptions:
    return PlannerOptions(order="optimize", **kw)


def _pair_table(pts, rho, k, fixed=None):
    """L[i, a, j, b]: Dubins length from (pts[i], heading a of i) to (pts[j], heading b of j)."""
    n = len(pts)
    H = [np.array([fixed[i]]) if fixed and i in fixed else TWO_PI * np.arange(k) / k for i in range(n)]
    m = max(len(h) for h in H)
    L = np.full((n, m, n, m), np.inf)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            q0 = np.stack([np.full(len(H[i]), pts[i, 0]), np.full(len(H[i]), pts[i, 1]), H[i]], axis=1)
            q1 = np.stack([np.full(len(H[j]), pts[j, 0]), np.full(len(H[j]), pts[j, 1]), H[j]], axis=1)
            L[i, :len(H[i]), j, :len(H[j])] = shortest_length(q0[:, None, :], q1[None, :, :], rho)
    return L


def _brute_force(pts, rho, k, *, closed=False, start=None, end=None, fixed=None):
    """Shortest tour over all orders with headings on a k-grid (fixed headings kept)."""
    n = len(pts)
    L = _pair_table(pts, rho, k, fixed)
    best = math.inf
    rest = [i for i in range(n) if i != start and i != end]
    if closed:
        first = 0 if start is None else start
        rest = [i for i in range(n) if i != first]
    for perm in itertools.permutations(rest):
        if closed:
            order = (first,) + perm
        else:
            order = ((start,) if start is not None else ()) + perm + ((end,) if end is not None else ())
        if closed:
            # cycle: fix the heading at order[0], DP round the cycle
            for a in range(L.shape[1]):
                if not np.isfinite(L[order[0], a, order[1], :]).any():
                    continue
                v = L[order[0], a, order[1], :].copy()
                for t in range(1, n - 1):
                    v = np.min(v[:, None] + L[order[t], :, order[t + 1], :], axis=0)
                best = min(best, float(np.min(v + L[order[-1], :, order[0], a])))
        else:
            v = np.zeros(L.shape[1])
            v[np.isinf(L[order[0], :, order[1], :]).all(axis=1)] = np.inf
            for t in range(n - 1):
                v = np.min(v[:, None] + L[order[t], :, order[t + 1], :], axis=0)
            best = min(best, float(np.min(v)))
    return best


def _length(tour, closed):
    """The tour's length recomputed from its points and headings."""
    p, h = tour.points, tour.headings
    q = np.column_stack([p, h])
    legs = shortest_length(q[:-1], q[1:], tour.rho)
    tot = float(np.sum(legs))
    if closed:
        tot += float(shortest_length(q[-1], q[0], tour.rho))
    return tot


CASES = [
    dict(n=6, side=3.0, seed=1),
    dict(n=6, side=6.0, seed=2, closed=True),
    dict(n=6, side=4.0, seed=3, start=2),
    dict(n=6, side=4.0, seed=4, start=0, end=5),
    dict(n=5, side=3.0, seed=5, start=1, start_heading=1.0, end=3, end_heading=-2.0),
]
#: larger exhaustive cases (make stress runs them all; make test the first)
STRESS_CASES = [
    dict(n=7, side=5.0, seed=6, closed=True, start=3),
    dict(n=7, side=2.0, seed=7),
    dict(n=8, side=4.0, seed=8, closed=True),
    dict(n=8, side=8.0, seed=9, start=4, end=1),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(f"{k}{v}" for k, v in c.items()))
def test_bound_below_exhaustive_search_and_tour_near_it(case):
    _check_against_exhaustive_search(case)


@pytest.mark.stress
def test_bound_below_exhaustive_search_on_larger_instances():
    for case in STRESS_CASES[:stress_size(1, len(STRESS_CASES))]:
        _check_against_exhaustive_search(case)


def _check_against_exhaustive_search(case):
    rng = np.random.default_rng(case["seed"])
    rho = 50.0
    pts = rng.uniform(0.0, case["side"] * rho, (case["n"], 2))
    closed = case.get("closed", False)
    start, end = case.get("start"), case.get("end")
    fixed = {}
    if "start_heading" in case:
        fixed[start] = case["start_heading"] % TWO_PI
    if "end_heading" in case:
        fixed[end] = case["end_heading"] % TWO_PI
    ref = _brute_force(pts, rho, 48, closed=closed, start=start, end=end, fixed=fixed)
    tour = plan_order(pts, rho, _opts(closed=closed, start_at=start, end_at=end, max_rounds=6,
                                      start_heading=case.get("start_heading"), end_heading=case.get("end_heading")),
                      budget=SMALL)
    # the bound is valid: no real tour (the grid optimum is one) is shorter
    assert tour.lower_bound <= ref * (1 + 1e-9)
    assert tour.lower_bound > 0.5 * ref
    # the tour is real, meets the constraints, and is about as short as exhaustive search
    order = list(tour.order)
    assert sorted(order) == list(range(case["n"]))
    np.testing.assert_allclose(tour.points, pts[order])
    if start is not None:
        assert order[0] == start
    if end is not None:
        assert order[-1] == end
    if "start_heading" in case:
        assert abs((tour.headings[0] - case["start_heading"] + math.pi) % TWO_PI - math.pi) < 1e-9
    if "end_heading" in case:
        assert abs((tour.headings[-1] - case["end_heading"] + math.pi) % TWO_PI - math.pi) < 1e-9
    assert _length(tour, closed) == pytest.approx(tour.length, rel=1e-9)
    assert tour.length <= ref * (1 + 1e-6)       # the grid optimum is only a (fine) sample
    assert tour.lower_bound <= tour.length


def test_never_longer_than_the_order_given_or_the_euclidean_order():
    rng = np.random.default_rng(11)
    pts = rng.uniform(0.0, 500.0, (12, 2))
    tour = plan_order(pts, 50.0, _opts(lower_bound=False), budget=SMALL)
    s = tour.stats
    assert tour.length <= s["given_order_length_m"] * (1 + 1e-12)
    assert tour.length <= s["euclidean_order_length_m"] * (1 + 1e-12)
    # the Euclidean order really is a short straight-line tour: no worse than 2-opt leaves it
    e = pts[s["euclidean_order"]]
    eu = float(np.sum(np.hypot(*np.diff(e, axis=0).T)))
    for i in range(1, 11):
        for j in range(i + 1, 12):
            f = np.concatenate([e[:i], e[i:j][::-1], e[j:]])
            assert eu <= float(np.sum(np.hypot(*np.diff(f, axis=0).T))) + 1e-6


def test_finer_headings_shorten_a_dense_tour_and_its_legs_add_up():
    # 12 targets in a square of 3 rho, closer than a turn radius: the 8-heading generalized TSP
    # and the local search leave a tour that the 16-heading one shortens (by 9 % here,
    # deterministic: LKH is seeded); never longer, and its legs add up to its length
    rng = np.random.default_rng(8)
    rho = 100.0
    pts = rng.uniform(0.0, 3 * rho, (12, 2))
    msgs = []
    coarse = plan_order(pts, rho, _opts(closed=True, lower_bound=False), budget=OrderBudget(gtsp_nodes=0, restarts=1))
    fine = plan_order(pts, rho, _opts(closed=True, lower_bound=False),
                      budget=OrderBudget(gtsp_nodes=12 * 16, restarts=1), progress=lambda f, m: msgs.append(m))
    assert any("over 16 headings" in m for m in msgs)
    assert not any("over 32 headings" in m for m in msgs)       # 12 x 32 nodes is over the budget
    assert fine.length < 0.97 * coarse.length
    q = np.column_stack([np.asarray(fine.points), np.asarray(fine.headings)])
    legs = float(np.sum(shortest_length(q[:-1], q[1:], rho))) + float(shortest_length(q[-1], q[0], rho))
    assert legs == pytest.approx(fine.length, rel=1e-9)
    assert sorted(fine.order) == list(range(12)) and np.allclose(np.asarray(fine.points), pts[list(fine.order)])
    # the same targets spread over 12 rho (nearest neighbours ~1.8 rho apart): not dense, not tried
    msgs.clear()
    plan_order(4 * pts, rho, _opts(closed=True, lower_bound=False), budget=OrderBudget(gtsp_nodes=12 * 16, restarts=1),
               progress=lambda f, m: msgs.append(m))
    assert msgs and not any("over 16 headings" in m for m in msgs)
    with pytest.raises(PlanningError, match="gtsp_nodes must be an integer >= 0"):
        plan_order(pts, rho, _opts(), budget=OrderBudget(gtsp_nodes=-1))


def test_the_finer_search_keeps_fixed_ends_and_the_start_heading():
    rng = np.random.default_rng(8)
    rho = 100.0
    pts = rng.uniform(0.0, 3 * rho, (12, 2))
    msgs = []
    opts = _opts(start_at=3, end_at=7, start_heading=0.5, lower_bound=False)
    coarse = plan_order(pts, rho, opts, budget=OrderBudget(gtsp_nodes=0, restarts=1))
    fine = plan_order(pts, rho, opts, budget=OrderBudget(gtsp_nodes=12 * 16, restarts=1),
                      progress=lambda f, m: msgs.append(m))
    assert any("over 16 headings" in m for m in msgs)
    assert fine.order[0] == 3 and fine.order[-1] == 7 and fine.headings[0] == pytest.approx(0.5)
    assert fine.length <= coarse.length * (1 + 1e-12)
    q = np.column_stack([np.asarray(fine.points), np.asarray(fine.headings)])
    assert float(np.sum(shortest_length(q[:-1], q[1:], rho))) == pytest.approx(fine.length, rel=1e-9)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(3, 6), side=st.floats(1.5, 12.0), seed=st.integers(0, 10_000),
       closed=st.booleans())
def test_bound_never_above_a_feasible_tour(n, side, seed, closed):
    rng = np.random.default_rng(seed)
    rho = 20.0
    pts = rng.uniform(0.0, side * rho, (n, 2))
    if np.min(np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))[~np.eye(n, dtype=bool)]) < 1e-3:
        return
    tour = plan_order(pts, rho, _opts(closed=closed, max_rounds=3), budget=OrderBudget(restarts=0))
    lb = tour.lower_bound
    assert lb <= tour.length * (1 + 1e-12)
    # random orders with random headings, and each order with the grid's best headings
    for _ in range(20):
        order = rng.permutation(n)
        q = np.column_stack([pts[order], rng.uniform(0, TWO_PI, n)])
        tot = float(np.sum(shortest_length(q[:-1], q[1:], rho)))
        if closed:
            tot += float(shortest_length(q[-1], q[0], rho))
        assert lb <= tot * (1 + 1e-9)
    assert lb <= _brute_force(pts, rho, 12, closed=closed) * (1 + 1e-9)


def test_bad_constraints_are_planning_errors():
    pts = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 300.0], [0.0, 300.0]])
    with pytest.raises(PlanningError, match="start_at 7 is out of range"):
        plan_order(pts, 50.0, _opts(start_at=7))
    with pytest.raises(PlanningError, match="closed tour ends where it starts"):
        plan_order(pts, 50.0, _opts(closed=True, end_at=1))
    with pytest.raises(PlanningError, match="needs start_at"):
        plan_order(pts, 50.0, _opts(start_heading=0.5))
    with pytest.raises(PlanningError, match="same target"):
        plan_order(pts, 50.0, _opts(start_at=1, end_at=1))
    with pytest.raises(PlanningError, match="distinct place"):
        plan_order(np.vstack([pts, pts[:1]]), 50.0, _opts())
    with pytest.raises(PlanningError, match="needs the targets' names"):
        plan_order(pts, 50.0, _opts(start_at="T1"))
    with pytest.raises(PlanningError, match="order='optimize'"):
        plan_order(pts, 50.0, PlannerOptions())



@pytest.mark.parametrize("closed", [True, False])
def test_benders_master_with_any_potentials_stays_below_exhaustive_search(closed):
    from uavmission.plan.order.bound import _Benders, _Costs, _Nodes, _order_potentials
    from uavmission.plan.order.instance import OrderInstance

    rng = np.random.default_rng(21 if closed else 22)
    rho = 50.0
    pts = rng.uniform(0.0, 4.0 * rho, (6, 2))
    inst = OrderInstance.make(pts, rho, closed=closed)
    nodes = _Nodes(inst, 8)
    C = _Costs(inst).build(nodes)
    master = _Benders(inst)
    # arbitrary potentials give valid cuts too (they only telescope), however poor
    for scale in (0.0, 1.0, 10.0):
        master.add(nodes, C, scale * rho * rng.standard_normal(nodes.size))
    value = 0.0
    for _ in range(12):
        value, cyc = master.solve()
        if cyc is None:
            break
        pot = _order_potentials(inst, nodes, C, cyc)
        if pot[0] <= value * (1 + 1e-9):
            break
        master.add(nodes, C, pot[1])
    ref = _brute_force(pts, rho, 48, closed=closed)
    assert value <= ref * (1 + 1e-9)
    assert value > 0.6 * ref
