"""Targets: the geodetic points a mission must pass, in the order given."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Targets:
    """Survey targets in visiting order.

    ``lat_deg``/``lon_deg`` in WGS84 degrees; ``alt_m`` per target (NaN where
    the input gave none: the mission altitude applies); ``names`` may be empty
    strings; ``source`` names the file and ``locations`` where each target came
    from ("line 4", "feature 2") so errors and reports can point at it.
    """

    lat_deg: np.ndarray
    lon_deg: np.ndarray
    alt_m: np.ndarray
    names: tuple[str, ...] = ()
    source: str = "<targets>"
    locations: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        n = len(self.lat_deg)
        for name in ("lon_deg", "alt_m"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"Targets.{name} has {len(getattr(self, name))} entries, expected {n}")
        if not self.names:
            object.__setattr__(self, "names", tuple(f"T{i + 1}" for i in range(n)))
        if not self.locations:
            object.__setattr__(self, "locations", tuple(f"target {i + 1}" for i in range(n)))

    def __len__(self) -> int:
        return len(self.lat_deg)

    @classmethod
    def from_lists(cls, lat, lon, alt=None, names=(), source="<targets>", locations=()) -> "Targets":
        lat = np.asarray(lat, dtype=float)
        lon = np.asarray(lon, dtype=float)
        alt = np.full(lat.shape, np.nan) if alt is None else np.asarray(alt, dtype=float)
        return cls(lat, lon, alt, tuple(names), source, tuple(locations))
