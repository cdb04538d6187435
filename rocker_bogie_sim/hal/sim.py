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
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from ..errors import TerrainError
from ..physics.plant import SimPlant
from ..physics.terrain import Terrain, parse_terrain
from .base import Backend, Feedback, State, WheelFeedback
from .errors import BackendConfigError, LifecycleError
from .sim_options import OPTIONS, _number, _option

if TYPE_CHECKING:
    from ..physics.params import RoverParams



class SimBackend(Backend):
    """Simulated wheels: voltages drive the bond-graph plant on simulated time."""

    name = "sim"
    simulated = True

    def __init__(self, params: RoverParams, terrain: Terrain, physics_rate_hz: float = 1000.0,
                 x_rear_m: float = 0.0, supply_v: float | None = None) -> None:
        super().__init__()
        self.params = params
        self.terrain = terrain
        self.physics_rate_hz = physics_rate_hz
        self.x_rear_m = x_rear_m
        self.supply_v = params.motor.nominal_voltage_v if supply_v is None else supply_v
        self._plant: SimPlant | None = None

    @classmethod
    def from_options(cls, params: RoverParams, options: dict[str, Any]) -> SimBackend:
        unknown = sorted(set(options) - set(OPTIONS))
        if unknown:
            raise BackendConfigError(f"sim option '{unknown[0]}' is unknown; allowed: {', '.join(OPTIONS)}")
        spec = options.get("terrain", "flat")
        if isinstance(spec, Terrain):
            terrain = spec
        elif isinstance(spec, str):
            try:
                terrain = parse_terrain(spec)
            except TerrainError as exc:
                raise BackendConfigError(str(exc)) from None
        else:
            raise BackendConfigError(f"sim option 'terrain' = {spec!r} must be a terrain spec string")
        return cls(params, terrain,
                   physics_rate_hz=_option(options, "physics_rate_hz"),
                   x_rear_m=_option(options, "x_rear_m"),
                   supply_v=_number(options, "supply_v", params.motor.nominal_voltage_v, 0.0, 1000.0))

    @classmethod
    def from_options3d(cls, params3d: Any, options: dict[str, Any]) -> Backend:
        """The spatial rover: :class:`~.sim3d.SpatialSimBackend` (imported only when used)."""
        from .sim3d import SpatialSimBackend

        return SpatialSimBackend.from_options(params3d, options)

    @property
    def plant(self) -> SimPlant:
        """The plant (built by ``configure``)."""
        if self._plant is None:
            raise LifecycleError(f"backend '{self.name}': the plant exists only after configure()")
        return self._plant

    # ----------------------------------------------------------------- hooks
    def _configure(self) -> None:
        self._plant = SimPlant(self.params, self.terrain, self.physics_rate_hz, self.x_rear_m)

    def _write(self, volts: tuple[float, ...]) -> None:
        self.plant.set_voltages(list(volts))

    def _zero_outputs(self) -> None:
        if self._plant is not None:
            self._plant.set_voltages([0.0, 0.0, 0.0])

    def _update(self, t_s: float, max_steps: int) -> bool:
        _, capped = self.plant.advance_to(t_s, max_steps=max_steps)
        return capped

    def _read(self) -> Feedback:
        s = self.plant.snapshot()
        wheels = tuple(
            WheelFeedback(position_rad=s.joint_position[2 + k], velocity_rad_s=s.joint_velocity[2 + k],
                          current_a=s.current[k], bus_voltage_v=self.supply_v, temperature_c=math.nan)
            for k in range(3))
        return Feedback(t_s=s.t, wheels=wheels, rocker_rad=s.joint_position[0], bogie_rad=s.joint_position[1],
                        rocker_rate_rad_s=s.joint_velocity[0], bogie_rate_rad_s=s.joint_velocity[1],
                        fault=self.fault, snapshot=s, commanded_v=(s.voltage[0], s.voltage[1], s.voltage[2]))

    def _time(self) -> float:
        return self._plant.t if self._plant is not None else 0.0

    # ----------------------------------------------------------------- simulation only
    def reset(self) -> None:
        """Put the rover back at rest at ``x_rear_m``, simulated time 0 (the voltages stay)."""
        self._require({State.INACTIVE, State.ACTIVE, State.FAULT}, "reset")
        self.plant.reset()

    def healthy(self) -> bool:
        return self._plant is None or self._plant.healthy()
