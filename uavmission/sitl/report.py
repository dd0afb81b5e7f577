"""Human-readable reports of flight scores (the CLI prints these)."""

from __future__ import annotations

import math

from .score import FlightScore


def _f(v, nd=1, unit=""):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{nd}f}{unit}"


def deviation_where(sc: FlightScore) -> str:
    """Where the flight's largest deviation from the plan is, e.g. "on T3->T4, 120 m past T3"."""
    a, b = sc.targets[sc.deviation_max_leg - 1].name, sc.targets[sc.deviation_max_leg].name
    return f"on {a}->{b}, {sc.deviation_max_into_leg_m:.0f} m past {a}"


def format_score(sc: FlightScore, title: str | None = None, max_waypoints: int = 40) -> str:
    """A plain-text table: per target, per leg, the totals, waypoint switches and loiters."""
    lines = []
    first, last = sc.targets[0].name, sc.targets[-1].name
    lines.append(title or f"flight {sc.source}")
    lines.append(f"  planned path: {sc.planned_source}")
    lines.append("")
    lines.append(f"  {'target':<8} {'miss m':>8} {'nearest sample m':>17} {'t s':>9} {'alt m':>7}")
    for t in sc.targets:
        lines.append(f"  {t.name:<8} {t.miss_m:8.1f} {t.nearest_sample_m:17.1f} {t.t_s:9.1f} {t.rel_alt_m:7.1f}")
    if sc.legs:
        lines.append("")
        lines.append(f"  {'leg':<12} {'flown m':>9} {'planned m':>10} {'time s':>8}")
        for leg in sc.legs:
            a, b = sc.targets[leg.leg - 1].name, sc.targets[leg.leg].name
            lines.append(f"  {a + '->' + b:<12} {leg.flown_m:9.1f} {leg.planned_m:10.1f} {leg.time_s:8.1f}")
    lines.append("")
    lines.append(f"  miss mean / max: {sc.miss_mean_m:.1f} / {sc.miss_max_m:.1f} m")
    if len(sc.targets) > 1:
        lines.append(f"  flown / planned ({first}->{last}): {sc.flown_m:.0f} / {sc.planned_m:.0f} m"
                     f" = {_f(sc.length_ratio, 3)}")
        lines.append(f"  deviation from the plan: max {sc.deviation_max_m:.1f} m ({deviation_where(sc)}), "
                     f"mean {sc.deviation_mean_m:.1f} m")
        lines.append(f"  time {first}->{last}: {sc.duration_s:.1f} s")
    if sc.waypoints:
        lines.append("")
        lines.append("  waypoint switches (+ m before the waypoint, - beyond it along the incoming leg; "
                     "cross: + left of that leg):")
        lines.append(f"  {'seq':>4} {'accept':>6} {'passby':>6} {'turn deg':>8} {'switch m':>9} "
                     f"{'last sample m':>13} {'cross m':>8} {'autopilot m':>11} {'closest m':>9}")
        shown = sc.waypoints if len(sc.waypoints) <= max_waypoints else sc.waypoints[:max_waypoints]
        for w in shown:
            lines.append(f"  {w.seq:>4} {w.acceptance_m:6.0f} {w.pass_by_m:6.0f} {_f(w.turn_deg, 0):>8} "
                         f"{w.switch_dist_m:9.1f} {w.last_sample_dist_m:13.1f} {w.switch_cross_m:8.1f} "
                         f"{_f(w.autopilot_reported_m, 0):>11} "
                         f"{w.closest_m:9.1f}")
        if len(shown) < len(sc.waypoints):
            lines.append(f"  ... {len(sc.waypoints) - len(shown)} more waypoints (all of them in --json)")
    for lo in sc.loiters:
        lines.append("")
        cmd = lo.command.replace("MAV_CMD_NAV_", "")
        lines.append(f"  loiter item {lo.seq} ({cmd}): flew {lo.direction} r = {lo.radius_m:.1f} +- "
                     f"{lo.radius_std_m:.1f} m for {_f(lo.commanded_radius_m, 0)} m commanded "
                     f"({lo.commanded_direction or 'default direction'}), {lo.ground_speed_mps:.1f} m/s, "
                     f"{lo.revolutions:.1f} turns, centre {_f(lo.centre_offset_m, 1)} m off")
    for note in sc.notes:
        lines.append(f"  note: {note}")
    return "\n".join(lines)
