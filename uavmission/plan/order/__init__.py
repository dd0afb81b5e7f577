"""Unordered targets: choose the visiting order and the headings together, with a certified bound.

``plan_order(points, rho, ...)`` returns a :class:`~uavmission.plan.tour.Tour` through
the targets in the order it chose (``tour.order``: indices into ``points``), whose
``lower_bound`` is a certified lower bound on the shortest tour over *every* order
(so ``tour.gap`` is the gap to the unordered optimum), with the lengths of the order
given and of the Euclidean-TSP order (each with optimal headings) in ``tour.stats``.

Upper bound (``lkh``): the order given and the Euclidean TSP order, then the Dubins
TSP as a generalized TSP over sampled headings (Noon--Bean transformation, LKH),
restarted from the best tour with its own headings added to the candidates, then a
local search and, on dense instances (targets mostly closer than 0.7 rho to their
nearest neighbour) and while they find shorter tours, generalized TSPs over finer
heading grids (``OrderBudget.gtsp_nodes``); every
order found gets optimal headings from the fixed-order planner (``plan.optimal``,
heading DP + refinement). The best tour is kept, so it is never longer than the
Euclidean-TSP order with optimal headings, nor than the order given.

Lower bound (``bound``): the generalized TSP over heading intervals with Dubins
interval costs, bounded by its LP (HiGHS) with subtour cuts, refined adaptively.

Everything is deterministic: budgets count LKH trials and bound rounds, not seconds.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ...errors import PlanningError
from ..options import ORDERS, PlannerOptions
from ..tour import Tour
from .instance import OrderInstance

#: candidate headings per target also include the directions to and from this many nearest targets
NEAR_HEADINGS = 4


@dataclass(frozen=True)
class OrderBudget:
    """The deterministic work budget of the order search (the bound's rounds and gap come
    from :class:`~uavmission.plan.PlannerOptions`).

    * ``grid``: candidate headings per target in the first generalized TSP;
    * ``restarts``: generalized-TSP restarts from the best tour (its headings added);
    * ``gtsp_nodes``: on dense instances (``DENSE_NEAREST_RHO``), after the local search and
      while the tour gets shorter, the generalized TSP again with twice the headings (the best
      tour's added), as long as targets x headings stays within this many nodes; a shorter
      order found goes through the local search too (targets closer than the turn radius
      need the finer heading choice);
    * ``lkh_runs`` / ``lkh_trials``: LKH runs and trials per run (None: LKH's default, n);
    * ``search_grid`` / ``search_sweeps`` / ``search_near``: headings per target, sweeps and
      neighbours of the local search over orders (2-opt, or-opt) on the heading-grid DP;
    * ``bound_nodes``: the most heading intervals of the bound.
    """

    grid: int = 8
    restarts: int = 2
    gtsp_nodes: int = 640
    lkh_runs: int = 1
    lkh_trials: int | None = None
    search_grid: int = 16
    search_sweeps: int = 50
    search_near: int = 8
    bound_nodes: int = 2500

    def checked(self) -> "OrderBudget":
        for name in ("grid", "lkh_runs", "search_grid", "search_near"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise PlanningError(f"order budget: {name} must be an integer >= 1, got {v!r}")
        for name in ("restarts", "gtsp_nodes", "bound_nodes", "search_sweeps"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 0):
                raise PlanningError(f"order budget: {name} must be an integer >= 0, got {v!r}")
        if self.lkh_trials is not None and not (isinstance(self.lkh_trials, int) and self.lkh_trials >= 1):
            raise PlanningError(f"order budget: lkh_trials must be an integer >= 1, got {self.lkh_trials!r}")
        return self


def _fixed_order(inst: OrderInstance, order) -> tuple[float, np.ndarray, Tour]:
    """The shortest tour for one order (fixed-order planner, no bound): (length, headings, tour)."""
    from ..optimal import plan_optimal

    pts = inst.points[list(order)]
    sh = inst.start_heading
    eh = inst.end_heading
    t = plan_optimal(pts, inst.rho, lower_bound=False, start_heading=sh, end_heading=eh,
                     closed=inst.closed)
    return t.length, np.asarray(t.headings, dtype=float), t


#: instances with at most this many orders are searched exhaustively (grid DP, best few polished)
EXHAUSTIVE_ORDERS = 5040
#: orders polished after the exhaustive search
EXHAUSTIVE_KEEP = 24


def _free_orders(inst: OrderInstance) -> int:
    """How many orders meet the constraints (rotations of a closed tour counted once)."""
    n = inst.n
    fixed = 1 if inst.closed else (inst.start is not None) + (inst.end is not None)
    return math.factorial(max(n - fixed, 0))


def _grid(inst: OrderInstance, k: int):
    """(hs, L): candidate headings per target (uniform + towards the nearest targets) and the
    Dubins lengths between all of them."""
    from . import _kernels as K
    from .lkh import heading_sets

    sets = heading_sets(inst, k, near=NEAR_HEADINGS)
    k = max(len(h) for h in sets)
    hs = np.array([np.resize(h, k) for h in sets])      # a fixed heading repeated k times
    xs = np.ascontiguousarray(inst.points[:, 0])
    ys = np.ascontiguousarray(inst.points[:, 1])
    return hs, K.pair_tensor(xs, ys, hs, inst.rho)


def _exhaustive(inst: OrderInstance, budget: OrderBudget) -> list[list[int]]:
    """The few best orders by grid-DP cost among all orders meeting the constraints."""
    import itertools

    from . import _kernels as K

    n = inst.n
    hs, L = _grid(inst, 2 * budget.search_grid)
    if inst.closed:
        head, tail = [inst.start], []
    else:
        head = [] if inst.start is None else [inst.start]
        tail = [] if inst.end is None else [inst.end]
    rest = [i for i in range(n) if i not in head and i not in tail]
    orders = np.array([head + list(p) + tail for p in itertools.permutations(rest)], dtype=np.int64)
    cost = K.orders_costs(orders, L, inst.closed, np.arange(hs.shape[1], dtype=np.int64))
    best = np.argsort(cost, kind="stable")[:EXHAUSTIVE_KEEP]
    return [orders[b].tolist() for b in best]


def _local_search(inst: OrderInstance, starts, budget: OrderBudget, h0: float) -> list[list[int]]:
    """Orders improved by 2-opt / or-opt on the heading-grid DP cost (one per start); a closed
    tour's first heading is tried at the 3 grid headings nearest ``h0``."""
    from . import _kernels as K

    n = inst.n
    hs, L = _grid(inst, budget.search_grid)
    xs, ys = inst.points[:, 0], inst.points[:, 1]
    d = np.hypot(xs[:, None] - xs[None, :], ys[:, None] - ys[None, :])
    np.fill_diagonal(d, np.inf)
    near = np.argsort(d, axis=1, kind="stable")[:, :min(budget.search_near, n - 1)].astype(np.int64)
    lock_first = inst.closed or inst.start is not None
    lock_last = (not inst.closed) and inst.end is not None
    f0 = hs[starts[0][0]]
    dist = np.abs((f0 - h0 + np.pi) % (2.0 * np.pi) - np.pi)
    first = np.argsort(dist, kind="stable")[:3].astype(np.int64)
    out = []
    for o in starts:
        _, res = K.local_search(np.array(o, dtype=np.int64), L, inst.closed, first, lock_first, lock_last,
                                near, budget.search_sweeps)
        out.append(inst.check_order(res.tolist()))
    return out


#: an instance is dense when the median distance from a target to its nearest neighbour is
#: below this many turn radii (uniform instances of bench order: 0.35-0.64 rho in a 5 rho square
#: at n = 20-30, where finer heading grids shortened the tour by 0.6-4.7 %; 0.75-0.95 rho at
#: n = 10 / 5 rho, n = 30 / 10 rho and the paper family's n = 30, where they did not, or by 0.3 %)
DENSE_NEAREST_RHO = 0.7


def _dense(inst: OrderInstance) -> bool:
    p = inst.points
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    return bool(np.median(d.min(axis=1)) < DENSE_NEAREST_RHO * inst.rho)


def _finer_gtsp(inst: OrderInstance, budget: OrderBudget, best, evaluate, say):
    """The best (length, order) after generalized TSPs over 2, 4, ... times ``budget.grid``
    headings (the best tour's own added), while they find shorter tours and targets x
    headings stays within ``budget.gtsp_nodes``; each shorter order is then polished by the
    local search. Never longer than ``best``."""
    from .lkh import gtsp_order, heading_sets

    n = inst.n
    k = 2 * budget.grid
    while k * n <= budget.gtsp_nodes:
        bo = list(best[1])
        extra = np.empty(n)
        extra[bo] = evaluate(bo)[1]
        o, _ = gtsp_order(inst, heading_sets(inst, k, extra=extra, near=NEAR_HEADINGS), runs=budget.lkh_runs,
                          max_trials=budget.lkh_trials)
        L = evaluate(o)[0]
        if budget.search_sweeps > 0:
            for p in _local_search(inst, [list(o)], budget, float(evaluate(o)[1][0])):
                if evaluate(p)[0] < L:
                    o, L = p, evaluate(p)[0]
        say(0.15, f"generalized TSP over {k} headings: {L:.1f} m")
        if not L < best[0] - 1e-9 * best[0]:
            break
        best = (L, tuple(o))
        k *= 2
    return best


_OPTIMIZE = PlannerOptions(order="optimize")
_BUDGET = OrderBudget()


def _end_index(name: str, v) -> int | None:
    if isinstance(v, str):
        raise PlanningError(f"{name} {v!r}: a target name needs the targets' names (plan_mission); "
                            "plan_order takes a 0-based index")
    return v


def plan_order(points, rho: float, options: PlannerOptions = _OPTIMIZE, *, budget: OrderBudget = _BUDGET,
               given_order=None, progress=None, clock=None) -> Tour:
    """The shortest tour through ``points`` ((n, 2) metres) in an order chosen for ``rho`` (m).

    options: :class:`~uavmission.plan.PlannerOptions` with ``order="optimize"``: ``closed``
    (return to the first target), ``start_at`` / ``end_at`` (0-based index of the target
    flown first / last; None: free; a closed tour starts at ``start_at``, default 0),
    ``start_heading`` / ``end_heading`` (rad CCW from east, fixed there), and the bound's
    ``gap``, ``max_rounds`` (its rounds: the work budget), ``intervals`` (per target in its
    first round), ``lower_bound`` (False: skip it) and ``time_limit_s`` (an opt-in
    wall-clock cap on the bound; results then depend on the machine).
    budget: the search's deterministic work budget. given_order: the order to compare
    with (default 0..n-1; moved to meet start_at / end_at). progress: callable(fraction,
    message). clock: what ``time_limit_s`` counts (default ``time.perf_counter``, wall-clock
    seconds; ``uavmission bench order`` passes ``time.process_time``, CPU seconds, so its
    figures do not depend on how loaded a shared machine is).

    ``tour.points`` are in flying order, ``tour.order[k]`` the input index of point k;
    ``tour.lower_bound`` holds for every order; ``tour.stats`` adds the order given and
    the Euclidean-TSP order with their lengths (each with optimal headings).
    """
    if not isinstance(options, PlannerOptions) or not options.optimizes_order:
        raise PlanningError("plan_order takes PlannerOptions(order='optimize', ...)")
    if not isinstance(budget, OrderBudget):
        raise PlanningError(f"budget must be an OrderBudget, got {type(budget).__name__}")
    clock = time.perf_counter if clock is None else clock
    t0 = time.perf_counter()
    c0 = clock()
    inst = OrderInstance.make(points, rho, closed=options.closed, start=_end_index("start_at", options.start_at),
                              end=_end_index("end_at", options.end_at), start_heading=options.start_heading,
                              end_heading=options.end_heading)
    budget = budget.checked()
    gap = options.effective_gap
    max_rounds = options.effective_max_rounds
    n = inst.n
    given = inst.normalised(range(n) if given_order is None else inst.check_order_perm(given_order))
    say = progress if progress is not None else (lambda f, m: None)

    found: dict[tuple, tuple[float, np.ndarray, Tour]] = {}

    def evaluate(order):
        key = tuple(int(i) for i in order)
        if key not in found:
            found[key] = _fixed_order(inst, key)
        return found[key]

    L_given, _, _ = evaluate(given)
    say(0.0, f"order given: {L_given:.1f} m")
    best = (L_given, tuple(given))
    e_order = given
    L_eucl = L_given
    if n >= 3:
        from .lkh import euclidean_order, gtsp_order, heading_sets
        e_order = euclidean_order(inst)
        L_eucl = evaluate(e_order)[0]
        say(0.05, f"Euclidean-TSP order: {L_eucl:.1f} m")
        if L_eucl < best[0]:
            best = (L_eucl, tuple(e_order))
        o, _ = gtsp_order(inst, heading_sets(inst, budget.grid, near=NEAR_HEADINGS), runs=budget.lkh_runs,
                          max_trials=budget.lkh_trials)
        L = evaluate(o)[0]
        say(0.1, f"generalized TSP over {budget.grid} headings: {L:.1f} m")
        if L < best[0]:
            best = (L, tuple(o))
        for r in range(budget.restarts):
            bo = list(best[1])
            bh = evaluate(bo)[1]
            extra = np.empty(n)
            extra[bo] = bh
            sets = heading_sets(inst, budget.grid, extra=extra, near=NEAR_HEADINGS)
            o, _ = gtsp_order(inst, sets, runs=budget.lkh_runs, max_trials=budget.lkh_trials)
            L = evaluate(o)[0]
            say(0.1, f"restart {r + 1}: {L:.1f} m")
            if L < best[0] - 1e-9 * best[0]:
                best = (L, tuple(o))
            else:
                break
    if n >= 4 and _free_orders(inst) <= EXHAUSTIVE_ORDERS:
        for o in _exhaustive(inst, budget):
            L = evaluate(o)[0]
            if L < best[0]:
                best = (L, tuple(o))
        say(0.15, f"all {_free_orders(inst)} orders: {best[0]:.1f} m")
    elif n >= 4 and budget.search_sweeps > 0:
        for o in _local_search(inst, [list(best[1]), list(e_order)], budget, float(evaluate(best[1])[1][0])):
            L = evaluate(o)[0]
            if L < best[0]:
                best = (L, tuple(o))
        say(0.15, f"local search: {best[0]:.1f} m")
    if n >= 4 and _free_orders(inst) > EXHAUSTIVE_ORDERS and _dense(inst):
        best = _finer_gtsp(inst, budget, best, evaluate, say)
    t_ub = time.perf_counter() - t0

    lb = None
    bstats: dict = {}
    stopped = "no bound"
    if options.lower_bound:
        from .bound import lower_bound as bound

        def on_order(order):
            L, h, _ = evaluate(order)
            return L, list(order), h

        def report(rnd, ub, lbv, nodes):
            g = ub / lbv - 1.0 if lbv > 0 else math.inf
            say(min(rnd / max(max_rounds, 1), 1.0),
                f"bound round {rnd}: length {ub:.1f} m, bound {lbv:.1f} m, gap {100 * g:.2f}%, {nodes} intervals")

        deadline = None if options.time_limit_s is None else c0 + float(options.time_limit_s)
        res = bound(inst, best[0], (list(best[1]), evaluate(best[1])[1]), gap=gap,
                    max_rounds=max_rounds, max_nodes=budget.bound_nodes, intervals=options.effective_intervals,
                    deadline=deadline, clock=clock, progress=report, on_order=on_order)
        lb = res.value
        bstats = res.stats
        stopped = bstats.get("stopped", "rounds")
        for key, (L, _, _) in found.items():
            if L < best[0]:
                best = (L, key)

    L, h, tour = evaluate(best[1])
    if lb is not None:
        lb = min(lb, L)
    stats = dict(tour.stats)
    stats.update({
        "order": list(best[1]), "given_order": list(given), "given_order_length_m": L_given,
        "euclidean_order": list(e_order), "euclidean_order_length_m": L_eucl,
        "orders_evaluated": len(found), "search_time_s": t_ub, "bound": bstats,
        "time_s": time.perf_counter() - t0, "stopped": stopped, "iterations": bstats.get("rounds", 0),
    })
    return replace(tour, order=tuple(best[1]), lower_bound=lb, stats=stats, method="optimal")


__all__ = ["plan_order", "OrderBudget", "OrderInstance", "ORDERS"]
