"""The one small backend interface: voltages in, per-wheel measurements out (no rclpy).

A backend's life follows ros2_control's hardware lifecycle::

    UNCONFIGURED --configure()--> INACTIVE --activate()--> ACTIVE
         ACTIVE --deactivate()--> INACTIVE;   any --close()--> CLOSED;   ACTIVE --fault--> FAULT

``configure`` brings communication up (measurements can be read, nothing is commanded);
``activate`` lets commands through. The public methods below check the state and the input
and then call one narrow hook each (``_configure``, ``_activate``, ``_deactivate``,
``_close``, ``_write``, ``_read``, ``_update``), in the manner of python-can's
``BusABC.recv`` around ``_recv_internal``. ``close`` is idempotent and a backend is a
context manager. In the FAULT state every wheel is held at zero output until the cause
is gone and ``reset_fault`` is called.
"""

from __future__ import annotations

import enum
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from types import TracebackType
from typing import TYPE_CHECKING, Any, ClassVar

from ..physics.params import WHEEL_ORDER
from .errors import BackendConfigError, BackendFault, LifecycleError

if TYPE_CHECKING:
    from ..physics.params import RoverParams
    from ..physics.plant import Snapshot
    from ..physics.spatial.params3d import Rover3DParams
    from ..physics.spatial.simplant3d import Snapshot3D

N_WHEELS = 3


class State(enum.Enum):
    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    FAULT = "fault"
    CLOSED = "closed"


@dataclass(frozen=True)
class WheelFeedback:
    """What one wheel's controller last reported (SI units, at the WHEEL, after the gear)."""

    position_rad: float
    velocity_rad_s: float
    current_a: float  # motor current (A), signed
    bus_voltage_v: float  # supply voltage seen by the controller (V); nan if unknown
    temperature_c: float  # motor temperature (deg C); nan if unknown
    fault_flags: tuple[str, ...] = ()  # controller-reported faults, e.g. ("heartbeat_lost",)
    age_s: float = 0.0  # time since this wheel's newest feedback (s)


@dataclass(frozen=True)
class Feedback:
    """One read(): every wheel in WHEEL_ORDER, plus the suspension angles where measured."""

    t_s: float  # backend time of the reading: simulated time for sim, monotonic seconds for hardware
    wheels: tuple[WheelFeedback, ...]
    rocker_rad: float | None = None  # absolute rocker (body pitch) angle, if a sensor is configured
    bogie_rad: float | None = None  # bogie angle relative to the rocker, if a sensor is configured
    rocker_rate_rad_s: float | None = None
    bogie_rate_rad_s: float | None = None
    fault: str | None = None  # why the backend is in FAULT, else None
    snapshot: Snapshot | Snapshot3D | None = None  # the full simulated state (sim backends only)
    commanded_v: tuple[float, ...] = field(default=(0.0, 0.0, 0.0))  # the voltages actually applied (V)
    steer_rad: tuple[float, ...] = ()  # hardware, model spatial: the measured steering angles (steered order)
    steer_rate_rad_s: tuple[float, ...] = ()  # their rates (nan where the controller does not report one)
    steer_command_rad: tuple[float, ...] = ()  # the steering commands in force (rad)


class Backend(ABC):
    """Base class of every backend. Subclasses set ``name`` and implement the hooks."""

    name: ClassVar[str] = "abstract"
    simulated: ClassVar[bool] = False  # True: update() integrates simulated time
    wheel_names: ClassVar[tuple[str, ...]] = WHEEL_ORDER  # the drive wheels write() and read() carry, in order
    steered: ClassVar[tuple[str, ...]] = ()  # the wheels with a steering servo (steer()), in order

    @classmethod
    @abstractmethod
    def from_options(cls, params: RoverParams, options: dict[str, Any]) -> Backend:
        """Build from the rover parameters and a plain dict of options; unknown or bad options
        raise BackendConfigError naming the option."""

    @classmethod
    def from_options3d(cls, params3d: Rover3DParams, options: dict[str, Any]) -> Backend:
        """Build for the spatial rover (``model`` spatial: six drive wheels, the steering servos of
        ``steered`` commanded by ``steer``). Optional: a backend without it refuses in one line."""
        raise BackendConfigError(f"backend '{cls.name}' does not drive the spatial rover (model spatial)")

    def __init__(self) -> None:
        self._state = State.UNCONFIGURED
        self._fault: str | None = None
        self._volts: tuple[float, ...] = (0.0,) * len(self.wheel_names)
        self.steer_rad: list[float] = [0.0] * len(self.steered)  # the last steering commands (rad)

    # ----------------------------------------------------------------- lifecycle
    @property
    def state(self) -> State:
        return self._state

    @property
    def fault(self) -> str | None:
        return self._fault

    def configure(self) -> None:
        """Bring communication up; measurements can be read, nothing is commanded."""
        self._require({State.UNCONFIGURED}, "configure")
        self._configure()
        self._state = State.INACTIVE

    def activate(self) -> None:
        """Accept commands from now on."""
        self._require({State.INACTIVE}, "activate")
        self._activate()
        self._state = State.ACTIVE

    def deactivate(self) -> None:
        """Zero every wheel and stop accepting commands (communication stays up)."""
        if self._state in (State.ACTIVE, State.FAULT):
            self._volts = (0.0,) * len(self.wheel_names)
            self._deactivate()
            self._state = State.INACTIVE

    def close(self) -> None:
        """Zero every wheel (when commands were accepted) and release the hardware. Idempotent."""
        if self._state is State.CLOSED:
            return
        try:
            self.deactivate()
        finally:
            self._state = State.CLOSED
            self._close()

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # ----------------------------------------------------------------- cycle
    def write(self, volts: Sequence[float]) -> None:
        """Command each wheel's motor voltage (V), in the order of ``wheel_names``. Raises BackendFault in FAULT."""
        if self._state is State.FAULT:
            raise BackendFault(f"backend '{self.name}' is in fault ({self._fault}); reset_fault() first")
        self._require({State.ACTIVE}, "write")
        if len(volts) != len(self.wheel_names):
            raise ValueError(f"volts has {len(volts)} entries, expected {len(self.wheel_names)} "
                             f"({', '.join(self.wheel_names)})")
        for k, v in enumerate(volts):
            if not math.isfinite(v):
                raise ValueError(f"volts[{k}] ({self.wheel_names[k]}) = {v} is not finite")
        self._volts = tuple(float(v) for v in volts)
        self._write(self._volts)

    def steer(self, angles_rad: Sequence[float]) -> None:
        """Command each steering servo's angle (rad), in the order of ``steered``."""
        raise LifecycleError(f"backend '{self.name}' has no steering servos")

    def update(self, t_s: float, max_steps: int) -> bool:
        """Bring the backend up to time ``t_s`` (sim: integrate; hardware: poll the bus and check
        feedback age). Returns True when the work was capped by ``max_steps`` (fell behind)."""
        self._require({State.INACTIVE, State.ACTIVE, State.FAULT}, "update")
        return self._update(t_s, max_steps)

    def read(self) -> Feedback:
        """The newest measurements of every wheel."""
        self._require({State.INACTIVE, State.ACTIVE, State.FAULT}, "read")
        return self._read()

    def reset_fault(self) -> bool:
        """Leave FAULT (to ACTIVE) if its cause is gone; returns whether it did."""
        if self._state is not State.FAULT:
            return True
        if self._can_recover():
            self._fault = None
            self._state = State.ACTIVE
            return True
        return False

    def reset(self) -> None:
        """Put a simulated rover back at its start; hardware backends refuse (LifecycleError)."""
        raise LifecycleError(f"backend '{self.name}' cannot be reset")

    def healthy(self) -> bool:
        """False when a simulated state has gone non-finite (the node then resets); hardware: True."""
        return True

    def diagnostics(self) -> dict[str, str]:
        """Backend-specific key/value pairs for /diagnostics (counters, link state); none by default."""
        return {}

    @property
    def time_s(self) -> float:
        """The backend's clock (simulated seconds for sim, monotonic seconds for hardware)."""
        return self._time()

    # ----------------------------------------------------------------- for subclasses
    def _enter_fault(self, why: str) -> None:
        """Zero every output (through ``_zero_outputs``) and enter FAULT with a one-line reason."""
        if self._state is State.FAULT:
            return
        self._fault = why
        self._volts = (0.0,) * len(self.wheel_names)
        self._state = State.FAULT
        self._zero_outputs()

    def _require(self, allowed: set[State], what: str) -> None:
        if self._state not in allowed:
            names = ", ".join(sorted(s.value for s in allowed))
            raise LifecycleError(f"backend '{self.name}': {what}() needs state {names}, "
                                 f"but the state is {self._state.value}")

    def _configure(self) -> None:  # noqa: B027 - optional hook
        pass

    def _activate(self) -> None:  # noqa: B027 - optional hook
        pass

    def _deactivate(self) -> None:
        self._zero_outputs()

    def _close(self) -> None:  # noqa: B027 - optional hook
        pass

    def _can_recover(self) -> bool:
        return True

    @abstractmethod
    def _write(self, volts: tuple[float, ...]) -> None: ...

    @abstractmethod
    def _read(self) -> Feedback: ...

    @abstractmethod
    def _update(self, t_s: float, max_steps: int) -> bool: ...

    @abstractmethod
    def _zero_outputs(self) -> None:
        """Command zero on every wheel now (deactivate, close, fault)."""

    @abstractmethod
    def _time(self) -> float: ...
