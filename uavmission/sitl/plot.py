"""``--plot``: the planned path drawn over the flown track (matplotlib, PNG/SVG/PDF)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .._io import atomic_write
from ..errors import InputError
from .score import FlightScore, PlannedPath, centre_of, local_frame, to_xy


def plot_flight(path: str | Path, track_lat, track_lon, score: FlightScore, plan: PlannedPath | None = None,
                title: str | None = None) -> None:
    """Write a plot of the flown track, the planned path, the targets and their misses."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(path)
    fmt = out.suffix.lower().lstrip(".") or "png"
    if fmt not in ("png", "svg", "pdf"):
        raise InputError(f"{out}: plot format {fmt!r} not supported; use .png, .svg or .pdf")
    tl = np.array([t.lat_deg for t in score.targets])
    tn = np.array([t.lon_deg for t in score.targets])
    frame = local_frame(*centre_of(tl, tn))
    trk = to_xy(frame, track_lat, track_lon)
    tgt = to_xy(frame, tl, tn)
    close = to_xy(frame, [t.closest_lat_deg for t in score.targets], [t.closest_lon_deg for t in score.targets])
    fig, ax = plt.subplots(figsize=(9, 8))
    ax.plot(trk[:, 0], trk[:, 1], "-", color="tab:blue", lw=1.0, label="flown track")
    if plan is not None:
        p = to_xy(frame, plan.lat_deg, plan.lon_deg)
        ax.plot(p[:, 0], p[:, 1], "--", color="tab:orange", lw=1.2, label=f"planned ({Path(plan.source).name})")
    else:
        ax.plot(tgt[:, 0], tgt[:, 1], "--", color="tab:orange", lw=1.0, label="straight legs")
    ax.plot(tgt[:, 0], tgt[:, 1], "o", color="tab:red", ms=5, label="targets")
    for t, a, b in zip(score.targets, tgt, close):
        ax.plot([a[0], b[0]], [a[1], b[1]], "-", color="tab:red", lw=0.8)
        ax.annotate(f"{t.name} {t.miss_m:.1f} m", a, textcoords="offset points", xytext=(5, 5), fontsize=7)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or (f"{Path(score.source).name}: miss mean {score.miss_mean_m:.1f} / max "
                           f"{score.miss_max_m:.1f} m, flown/planned {score.length_ratio:.3f}, "
                           f"max deviation {score.deviation_max_m:.1f} m"), fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=120, bbox_inches="tight")
    plt.close(fig)
    atomic_write(out, buf.getvalue())
