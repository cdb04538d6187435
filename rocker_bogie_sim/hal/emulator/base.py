"""What every emulated motor controller has: its id and wheel, its command bookkeeping, its interface.

A controller class owns one protocol's firmware behaviour: the command frames it accepts
(``COMMANDS``, ``on_command``), the motor voltage it applies (``motor_voltage``) and the feedback
frames it emits (``CYCLIC``, ``feedback``). The emulator (``core``) owns the plant, the bus, the
fault injection and the scheduling of those frames.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from .. import can_odrive
from ..errors import HalError

if TYPE_CHECKING:
    from ...physics.params import RoverParams


class EmulatorError(HalError, ValueError):
    """A bad emulator option or control command (one line, names it)."""


@dataclass(frozen=True)
class PlantWheel:
    """The plant's state of one wheel now (SI units at the wheel)."""

    position_rad: float
    velocity_rad_s: float
    current_a: float
    voltage_v: float  # on the motor


IDLE_STATUS: Mapping[str, float | int] = {"duty": 0.0, "torque_nm": 0.0, "vel_setpoint_rev_s": 0.0,
                                          "axis_state": can_odrive.AXIS_STATE_IDLE, "axis_error": 0}
"""The per-controller fields of ``CanEmulator.status()``, as a controller without that quantity reports them."""


class EmulatedController(ABC):
    """One emulated motor controller: its id, the plant wheel it drives, the time of its last command."""

    PROTOCOL: ClassVar[str]
    MAX_ID: ClassVar[int]
    IS_EXTENDED_ID: ClassVar[bool]  # 29-bit frame ids (else 11-bit)
    COMMANDS: ClassVar[tuple[int, ...]]  # the command ids it takes
    CYCLIC: ClassVar[tuple[str, ...]]  # the feedback kinds it streams, in the order they are sent
    LIVENESS: ClassVar[str]  # the kind the no_heartbeat fault stops
    AT_HEARTBEAT_RATE: ClassVar[tuple[str, ...]] = ()  # kinds streamed at heartbeat_rate_hz, not feedback_rate_hz
    REMOTE: ClassVar[Mapping[int, str]] = {}  # command id of a remote (RTR) frame -> the feedback kind it asks for
    UNSUPPORTED_FAULTS: ClassVar[Mapping[str, str]] = {}  # fault kind -> why this protocol cannot show it
    VOLTAGE_HOLD_S: ClassVar[float | None] = None  # recompute the motor voltage this often (None: once a step)
    STEER: ClassVar[bool] = False  # a steering servo (spatial emulator): ``wheel`` indexes the steered wheels

    def steer_target_rad(self, angle_rad: float) -> float:
        """Steering servos: the angle (rad) the servo drives to now, from its measured ``angle_rad``; ``math.inf``
        (the plant's servo released, ``plant3d.SERVO_OFF_RAD``) for a released or disarmed servo: limp, no
        holding torque."""
        return angle_rad

    def __init__(self, cid: int, wheel: int, drives_plant: bool, params: RoverParams) -> None:
        self.cid = cid
        self.wheel = wheel  # plant wheel 0 front, 1 middle, 2 rear
        self.drives_plant = drives_plant
        self.params = params
        self.last_cmd_s = -math.inf
        self.zero_since_s: float | None = 0.0  # since when the commanded output is zero (None: non-zero)
        self.commands_rx = 0

    # ----------------------------------------------------------------- commands
    @classmethod
    @abstractmethod
    def id_of(cls, arbitration_id: int, is_extended_id: bool) -> tuple[int, int] | None:
        """(controller id, command or feedback id) of a frame of this protocol; None if its id format is not."""

    @abstractmethod
    def on_command(self, cmd: int, data: bytes, t_s: float) -> bool:
        """Apply one command (may raise FrameError, then nothing changed); True if the output is now zero."""

    def mark(self, t_s: float, zero: bool) -> None:
        """A command was taken at ``t_s``; ``zero``: the commanded output is zero since then (or before)."""
        self.last_cmd_s = t_s
        self.commands_rx += 1
        if zero:
            if self.zero_since_s is None:
                self.zero_since_s = t_s
        else:
            self.zero_since_s = None

    def command_timeout(self, t_s: float, timeout_s: float) -> bool:
        """Release the motor if the firmware's command timeout ran out; True if it did so now."""
        return False

    def clear_error(self) -> None:
        """End an injected error (a firmware error a clear command does not end)."""
        return

    def inject_error(self, bits: int | None, t_s: float) -> None:
        """Raise controller error ``bits`` (None: the protocol's default) at ``t_s``."""
        raise EmulatorError(f"fault error: {self.UNSUPPORTED_FAULTS.get('error', 'not emulated')}")

    # ----------------------------------------------------------------- motor and feedback
    @abstractmethod
    def motor_voltage(self, wheel_rad_s: float, v_bus: float) -> float:
        """The voltage (V) the controller puts on its motor at this wheel speed and bus voltage."""

    @abstractmethod
    def feedback(self, kind: str, w: PlantWheel, v_bus: float) -> tuple[int, bytes]:
        """(feedback id, data) of one feedback frame of ``kind`` from the plant's wheel now."""

    @abstractmethod
    def arbitration_id(self, kind_id: int) -> int:
        """The frame id of this controller's feedback ``kind_id``."""

    def status(self, wheel_rad_s: float) -> dict[str, Any]:
        """This controller's fields of ``CanEmulator.status()`` (keys of IDLE_STATUS)."""
        return dict(IDLE_STATUS)
