"""Targets and planned paths for scoring, from the files users have.

* targets: any targets file ``uavmission.formats.read_targets`` reads (CSV,
  GeoJSON, KML, .plan, .waypoints), a scenario (.toml), or a recorded flight's
  ``NAME.mission.json`` (its T1..Tn items);
* planned path: a ``NAME.mission.json`` (``plan.dense``), a GeoJSON with the
  path as a LineString (what ``uavmission plan --geojson`` writes), or a
  mission file (.plan / .waypoints): the polyline through its positioned
  navigation items.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..targets import Targets
from .score import NAV_POSITION_COMMANDS, PlannedPath, planned_path_from_geojson, planned_path_from_mission_json


def _json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read: {exc}") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: line {exc.lineno}: not valid JSON ({exc.msg})") from None


def _is_mission_json(data) -> bool:
    return isinstance(data, dict) and "items" in data and isinstance(data.get("plan"), dict)


def load_targets(path: str | Path) -> Targets:
    """Targets from a targets file, a scenario (.toml) or a recorded flight's mission.json."""
    p = Path(path)
    if p.suffix.lower() == ".toml":
        from .scenario import load_scenario
        return load_scenario(p).targets
    if p.suffix.lower() == ".json":
        data = _json(p)
        if _is_mission_json(data):
            _plan, (lat, lon, names) = planned_path_from_mission_json(data, str(p))
            return Targets.from_lists(lat, lon, names=names, source=str(p),
                                      locations=tuple(f"item role {n}" for n in names))
    from ..formats import read_targets
    return read_targets(p)


def mission_polyline(mission, source: str) -> PlannedPath:
    """The path a mission draws: its positioned navigation items in order.

    For ArduPilot item 0 (home) is left out, and so are items at 0, 0 (a
    take-off with no position)."""
    items = [it for it in mission.items
             if it.command in NAV_POSITION_COMMANDS and (it.x or it.y)
             and not (mission.firmware == "ardupilot" and it.seq == 0)]
    if len(items) < 2:
        raise InputError(f"{source}: fewer than 2 positioned waypoints; no planned path to compare with")
    return PlannedPath(np.array([it.lat_deg for it in items]), np.array([it.lon_deg for it in items]), source)


def load_planned_path(path: str | Path) -> PlannedPath:
    """A planned path from a mission.json, a GeoJSON or a mission file."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext in (".json", ".geojson"):
        data = _json(p)
        if _is_mission_json(data):
            return planned_path_from_mission_json(data, str(p))[0]
        return planned_path_from_geojson(data, str(p))
    from ..formats import read_mission
    return mission_polyline(read_mission(p), str(p))


__all__ = ["load_targets", "load_planned_path", "mission_polyline"]
