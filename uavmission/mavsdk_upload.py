"""``python -m uavmission.mavsdk_upload FILE --connect URL``: see :mod:`uavmission.link.mavsdk_upload`."""

from __future__ import annotations

import sys

from .link.mavsdk_upload import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
