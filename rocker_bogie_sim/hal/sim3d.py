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
from .base import Backend, Feedback, State, WheelFeedback
from .errors import BackendConfigError, LifecycleError
from .sim_options import OPTIONS, _number, _option

STEERED = STEERED_NAMES


class SpatialSimBackend(Backend):
    """Simulated six-wheeled rover with corner steering, on simulated time."""

    name = "sim"
    simulated = True
    wheel_names = WHEEL_NAMES3D
    steered = STEERED_NAMES

    def __init__(self, params: Rover3DParams, terrain: Terrain25D, physics_rate_hz: float = 1000.0,
                 x_rear_m: float = 0.0, supply_v: float | None = None) -> None:
        super().__init__()
        self.params3d = params
        self.terrain = terrain
        self.physics_rate_hz = physics_rate_hz
        self.x_rear_m = x_rear_m
        self.supply_v = params.planar.motor.nominal_voltage_v if supply_v is None else supply_v
        self._plant: SpatialSimPlant | None = None

    @classmethod
    def from_options(cls, params: Any, options: dict[str, Any]) -> SpatialSimBackend:
        if not isinstance(params, Rover3DParams):
            raise BackendConfigError("the spatial sim backend needs the spatial rover parameters (config/rover3d.yaml)")
        unknown = sorted(set(options) - set(OPTIONS))
        if unknown:
            raise BackendConfigError(f"sim option '{unknown[0]}' is unknown; allowed: {', '.join(OPTIONS)}")
        spec = options.get("terrain", "flat")
        if isinstance(spec, Terrain25D):
            terrain = spec
        elif isinstance(spec, str):
            try:
                terrain = parse_terrain25d(spec)
            except (TerrainError, ConfigError) as exc:
                raise BackendConfigError(str(exc)) from None
        else:
            raise BackendConfigError(f"sim option 'terrain' = {spec!r} must be a terrain spec string")
        return cls(params, terrain, physics_rate_hz=_option(options, "physics_rate_hz"),
                   x_rear_m=_option(options, "x_rear_m"),
                   supply_v=_number(options, "supply_v", params.planar.motor.nominal_voltage_v, 0.0, 1000.0))

    @property
    def plant(self) -> SpatialSimPlant:
        if self._plant is None:
            raise LifecycleError(f"backend '{self.name}': the plant exists only after configure()")
        return self._plant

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
        self.plant.set_voltages(list(volts))
        self.plant.set_steering(self.steer_rad)

    def _zero_outputs(self) -> None:
        if self._plant is not None:
            self._plant.set_voltages([0.0] * len(self.wheel_names))

    def _update(self, t_s: float, max_steps: int) -> bool:
        _, capped = self.plant.advance_to(t_s, max_steps=max_steps)
        return capped

    def _read(self) -> Feedback:
        s = self.plant.snapshot()
        n = len(self.wheel_names)
        first = len(s.joint_position) - n
        wheels = tuple(WheelFeedback(position_rad=s.joint_position[first + k],
                                     velocity_rad_s=s.joint_velocity[first + k], current_a=s.current[k],
                                     bus_voltage_v=self.supply_v, temperature_c=math.nan) for k in range(n))
        return Feedback(t_s=s.t, wheels=wheels, fault=self.fault, snapshot=s,
                        commanded_v=tuple(s.voltage))

    def _time(self) -> float:
        return self._plant.t if self._plant is not None else 0.0

    def reset(self) -> None:
        """Put the rover back at rest at ``x_rear_m``, simulated time 0 (the commands stay)."""
        self._require({State.INACTIVE, State.ACTIVE, State.FAULT}, "reset")
        self.plant.reset()

    def healthy(self) -> bool:
        return self._plant is None or self._plant.healthy()
