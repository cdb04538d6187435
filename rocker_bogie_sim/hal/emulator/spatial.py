"""The CAN emulator of the spatial rover: six drive controllers and four steering servos on one bus,
driven by the spatial bond-graph plant (``SpatialSimPlant``).

The drive controllers are the planar emulator's (VESC SET_DUTY, ODrive torque or velocity control),
one per wheel (front_left ... rear_right). The steering controllers take the position command of
their protocol (ODrive Set_Input_Pos in motor turns with ``can.steer_gear_ratio``; VESC SET_POS in
degrees) and set the plant's servo target; the plant's servo model (``steering:`` of the rover3d
config: rate and torque limits) turns the wheel, and the feedback reports the plant's angle. A
released or disarmed steering controller leaves its servo limp (no torque). Fault
targets: a wheel name (``front_left`` ...), ``steer_<wheel>`` for a steering controller, ``all`` or an id.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import can

from ...errors import ConfigError, TerrainError
from ...physics.spatial.params3d import DRIVE_NAMES, STEER_NAMES, Rover3DParams
from ...physics.spatial.simplant3d import SpatialSimPlant
from ...physics.spatial.terrain25d import parse_terrain25d
from .base import IDLE_STATUS, EmulatedController, EmulatorError, PlantWheel
from .core import CanEmulator
from .odrive import OdriveSteerController
from .vesc import VescSteerController

STEER_CONTROLLERS: dict[str, type[EmulatedController]] = {"vesc": VescSteerController, "odrive": OdriveSteerController}
N_IDS = len(DRIVE_NAMES) + len(STEER_NAMES)


def default_ids(params3d: Rover3DParams) -> list[int]:
    """The rover3d config's drive ids, then its steering ids (the emulator's ``--ids`` with ``--model spatial``)."""
    if params3d.can is None:
        raise EmulatorError("the rover3d config has no 'can' section (drive_ids, steer_ids): give --ids")
    return [*params3d.can.drive_ids, *params3d.can.steer_ids]


class SpatialCanEmulator(CanEmulator):
    """``ids``: the six drive controllers (DRIVE_NAMES order), then the four steering ones (STEER_NAMES)."""

    WHEEL_Q0 = 8  # JOINTS3D: rocker x2, bogie x2, steer x4, then the six wheels
    STEER_Q0 = 4
    N_WHEELS = len(DRIVE_NAMES)

    def __init__(self, protocol: str, bus: can.BusABC, params3d: Rover3DParams, ids: Sequence[int],
                 **kwargs: Any) -> None:
        if kwargs.get("angle_sensor_id", -1) != -1:
            raise EmulatorError("angle_sensor_id: the spatial emulator has no angle sensor (use -1)")
        self.params3d = params3d
        self.steer_gear_ratio = params3d.can.steer_gear_ratio if params3d.can is not None else 1.0
        super().__init__(protocol, bus, params3d.planar, ids, **kwargs)
        self._joints: tuple[list[float], list[float]] = (self._snap.joint_position, self._snap.joint_velocity)

    def _check_ids(self, ids: Sequence[int], max_id: int) -> None:
        if len(ids) != N_IDS or len(set(ids)) != len(ids) or any(not 0 <= i <= max_id for i in ids):
            raise EmulatorError(f"ids {list(ids)}: give {N_IDS} different ids 0 ... {max_id} (six drive "
                                f"controllers {', '.join(DRIVE_NAMES)}, then four steering ones)")

    def _make_plant(self, terrain: Any, physics_rate_hz: float, x_rear_m: float) -> Any:
        try:
            t = parse_terrain25d(terrain) if isinstance(terrain, str) else terrain
        except (TerrainError, ConfigError) as exc:
            raise EmulatorError(str(exc)) from None
        return SpatialSimPlant(self.params3d, t, physics_rate_hz, x_rear_m)

    def _make_controllers(self, cls: type[EmulatedController], ids: Sequence[int]) -> list[EmulatedController]:
        steer_cls: Any = STEER_CONTROLLERS[self.protocol]
        n = self.N_WHEELS
        drive = [cls(cid, k, True, self.params) for k, cid in enumerate(ids[:n])]
        steer = [steer_cls(cid, j, True, self.params, self.steer_gear_ratio) for j, cid in enumerate(ids[n:])]
        return drive + steer

    def _named_targets(self) -> dict[str, list[EmulatedController]]:
        drive = [c for c in self.controllers if not c.STEER]
        steer = [c for c in self.controllers if c.STEER]
        return {**{name: [drive[k]] for k, name in enumerate(DRIVE_NAMES)},
                **{f"steer_{name}": [steer[j]] for j, name in enumerate(STEER_NAMES)}}

    def _plant_wheel(self, c: EmulatedController) -> PlantWheel:
        if not c.STEER:
            return super()._plant_wheel(c)
        s = self._snap
        q = self.STEER_Q0 + c.wheel
        return PlantWheel(position_rad=float(s.joint_position[q]), velocity_rad_s=float(s.joint_velocity[q]),
                          current_a=0.0, voltage_v=0.0)

    def _refresh(self) -> None:  # the joints only, without the contact probes of a full snapshot (4x cheaper)
        self._joints = self.plant.joint_state()

    def _advance(self) -> None:
        super()._advance()
        self._joints = self.plant.joint_state()

    def _wheel_speed(self, k: int) -> float:
        return self._joints[1][self.WHEEL_Q0 + k]

    def _apply_inputs(self) -> None:
        self.plant.set_voltages(self._motor_voltages())
        targets = []
        for c in self.controllers:
            if not c.STEER:
                continue
            if c.command_timeout(self.t_s, self.command_timeout_s):
                self.counters["command_timeouts"] += 1
            targets.append(c.steer_target_rad(self._joints[0][self.STEER_Q0 + c.wheel]))
        self.plant.set_steering(targets)

    def status(self) -> dict[str, Any]:
        """As the planar emulator's, per controller (drive then steering), with the plant's six wheels, its
        steering angles and targets, and the body's position."""
        s = self._snap
        fields = [c.status(float(self._plant_wheel(c).velocity_rad_s)) for c in self.controllers]
        n = self.N_WHEELS
        return {
            "t": round(self.t_s, 6), "protocol": self.protocol, "ids": [c.cid for c in self.controllers],
            **{key: [f[key] for f in fields] for key in IDLE_STATUS},
            "zero_since_s": [c.zero_since_s for c in self.controllers],
            "motor_voltage_v": [float(v) for v in s.voltage],
            "wheel_rad_s": [float(v) for v in s.joint_velocity[self.WHEEL_Q0:self.WHEEL_Q0 + n]],
            "wheel_rad": [float(v) for v in s.joint_position[self.WHEEL_Q0:self.WHEEL_Q0 + n]],
            "current_a": [float(v) for v in s.current],
            "steer_rad": [float(v) for v in s.joint_position[self.STEER_Q0:self.STEER_Q0 + len(STEER_NAMES)]],
            "steer_target_rad": [float(v) if math.isfinite(v) else None for v in s.steer_command],  # None: limp
            "position_m": [float(v) for v in s.position_m],
            "counters": dict(self.counters), "sent": dict(self.sent_by_kind),
        }
