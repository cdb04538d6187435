"""An emulated ODrive axis (CAN Simple, firmware 0.6): a torque or velocity loop turned into a motor voltage.

Commands: Set_Axis_State, Set_Controller_Mode, Set_Input_Torque, Set_Input_Vel, Clear_Errors,
Estop. In CLOSED_LOOP_CONTROL the axis makes a motor torque: the torque command (torque control),
or ``vel_gain (2 pi vel - w_motor) + torque_ff`` (velocity control, P only, with the ODrive
configured as ``hal/odrive.py`` says: vel_gain = k_t k_e / R per rad/s). That torque is turned back
into the motor voltage that gives its current through the plant's motor law: ``i = torque / k_t``,
``V = R i + k_e w_motor`` (clamped to the bus voltage), recomputed every 1 ms (VOLTAGE_HOLD_S)
from the plant's wheel speed. Otherwise the motor is open (zero current: ``V = k_e w_motor``).
Feedback: Heartbeat (at the heartbeat rate), Get_Encoder_Estimates, Get_Iq, Get_Bus_Voltage_Current;
a remote (RTR) frame asks for one of them now.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, ClassVar

from ...physics import motor
from .. import can_odrive
from .base import EmulatedController, PlantWheel

if TYPE_CHECKING:
    from ...physics.params import RoverParams


class OdriveController(EmulatedController):
    PROTOCOL: ClassVar[str] = "odrive"
    MAX_ID: ClassVar[int] = can_odrive.MAX_NODE_ID
    IS_EXTENDED_ID: ClassVar[bool] = False
    COMMANDS: ClassVar[tuple[int, ...]] = can_odrive.COMMANDS
    CYCLIC: ClassVar[tuple[str, ...]] = ("heartbeat", "encoder", "iq", "bus")
    LIVENESS: ClassVar[str] = "heartbeat"
    AT_HEARTBEAT_RATE: ClassVar[tuple[str, ...]] = ("heartbeat",)
    REMOTE: ClassVar[dict[int, str]] = {can_odrive.HEARTBEAT: "heartbeat", can_odrive.GET_ENCODER_ESTIMATES: "encoder",
                                        can_odrive.GET_IQ: "iq", can_odrive.GET_BUS_VOLTAGE_CURRENT: "bus"}
    VOLTAGE_HOLD_S: ClassVar[float | None] = 0.001  # the torque loop: 1 ms zero-order hold

    def __init__(self, cid: int, wheel: int, drives_plant: bool, params: RoverParams) -> None:
        super().__init__(cid, wheel, drives_plant, params)
        self.torque_nm = 0.0  # Set_Input_Torque (N m at the motor)
        self.vel_setpoint_rev_s = 0.0  # Set_Input_Vel (motor turns/s) and its torque feed-forward (N m)
        self.torque_ff_nm = 0.0
        self.axis_state = can_odrive.AXIS_STATE_IDLE
        self.axis_error = 0
        self.control_mode = 3  # firmware default: position control
        self.injected_error = 0

    # ----------------------------------------------------------------- commands
    @classmethod
    def id_of(cls, arbitration_id: int, is_extended_id: bool) -> tuple[int, int] | None:
        return None if is_extended_id else can_odrive.split_id(arbitration_id)

    def on_command(self, cmd: int, data: bytes, t_s: float) -> bool:
        if cmd == can_odrive.SET_INPUT_TORQUE:
            self.torque_nm = can_odrive.decode_set_input_torque(data)
        elif cmd == can_odrive.SET_AXIS_STATE:
            state = can_odrive.decode_set_axis_state(data)
            if state == can_odrive.AXIS_STATE_CLOSED_LOOP_CONTROL and self.axis_error == 0:
                self.axis_state = state
            elif state == can_odrive.AXIS_STATE_IDLE:
                self.axis_state = state
        elif cmd == can_odrive.SET_CONTROLLER_MODE:
            self.control_mode, _ = can_odrive.decode_set_controller_mode(data)
        elif cmd == can_odrive.CLEAR_ERRORS:
            self.axis_error = self.injected_error
        elif cmd == can_odrive.ESTOP:
            self._error(can_odrive.ERROR_ESTOP_REQUESTED, t_s)
        elif cmd == can_odrive.SET_INPUT_VEL:
            self.vel_setpoint_rev_s, self.torque_ff_nm = can_odrive.decode_set_input_vel(data)
        return self._output_zero()

    def inject_error(self, bits: int | None, t_s: float) -> None:
        """The axis error ``bits`` (default DRV_FAULT; Clear_Errors leaves it until ``clear_error``); it disarms."""
        self.injected_error = can_odrive.ERROR_DRV_FAULT if bits is None else bits
        self._error(self.injected_error, t_s)

    def clear_error(self) -> None:
        self.injected_error = 0

    def _error(self, bits: int, t_s: float) -> None:
        self.axis_error |= bits
        self.axis_state = can_odrive.AXIS_STATE_IDLE
        if self.zero_since_s is None:
            self.zero_since_s = t_s

    def armed(self) -> bool:
        return self.axis_state == can_odrive.AXIS_STATE_CLOSED_LOOP_CONTROL \
            and self.control_mode in (can_odrive.CONTROL_MODE_TORQUE, can_odrive.CONTROL_MODE_VELOCITY)

    def _output_zero(self) -> bool:
        """The commanded output is zero: disarmed, or a zero torque / zero velocity input."""
        if not self.armed():
            return True
        if self.control_mode == can_odrive.CONTROL_MODE_TORQUE:
            return self.torque_nm == 0.0
        return self.vel_setpoint_rev_s == 0.0 and self.torque_ff_nm == 0.0

    # ----------------------------------------------------------------- motor and feedback
    def motor_torque_nm(self, w_motor_rad_s: float) -> float:
        """The motor torque an armed axis makes (N m at the motor shaft)."""
        if self.control_mode == can_odrive.CONTROL_MODE_TORQUE:
            return self.torque_nm
        vel_gain = motor.damping_nm_s_per_rad(self.params.motor)  # N m per rad/s
        return vel_gain * (2.0 * math.pi * self.vel_setpoint_rev_s - w_motor_rad_s) + self.torque_ff_nm

    def motor_voltage(self, wheel_rad_s: float, v_bus: float) -> float:
        m = self.params.motor
        w_motor = m.gear_ratio * wheel_rad_s
        if not self.armed():
            v = motor.voltage_v(0.0, w_motor, m)  # open windings: no current
        else:
            v = motor.voltage_v(self.motor_torque_nm(w_motor) / m.torque_constant_nm_per_a, w_motor, m)
        return max(-v_bus, min(v_bus, v))

    def feedback(self, kind: str, w: PlantWheel, v_bus: float) -> tuple[int, bytes]:
        m = self.params.motor
        if kind == "heartbeat":
            return can_odrive.HEARTBEAT, can_odrive.encode_heartbeat(
                can_odrive.Heartbeat(self.axis_error, self.axis_state, 0, False))
        if kind == "encoder":
            turns = w.position_rad * m.gear_ratio / (2.0 * math.pi)
            return can_odrive.GET_ENCODER_ESTIMATES, can_odrive.encode_encoder_estimates(
                turns, w.velocity_rad_s * m.gear_ratio / (2.0 * math.pi))
        if kind == "iq":
            w_motor = m.gear_ratio * w.velocity_rad_s
            setpoint = self.motor_torque_nm(w_motor) / m.torque_constant_nm_per_a if self.armed() else 0.0
            return can_odrive.GET_IQ, can_odrive.encode_iq(setpoint, w.current_a)
        if kind != "bus":
            raise KeyError(f"ODrive feedback '{kind}' is not emulated")
        return can_odrive.GET_BUS_VOLTAGE_CURRENT, can_odrive.encode_bus_voltage_current(
            v_bus, w.voltage_v * w.current_a / v_bus if v_bus > 0.0 else 0.0)

    def arbitration_id(self, kind_id: int) -> int:
        return can_odrive.arbitration_id(self.cid, kind_id)

    def status(self, wheel_rad_s: float) -> dict[str, Any]:
        torque = self.motor_torque_nm(self.params.motor.gear_ratio * wheel_rad_s) if self.armed() else 0.0
        return {**super().status(wheel_rad_s), "torque_nm": torque, "vel_setpoint_rev_s": self.vel_setpoint_rev_s,
                "axis_state": self.axis_state, "axis_error": self.axis_error}


class OdriveSteerController(OdriveController):
    """An ODrive steering axis of the spatial rover in position control: Set_Input_Pos (motor turns)
    sets the servo's target, ``turns x 2 pi / gear_ratio`` rad at the steering axis; the plant's
    servo model (rate and torque limits) drives the angle there. The encoder estimates report the
    steering motor (angle x gear_ratio / 2 pi turns). Disarmed (IDLE, an error, another control
    mode), the axis is off: the servo is limp (no holding torque) and the wheel turns freely about its
    steering axis."""

    STEER: ClassVar[bool] = True

    def __init__(self, cid: int, wheel: int, drives_plant: bool, params: RoverParams, gear_ratio: float) -> None:
        super().__init__(cid, wheel, drives_plant, params)
        self.gear_ratio = gear_ratio
        self.pos_setpoint_rev = 0.0
        self.positions_rx = 0

    def on_command(self, cmd: int, data: bytes, t_s: float) -> bool:
        if cmd == can_odrive.SET_INPUT_POS:
            self.pos_setpoint_rev, _, _ = can_odrive.decode_set_input_pos(data)
            self.positions_rx += 1
        return super().on_command(cmd, data, t_s)

    def armed(self) -> bool:
        return self.axis_state == can_odrive.AXIS_STATE_CLOSED_LOOP_CONTROL \
            and self.control_mode == can_odrive.CONTROL_MODE_POSITION

    def _output_zero(self) -> bool:
        return not self.armed()

    def steer_target_rad(self, angle_rad: float) -> float:
        return self.pos_setpoint_rev * 2.0 * math.pi / self.gear_ratio if self.armed() else math.inf

    def motor_voltage(self, wheel_rad_s: float, v_bus: float) -> float:
        return 0.0

    def feedback(self, kind: str, w: PlantWheel, v_bus: float) -> tuple[int, bytes]:
        if kind == "encoder":
            scale = self.gear_ratio / (2.0 * math.pi)
            return can_odrive.GET_ENCODER_ESTIMATES, can_odrive.encode_encoder_estimates(
                w.position_rad * scale, w.velocity_rad_s * scale)
        if kind == "iq":
            return can_odrive.GET_IQ, can_odrive.encode_iq(0.0, 0.0)
        return super().feedback(kind, w, v_bus)

    def status(self, wheel_rad_s: float) -> dict[str, Any]:
        return {**super().status(wheel_rad_s), "torque_nm": 0.0}
