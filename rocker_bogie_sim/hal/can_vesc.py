"""VESC CAN frames (vedderb/bldc comm_can.c), as in config/can/vesc.dbc.

29-bit extended ids: ``arbitration_id = controller_id | (packet_id << 8)``; payloads big-endian.
Functions return or take the data bytes only; the DBC file is the reference the tests hold them to.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from .can_frames import FrameError, check_length

SET_DUTY = 0
SET_CURRENT = 1
SET_CURRENT_BRAKE = 2
SET_RPM = 3
SET_POS = 4
STATUS = 9
STATUS_2 = 14
STATUS_3 = 15
STATUS_4 = 16
STATUS_5 = 27
STATUS_6 = 28
COMMANDS = (SET_DUTY, SET_CURRENT, SET_CURRENT_BRAKE, SET_RPM, SET_POS)
FEEDBACK = (STATUS, STATUS_4, STATUS_5)
KNOWN_FEEDBACK = (STATUS, STATUS_2, STATUS_3, STATUS_4, STATUS_5, STATUS_6)
TACHO_COUNTS_PER_EREV = 6  # the firmware counts 6 commutation steps per electrical revolution
MAX_CONTROLLER_ID = 253  # 254 and 255 are broadcast ids in the firmware

_I32 = struct.Struct(">i")
_STATUS = struct.Struct(">ihh")
_STATUS_4 = struct.Struct(">hhhh")
_STATUS_5 = struct.Struct(">ihh")


def arbitration_id(controller_id: int, packet_id: int) -> int:
    return (controller_id & 0xFF) | ((packet_id & 0xFFFFFF) << 8)


def split_id(arbitration_id: int) -> tuple[int, int]:
    """(controller_id, packet_id) of a 29-bit VESC id."""
    return arbitration_id & 0xFF, (arbitration_id >> 8) & 0x1FFFFF


def _i16(name: str, value: float) -> int:
    scaled = round(value)
    if not -32768 <= scaled <= 32767:
        raise FrameError(f"{name} = {value} does not fit the frame")
    return scaled


def _scaled_i32(value: float, scale: float, limit: float, problem: str) -> bytes:
    """int32 ``value x scale``; a value not finite or beyond +-``limit`` raises FrameError(``problem``, the
    value in its ``{}``)."""
    if not math.isfinite(value) or abs(value) > limit:
        raise FrameError(problem.format(value))
    return _I32.pack(round(value * scale))


def _unscaled_i32(packet: str, data: bytes, scale: float) -> float:
    """The int32 of a 4-byte ``packet`` over ``scale``."""
    check_length(packet, data, 4)
    return float(_I32.unpack_from(data)[0]) / scale


def encode_set_duty(duty: float) -> bytes:
    """SET_DUTY: int32 duty x 100000, duty in [-1, 1]."""
    return _scaled_i32(duty, 100000.0, 1.0, "SET_DUTY duty = {} is outside [-1, 1]")


def decode_set_duty(data: bytes) -> float:
    return _unscaled_i32("SET_DUTY", data, 100000.0)


def encode_set_pos(pos_deg: float) -> bytes:
    """SET_POS: int32 degrees x 1000000, the position PID's target angle of its encoder (0 ... 360)."""
    return _scaled_i32(pos_deg, 1e6, 2147.0, "SET_POS position = {} deg does not fit the frame")


def decode_set_pos(data: bytes) -> float:
    return _unscaled_i32("SET_POS", data, 1e6)


def angle_to_pid_pos_deg(angle_rad: float) -> float:
    """A steering angle (rad, -pi ... pi) as the VESC position PID's angle: degrees in [0, 360)."""
    return math.degrees(angle_rad) % 360.0


def pid_pos_deg_to_angle(pos_deg: float) -> float:
    """The VESC position PID's angle (degrees, 0 ... 360) as a steering angle in (-pi, pi] (rad)."""
    wrapped = pos_deg % 360.0
    return math.radians(wrapped - 360.0 if wrapped > 180.0 else wrapped)


def encode_set_current(current_a: float) -> bytes:
    return _I32.pack(round(current_a * 1000.0))


def decode_set_current(data: bytes) -> float:
    return _unscaled_i32("SET_CURRENT", data, 1000.0)


@dataclass(frozen=True)
class Status:
    erpm: float
    current_a: float
    duty: float


@dataclass(frozen=True)
class Status4:
    temp_fet_c: float
    temp_motor_c: float
    current_in_a: float
    pid_pos_deg: float


@dataclass(frozen=True)
class Status5:
    tachometer: int
    v_in_v: float


def encode_status(s: Status) -> bytes:
    erpm = round(s.erpm)
    if not -2**31 <= erpm < 2**31:
        raise FrameError(f"STATUS erpm = {s.erpm} does not fit the frame")
    return _STATUS.pack(erpm, _i16("STATUS current", s.current_a * 10.0), _i16("STATUS duty", s.duty * 1000.0))


def decode_status(data: bytes) -> Status:
    check_length("STATUS", data, 8)
    erpm, cur, duty = _STATUS.unpack_from(data)
    return Status(float(erpm), cur / 10.0, duty / 1000.0)


def encode_status_4(s: Status4) -> bytes:
    return _STATUS_4.pack(_i16("STATUS_4 temp_fet", s.temp_fet_c * 10.0),
                          _i16("STATUS_4 temp_motor", s.temp_motor_c * 10.0),
                          _i16("STATUS_4 current_in", s.current_in_a * 10.0),
                          _i16("STATUS_4 pid_pos", s.pid_pos_deg * 50.0))


def decode_status_4(data: bytes) -> Status4:
    check_length("STATUS_4", data, 8)
    fet, motor, cin, pid = _STATUS_4.unpack_from(data)
    return Status4(fet / 10.0, motor / 10.0, cin / 10.0, pid / 50.0)


def encode_status_5(s: Status5) -> bytes:
    tach = int(s.tachometer)
    if not -2**31 <= tach < 2**31:
        raise FrameError(f"STATUS_5 tachometer = {tach} does not fit the frame")
    return _STATUS_5.pack(tach, _i16("STATUS_5 v_in", s.v_in_v * 10.0), 0)


def decode_status_5(data: bytes) -> Status5:
    check_length("STATUS_5", data, 6)
    tach, v_in = struct.unpack_from(">ih", data)
    return Status5(int(tach), v_in / 10.0)


def erpm_to_wheel_rad_s(erpm: float, pole_pairs: int, gear_ratio: float) -> float:
    """Wheel speed from electrical RPM: ERPM 2 pi / 60 / (pole pairs x gear ratio)."""
    return erpm * 2.0 * math.pi / 60.0 / (pole_pairs * gear_ratio)


def wheel_rad_s_to_erpm(wheel_rad_s: float, pole_pairs: int, gear_ratio: float) -> float:
    return wheel_rad_s * pole_pairs * gear_ratio * 60.0 / (2.0 * math.pi)


def tacho_to_wheel_rad(tachometer: int, pole_pairs: int, gear_ratio: float) -> float:
    """Wheel angle from the tachometer (6 counts per electrical revolution)."""
    return tachometer * 2.0 * math.pi / (TACHO_COUNTS_PER_EREV * pole_pairs * gear_ratio)


def wheel_rad_to_tacho(wheel_rad: float, pole_pairs: int, gear_ratio: float) -> int:
    return math.floor(wheel_rad * TACHO_COUNTS_PER_EREV * pole_pairs * gear_ratio / (2.0 * math.pi))
