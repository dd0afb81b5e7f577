"""Waypoint placement: move the sampled path waypoints sideways so that ArduPlane, as the flight
model predicts it, flies the planned path and over every target.

ArduPlane's L1 steers along the line between the previous and the active waypoint; with
param2 = rho as a look-ahead (the active waypoint stays about rho ahead) it runs outside
every arc (8 m on a steady rho = 79 m circle at 22 m/s in the model), cuts in before
arcs, and where a target's waypoint has a small acceptance radius (so that the autopilot
reaches it -- and runs the DO_ items after it -- at the target) the look-ahead collapses
over the last ~90 m before the target. The straights carry waypoints within 1.5 rho of each
turn (``uavmission.sample.approach_stations``): without them the look-ahead jumps from a
straight's end to a waypoint well into the next arc and the aircraft cuts inside it before
the turn begins, where nothing could be moved to stop it. The placement shifts each path
waypoint along its path normal by ``delta_i`` (targets stay where they are) to minimise

    sum over stations s of  d(s)^2  +  w_t sum over targets  d(T)^2
      + w_s sum (delta_{i+1} - delta_i)^2 + w_r sum delta_i^2

where d(s) is the signed distance of the predicted track from the planned path at
stations every 4 m between the first and the last target. Levenberg-Marquardt with a
finite-difference Jacobian; each column is flown only over the stretch the waypoint
influences (from the model state saved when the waypoint before it completes, 25 s on),
so a Jacobian costs a few simulated seconds per waypoint. The objective is averaged over
two navigation-cycle phases (Plane's 10 Hz loop has no fixed phase to the mission), which
also smooths the switching steps out of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from . import kernel as K
from .model import FlightModel
from ..mavlink import mavlink
from .predict import NavItems, nav_items, start_state

K_NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT

#: station spacing along the planned path (m)
STATION_M = 4.0
#: how long a waypoint's move is flown for its Jacobian column (s)
HORIZON_S = 25.0
#: the bend penalty's unit: a change of direction at a waypoint counts as the sideways move it
#: makes over a leg this long (m; the path waypoints' spacing on arcs)
BEND_SCALE_M = 14.0


#: track samples per block of the nearest-point searches' bounding boxes
_BLOCK = 16


@njit(cache=True, nogil=True)
def _block_boxes(tx, ty, out):
    """Bounding box (min x, max x, min y, max y) of the track points of each block of _BLOCK
    segments (block b: points b*_BLOCK .. (b+1)*_BLOCK, the segments' ends included)."""
    m = tx.shape[0]
    for b in range(out.shape[0]):
        lo = b * _BLOCK
        hi = min(lo + _BLOCK + 1, m)
        x0, x1, y0, y1 = tx[lo], tx[lo], ty[lo], ty[lo]
        for k in range(lo + 1, hi):
            x0, x1 = min(x0, tx[k]), max(x1, tx[k])
            y0, y1 = min(y0, ty[k]), max(y1, ty[k])
        out[b, 0], out[b, 1], out[b, 2], out[b, 3] = x0, x1, y0, y1


@njit(cache=True, nogil=True, inline="always")
def _box_d2(box, b, x, y):
    """Squared distance from (x, y) to block b's box, a little less (every point of the
    block's segments is at least this far, also after rounding)."""
    dx = max(box[b, 0] - x, 0.0, x - box[b, 1])
    dy = max(box[b, 2] - y, 0.0, y - box[b, 3])
    return (dx * dx + dy * dy) * (1.0 - 1e-9) - 1e-12


def _boxes(tx, ty):
    m = tx.shape[0]
    out = np.empty((max((m - 2) // _BLOCK + 1, 1), 4))
    _block_boxes(tx, ty, out)
    return out


@njit(cache=True, nogil=True)
def _signed_offsets(sx, sy, sh, tx, ty, box, k_start, out):
    n = sx.shape[0]
    m = tx.shape[0]
    k0 = k_start
    for j in range(n):
        best = 1e30
        bk = k0
        bqx, bqy = tx[k0], ty[k0]
        lo = max(0, k0 - 20)
        hi = min(m - 1, k0 + 600)
        k = lo
        while k < hi:
            b = k // _BLOCK
            if _box_d2(box, b, sx[j], sy[j]) > best:    # nothing in this block is closer
                k = (b + 1) * _BLOCK
                continue
            vx, vy = tx[k + 1] - tx[k], ty[k + 1] - ty[k]
            l2 = vx * vx + vy * vy
            u = 0.0
            if l2 > 0:
                u = min(max(((sx[j] - tx[k]) * vx + (sy[j] - ty[k]) * vy) / l2, 0.0), 1.0)
            qx, qy = tx[k] + u * vx, ty[k] + u * vy
            d = (qx - sx[j]) ** 2 + (qy - sy[j]) ** 2
            if d < best:
                best, bk, bqx, bqy = d, k, qx, qy
            k += 1
        k0 = bk
        cr = math.cos(sh[j]) * (bqy - sy[j]) - math.sin(sh[j]) * (bqx - sx[j])
        out[j] = math.copysign(math.sqrt(best), cr)


def signed_offsets(sx, sy, sh, tx, ty, k_start, out):
    """Signed distance (+ left of the path heading) from each station to the track polyline,
    matched in order (each station searches from the previous match on, 600 samples ahead;
    blocks of the track whose bounding box is farther than the best so far are skipped)."""
    _signed_offsets(sx, sy, sh, tx, ty, _boxes(tx, ty), k_start, out)


@njit(cache=True, nogil=True)
def _closest_samples(sx, sy, tx, ty, box, k, out):
    """For each station, the index of the closest track sample from the previous station's on
    (600 samples ahead; the first of equals)."""
    m = tx.shape[0]
    for j in range(sx.shape[0]):
        hi = min(m, k + 600)
        best = math.inf
        bk = k
        i = k
        while i < hi:
            b = min(i, m - 2) // _BLOCK
            if _box_d2(box, b, sx[j], sy[j]) > best * best:     # block b holds sample i on
                i = max(b * _BLOCK + _BLOCK, i + 1)
                continue
            d = math.hypot(tx[i] - sx[j], ty[i] - sy[j])
            if d < best:
                best, bk = d, i
            i += 1
        k = bk
        out[j] = k


def path_stations(tour, step_m: float = STATION_M):
    """(x, y, heading) every ``step_m`` along the tour from its first target to its last."""
    legs = list(tour.legs)
    if tour.start_pose is not None:
        legs = legs[1:]
    parts = []
    for leg in legs:
        if leg.length <= 0:
            continue
        q = leg.sample(step_m)
        parts.append(q if not parts else q[1:])
    q = np.vstack(parts)
    return q[:, 0].copy(), q[:, 1].copy(), q[:, 2].copy()


@dataclass
class _Run:
    track: np.ndarray       # rows of the kernel track
    snaps: np.ndarray       # states, one per navigation cycle
    events: np.ndarray
    offsets: np.ndarray     # per station


class Placement:
    """The placement problem for one mission (see the module docstring)."""

    def __init__(self, mission, frame, tour, waypoint_seqs, is_target, headings, model: FlightModel, *,
                 takeoff_heading_deg=None, target_weight: float = 30.0, smooth_weight: float = 0.05,
                 bend_weight: float = 0.1, target_bend_weight: float = 5.0, ridge_weight: float = 0.001,
                 phases=(0.0, 0.05)):
        self.mission, self.frame, self.model = mission, frame, model
        self.items: NavItems = nav_items(mission, frame)
        self.nav_index = np.array([self.items.seqs.index(s) for s in waypoint_seqs], dtype=int)
        self.is_target = np.asarray(is_target, bool)
        self.free = np.flatnonzero(~self.is_target)
        # second differences of the offsets along every path waypoint (targets fixed at 0): the
        # bend the placement adds to the waypoint polyline, kept small so its turns stay flyable
        m = len(self.is_target)
        col = {int(w): j for j, w in enumerate(self.free)}
        pos = np.column_stack([self.items.pos_n[self.nav_index], self.items.pos_e[self.nav_index]])
        legs = np.maximum(np.hypot(*np.diff(pos, axis=0).T), 0.5)
        bend = np.zeros((max(m - 2, 0), len(self.free)))
        for i in range(m - 2):
            # the change of direction the offsets add at waypoint i+1 (rad), in metres of a
            # BEND_SCALE_M leg; a kink at a target (its waypoint is flown through) weighs more
            w = BEND_SCALE_M * (math.sqrt(target_bend_weight / bend_weight) if self.is_target[i + 1] else 1.0)
            a, b = legs[i], legs[i + 1]
            for k, c in ((i, 1.0 / a), (i + 1, -1.0 / a - 1.0 / b), (i + 2, 1.0 / b)):
                if k in col:
                    bend[i, col[k]] = c * w
        self.bend = bend
        h = np.asarray(headings, float)            # radians CCW from east, in the frame
        self.normal_ne = np.column_stack([np.cos(h), -np.sin(h)])   # left normal (n, e)
        self.sx, self.sy, self.sh = path_stations(tour)
        tp = np.asarray(tour.points, float)
        self.target_station = np.array([int(np.argmin(np.hypot(self.sx - p[0], self.sy - p[1]))) for p in tp])
        self.weights = (target_weight, smooth_weight, ridge_weight)
        self.bend_weight = bend_weight
        self.cfgs = [replace(model, nav_phase_s=ph).cfg() for ph in phases]
        self.state0 = start_state(self.items, model, frame, takeoff_heading_deg=takeoff_heading_deg)
        self.base_n = self.items.pos_n.copy()
        self.base_e = self.items.pos_e.copy()
        # the first waypoint of the path (the first target) and everything after it is scored
        self.first_nav = int(self.nav_index[0])
        kind = self.items.kind.copy()
        never = (kind == K.LOITER_UNLIM) | (kind == K.RTL)
        if never.any():
            kind[int(np.flatnonzero(never)[0]) + 1:] = K.STOP
        self.kind = kind
        pts = np.column_stack([self.base_n, self.base_e])
        length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) + 1500.0
        self.max_t = 2.0 * length / max(model.true_airspeed_mps - model.wind_mps, 1.0) + 120.0

    # -- flying
    def _positions(self, delta):
        pn, pe = self.base_n.copy(), self.base_e.copy()
        idx = self.nav_index[self.free]
        pn[idx] += delta * self.normal_ne[self.free, 0]
        pe[idx] += delta * self.normal_ne[self.free, 1]
        return pn, pe

    def _fly(self, cfg, pn, pe, state, until_t, snap=True):
        it = self.items
        rows_max = int((until_t - state[K.S_T]) / self.model.sample_dt_s) + 4
        track = np.zeros((rows_max, K.N_TRACK))
        events = np.full((len(it), K.N_EVENT), np.nan)
        nsnap = int((until_t - state[K.S_T]) * self.model.nav_hz) + 4 if snap else 0
        snaps = np.zeros((nsnap, K.N_STATE))
        st = state.copy()
        rows, ns = K.simulate(self.kind, pn, pe, it.acc_m, it.passby_m, it.radius_m, it.turns, it.next_course,
                              it.home_ne[0], it.home_ne[1], cfg, st, until_t, 5.0, track, events, snaps,
                              1 if snap else 0)
        return track[:rows], snaps[:ns], events

    def _offsets(self, track, stations=None, k_start=None):
        lo, hi = (0, len(self.sx)) if stations is None else stations
        out = np.empty(hi - lo)
        tx, ty = track[:, K.T_E].copy(), track[:, K.T_N].copy()
        if k_start is None:
            ok = np.flatnonzero(track[:, K.T_ITEM] >= self.first_nav - 1)
            if ok.size == 0:
                return np.full(hi - lo, 1e3)
            k_start = int(ok[np.argmin(np.hypot(tx[ok] - self.sx[lo], ty[ok] - self.sy[lo]))])
        signed_offsets(self.sx[lo:hi], self.sy[lo:hi], self.sh[lo:hi], tx, ty, int(k_start), out)
        return out

    def run(self, delta):
        runs = []
        pn, pe = self._positions(delta)
        for cfg in self.cfgs:
            track, snaps, events = self._fly(cfg, pn, pe, self.state0, self.max_t)
            runs.append(_Run(track, snaps, events, self._offsets(track)))
        return runs

    def residuals(self, delta, runs):
        wt, ws, wr = self.weights
        dev = np.mean([r.offsets for r in runs], axis=0)
        parts = [r.offsets / math.sqrt(len(runs)) for r in runs]
        parts += [math.sqrt(wt / len(runs)) * r.offsets[self.target_station] for r in runs]
        parts += [math.sqrt(ws) * np.diff(delta), math.sqrt(wr) * delta,
                  math.sqrt(self.bend_weight) * (self.bend @ delta)]
        return np.concatenate(parts), dev

    def _column(self, cfg, run, t_st, base_pn, base_pe, w, eps):
        """One finite-difference column over the stretch waypoint ``w`` influences:
        (first station, d offsets / d move) or None."""
        nav = int(self.nav_index[w])
        # the state when the item before this waypoint started (its line begins then)
        t_done = run.events[nav - 2, K.E_T] if nav >= 2 else np.nan
        if not math.isfinite(t_done):
            t_done = run.events[nav - 1, K.E_T] if nav >= 1 else 0.0
        if not math.isfinite(t_done):
            return None
        snaps = run.snaps
        k = max(int(np.searchsorted(snaps[:, K.S_T], t_done - 0.3)) - 1, 0)
        state = snaps[k]
        pn, pe = base_pn.copy(), base_pe.copy()
        pn[nav] += eps * self.normal_ne[w, 0]
        pe[nav] += eps * self.normal_ne[w, 1]
        t0 = state[K.S_T]
        track, _, _ = self._fly(cfg, pn, pe, state, t0 + HORIZON_S, snap=False)
        lo = int(np.searchsorted(t_st, t0))
        hi = int(np.searchsorted(t_st, t0 + HORIZON_S - 4.0))
        if hi <= lo or len(track) < 2:
            return None
        new = self._offsets(track, (lo, hi), k_start=0)
        return lo, (new - run.offsets[lo:hi]) / eps

    def jacobian(self, delta, runs, eps=2.0):
        """Finite differences, each column flown from the saved state before its waypoint (the
        columns on ``uavmission.dubins.threads()`` threads: the kernels release the GIL)."""
        from ..dubins import thread_map, threads

        n = len(self.free)
        nst = len(self.sx)
        nr = len(runs)
        rows = nr * nst + nr * len(self.target_station) + 2 * n - 1 + self.bend.shape[0]
        J = np.zeros((rows, n))
        base_pn, base_pe = self._positions(delta)
        wt = self.weights[0]
        workers = min(threads(), max(n // 8, 1))
        for r_i, (cfg, run) in enumerate(zip(self.cfgs, runs)):
            t_st = self._station_times(run.track)
            cols = thread_map(lambda w, c=cfg, r=run, t=t_st: self._column(c, r, t, base_pn, base_pe, w, eps),
                              self.free, workers)
            for col, got in enumerate(cols):
                if got is None:
                    continue
                lo, d = got
                hi = lo + len(d)
                J[r_i * nst + lo:r_i * nst + hi, col] = d / math.sqrt(nr)
                # the target rows
                for ti, s_idx in enumerate(self.target_station):
                    if lo <= s_idx < hi:
                        J[nr * nst + r_i * len(self.target_station) + ti, col] = \
                            math.sqrt(wt / nr) * d[s_idx - lo]
        ws, wr = self.weights[1], self.weights[2]
        base = nr * nst + nr * len(self.target_station)
        for i in range(n - 1):
            J[base + i, i] = -math.sqrt(ws)
            J[base + i, i + 1] = math.sqrt(ws)
        for i in range(n):
            J[base + n - 1 + i, i] = math.sqrt(wr)
        J[base + 2 * n - 1:, :] = math.sqrt(self.bend_weight) * self.bend
        return J

    def _station_times(self, track):
        """The track time at each station's closest approach (monotone in the station index)."""
        tx, ty, tt = track[:, K.T_E], track[:, K.T_N], track[:, K.T_T]
        ok = np.flatnonzero(track[:, K.T_ITEM] >= self.first_nav - 1)
        k = int(ok[np.argmin(np.hypot(tx[ok] - self.sx[0], ty[ok] - self.sy[0]))]) if ok.size else 0
        tx, ty = tx.copy(), ty.copy()
        idx = np.empty(len(self.sx), dtype=np.int64)
        _closest_samples(self.sx, self.sy, tx, ty, _boxes(tx, ty), k, idx)
        return np.maximum.accumulate(tt[idx])

    def solve(self, iterations: int = 8, lam: float = 1.0, progress=None, start=None, fixed=()):
        """(delta per free waypoint, metres; the final runs), from ``start`` (default: no move)
        with the moves of the free waypoints ``fixed`` (indices into the free ones) held."""
        n = len(self.free)
        delta = np.zeros(n) if start is None else np.array(start, float)
        vary = np.ones(n, bool)
        vary[np.asarray(list(fixed), int)] = False
        runs = self.run(delta)
        r, dev = self.residuals(delta, runs)
        cost = float(r @ r)
        for it in range(iterations):
            J = self.jacobian(delta, runs)[:, vary]
            JTJ = J.T @ J
            g = J.T @ r
            accepted = False
            for _ in range(8):
                A = JTJ + lam * np.diag(np.diag(JTJ) + 1e-6)
                step = np.zeros(n)
                step[vary] = -np.linalg.solve(A, g)
                cand = delta + step
                runs2 = self.run(cand)
                r2, dev2 = self.residuals(cand, runs2)
                c2 = float(r2 @ r2)
                if c2 < cost:
                    delta, runs, r, dev, cost = cand, runs2, r2, dev2, c2
                    lam = max(lam / 3.0, 1e-4)
                    accepted = True
                    break
                lam *= 4.0
            if progress is not None:
                progress(it, cost, float(np.abs(dev).max()), float(np.abs(dev[self.target_station]).max()))
            if not accepted:
                break
        return delta, runs

    def free_near(self, seqs, reach: int) -> np.ndarray:
        """Indices into the free waypoints within ``reach`` waypoints of the mission items
        ``seqs`` (as numbered in :meth:`mission_for`'s missions)."""
        wp_seq = np.array([self.items.seqs[int(self.nav_index[w])] for w in range(len(self.nav_index))])
        pos = np.zeros(len(wp_seq), bool)
        for s in seqs:
            if s is None:
                continue
            j = int(np.argmin(np.abs(wp_seq - int(s))))
            pos[max(j - reach, 0):j + reach + 1] = True
        return np.flatnonzero(pos[self.free])

    def mission_for(self, delta):
        """The mission with the path waypoints moved by ``delta``."""
        pn, pe = self._positions(delta)
        lat, lon = self.frame.to_geodetic(pe, pn)
        lat, lon = np.atleast_1d(lat), np.atleast_1d(lon)
        from ..mission import degrees_to_int
        items = list(self.mission.items)
        by_seq = {s: i for i, s in enumerate(self.items.seqs)}
        for w in self.free:
            seq = self.items.seqs[int(self.nav_index[w])]
            i = by_seq[seq]
            items[seq] = replace(items[seq], x=degrees_to_int(lat[i]), y=degrees_to_int(lon[i]))
        return replace(self.mission, items=tuple(items))




#: path waypoints closer than this to a target are left out of a placed mission (m): a leg that
#: short next to a target's waypoint (flown through) is below anything L1 resolves, and once the
#: waypoints move it would read as a corner no aircraft flies
NEAR_TARGET_M = 15.0


def _drop_near_targets(mission, waypoints, first: int):
    """(mission without the path waypoints within NEAR_TARGET_M of a target, indices kept)."""
    xy = waypoints.xy
    tgt = xy[np.asarray(waypoints.is_target, bool)]
    keep = []
    for i in range(len(waypoints)):
        if not waypoints.is_target[i] and len(tgt) and float(np.hypot(*(tgt - xy[i]).T).min()) < NEAR_TARGET_M:
            continue
        keep.append(i)
    if len(keep) == len(waypoints):
        return mission, np.arange(len(waypoints))
    drop = {first + i for i in range(len(waypoints))} - {first + i for i in keep}
    items = [it for it in mission.items if it.seq not in drop]
    items = tuple(replace(it, seq=k) for k, it in enumerate(items))
    return replace(mission, items=items), np.array(keep)


@dataclass(frozen=True)
class PlacementReport:
    """What the placement did, in the model: before / after, metres."""

    iterations: int
    moved_max_m: float
    before_miss_max_m: float
    after_miss_max_m: float
    before_deviation_max_m: float
    after_deviation_max_m: float
    seconds: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


#: the target weights the placement starts from (one solve each, the best result kept)
TARGET_WEIGHTS = (100.0, 300.0)
#: factors applied in turn to the moves of the waypoints around a refused item (cumulative)
BACK_OFF = (0.5, 0.5, 0.0, 0.0)
#: how many waypoints either side of a refused item are backed off
BACK_OFF_REACH = 3


def place_waypoints(mission, waypoints, tour, frame, vehicle, *, altitude_amsl_m: float,
                    iterations: int = 20, progress=None, refused=None):
    """``(mission, PlacementReport)``: the ArduPilot ``mission`` built from ``waypoints`` (its
    meta names the first sampled waypoint's seq) with the path waypoints and the lead-in point
    moved so that the flight model flies the planned ``tour`` (see the module docstring);
    ``refused(mission) -> seqs`` names the items that rule a candidate out (e.g. where it does
    not validate; empty: acceptable): the moves of the waypoints around them are backed off.
    The vehicle's wind is used when its direction is known; a wind speed without a direction
    is planned for in the turn radius only (calm placement)."""
    import time

    t0 = time.perf_counter()
    first = int(mission.meta["first_waypoint_seq"])
    mission, keep = _drop_near_targets(mission, waypoints, first)
    seqs = [first + i for i in range(len(keep))]
    is_target = list(np.asarray(waypoints.is_target, bool)[keep])
    heads = list(np.asarray(waypoints.heading, float)[keep])
    # the lead-in start and the approach waypoints on the lead-in are free too
    n_lead = int(mission.meta.get("lead_in_points") or 0)
    chain = list(range(first - 1 - n_lead, first))
    if (float(mission.meta.get("lead_in_m") or 0) > 0 and chain and chain[0] >= 0
            and all(mission.items[s].command == K_NAV_WAYPOINT for s in chain)):
        seqs = chain + seqs
        is_target = [False] * len(chain) + is_target
        heads = [heads[0]] * len(chain) + heads
    model = FlightModel.from_vehicle(vehicle, altitude_amsl_m=altitude_amsl_m,
                                     wind_mps=vehicle.wind_mps if vehicle.wind_from_deg is not None else 0.0)
    home = mission.home
    h_tk = mission.meta.get("takeoff_heading_rad")
    tk_deg = None
    if h_tk is not None and home is not None:
        hx, hy = frame.to_local(home.lat_deg, home.lon_deg)
        tk_deg = float(frame.compass_from_heading(h_tk, float(hx), float(hy)))
    best = None
    for weight in TARGET_WEIGHTS:     # the problem has many local minima: a start per weight, the best kept
        prob = Placement(mission, frame, tour, seqs, is_target, heads, model, takeoff_heading_deg=tk_deg,
                         target_weight=weight)
        if best is None:
            before = prob.run(np.zeros(len(prob.free)))
            dev0 = np.mean([r.offsets for r in before], axis=0)
        delta, runs = prob.solve(iterations=iterations, progress=progress)
        placed = prob.mission_for(delta)
        bad = list(refused(placed)) if refused is not None else []
        if bad:
            # a few moved waypoints can read as a turn tighter than the vehicle's to the
            # validator: back the moves around the refused items off rather than drop them all
            delta = delta.copy()
            held: set[int] = set()
            for scale in BACK_OFF:
                near = prob.free_near(bad, BACK_OFF_REACH)
                held.update(int(j) for j in near)
                delta[near] *= scale
                placed = prob.mission_for(delta)
                bad = list(refused(placed))
                if not bad:
                    break
            else:
                continue
            # the other waypoints re-placed around the backed-off ones (kept if it still validates)
            again, runs = prob.solve(iterations=max(iterations // 2, 1), progress=progress, start=delta, fixed=held)
            placed_again = prob.mission_for(again)
            if not list(refused(placed_again)):
                delta, placed = again, placed_again
            else:
                runs = prob.run(delta)
        dev1 = np.mean([r.offsets for r in runs], axis=0)
        miss, dev = float(np.abs(dev1[prob.target_station]).max()), float(np.abs(dev1).max())
        if best is None or badness(miss, dev) < badness(best[1], best[2]):
            best = (placed, miss, dev, float(np.abs(delta).max()) if delta.size else 0.0)
    if best is None:
        best = (mission, float(np.abs(dev0[prob.target_station]).max()), float(np.abs(dev0).max()), 0.0)
    placed, miss, dev, moved = best
    rep = PlacementReport(iterations=iterations, moved_max_m=moved,
                          before_miss_max_m=float(np.abs(dev0[prob.target_station]).max()),
                          after_miss_max_m=miss, before_deviation_max_m=float(np.abs(dev0).max()),
                          after_deviation_max_m=dev, seconds=time.perf_counter() - t0)
    meta = dict(placed.meta, placement=rep.to_dict())
    return replace(placed, meta=meta), rep


def badness(miss_m: float, deviation_m: float) -> float:
    """What the placement is judged by, in one number (m): the worst target miss plus a quarter
    of the largest deviation from the path, as the flight model predicts them."""
    return miss_m + 0.25 * deviation_m


__all__ = ["Placement", "PlacementReport", "place_waypoints", "path_stations", "signed_offsets", "STATION_M",
           "HORIZON_S"]
