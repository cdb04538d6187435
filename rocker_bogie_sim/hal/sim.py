"""The ``sim`` backend: the bond-graph plant (:class:`physics.plant.SimPlant`) behind the backend interface.

``update(t_s, max_steps)`` integrates whole fixed physics steps up to the simulated time
``t_s``; ``read()`` reports each wheel as a motor controller would (angle, speed, current,
the configured supply voltage, no temperature) and carries the full
:class:`~rocker_bogie_sim.physics.plant.Snapshot` for the node's simulated topics.
``reset()`` puts the rover back at its start. Options (all optional):

* ``terrain``: terrain spec (``flat``, ``slope:angle=30``, ..., see ``physics.terrain``) or a Terrain;
* ``physics_rate_hz``: fixed step rate (Hz), 100 to 10000, default 1000;
* ``x_rear_m``: rear wheel x at the start and after ``reset`` (m), default 0;
* ``supply_v``: the bus voltage the wheels report (V), default the motor's nominal voltage.

What it shares with the spatial sim backend is :class:`~.sim_base.PlantBackend`'s.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..errors import TerrainError
from ..physics.plant import SimPlant
from ..physics.terrain import Terrain, parse_terrain
from .base import Backend, Feedback
from .sim_base import PlantBackend
from .sim_options import check_names, plant_options, terrain_option

if TYPE_CHECKING:
    from ..physics.params import RoverParams



class SimBackend(PlantBackend[SimPlant]):
    """Simulated wheels: voltages drive the bond-graph plant on simulated time."""

    name = "sim"

    def __init__(self, params: RoverParams, terrain: Terrain, physics_rate_hz: float = 1000.0,
                 x_rear_m: float = 0.0, supply_v: float | None = None) -> None:
        super().__init__(terrain, physics_rate_hz, x_rear_m,
                         params.motor.nominal_voltage_v if supply_v is None else supply_v)
        self.params = params

    @classmethod
    def from_options(cls, params: RoverParams, options: dict[str, Any]) -> SimBackend:
        check_names(options)
        terrain = terrain_option(options, Terrain, parse_terrain, (TerrainError,))
        rate_hz, x_rear_m, supply_v = plant_options(options, params.motor.nominal_voltage_v)
        return cls(params, terrain, physics_rate_hz=rate_hz, x_rear_m=x_rear_m, supply_v=supply_v)

    @classmethod
    def from_options3d(cls, params3d: Any, options: dict[str, Any]) -> Backend:
        """The spatial rover: :class:`~.sim3d.SpatialSimBackend` (imported only when used)."""
        from .sim3d import SpatialSimBackend

        return SpatialSimBackend.from_options(params3d, options)

    # ----------------------------------------------------------------- hooks
    def _configure(self) -> None:
        self._plant = SimPlant(self.params, self.terrain, self.physics_rate_hz, self.x_rear_m)

    def _read(self) -> Feedback:
        s = self.plant.snapshot()
        return Feedback(t_s=s.t, wheels=self._wheel_feedback(s), rocker_rad=s.joint_position[0],
                        bogie_rad=s.joint_position[1], rocker_rate_rad_s=s.joint_velocity[0],
                        bogie_rate_rad_s=s.joint_velocity[1], fault=self.fault, snapshot=s,
                        commanded_v=(s.voltage[0], s.voltage[1], s.voltage[2]))
