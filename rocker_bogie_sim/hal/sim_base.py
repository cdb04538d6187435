"""What the sim backends (planar :class:`~.sim.SimBackend`, spatial :class:`~.sim3d.SpatialSimBackend`)
share: a real-time plant built by ``configure``, integrated by ``update`` on simulated time, read as
motor controllers would report its wheels, reset to its start, and healthy while its state is finite."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Generic, Protocol, TypeVar

from .base import Backend, State, WheelFeedback
from .errors import LifecycleError

if TYPE_CHECKING:
    from ..physics.plant import Snapshot
    from ..physics.spatial.simplant3d import Snapshot3D


class RealTimePlant(Protocol):
    """The plant a sim backend drives (:class:`~..physics.fixed_step.FixedStepPlant` and its voltages)."""

    @property
    def t(self) -> float: ...

    def set_voltages(self, volts: list[float]) -> None: ...

    def advance_to(self, t_target: float, max_steps: int) -> tuple[int, bool]: ...

    def reset(self) -> None: ...

    def healthy(self) -> bool: ...


PlantT = TypeVar("PlantT", bound=RealTimePlant)


class PlantBackend(Backend, Generic[PlantT]):
    """Voltages drive a real-time plant on simulated time; ``supply_v`` is the bus voltage the wheels report (V)."""

    simulated = True

    def __init__(self, terrain: Any, physics_rate_hz: float, x_rear_m: float, supply_v: float) -> None:
        super().__init__()
        self.terrain = terrain
        self.physics_rate_hz = physics_rate_hz
        self.x_rear_m = x_rear_m
        self.supply_v = supply_v
        self._plant: PlantT | None = None

    @property
    def plant(self) -> PlantT:
        """The plant (built by ``configure``)."""
        if self._plant is None:
            raise LifecycleError(f"backend '{self.name}': the plant exists only after configure()")
        return self._plant

    def _wheel_feedback(self, s: Snapshot | Snapshot3D) -> tuple[WheelFeedback, ...]:
        """Each drive wheel of a snapshot as its motor controller reports it (the wheel joints come last)."""
        n = len(self.wheel_names)
        first = len(s.joint_position) - n
        return tuple(WheelFeedback(position_rad=s.joint_position[first + k], velocity_rad_s=s.joint_velocity[first + k],
                                   current_a=s.current[k], bus_voltage_v=self.supply_v, temperature_c=math.nan)
                     for k in range(n))

    # ----------------------------------------------------------------- hooks
    def _write(self, volts: tuple[float, ...]) -> None:
        self.plant.set_voltages(list(volts))

    def _zero_outputs(self) -> None:
        if self._plant is not None:
            self._plant.set_voltages([0.0] * len(self.wheel_names))

    def _update(self, t_s: float, max_steps: int) -> bool:
        _, capped = self.plant.advance_to(t_s, max_steps=max_steps)
        return capped

    def _time(self) -> float:
        return self._plant.t if self._plant is not None else 0.0

    # ----------------------------------------------------------------- simulation only
    def reset(self) -> None:
        """Put the rover back at rest at ``x_rear_m``, simulated time 0 (the commands stay)."""
        self._require({State.INACTIVE, State.ACTIVE, State.FAULT}, "reset")
        self.plant.reset()

    def healthy(self) -> bool:
        return self._plant is None or self._plant.healthy()
