"""ODrive backend, CAN Simple protocol of firmware 0.6: the voltage command through the DC-motor law.

The ODrive has no voltage setpoint. Each wheel's voltage command V must act as the plant's DC
motor does: ``torque_motor = k_t (V - k_e w_motor) / R`` (N m at the motor shaft, the firmware's
unit: ``motor.config.torque_constant`` = k_t; the encoder is on the motor, ``w_motor = gear x
w_wheel``). Two ways, chosen by ``can.odrive_control`` in the rover config:

* ``velocity`` (default): that law is a proportional velocity loop,
  ``(k_t k_e / R) (V / k_e - w_motor)``, so the ODrive runs it itself at its 8 kHz loop rate:
  Set_Input_Vel(V / k_e, 0) with ``controller.config.vel_gain`` = 2 pi k_t k_e / R (N m per
  turn/s) and ``vel_integrator_gain`` = 0. Exact, and independent of the host's timing.
* ``torque``: the host evaluates the law at the measured speed each command tick and sends
  Set_Input_Torque (the ODrive as a current source). The back-EMF damping of the law then acts
  through the host's loop: with this motor (n^2 k_t k_e / R = 14.3 N m s/rad at the wheel against
  the 0.07 kg m^2 of rotor and wheel, or less where the stator's reaction turns the link the
  motor is bolted to, the 0.02 kg m^2 bogie) the mechanical time constant is under 5 ms, shorter
  than a 100 Hz tick. Measured on the emulator's plant: the law sampled at 100 Hz oscillates (the
  wheels swing between -1.0 and 3.9 rad/s), at 200 Hz it holds the law's speed. Torque mode needs
  the node at 200 Hz or more (``publish_rate_hz`` and ``can.send_rate_hz``), and each command uses
  the feedback received just before it (write drains the bus first). A host loop that stalls
  for several ticks (a loaded machine)
  holds a torque that no longer fits the speed: velocity mode does not have that weakness.

Activate: Clear_Errors, Set_Controller_Mode(velocity or torque, passthrough), a zero input,
Set_Axis_State(CLOSED_LOOP_CONTROL). Feedback: Heartbeat (axis error and
state), Get_Encoder_Estimates (turns and turns/s of the motor), Get_Iq, Get_Bus_Voltage_Current
(cyclic messages enabled on the ODrive: heartbeat, encoder, iq and bus_vi rates). Heartbeat and
encoder estimates must stay fresher than ``feedback_timeout_s``; an axis error, or an axis not in
closed loop once ``feedback_timeout_s`` has passed since arming, is a fault.
Fault: a zero input (Set_Input_Torque(0) or Set_Input_Vel(0, 0)), Set_Axis_State(IDLE), then Estop, on
every node. Deactivate and close: the zero input, then IDLE. reset_fault: Clear_Errors and the activate sequence again.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, ClassVar

import can

from ..physics import motor as motor_law
from ..physics.spatial.params3d import DRIVE_NAMES, STEER_NAMES
from . import can_odrive as fr
from .can_backend import CanBackend, CanOptions, SendFailed
from .errors import CommunicationError

if TYPE_CHECKING:
    from ..physics.params import MotorParams, RoverParams


def motor_velocity_setpoint_rev_s(volts: float, motor: MotorParams) -> float:
    """The ODrive velocity setpoint (motor turns/s) whose P loop with vel_gain k_t k_e / R is the motor at V."""
    return volts / motor.back_emf_v_s_per_rad / (2.0 * math.pi)


def vel_gain_nm_per_rev_s(motor: MotorParams) -> float:
    """The ODrive ``controller.config.vel_gain`` (N m per turn/s) that makes its velocity loop the DC motor."""
    return 2.0 * math.pi * motor_law.damping_nm_s_per_rad(motor)


def motor_torque_for(volts: float, wheel_rad_s: float, motor: MotorParams) -> float:
    """Motor-shaft torque (N m) of the DC-motor law at voltage ``volts`` and wheel speed ``wheel_rad_s``."""
    return motor_law.shaft_torque_nm(volts, motor.gear_ratio * wheel_rad_s, motor)


class OdriveBackend(CanBackend):
    name: ClassVar[str] = "odrive"
    ID_WHAT: ClassVar[str] = "node"
    MAX_ID: ClassVar[int] = fr.MAX_NODE_ID
    REQUIRED: ClassVar[tuple[str, ...]] = ("heartbeat", "encoder")

    REQUIRED_STEER: ClassVar[tuple[str, ...]] = ("heartbeat", "encoder")
    FEEDBACK_PACKETS: ClassVar[tuple[int, ...]] = fr.FEEDBACK

    def __init__(self, params: RoverParams, options: CanOptions, **kwargs: Any) -> None:
        super().__init__(params, options, **kwargs)
        n = len(self.axis_ids)
        self._axis_error = [0] * n
        self._axis_state = [0] * n
        self._heartbeat_s = [-math.inf] * n
        self._armed_s = math.inf  # no closed-loop check before the axes were asked for it
        self.last_torque_nm: list[float] = [0.0] * self.n_drive
        self.last_pos_rev: list[float] = [0.0] * len(self.steered)
        self._velocity_mode = params.can.odrive_control == "velocity"

    @classmethod
    def spatial_class(cls) -> type[CanBackend]:
        return SpatialOdriveBackend

    def _msg(self, k: int, cmd: int, data: bytes) -> can.Message:
        return can.Message(arbitration_id=fr.arbitration_id(self.axis_ids[k], cmd), data=data,
                           is_extended_id=False)

    def _allowed_arbitration_ids(self) -> Iterable[int]:
        return [fr.arbitration_id(nid, c) for nid in self.axis_ids for c in fr.COMMANDS]

    def steer_turns(self, angle_rad: float) -> float:
        """Set_Input_Pos of a steering servo: the motor's turns at steering angle ``angle_rad``."""
        return angle_rad * self.steer_gear_ratio / (2.0 * math.pi)

    def _steer_input(self, j: int) -> can.Message:
        self.last_pos_rev[j] = self.steer_turns(self.steer_rad[j])
        return self._msg(self.n_drive + j, fr.SET_INPUT_POS, fr.encode_set_input_pos(self.last_pos_rev[j]))

    _split_id = staticmethod(fr.split_id)

    def _on_feedback(self, k: int, cmd: int, data: bytes, now_s: float) -> None:
        w = self.wheels[k]
        gear = self.steer_gear_ratio if self.is_steer(k) else self.params.motor.gear_ratio
        if cmd == fr.HEARTBEAT:
            hb = fr.decode_heartbeat(data)
            self._axis_error[k] = hb.axis_error
            self._axis_state[k] = hb.axis_state
            self._heartbeat_s[k] = now_s
            w.flags = () if hb.axis_error == 0 else tuple(fr.error_names(hb.axis_error).split("|"))
            w.last_rx_s["heartbeat"] = now_s
        elif cmd == fr.GET_ENCODER_ESTIMATES:
            pos_rev, vel_rev_s = fr.decode_encoder_estimates(data)
            w.position_rad = pos_rev * 2.0 * math.pi / gear
            w.velocity_rad_s = vel_rev_s * 2.0 * math.pi / gear
            w.last_rx_s["encoder"] = now_s
        elif cmd == fr.GET_IQ:
            _, w.current_a = fr.decode_iq(data)
            w.last_rx_s["iq"] = now_s
        elif cmd == fr.GET_BUS_VOLTAGE_CURRENT:
            w.bus_voltage_v, _ = fr.decode_bus_voltage_current(data)
            w.last_rx_s["bus"] = now_s

    def _protocol_health(self, now_s: float) -> str | None:
        grace_over = now_s - self._armed_s > self.options.feedback_timeout_s
        for k in range(len(self.axis_ids)):
            if not (grace_over and self._heartbeat_s[k] > self._armed_s + self.options.feedback_timeout_s):
                continue
            if self._axis_error[k]:
                return f"{self._wheel_name(k)}: axis error {fr.error_names(self._axis_error[k])}"
            if self._axis_state[k] != fr.AXIS_STATE_CLOSED_LOOP_CONTROL:
                return f"{self._wheel_name(k)}: axis state {self._axis_state[k]}, not CLOSED_LOOP_CONTROL (8)"
        return None

    def _arm_frames(self) -> list[can.Message]:
        out = []
        for k in range(len(self.axis_ids)):
            steer = self.is_steer(k)
            mode = fr.CONTROL_MODE_POSITION if steer else \
                fr.CONTROL_MODE_VELOCITY if self._velocity_mode else fr.CONTROL_MODE_TORQUE
            out += [self._msg(k, fr.CLEAR_ERRORS, fr.encode_clear_errors(0)),
                    self._msg(k, fr.SET_CONTROLLER_MODE,
                              fr.encode_set_controller_mode(mode, fr.INPUT_MODE_PASSTHROUGH)),
                    self._steer_input(k - self.n_drive) if steer else self._zero_input(k),
                    self._msg(k, fr.SET_AXIS_STATE, fr.encode_set_axis_state(fr.AXIS_STATE_CLOSED_LOOP_CONTROL))]
        return out

    def _rearm(self) -> None:
        self._armed_s = self._clock()
        self._axis_error = [0] * len(self.axis_ids)
        for msg in self._arm_frames():
            self._send(msg)

    def _activate(self) -> None:
        super()._activate()
        try:
            self._rearm()
        except SendFailed as exc:  # activation did not reach the controllers
            raise CommunicationError(f"odrive activate: {exc}") from None

    def _command_frames(self, volts: tuple[float, ...]) -> list[can.Message]:
        out = []
        m = self.params.motor
        for k, v in enumerate(volts):
            speed = self.wheels[k].velocity_rad_s
            torque = motor_torque_for(v, speed if math.isfinite(speed) else 0.0, m)
            self.last_torque_nm[k] = torque  # velocity mode: what the ODrive's loop applies at that speed
            if self._velocity_mode:
                out.append(self._msg(k, fr.SET_INPUT_VEL,
                                     fr.encode_set_input_vel(motor_velocity_setpoint_rev_s(v, m), 0.0)))
            else:
                out.append(self._msg(k, fr.SET_INPUT_TORQUE, fr.encode_set_input_torque(torque)))
        out += [self._steer_input(j) for j in range(len(self.steered))]  # position mode: Set_Input_Pos in turns
        return out

    def _zero_input(self, k: int) -> can.Message:
        if self._velocity_mode:
            return self._msg(k, fr.SET_INPUT_VEL, fr.encode_set_input_vel(0.0, 0.0))
        return self._msg(k, fr.SET_INPUT_TORQUE, fr.encode_set_input_torque(0.0))

    def _stop_frames(self) -> list[can.Message]:
        """Zero input on the drives, then IDLE on every axis (the steering servos too: released)."""
        self.last_torque_nm = [0.0] * self.n_drive
        n = len(self.axis_ids)
        return [self._zero_input(k) for k in range(self.n_drive)] + \
               [self._msg(k, fr.SET_AXIS_STATE, fr.encode_set_axis_state(fr.AXIS_STATE_IDLE)) for k in range(n)]

    def _zero_frames(self) -> list[can.Message]:
        frames = self._stop_frames()
        if self._fault is not None:  # in FAULT: also latch an Estop on every node
            frames += [self._msg(k, fr.ESTOP, b"") for k in range(len(self.axis_ids))]
        return frames

    def _deactivate(self) -> None:
        self._armed_s = math.inf
        super()._deactivate()


class SpatialOdriveBackend(OdriveBackend):
    """The spatial rover on ODrives: six drive axes (as above) and four steering axes in position
    control (Set_Controller_Mode(POSITION, PASSTHROUGH); Set_Input_Pos(angle x steer_gear_ratio / 2 pi
    turns of the motor, no feed-forward) with every command tick). Steering feedback: the encoder
    estimates (motor turns / steer_gear_ratio) and the heartbeat, held to the same timeouts and axis
    checks as the drives. Zero: the drives' zero input, then IDLE on every axis (the steering released),
    and Estop on every axis in FAULT. Configure the steering axes' pos_gain, vel_limit and current limit
    on the ODrive: the backend sends positions only."""

    wheel_names: ClassVar[tuple[str, ...]] = DRIVE_NAMES
    steered: ClassVar[tuple[str, ...]] = STEER_NAMES
