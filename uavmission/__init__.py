"""uavmission: geodetic targets to missions a fixed-wing UAV can fly.

Pipeline (one module or sub-package per stage, imports flowing one way)::

    Targets --geo.LocalFrame--> points (n, 2) m --plan.plan_tour--> Tour
      --sample.sample_tour--> Waypoints --mission.build--> Mission
      --formats.* / link.*--> files / vehicle;  validate reads any Mission.

Planar conventions everywhere: metres, x east, y north, headings in radians
counter-clockwise from east. Compass degrees appear only at the CLI and in files.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (  # noqa: E402
    InputError, LinkError, MissionTooLargeError, PlanningError, UavMissionError, VerifyError,
)

__all__ = [
    "__version__", "UavMissionError", "InputError", "PlanningError", "MissionTooLargeError",
    "LinkError", "VerifyError",
]

from .dubins import DubinsPath, shortest_length, shortest_path  # noqa: E402
from .geo import LocalFrame  # noqa: E402
from .plan import Tour, plan_tour  # noqa: E402

__all__ += ["LocalFrame", "DubinsPath", "shortest_length", "shortest_path", "Tour", "plan_tour"]
