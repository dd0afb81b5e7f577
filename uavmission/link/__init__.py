"""The vehicle link: the MAVLink mission micro-service over pymavlink, and MAVSDK helpers.

* :mod:`.connection` -- ``Link``: URL parsing, heartbeats, MAVLink 2 signing, tlog recording
* :mod:`.protocol` -- ``MissionClient``: upload / download / clear with retries and settling
* :mod:`.compare` -- item-by-item comparison with the autopilot's documented rewriting
* :mod:`.relay` -- ``LossyRelay``: a seeded lossy UDP relay for tests and benchmarks
* :mod:`.vehicle_sim` -- ``MavsdkVehicle``: MAVSDK 4.x as an in-process autopilot
* :mod:`.mavsdk_upload` -- the MAVSDK ``MissionRaw`` upload script
"""
