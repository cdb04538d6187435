"""The spatial ``sim`` backend: the spatial bond-graph plant behind the backend interface (node
parameter ``model: spatial``).

As :class:`~.sim.SimBackend`, with six drive wheels (``wheel_names``: front_left, front_right,
middle_left, middle_right, rear_left, rear_right) and four corner-steering servos
(:data:`STEERED`: front_left, front_right, rear_left, rear_right) commanded by :meth:`steer`
(rad; the servos hold their last command, 0 at the start). Options (all optional):

* ``terrain``: a 2.5D terrain spec (``flat``, ``rock:x=1,y=0.25,height=0.05,radius=0.25``,
  ``rough:...``, the planar specs extruded, ``+`` to combine; see ``physics/spatial/terrain25d``);
* ``physics_rate_hz``, ``x_rear_m``, ``supply_v``: as the planar sim backend.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from ..errors import ConfigError, TerrainError
from ..physics.spatial.params3d import Rover3DParams
from ..physics.spatial.simplant3d import STEERED_NAMES, WHEEL_NAMES3D, SpatialSimPlant
from ..physics.spatial.terrain25d import Terrain25D, parse_terrain25d
from .base import Feedback, State
from .errors import BackendConfigError
from .sim_base import PlantBackend
from .sim_options import check_names, plant_options, terrain_option

STEERED = STEERED_NAMES


class SpatialSimBackend(PlantBackend[SpatialSimPlant]):
    """Simulated six-wheeled rover with corner steering, on simulated time."""

    name = "sim"
    wheel_names = WHEEL_NAMES3D
    steered = STEERED_NAMES

    def __init__(self, params: Rover3DParams, terrain: Terrain25D, physics_rate_hz: float = 1000.0,
                 x_rear_m: float = 0.0, supply_v: float | None = None) -> None:
        super().__init__(terrain, physics_rate_hz, x_rear_m,
                         params.planar.motor.nominal_voltage_v if supply_v is None else supply_v)
        self.params3d = params

    @classmethod
    def from_options(cls, params: Any, options: dict[str, Any]) -> SpatialSimBackend:
        if not isinstance(params, Rover3DParams):
            raise BackendConfigError("the spatial sim backend needs the spatial rover parameters (config/rover3d.yaml)")
        check_names(options)
        terrain = terrain_option(options, Terrain25D, parse_terrain25d, (TerrainError, ConfigError))
        rate_hz, x_rear_m, supply_v = plant_options(options, params.planar.motor.nominal_voltage_v)
        return cls(params, terrain, physics_rate_hz=rate_hz, x_rear_m=x_rear_m, supply_v=supply_v)

    # ----------------------------------------------------------------- steering
    def steer(self, angles_rad: Sequence[float]) -> None:
        """Command the four steering servos (rad, STEERED order); clamped to the servo's angle limit.
        Held at their last command in FAULT (a servo keeps its angle)."""
        if len(angles_rad) != len(STEERED) or not all(math.isfinite(a) for a in angles_rad):
            raise ValueError(f"steering needs {len(STEERED)} finite angles ({', '.join(STEERED)}), got {angles_rad!r}")
        limit = self.params3d.steering.angle_limit_rad
        self.steer_rad = [max(-limit, min(limit, float(a))) for a in angles_rad]
        if self._plant is not None and self.state is State.ACTIVE:
            self._plant.set_steering(self.steer_rad)

    # ----------------------------------------------------------------- hooks
    def _configure(self) -> None:
        self._plant = SpatialSimPlant(self.params3d, self.terrain, self.physics_rate_hz, self.x_rear_m)

    def _write(self, volts: tuple[float, ...]) -> None:
        super()._write(volts)
        self.plant.set_steering(self.steer_rad)

    def _read(self) -> Feedback:
        s = self.plant.snapshot()
        return Feedback(t_s=s.t, wheels=self._wheel_feedback(s), fault=self.fault, snapshot=s,
                        commanded_v=tuple(s.voltage))
