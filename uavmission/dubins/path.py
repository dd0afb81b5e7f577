"""DubinsPath and Segment: immutable values describing one curvature-bounded path.

Planar conventions: metres, x east, y north, headings in radians CCW from east.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_WORDS = frozenset(("LSL", "LSR", "RSL", "RSR", "RLR", "LRL"))


def _frozen(a) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


def _advance(start, kind: str, length_m: float, rho: float) -> np.ndarray:
    """Pose after flying ``length_m`` along a segment of ``kind`` from ``start``."""
    x, y, h = float(start[0]), float(start[1]), float(start[2])
    if kind == "S":
        return np.array([x + length_m * math.cos(h), y + length_m * math.sin(h), h])
    theta = length_m / rho
    if kind == "L":
        cx, cy = x - rho * math.sin(h), y + rho * math.cos(h)
        h2 = h + theta
        return np.array([cx + rho * math.sin(h2), cy - rho * math.cos(h2), h2])
    cx, cy = x + rho * math.sin(h), y - rho * math.cos(h)
    h2 = h - theta
    return np.array([cx - rho * math.sin(h2), cy + rho * math.cos(h2), h2])


@dataclass(frozen=True, eq=False)
class Segment:
    """One arc ("L" CCW / "R" CW, radius ``rho``) or straight ("S") piece of a path.

    ``start`` is the pose (x, y, heading_rad) where it begins; ``length_m`` >= 0.
    """

    kind: str
    start: np.ndarray
    length_m: float
    rho: float

    def __post_init__(self) -> None:
        if self.kind not in ("L", "S", "R"):
            raise ValueError(f"segment kind must be 'L', 'S' or 'R', got {self.kind!r}")
        object.__setattr__(self, "start", _frozen(self.start))
        object.__setattr__(self, "length_m", float(self.length_m))
        object.__setattr__(self, "rho", float(self.rho))

    @property
    def end(self) -> np.ndarray:
        """Pose (x, y, heading_rad) at the end; heading not wrapped."""
        return _frozen(_advance(self.start, self.kind, self.length_m, self.rho))

    @property
    def centre(self) -> np.ndarray | None:
        """Centre (x, y) of the turning circle, None for a straight."""
        x, y, h = self.start
        if self.kind == "L":
            return _frozen((x - self.rho * math.sin(h), y + self.rho * math.cos(h)))
        if self.kind == "R":
            return _frozen((x + self.rho * math.sin(h), y - self.rho * math.cos(h)))
        return None

    @property
    def turn_angle_rad(self) -> float:
        """Signed heading change: + CCW (left), - CW (right), 0 for a straight."""
        if self.kind == "S":
            return 0.0
        theta = self.length_m / self.rho
        return theta if self.kind == "L" else -theta

    def pose_at(self, s: float) -> np.ndarray:
        """Pose at arc length ``s`` (clamped to [0, length_m]) from the start."""
        return _advance(self.start, self.kind, min(max(float(s), 0.0), self.length_m), self.rho)


@dataclass(frozen=True, eq=False)
class DubinsPath:
    """A Dubins path: three segments of kinds ``word`` with ``segment_lengths`` (metres).

    ``q0``/``q1`` are the end poses (x, y, heading_rad) as given; ``rho`` the turn
    radius (metres). Segments may have zero length (e.g. a pure straight is "LSL"
    with two zero arcs; identical poses give three zero segments).
    """

    q0: np.ndarray
    q1: np.ndarray
    rho: float
    word: str
    segment_lengths: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "q0", _frozen(self.q0))
        object.__setattr__(self, "q1", _frozen(self.q1))
        object.__setattr__(self, "rho", float(self.rho))
        object.__setattr__(self, "segment_lengths", _frozen(self.segment_lengths))
        if self.word not in _WORDS:
            raise ValueError(f"bad Dubins word {self.word!r}")

    @property
    def length(self) -> float:
        """Total length in metres."""
        return float(math.fsum(self.segment_lengths))

    @property
    def segments(self) -> tuple[Segment, ...]:
        """The three segments, each starting where the previous one ends."""
        segs = []
        pose = self.q0
        for kind, length in zip(self.word, self.segment_lengths):
            seg = Segment(kind, pose, float(length), self.rho)
            segs.append(seg)
            pose = _advance(pose, kind, float(length), self.rho)
        return tuple(segs)

    def pose_at(self, s: float) -> np.ndarray:
        """Pose (x, y, heading_rad) at arc length ``s`` metres (clamped to [0, length]).

        Headings are continuous along the path (not wrapped); ``s >= length``
        returns ``q1`` exactly.
        """
        s = float(s)
        if s >= self.length:
            return np.array(self.q1)
        if s <= 0.0:
            return np.array(self.q0)
        pose = self.q0
        for kind, length in zip(self.word, self.segment_lengths):
            length = float(length)
            if s <= length:
                return _advance(pose, kind, s, self.rho)
            pose = _advance(pose, kind, length, self.rho)
            s -= length
        return np.array(self.q1)  # pragma: no cover - rounding at the very end

    def sample(self, step_m: float) -> np.ndarray:
        """Poses (m, 3) spaced evenly by at most ``step_m`` metres along the path.

        The first row is ``q0`` and the last ``q1``, exactly as given (m >= 2;
        m == 1 only when the path has zero length). Headings in between are
        continuous from ``q0``'s; ``q1``'s heading may differ from the continued
        one by a multiple of 2 pi.
        """
        step_m = float(step_m)
        if not (math.isfinite(step_m) and step_m > 0):
            raise ValueError(f"sample step must be a finite number > 0, got {step_m}")
        total = self.length
        if total <= 0.0:
            return np.array([self.q0])
        m = max(int(math.ceil(total / step_m - 1e-12)), 1) + 1
        s = np.linspace(0.0, total, m)
        out = np.empty((m, 3))
        out[0] = self.q0
        out[-1] = self.q1
        # walk the segments once, vectorised per segment
        offset = 0.0
        pose = np.array(self.q0)
        for kind, length in zip(self.word, self.segment_lengths):
            length = float(length)
            sel = np.flatnonzero((s > offset) & (s <= offset + length))
            sel = sel[(sel > 0) & (sel < m - 1)]
            if sel.size:
                out[sel] = _advance_many(pose, kind, s[sel] - offset, self.rho)
            pose = _advance(pose, kind, length, self.rho)
            offset += length
        return out


def _advance_many(start, kind: str, ds: np.ndarray, rho: float) -> np.ndarray:
    x, y, h = float(start[0]), float(start[1]), float(start[2])
    out = np.empty((ds.size, 3))
    if kind == "S":
        out[:, 0] = x + ds * math.cos(h)
        out[:, 1] = y + ds * math.sin(h)
        out[:, 2] = h
        return out
    if kind == "L":
        cx, cy = x - rho * math.sin(h), y + rho * math.cos(h)
        h2 = h + ds / rho
        out[:, 0] = cx + rho * np.sin(h2)
        out[:, 1] = cy - rho * np.cos(h2)
    else:
        cx, cy = x + rho * math.sin(h), y - rho * math.cos(h)
        h2 = h - ds / rho
        out[:, 0] = cx - rho * np.sin(h2)
        out[:, 1] = cy + rho * np.cos(h2)
    out[:, 2] = h2
    return out
