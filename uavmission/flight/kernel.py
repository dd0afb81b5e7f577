"""The flight model's time loop (numba): ArduPlane's L1 guidance and waypoint logic flying a
point-mass aircraft.

What is modelled, as ArduPlane (ArduPilot master, 2025) does it -- the facts come from
``libraries/AP_L1_Control/AP_L1_Control.cpp``, ``ArduPlane/commands_logic.cpp``,
``commands.cpp`` and ``navigation.cpp``; the code here is written from those formulas:

* Navigation runs every ``nav_dt`` (Plane: 10 Hz). Each cycle runs the active item's
  verify step. NAV_WAYPOINT: the L1 waypoint law along the line prev -> next (prev = the
  aircraft itself while the item is flown without cross-track: the first waypoint after
  take-off or after an RTL), then completion -- within the acceptance radius (param2;
  0: ``min(WP_RADIUS EAS2TAS^2, L1) min(|turn|, 90 deg) / 90 deg``, the turn from this leg
  to the next item's course; none with a pass-by distance), or past the finish line
  through the waypoint perpendicular to prev -> next ("Passed waypoint"). A completed item
  starts the next one in the same cycle (set_next_WP: prev = the old next, or the aircraft
  when the new waypoint is already behind it); its guidance runs from the next cycle.
* L1 waypoint law: ``L1 = zeta P V / pi`` (V the ground speed); fly to A when more than L1
  behind it outside a 135 deg cone, to B when 3 s past it, else ``Nu = Nu2 +
  asin(clip(xtrack / L1, +-0.7071)) + integral`` (NAVL1_XTRACK_I, integrating while
  |Nu1| < 5 deg, within +-0.1 rad); the indecision guard; ``|Nu| <= 90 deg``;
  ``a = 4 zeta^2 V^2 / L1 sin Nu``.
* L1 loiter law (LOITER_UNLIM / LOITER_TURNS / RTL): the capture demand or the circle's
  PD + centripetal demand, whichever the switch-over picks, radius x EAS2TAS^2; beyond
  3 radii the line to the centre is flown like a waypoint (with cross-track).
* Roll demand ``atan(a / g)`` within +-ROLL_LIMIT_DEG.

The airframe -- what an aircraft does with a roll demand -- is a second-order roll
response (rate demand ``(phi_d - phi) / tau_att`` within +-rate_max, the roll rate
following it with lag ``tau_rate``) and a turn whose rate tends to ``k g tan(phi) / V``
with k depending on the bank (:func:`_turn_rate`) -- instantly, or through a second-order
response with natural frequency ``turn_wn``, damping ``turn_zeta`` and a lead ``turn_tz`` --
at a constant true airspeed in a steady wind. :mod:`uavmission.flight.model` holds the constants and where
they were measured.

Internally north/east as in ArduPilot (bearings clockwise from north); the callers convert.
The whole simulation state is one float array (``S_*``), so a run can stop, be copied and
be resumed -- the waypoint placement (:mod:`uavmission.flight.place`) re-flies short
stretches from saved states.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

G = 9.80665

# nav item kinds
WAYPOINT = 0
LOITER_UNLIM = 1
LOITER_TURNS = 2
RTL = 3
LAND = 4
STOP = 5            # an item the model does not fly: the prediction ends when it starts

# configuration (cfg) indices
C_TAS, C_ROLL_LIMIT, C_PERIOD, C_DAMPING, C_XTRACK_I, C_WP_RADIUS, C_EAS2TAS = range(7)
C_TAU_ATT, C_TAU_RATE, C_RATE_MAX, C_K_TURN, C_TURN_WN, C_TURN_ZETA, C_TURN_TZ = range(7, 14)
C_NAV_DT, C_DT, C_SAMPLE_DT, C_LOITER_RAD, C_WIND_N, C_WIND_E, C_NAV_PHASE = range(14, 21)
C_K_TURN3, C_K_TURN_SHALLOW = 21, 22
N_CFG = 23

# state (S) indices: aircraft, guidance, mission
S_T, S_N, S_E, S_CHI, S_PHI, S_P, S_W, S_DW, S_U = range(9)          # time, position, air heading,
S_LAT_ACC, S_NAV_ROLL, S_XI, S_LAST_NU, S_L1 = range(9, 14)          # roll, roll rate, turn rate...
S_CUR, S_STARTED, S_PREV_N, S_PREV_E, S_NEXT_N, S_NEXT_E = range(14, 20)
S_XTRACK, S_NEXT_XTRACK, S_TURN, S_LOITER_SUM, S_LOITER_ON, S_LOITER_B = range(20, 26)
S_STEP, S_END_STEP = range(26, 28)
N_STATE = 28

# track columns
T_T, T_N, T_E, T_ROLL, T_NAVROLL, T_ITEM, T_VN, T_VE = range(8)
N_TRACK = 8
# event columns (one row per item): time, position, distance to the item, 1 = passed (finish line)
E_T, E_N, E_E, E_DIST, E_PASSED = range(5)
N_EVENT = 5


@njit(cache=True)
def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


@njit(cache=True)
def _wrap_pi(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def _bearing(n0, e0, n1, e1):
    return math.atan2(e1 - e0, n1 - n0)


@njit(cache=True)
def _past_line(pn, pe, an, ae, bn, be):
    """ArduPilot's past_interval_finish_line: the proportion along a -> b is >= 1."""
    vn, ve = bn - an, be - ae
    d2 = vn * vn + ve * ve
    if d2 < 0.001:
        return True
    return ((pn - an) * vn + (pe - ae) * ve) / d2 >= 1.0


@njit(cache=True)
def _indecision(nu, last_nu, target_bearing, yaw):
    lim = 0.9 * math.pi
    if (abs(nu) > lim and abs(last_nu) > lim and abs(_wrap_pi(target_bearing - yaw)) > math.radians(120.0)
            and nu * last_nu < 0.0):
        return last_nu
    return nu


def new_state(n_m: float, e_m: float, heading_rad: float, roll_rad: float = 0.0, *,
              crosstrack: bool = False) -> np.ndarray:
    """A state at (n, e) flying ``heading_rad`` (air heading, clockwise from north), item 0
    not yet started. ``crosstrack``: whether item 0 is flown along the line from the previous
    item (False after take-off: straight at it, as ArduPlane does)."""
    s = np.zeros(N_STATE)
    s[S_N], s[S_E], s[S_CHI], s[S_PHI] = n_m, e_m, heading_rad, roll_rad
    s[S_PREV_N] = s[S_NEXT_N] = n_m
    s[S_PREV_E] = s[S_NEXT_E] = e_m
    s[S_NEXT_XTRACK] = 1.0 if crosstrack else 0.0
    s[S_TURN] = 90.0
    s[S_END_STEP] = -1.0
    s[S_U] = np.nan             # turn-rate filter initialised from the roll at the first step
    return s


@njit(cache=True)
def _start_item(st, kind, pos_n, pos_e, next_course, home_n, home_e):
    """set_next_WP (or do_RTL) for item st[S_CUR]; marks the end when there is no such item."""
    cur = int(st[S_CUR])
    m = kind.shape[0]
    st[S_STARTED] = 1.0
    if cur >= m or kind[cur] == STOP:
        if st[S_END_STEP] < 0:
            st[S_END_STEP] = st[S_STEP]
        return
    pn, pe = st[S_N], st[S_E]
    if kind[cur] == RTL:
        st[S_PREV_N], st[S_PREV_E] = pn, pe
        st[S_NEXT_N], st[S_NEXT_E] = home_n, home_e
        st[S_XTRACK] = 0.0
        st[S_NEXT_XTRACK] = 0.0
        st[S_TURN] = 90.0
    else:
        if st[S_NEXT_XTRACK] > 0:
            st[S_PREV_N], st[S_PREV_E] = st[S_NEXT_N], st[S_NEXT_E]
            st[S_XTRACK] = 1.0
        else:
            st[S_PREV_N], st[S_PREV_E] = pn, pe
            st[S_XTRACK] = 0.0
        st[S_NEXT_XTRACK] = 1.0
        st[S_NEXT_N], st[S_NEXT_E] = pos_n[cur], pos_e[cur]
        if _past_line(pn, pe, st[S_PREV_N], st[S_PREV_E], st[S_NEXT_N], st[S_NEXT_E]):
            st[S_PREV_N], st[S_PREV_E] = pn, pe      # "Resetting previous waypoint"
        turn = 90.0
        if not math.isnan(next_course[cur]):
            turn = math.degrees(_wrap_pi(next_course[cur] - _bearing(st[S_PREV_N], st[S_PREV_E],
                                                                     st[S_NEXT_N], st[S_NEXT_E])))
        st[S_TURN] = turn
    st[S_LOITER_SUM] = 0.0
    st[S_LOITER_ON] = 0.0
    st[S_LOITER_B] = _bearing(st[S_NEXT_N], st[S_NEXT_E], pn, pe)


@njit(cache=True)
def _l1_line(st, cfg, an, ae, bn, be, gvn, gve, gs, integrate):
    """AP_L1_Control::update_waypoint(A, B): the lateral acceleration demand (m/s^2)."""
    zeta, P = cfg[C_DAMPING], cfg[C_PERIOD]
    pn, pe = st[S_N], st[S_E]
    l1 = zeta * P * gs / math.pi
    st[S_L1] = l1
    abn, abe = bn - an, be - ae
    ab_len = math.hypot(abn, abe)
    if ab_len < 1e-6:
        abn, abe = bn - pn, be - pe
        if math.hypot(abn, abe) < 1e-6:
            abn, abe = math.cos(st[S_CHI]), math.sin(st[S_CHI])
    nrm = math.hypot(abn, abe)
    abn, abe = abn / nrm, abe / nrm
    a_n, a_e = pn - an, pe - ae
    xtrack = _cross(a_n, a_e, abn, abe)
    wpa = math.hypot(a_n, a_e)
    along = a_n * abn + a_e * abe
    if wpa > l1 and along / max(wpa, 1.0) < -0.7071:
        un, ue = -a_n / wpa, -a_e / wpa
        nu = math.atan2(_cross(gvn, gve, un, ue), gvn * un + gve * ue)
    elif along > ab_len + gs * 3.0:
        b_n, b_e = pn - bn, pe - be
        bl = max(math.hypot(b_n, b_e), 1e-9)
        un, ue = -b_n / bl, -b_e / bl
        nu = math.atan2(_cross(gvn, gve, un, ue), gvn * un + gve * ue)
    else:
        nu2 = math.atan2(_cross(gvn, gve, abn, abe), gvn * abn + gve * abe)
        nu1 = math.asin(min(max(xtrack / max(l1, 0.1), -0.7071), 0.7071))
        if integrate and cfg[C_XTRACK_I] > 0 and abs(nu1) < math.radians(5.0):
            st[S_XI] = min(max(st[S_XI] + nu1 * cfg[C_XTRACK_I] * cfg[C_NAV_DT], -0.1), 0.1)
        nu = nu1 + st[S_XI] + nu2
    nu = _indecision(nu, st[S_LAST_NU], _bearing(pn, pe, bn, be), st[S_CHI])
    st[S_LAST_NU] = nu
    nu = min(max(nu, -1.5708), 1.5708)
    return 4.0 * zeta * zeta * gs * gs / l1 * math.sin(nu)


@njit(cache=True)
def _l1_loiter(st, cfg, cn, ce, radius, direction, gvn, gve, gs):
    """AP_L1_Control::update_loiter: (demand m/s^2, on the circle)."""
    zeta, P = cfg[C_DAMPING], cfg[C_PERIOD]
    pn, pe = st[S_N], st[S_E]
    omega = 2.0 * math.pi / P
    gsl = max(gs, 1.0)
    l1 = zeta * P * gsl / math.pi
    st[S_L1] = l1
    a_n, a_e = pn - cn, pe - ce
    al = math.hypot(a_n, a_e)
    if al > 0.1:
        un, ue = a_n / al, a_e / al
    else:
        un, ue = gvn / gs, gve / gs
    xv_cap = _cross(un, ue, gvn, gve)
    lv_cap = -(gvn * un + gve * ue)
    nu = math.atan2(xv_cap, lv_cap)
    nu = _indecision(nu, st[S_LAST_NU], _bearing(pn, pe, cn, ce), st[S_CHI])
    st[S_LAST_NU] = nu
    nu = min(max(nu, -0.5 * math.pi), 0.5 * math.pi)
    acc_cap = 4.0 * zeta * zeta * gsl * gsl / l1 * math.sin(nu)
    xe = al - radius
    pd = xe * omega * omega - lv_cap * 2.0 * zeta * omega
    vt = xv_cap * direction
    if lv_cap < 0.0 and vt < 0.0:
        pd = max(pd, 0.0)
    acc_circ = direction * (pd + vt * vt / max(0.5 * radius, radius + xe))
    if xe > 0.0 and direction * acc_cap < direction * acc_circ:
        return acc_cap, False
    return acc_circ, True


@njit(cache=True)
def _nav_cycle(st, kind, pos_n, pos_e, acc_m, passby_m, radius_m, turns, next_course, home_n, home_e,
               cfg, gvn, gve, events):
    """One navigation cycle: guidance for the active item, then its completion."""
    cur = int(st[S_CUR])
    k = kind[cur]
    gs = math.hypot(gvn, gve)
    if gs < 0.1:
        gs = 0.1
        gvn, gve = 0.1 * math.cos(st[S_CHI]), 0.1 * math.sin(st[S_CHI])
    pn, pe = st[S_N], st[S_E]
    done = False
    passed = False
    dist = 0.0
    if k == WAYPOINT or k == LAND:
        fn, fe = st[S_NEXT_N], st[S_NEXT_E]
        pb = passby_m[cur]
        if pb > 0:
            d = math.hypot(fn - st[S_PREV_N], fe - st[S_PREV_E])
            if d > 0:
                b = _bearing(st[S_PREV_N], st[S_PREV_E], fn, fe)
                fn += pb * math.cos(b)
                fe += pb * math.sin(b)
        if st[S_XTRACK] > 0:
            an, ae = st[S_PREV_N], st[S_PREV_E]
        else:
            an, ae = pn, pe
        st[S_LAT_ACC] = _l1_line(st, cfg, an, ae, fn, fe, gvn, gve, gs, True)
        if k == WAYPOINT:
            acc = 0.0
            if acc_m[cur] > 0:
                acc = acc_m[cur]
            elif pb == 0:
                d90 = min(cfg[C_WP_RADIUS] * cfg[C_EAS2TAS] * cfg[C_EAS2TAS], st[S_L1])
                ta = abs(st[S_TURN])
                acc = d90 if ta >= 90.0 else d90 * ta / 90.0
            dist = math.hypot(fn - pn, fe - pe)
            if dist <= acc:
                done = True
            elif _past_line(pn, pe, st[S_PREV_N], st[S_PREV_E], fn, fe):
                done = True
                passed = True
    else:
        r = abs(radius_m[cur])
        direction = -1.0 if radius_m[cur] < 0 else 1.0
        if r <= 1.0:
            r = abs(cfg[C_LOITER_RAD]) if abs(cfg[C_LOITER_RAD]) > 1.0 else 60.0
            direction = -1.0 if (radius_m[cur] < 0 or cfg[C_LOITER_RAD] < 0) else 1.0
        cn, ce = st[S_NEXT_N], st[S_NEXT_E]
        dist = math.hypot(cn - pn, ce - pe)
        on_circle = False
        if st[S_LOITER_ON] == 0 and st[S_XTRACK] > 0 and dist > 3.0 * r:
            st[S_LAT_ACC] = _l1_line(st, cfg, st[S_PREV_N], st[S_PREV_E], cn, ce, gvn, gve, gs, False)
        else:
            st[S_LAT_ACC], on_circle = _l1_loiter(st, cfg, cn, ce, r * cfg[C_EAS2TAS] * cfg[C_EAS2TAS],
                                                  direction, gvn, gve, gs)
        if on_circle:
            st[S_LOITER_ON] = 1.0
        b = _bearing(cn, ce, pn, pe)
        if st[S_LOITER_ON] > 0:
            st[S_LOITER_SUM] += abs(_wrap_pi(b - st[S_LOITER_B]))
        st[S_LOITER_B] = b
        if k == LOITER_TURNS and st[S_LOITER_ON] > 0 and st[S_LOITER_SUM] >= turns[cur] * 2.0 * math.pi:
            done = True
    lim = cfg[C_ROLL_LIMIT]
    st[S_NAV_ROLL] = min(max(math.atan(st[S_LAT_ACC] / G), -lim), lim)
    if done:
        events[cur, E_T] = st[S_T]
        events[cur, E_N] = pn
        events[cur, E_E] = pe
        events[cur, E_DIST] = dist
        events[cur, E_PASSED] = 1.0 if passed else 0.0
        st[S_CUR] = cur + 1
        _start_item(st, kind, pos_n, pos_e, next_course, home_n, home_e)


@njit(cache=True)
def _turn_rate(cfg, phi, V):
    """The course rate (rad/s) the airframe tends to at bank ``phi`` and true airspeed ``V``:
    ``k g tan(phi) / V``, k = k_turn less k_turn_shallow per unit of (1 - tan phi) below 45 deg,
    plus k_turn_steep per unit of (tan phi - 1) beyond 45 deg."""
    tp = math.tan(phi)
    a = abs(tp)
    k = cfg[C_K_TURN] - cfg[C_K_TURN_SHALLOW] * max(1.0 - a, 0.0)
    return (k * tp + cfg[C_K_TURN3] * math.copysign(max(a - 1.0, 0.0), tp)) * G / V


@njit(cache=True, nogil=True)
def simulate(kind, pos_n, pos_e, acc_m, passby_m, radius_m, turns, next_course, home_n, home_e,
             cfg, st, until_t, after_s, track, events, snapshots, snap_every):
    """Fly the nav items from state ``st`` (updated in place) until time ``until_t`` or
    ``after_s`` after the last item completed (or a STOP item started).

    Item arrays (length m): ``kind``; position (m north / east); ``acc_m`` (param2, 0:
    ArduPlane's default), ``passby_m`` (param3), ``radius_m`` (loiter radius, < 0
    counter-clockwise, 0: WP_LOITER_RAD), ``turns`` (LOITER_TURNS), ``next_course`` (bearing
    from the item to the next nav item's location, NaN: none -- the turn angle of the default
    acceptance). ``track`` gets one row per ``C_SAMPLE_DT`` (N_TRACK columns), ``events`` one row
    per completed item; ``snapshots`` (k, N_STATE) a copy of the state every ``snap_every``
    navigation cycles (k = 0: none). Returns (track rows written, snapshots written).
    """
    dt = cfg[C_DT]
    nav_every = max(1, int(round(cfg[C_NAV_DT] / dt)))
    nav_phase = int(round(cfg[C_NAV_PHASE] / dt)) % nav_every
    sample_every = max(1, int(round(cfg[C_SAMPLE_DT] / dt)))
    V = cfg[C_TAS]
    wn, we = cfg[C_WIND_N], cfg[C_WIND_E]
    rows = 0
    snaps = 0
    if math.isnan(st[S_U]):
        st[S_U] = _turn_rate(cfg, st[S_PHI], V)
        st[S_W] = st[S_U]
        st[S_DW] = 0.0
    nav_count = 0
    while st[S_T] < until_t:
        step = int(st[S_STEP])
        if st[S_END_STEP] >= 0 and (step - st[S_END_STEP]) * dt > after_s:
            break
        vn = V * math.cos(st[S_CHI]) + wn
        ve = V * math.sin(st[S_CHI]) + we
        if step % nav_every == nav_phase and st[S_END_STEP] < 0:
            if snap_every > 0 and nav_count % snap_every == 0 and snaps < snapshots.shape[0]:
                snapshots[snaps, :] = st
                snaps += 1
            nav_count += 1
            if st[S_STARTED] == 0:
                _start_item(st, kind, pos_n, pos_e, next_course, home_n, home_e)
            else:
                _nav_cycle(st, kind, pos_n, pos_e, acc_m, passby_m, radius_m, turns, next_course, home_n,
                           home_e, cfg, vn, ve, events)
        # airframe
        phi, p = st[S_PHI], st[S_P]
        pdem = min(max((st[S_NAV_ROLL] - phi) / cfg[C_TAU_ATT], -cfg[C_RATE_MAX]), cfg[C_RATE_MAX])
        p += (pdem - p) * dt / cfg[C_TAU_RATE]
        phi += p * dt
        u = _turn_rate(cfg, phi, V)
        wn_t = cfg[C_TURN_WN]
        if wn_t > 0:
            du = (u - st[S_U]) / dt
            st[S_DW] += (wn_t * wn_t * (u + cfg[C_TURN_TZ] * du - st[S_W])
                         - 2.0 * cfg[C_TURN_ZETA] * wn_t * st[S_DW]) * dt
            st[S_W] += st[S_DW] * dt
        else:
            st[S_W] = u
        st[S_U] = u
        st[S_PHI], st[S_P] = phi, p
        if step % sample_every == 0 and rows < track.shape[0]:
            track[rows, T_T] = st[S_T]
            track[rows, T_N] = st[S_N]
            track[rows, T_E] = st[S_E]
            track[rows, T_ROLL] = phi
            track[rows, T_NAVROLL] = st[S_NAV_ROLL]
            track[rows, T_ITEM] = st[S_CUR]
            track[rows, T_VN] = vn
            track[rows, T_VE] = ve
            rows += 1
        st[S_CHI] += st[S_W] * dt
        st[S_N] += vn * dt
        st[S_E] += ve * dt
        st[S_STEP] = step + 1
        st[S_T] = (step + 1) * dt
    return rows, snaps
