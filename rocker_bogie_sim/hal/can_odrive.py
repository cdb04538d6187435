"""ODrive CAN Simple frames, firmware 0.6.x, as in config/can/odrive.dbc.

11-bit ids: ``arbitration_id = node_id << 5 | cmd_id`` (node 0 ... 63); payloads little-endian.
Torques in these frames are at the motor shaft (N m; the ODrive's torque_constant is the motor's k_t);
positions and velocities are of the motor (the encoder is on the motor shaft), in turns.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from .can_frames import FrameError, check_length

HEARTBEAT = 0x001
ESTOP = 0x002
GET_ERROR = 0x003
SET_AXIS_STATE = 0x007
GET_ENCODER_ESTIMATES = 0x009
SET_CONTROLLER_MODE = 0x00B
SET_INPUT_POS = 0x00C
SET_INPUT_VEL = 0x00D
SET_INPUT_TORQUE = 0x00E
GET_IQ = 0x014
GET_BUS_VOLTAGE_CURRENT = 0x017
CLEAR_ERRORS = 0x018
GET_TORQUES = 0x01C
COMMANDS = (ESTOP, SET_AXIS_STATE, SET_CONTROLLER_MODE, SET_INPUT_POS, SET_INPUT_VEL, SET_INPUT_TORQUE, CLEAR_ERRORS)
FEEDBACK = (HEARTBEAT, GET_ERROR, GET_ENCODER_ESTIMATES, GET_IQ, GET_BUS_VOLTAGE_CURRENT, GET_TORQUES)
MAX_NODE_ID = 63

AXIS_STATE_IDLE = 1
AXIS_STATE_CLOSED_LOOP_CONTROL = 8
CONTROL_MODE_TORQUE = 1
CONTROL_MODE_VELOCITY = 2
CONTROL_MODE_POSITION = 3
INPUT_MODE_PASSTHROUGH = 1

# ODriveError bits (firmware 0.6), for messages.
ERRORS = {
    0x1: "INITIALIZING", 0x2: "SYSTEM_LEVEL", 0x4: "TIMING_ERROR", 0x8: "MISSING_ESTIMATE", 0x10: "BAD_CONFIG",
    0x20: "DRV_FAULT", 0x40: "MISSING_INPUT", 0x100: "DC_BUS_OVER_VOLTAGE", 0x200: "DC_BUS_UNDER_VOLTAGE",
    0x400: "DC_BUS_OVER_CURRENT", 0x800: "DC_BUS_OVER_REGEN_CURRENT", 0x1000: "CURRENT_LIMIT_VIOLATION",
    0x2000: "MOTOR_OVER_TEMP", 0x4000: "INVERTER_OVER_TEMP", 0x8000: "VELOCITY_LIMIT_VIOLATION",
    0x10000: "POSITION_LIMIT_VIOLATION", 0x1000000: "WATCHDOG_TIMER_EXPIRED", 0x2000000: "ESTOP_REQUESTED",
    0x4000000: "SPINOUT_DETECTED", 0x8000000: "BRAKE_RESISTOR_DISARMED", 0x10000000: "THERMISTOR_DISCONNECTED",
    0x40000000: "CALIBRATION_ERROR",
}
ERROR_DRV_FAULT = 0x20
ERROR_DC_BUS_UNDER_VOLTAGE = 0x200
ERROR_ESTOP_REQUESTED = 0x2000000

_FF = struct.Struct("<ff")
_F = struct.Struct("<f")
_U32 = struct.Struct("<I")
_UU = struct.Struct("<II")
_HEARTBEAT = struct.Struct("<IBBBx")
_POS = struct.Struct("<fhh")
FF_SCALE = 1000.0  # Set_Input_Pos: Vel_FF in 0.001 rev/s, Torque_FF in 0.001 N m (int16)


def arbitration_id(node_id: int, cmd_id: int) -> int:
    return ((node_id & 0x3F) << 5) | (cmd_id & 0x1F)


def split_id(arbitration_id: int) -> tuple[int, int]:
    """(node_id, cmd_id) of an 11-bit ODrive id."""
    return (arbitration_id >> 5) & 0x3F, arbitration_id & 0x1F


def error_names(bits: int) -> str:
    names = [name for bit, name in ERRORS.items() if bits & bit]
    unknown = bits & ~sum(ERRORS)
    if unknown:
        names.append(f"0x{unknown:x}")
    return "|".join(names) if names else "none"


def _finite_f32(name: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v) or abs(v) > 3.4e38:
            raise FrameError(f"{name} = {v} is not a finite float32")


def _pair(name: str, data: bytes) -> tuple[float, float]:
    check_length(name, data, 8)
    a, b = _FF.unpack_from(data)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise FrameError(f"{name}: value is not finite ({a}, {b})")
    return float(a), float(b)


def encode_pair(name: str, a: float, b: float) -> bytes:
    _finite_f32(name, a, b)
    return _FF.pack(a, b)


@dataclass(frozen=True)
class Heartbeat:
    axis_error: int
    axis_state: int
    procedure_result: int = 0
    trajectory_done: bool = False


def encode_heartbeat(h: Heartbeat) -> bytes:
    return _HEARTBEAT.pack(h.axis_error & 0xFFFFFFFF, h.axis_state & 0xFF, h.procedure_result & 0xFF,
                           1 if h.trajectory_done else 0)


def decode_heartbeat(data: bytes) -> Heartbeat:
    check_length("Heartbeat", data, 7)
    err, state, result, done = struct.unpack_from("<IBBB", data)
    return Heartbeat(int(err), int(state), int(result), bool(done & 1))


def encode_set_axis_state(state: int) -> bytes:
    return _U32.pack(state)


def decode_set_axis_state(data: bytes) -> int:
    check_length("Set_Axis_State", data, 4)
    return int(_U32.unpack_from(data)[0])


def encode_set_controller_mode(control_mode: int, input_mode: int) -> bytes:
    return _UU.pack(control_mode, input_mode)


def decode_set_controller_mode(data: bytes) -> tuple[int, int]:
    check_length("Set_Controller_Mode", data, 8)
    a, b = _UU.unpack_from(data)
    return int(a), int(b)


def encode_set_input_pos(pos_rev: float, vel_ff_rev_s: float = 0.0, torque_ff_nm: float = 0.0) -> bytes:
    """Set_Input_Pos: f32 position (motor turns), int16 velocity feed-forward x 1000 (rev/s), int16 torque
    feed-forward x 1000 (N m)."""
    _finite_f32("Set_Input_Pos", pos_rev, vel_ff_rev_s, torque_ff_nm)
    vel, torque = round(vel_ff_rev_s * FF_SCALE), round(torque_ff_nm * FF_SCALE)
    if not (-32768 <= vel <= 32767 and -32768 <= torque <= 32767):
        raise FrameError(f"Set_Input_Pos feed-forward ({vel_ff_rev_s}, {torque_ff_nm}) does not fit int16 x 0.001")
    return _POS.pack(pos_rev, vel, torque)


def decode_set_input_pos(data: bytes) -> tuple[float, float, float]:
    """(position [rev], velocity feed-forward [rev/s], torque feed-forward [N m])."""
    check_length("Set_Input_Pos", data, 8)
    pos, vel, torque = _POS.unpack_from(data)
    if not math.isfinite(pos):
        raise FrameError(f"Set_Input_Pos: position is not finite ({pos})")
    return float(pos), vel / FF_SCALE, torque / FF_SCALE


def encode_set_input_torque(torque_nm: float) -> bytes:
    _finite_f32("Set_Input_Torque torque", torque_nm)
    return _F.pack(torque_nm)


def decode_set_input_torque(data: bytes) -> float:
    check_length("Set_Input_Torque", data, 4)
    (value,) = _F.unpack_from(data)
    if not math.isfinite(value):
        raise FrameError(f"Set_Input_Torque: torque is not finite ({value})")
    return float(value)


def encode_clear_errors(identify: int = 0) -> bytes:
    return bytes([identify & 0xFF])


def encode_get_error(active_errors: int, disarm_reason: int) -> bytes:
    return _UU.pack(active_errors & 0xFFFFFFFF, disarm_reason & 0xFFFFFFFF)


def decode_get_error(data: bytes) -> tuple[int, int]:
    check_length("Get_Error", data, 8)
    a, b = _UU.unpack_from(data)
    return int(a), int(b)


@dataclass(frozen=True)
class PairFrame:
    """A frame of two little-endian float32 signals, both finite (``name`` and ``signals`` as in odrive.dbc)."""

    name: str
    signals: tuple[str, str]

    def encode(self, a: float, b: float) -> bytes:
        return encode_pair(self.name, a, b)

    def decode(self, data: bytes) -> tuple[float, float]:
        return _pair(self.name, data)


VEL_FRAME = PairFrame("Set_Input_Vel", ("Input_Vel", "Input_Torque_FF"))  # motor rev/s, N m
ENCODER_FRAME = PairFrame("Get_Encoder_Estimates", ("Pos_Estimate", "Vel_Estimate"))  # motor rev, rev/s
IQ_FRAME = PairFrame("Get_Iq", ("Iq_Setpoint", "Iq_Measured"))  # A
BUS_FRAME = PairFrame("Get_Bus_Voltage_Current", ("Bus_Voltage", "Bus_Current"))  # V, A
TORQUES_FRAME = PairFrame("Get_Torques", ("Torque_Target", "Torque_Estimate"))  # N m
encode_set_input_vel, decode_set_input_vel = VEL_FRAME.encode, VEL_FRAME.decode
encode_encoder_estimates, decode_encoder_estimates = ENCODER_FRAME.encode, ENCODER_FRAME.decode
encode_iq, decode_iq = IQ_FRAME.encode, IQ_FRAME.decode
encode_bus_voltage_current, decode_bus_voltage_current = BUS_FRAME.encode, BUS_FRAME.decode
encode_torques, decode_torques = TORQUES_FRAME.encode, TORQUES_FRAME.decode
