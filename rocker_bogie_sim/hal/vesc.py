"""VESC backend (brushed DC or BLDC): a true voltage command, duty = V / V_in.

Every command tick sends SET_DUTY to each wheel's controller with ``duty = V / V_in``, ``V_in`` the
controller's own input voltage from its newest STATUS_5, clamped to ``+-can.max_duty`` of the rover
config. Feedback: STATUS (ERPM, motor current, duty), STATUS_4 (temperatures, input current) and
STATUS_5 (tachometer, V_in); wheel speed = ERPM 2 pi / 60 / (pole pairs x gear ratio), wheel angle
= tachometer 2 pi / (6 pole pairs x gear ratio). STATUS and STATUS_5 must both stay fresher than
``feedback_timeout_s`` on every wheel. Zero command: duty 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, ClassVar

import can

from ..physics.spatial.params3d import DRIVE_NAMES, STEER_NAMES
from . import can_vesc as fr
from .can_backend import CanBackend, CanOptions

if TYPE_CHECKING:
    from ..physics.params import RoverParams


def duty_for(volts: float, v_in: float, max_duty: float) -> float:
    """The duty that puts ``volts`` on the motor at input voltage ``v_in``, clamped to +-max_duty (0 if V_in <= 0)."""
    if not (math.isfinite(v_in) and v_in > 0.0):
        return 0.0
    return max(-max_duty, min(max_duty, volts / v_in))


class VescBackend(CanBackend):
    name: ClassVar[str] = "vesc"
    ID_WHAT: ClassVar[str] = "controller"
    MAX_ID: ClassVar[int] = fr.MAX_CONTROLLER_ID
    REQUIRED: ClassVar[tuple[str, ...]] = ("STATUS", "STATUS_5")
    REQUIRED_STEER: ClassVar[tuple[str, ...]] = ("STATUS", "STATUS_4")  # STATUS_4 carries the PID position
    EXTENDED_IDS: ClassVar[bool] = True
    FEEDBACK_PACKETS: ClassVar[tuple[int, ...]] = fr.KNOWN_FEEDBACK

    def __init__(self, params: RoverParams, options: CanOptions, **kwargs: Any) -> None:
        super().__init__(params, options, **kwargs)
        self.last_duty: list[float] = [0.0] * self.n_drive
        self.last_pos_deg: list[float] = [fr.angle_to_pid_pos_deg(0.0)] * len(self.steered)

    @classmethod
    def spatial_class(cls) -> type[CanBackend]:
        return SpatialVescBackend

    def _allowed_arbitration_ids(self) -> Iterable[int]:
        return [fr.arbitration_id(cid, p) for cid in self.axis_ids for p in fr.COMMANDS]

    _split_id = staticmethod(fr.split_id)

    def _on_feedback(self, k: int, packet: int, data: bytes, now_s: float) -> None:
        w = self.wheels[k]
        m = self.params.motor
        steer = self.is_steer(k)  # a steering servo: its angle is the PID position; its rate is not reported
        if packet == fr.STATUS:
            s = fr.decode_status(data)
            if not steer:
                w.velocity_rad_s = fr.erpm_to_wheel_rad_s(s.erpm, m.pole_pairs, m.gear_ratio)
            w.current_a = s.current_a
            w.last_rx_s["STATUS"] = now_s
        elif packet == fr.STATUS_4:
            s4 = fr.decode_status_4(data)
            w.temperature_c = s4.temp_motor_c
            if steer:
                w.position_rad = fr.pid_pos_deg_to_angle(s4.pid_pos_deg)
            w.last_rx_s["STATUS_4"] = now_s
        elif packet == fr.STATUS_5:
            s5 = fr.decode_status_5(data)
            if not steer:
                w.position_rad = fr.tacho_to_wheel_rad(s5.tachometer, m.pole_pairs, m.gear_ratio)
            w.bus_voltage_v = s5.v_in_v
            w.last_rx_s["STATUS_5"] = now_s

    def _duty_frame(self, k: int, duty: float) -> can.Message:
        return can.Message(arbitration_id=fr.arbitration_id(self.options.ids[k], fr.SET_DUTY),
                           data=fr.encode_set_duty(duty), is_extended_id=True)

    def _frame(self, k: int, packet: int, data: bytes) -> can.Message:
        return can.Message(arbitration_id=fr.arbitration_id(self.axis_ids[k], packet), data=data, is_extended_id=True)

    def _command_frames(self, volts: tuple[float, ...]) -> list[can.Message]:
        out = []
        for k, v in enumerate(volts):
            duty = duty_for(v, self.wheels[k].bus_voltage_v, self.params.can.max_duty)
            self.last_duty[k] = duty
            out.append(self._duty_frame(k, duty))
        for j, angle in enumerate(self.steer_rad):  # the steering servos: SET_POS, degrees of the PID's encoder
            self.last_pos_deg[j] = fr.angle_to_pid_pos_deg(angle)
            out.append(self._frame(self.n_drive + j, fr.SET_POS, fr.encode_set_pos(self.last_pos_deg[j])))
        return out

    def _zero_frames(self) -> list[can.Message]:
        self.last_duty = [0.0] * self.n_drive
        release = [self._frame(k, fr.SET_CURRENT, fr.encode_set_current(0.0))  # steering: released, no torque
                   for k in range(self.n_drive, len(self.axis_ids))]
        return [self._duty_frame(k, 0.0) for k in range(self.n_drive)] + release


class SpatialVescBackend(VescBackend):
    """The spatial rover on VESCs: six drive controllers (SET_DUTY, as above) and four steering
    controllers in position mode: SET_POS with the steering angle in degrees, 0 ... 360, of the
    encoder the VESC's position PID reads (mounted on the steering axis; the angle -a is 360 - a).
    Steering feedback: STATUS_4's PID position (the angle back in (-180, 180] degrees; 0.02 degree
    steps) and STATUS (current); both must stay fresh. Zero (fault, deactivate, close): duty 0 on
    the drives, SET_CURRENT 0 on the steering (released)."""

    wheel_names: ClassVar[tuple[str, ...]] = DRIVE_NAMES
    steered: ClassVar[tuple[str, ...]] = STEER_NAMES
