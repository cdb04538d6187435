"""The suspension angle sensor frame (config/can/angle_sensor.dbc).

One 11-bit standard frame, id configurable (``angle_sensor_id``), 4 data bytes, little-endian:
int16 rocker angle (absolute, the body pitch) and int16 bogie angle (relative to the rocker), both in
1e-4 rad (range +-3.2767 rad).
"""

from __future__ import annotations

import math
import struct

from ..params_schema import ANGLE_SENSOR_MAX_ID
from .can_frames import FrameError, check_length

SCALE_RAD = 1e-4
MAX_ID = ANGLE_SENSOR_MAX_ID
_ANGLES = struct.Struct("<hh")


def encode_angles(rocker_rad: float, bogie_rad: float) -> bytes:
    raw = []
    for name, value in (("rocker", rocker_rad), ("bogie", bogie_rad)):
        scaled = round(value / SCALE_RAD) if math.isfinite(value) else None
        if scaled is None or not -32768 <= scaled <= 32767:
            raise FrameError(f"angle sensor {name} angle = {value} rad is outside +-3.2767 rad")
        raw.append(scaled)
    return _ANGLES.pack(raw[0], raw[1])


def decode_angles(data: bytes) -> tuple[float, float]:
    """(rocker_rad, bogie_rad)."""
    check_length("angle sensor", data, 4)
    rocker, bogie = _ANGLES.unpack_from(data)
    return rocker * SCALE_RAD, bogie * SCALE_RAD
