"""An emulated VESC: SET_DUTY puts ``duty x V_in`` on the motor; STATUS, STATUS_4 and STATUS_5 back.

No command for ``command_timeout_s`` releases the motor (duty 0), as the firmware's timeout does.
Current and RPM commands are not emulated: they release the motor. There is no thermal model:
temperatures stay at 25 degC.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, ClassVar

from .. import can_vesc
from .base import EmulatedController, PlantWheel

if TYPE_CHECKING:
    from ...physics.params import RoverParams

TEMPERATURE_C = 25.0


class VescController(EmulatedController):
    PROTOCOL: ClassVar[str] = "vesc"
    MAX_ID: ClassVar[int] = can_vesc.MAX_CONTROLLER_ID
    IS_EXTENDED_ID: ClassVar[bool] = True
    COMMANDS: ClassVar[tuple[int, ...]] = can_vesc.COMMANDS
    CYCLIC: ClassVar[tuple[str, ...]] = ("STATUS", "STATUS_4", "STATUS_5")
    LIVENESS: ClassVar[str] = "STATUS"
    UNSUPPORTED_FAULTS: ClassVar[dict[str, str]] = {
        "error": "VESC status frames carry no error code; use bus_off, silent, undervoltage, drop or delay"}

    def __init__(self, cid: int, wheel: int, drives_plant: bool, params: RoverParams) -> None:
        super().__init__(cid, wheel, drives_plant, params)
        self.duty = 0.0  # the newest SET_DUTY, -1 ... 1

    @classmethod
    def id_of(cls, arbitration_id: int, is_extended_id: bool) -> tuple[int, int] | None:
        return can_vesc.split_id(arbitration_id) if is_extended_id else None

    def on_command(self, cmd: int, data: bytes, t_s: float) -> bool:
        if cmd == can_vesc.SET_DUTY:
            self.duty = can_vesc.decode_set_duty(data)
            return self.duty == 0.0
        self.duty = 0.0  # current and RPM modes are not emulated: release the motor
        return True

    def command_timeout(self, t_s: float, timeout_s: float) -> bool:
        if t_s - self.last_cmd_s > timeout_s and self.duty != 0.0:
            self.duty = 0.0
            self.zero_since_s = t_s
            return True
        return False

    def motor_voltage(self, wheel_rad_s: float, v_bus: float) -> float:
        return self.duty * v_bus

    def feedback(self, kind: str, w: PlantWheel, v_bus: float) -> tuple[int, bytes]:
        m = self.params.motor
        if kind == "STATUS":
            erpm = can_vesc.wheel_rad_s_to_erpm(w.velocity_rad_s, m.pole_pairs, m.gear_ratio)
            return can_vesc.STATUS, can_vesc.encode_status(can_vesc.Status(erpm, w.current_a, self.duty))
        if kind == "STATUS_4":
            return can_vesc.STATUS_4, can_vesc.encode_status_4(
                can_vesc.Status4(TEMPERATURE_C, TEMPERATURE_C, abs(self.duty) * w.current_a, 0.0))
        if kind != "STATUS_5":
            raise KeyError(f"VESC feedback '{kind}' is not emulated")
        tach = can_vesc.wheel_rad_to_tacho(w.position_rad, m.pole_pairs, m.gear_ratio)
        return can_vesc.STATUS_5, can_vesc.encode_status_5(can_vesc.Status5(tach, v_bus))

    def arbitration_id(self, kind_id: int) -> int:
        return can_vesc.arbitration_id(self.cid, kind_id)

    def status(self, wheel_rad_s: float) -> dict[str, Any]:
        return {**super().status(wheel_rad_s), "duty": self.duty}


class VescSteerController(VescController):
    """A VESC steering servo of the spatial rover in position mode: SET_POS (degrees of the PID's
    encoder on the steering axis, 0 ... 360) sets the servo's target; the plant's servo model drives
    the angle there. STATUS_4's PID position reports the angle (0 ... 360 degrees). Any other command,
    or no command for ``command_timeout_s``, releases it (the firmware's timeout releases the motor):
    limp, no holding torque, the wheel turns freely about its steering axis."""

    STEER: ClassVar[bool] = True

    def __init__(self, cid: int, wheel: int, drives_plant: bool, params: RoverParams, gear_ratio: float) -> None:
        super().__init__(cid, wheel, drives_plant, params)
        self.pos_deg: float | None = None  # the newest SET_POS; None: released
        self.positions_rx = 0

    def on_command(self, cmd: int, data: bytes, t_s: float) -> bool:
        self.duty = 0.0
        if cmd == can_vesc.SET_POS:
            self.pos_deg = can_vesc.decode_set_pos(data)
            self.positions_rx += 1
            return False
        self.pos_deg = None
        return True

    def command_timeout(self, t_s: float, timeout_s: float) -> bool:
        if t_s - self.last_cmd_s > timeout_s and self.pos_deg is not None:
            self.pos_deg = None
            self.zero_since_s = t_s
            return True
        return False

    def steer_target_rad(self, angle_rad: float) -> float:
        return math.inf if self.pos_deg is None else can_vesc.pid_pos_deg_to_angle(self.pos_deg)

    def motor_voltage(self, wheel_rad_s: float, v_bus: float) -> float:
        return 0.0

    def feedback(self, kind: str, w: PlantWheel, v_bus: float) -> tuple[int, bytes]:
        if kind == "STATUS":
            return can_vesc.STATUS, can_vesc.encode_status(can_vesc.Status(0.0, 0.0, 0.0))
        if kind == "STATUS_4":
            return can_vesc.STATUS_4, can_vesc.encode_status_4(can_vesc.Status4(
                TEMPERATURE_C, TEMPERATURE_C, 0.0, can_vesc.angle_to_pid_pos_deg(w.position_rad)))
        if kind != "STATUS_5":
            raise KeyError(f"VESC feedback '{kind}' is not emulated")
        return can_vesc.STATUS_5, can_vesc.encode_status_5(can_vesc.Status5(0, v_bus))
