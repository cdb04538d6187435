"""The ``plant`` node without ROS (no rclpy here): the backend, the command watchdog, one tick, faults.

The node (``ros/plant_node.py``) keeps only the timer, the publishers, the services and the
parameter callbacks; everything it decides is here, and unit-tested without DDS.

One tick (:meth:`PlantCore.tick`) writes the command to the backend, brings the backend up to
date (sim: whole fixed physics steps on simulated time, paced by :class:`~.ticks.PacedClock`;
hardware: poll the bus, check the feedback age), reads it and builds the
:class:`~.outputs.PlantOutputs`. A command (:meth:`PlantCore.command`) is validated and stored; with
the sim backend it also reaches the physics at once: the physics is advanced to the first step
boundary at or after the command's arrival on the paced clock, and the command acts from there, so
it waits less than one physics period instead of up to a tick. That delay (simulated time between
the arrival and the step it acts from) is measured for every command and reported per status
window (``command_delay_p50_ms``, ``command_delay_p99_ms``); a hardware backend gets its command at
the next tick (it sends at its own rate) and reports 0, as does a window without commands (not nan:
a status message then still equals itself).
A watchdog holds every motor at 0 V when commands stop for ``command_timeout_s``; malformed
commands are rejected whole, counted and warned about at a limited rate. A backend fault holds
every wheel at 0 V and clears only when the feedback is back and :meth:`PlantCore.reset_fault` is
called; the wheels then wait for the next command. Log lines go to the ``log(level, message)``
callback (level ``info``, ``warning`` or ``error``); repeated warnings are throttled here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from ..errors import RockerBogieError
from .base import Backend, Feedback, State
from .checks import backend_options, command_volts, validate_command, validate_steering
from .errors import BackendFault, HalError
from .outputs import OutputBuilder, PlantOutputs
from .registry import backend_class
from .ticks import CATCH_UP_TICKS, PacedClock, TickStats

if TYPE_CHECKING:
    from ..physics.params import RoverParams
    from ..physics.spatial.params3d import Rover3DParams

Log = Callable[[str, str], None]


class PlantConfigError(RockerBogieError):
    """A parameter of the plant node is invalid."""


def start_backend(params: RoverParams, cfg: Mapping[str, Any], params3d: Rover3DParams | None = None) -> Backend:
    """Build, configure and activate the backend the parameters choose (closed again if any of it fails).
    ``model`` spatial builds the backend's spatial variant (``from_options3d``) from ``params3d``."""
    name = cfg["backend"]
    try:
        cls = backend_class(name)
    except ImportError as exc:
        raise PlantConfigError(f"parameter 'backend' = '{name}': the backend cannot be loaded ({exc})") from None
    if not cls.simulated and cfg["real_time_factor"] != 1.0:
        raise PlantConfigError(f"parameter 'real_time_factor' = {cfg['real_time_factor']:g}: backend "
                               f"'{name}' runs in real time (1.0 only)")
    options = backend_options(cfg, bool(cls.simulated))
    if cfg.get("model", "planar") == "spatial":
        if params3d is None:
            raise PlantConfigError("model spatial needs the spatial rover parameters")
        backend: Backend = cls.from_options3d(params3d, options)
    else:
        backend = cls.from_options(params, options)
    try:
        backend.configure()
        backend.activate()
    except BaseException:
        backend.close()
        raise
    return backend


class PlantCore:
    """The plant node's state and decisions; every ``now_s`` is the caller's monotonic clock (s)."""

    def __init__(self, params: RoverParams, cfg: dict[str, Any], backend: Backend, now_s: float, log: Log,
                 params3d: Rover3DParams | None = None) -> None:
        self.params, self.cfg, self.backend, self._log = params, cfg, backend, log
        self.simulated = bool(backend.simulated)
        self.accepted = self.rejected = self.backend_errors = 0
        self.wheels: tuple[str, ...] = tuple(backend.wheel_names)
        self.steered: tuple[str, ...] = tuple(backend.steered)
        self.steering_accepted = 0
        self.volts = [0.0] * len(self.wheels)
        self.last_command_s = -math.inf
        self.watchdog_active = True
        self.feedback: Feedback | None = None
        self._reported_fault: str | None = None
        self._outputs = OutputBuilder(params, self.wheels, self.steered, params3d)
        self._time0 = backend.time_s
        self.resets = 0  # the rover put back at its start (~/reset, or after a blow-up)
        self._time_before_resets_s = 0.0  # simulated time run before the last reset
        self.clock = PacedClock(cfg["real_time_factor"], cfg["physics_rate_hz"] / cfg["publish_rate_hz"])
        self.sync(now_s)
        self._first_tick = True
        self.stats = TickStats(1.0 / cfg["publish_rate_hz"], now_s, self.backend_time())
        self._said: dict[str, float] = {}

    def _say(self, level: str, message: str, throttle_s: float = 0.0, key: str = "") -> None:
        if throttle_s > 0.0:
            now = time.monotonic()
            if now - self._said.get(key, -math.inf) < throttle_s:
                return
            self._said[key] = now
        self._log(level, message)

    def backend_time(self) -> float:
        """Seconds on the backend's clock since start (simulated time for sim, since its last reset)."""
        return self.backend.time_s if self.simulated else self.backend.time_s - self._time0

    def stamp_time(self) -> float:
        """Seconds on the backend's clock since start, never going back: a reset does not rewind it."""
        return self._time_before_resets_s + self.backend_time()

    def _restart(self) -> None:
        """Reset the backend; the stamps run on from where they were (the pose jumps, the time does not)."""
        before = self.backend_time()
        self.backend.reset()
        self._time_before_resets_s += before
        self.resets += 1

    def sync(self, now_s: float) -> None:
        self.clock.sync(now_s, self.backend.time_s)

    # ----------------------------------------------------------------- inputs
    def command(self, names: list[str], volts: list[float], now_s: float) -> bool:
        """Take a wheel_voltages command (names, volts); False if it was rejected."""
        problem = validate_command(names, volts, self.wheels)
        if problem is not None:
            self.rejected += 1
            self._say("warning", f"rejected wheel_voltages ({self.rejected} so far): {problem}", 2.0, "rejected")
            return False
        self.volts = command_volts(names, volts, self.cfg["voltage_limit"], self.wheels)
        self.last_command_s = now_s
        self.accepted += 1
        if self.watchdog_active and self.accepted > 1:
            self._say("info", "commands resumed")
        self.watchdog_active = False
        self._apply_now(now_s)
        return True

    def steer(self, names: list[str], angles_rad: list[float], now_s: float) -> bool:
        """Take a steering_angles command (names of steered wheels, angles in rad; the wheels not named
        hold); False if it was rejected (counted with the rejected wheel_voltages). The angles reach the
        physics at once (as a voltage command does); they are clamped to the servos' angle limit."""
        problem = validate_steering(names, angles_rad, self.steered)
        if problem is not None:
            self.rejected += 1
            self._say("warning", f"rejected steering_angles ({self.rejected} commands rejected so far): {problem}",
                      2.0, "rejected_steering")
            return False
        current = dict(zip(self.steered, self.backend.steer_rad, strict=True))
        current.update(zip(names, angles_rad, strict=True))
        self._apply_now(now_s, write=False)
        try:
            self.backend.steer([current[n] for n in self.steered])
        except HalError as exc:
            self._backend_error("steer", exc)
            return False
        self.steering_accepted += 1
        return True

    def _apply_now(self, now_s: float, write: bool = True) -> None:
        """sim: advance the physics to the first step boundary at or after the command's arrival, apply it
        from there, and record the delay (before the first tick the clock is not running: the tick applies it)."""
        if not self.simulated or self._first_tick or self.backend.state is not State.ACTIVE:
            return
        arrival_s = self.clock.target(now_s)
        dt_s = 1.0 / self.cfg["physics_rate_hz"]
        t_s = self.backend.time_s
        steps = max(0, math.ceil((arrival_s - t_s) / dt_s - 1e-9))
        if steps > 0:  # capped (a stall): the tick counts the overrun and resynchronises
            self._call("update", self.backend.update, t_s + steps * dt_s, self.clock.max_steps())
        if write:
            self._write(self.volts)
        self.stats.command_delay(abs(self.backend.time_s - arrival_s) * 1000.0)

    def reset(self, now_s: float) -> tuple[bool, str]:
        """Put the simulated rover back at its start: (success, message)."""
        if not self.simulated:
            return False, (f"backend '{self.cfg['backend']}' drives real wheels: the rover cannot be put back; "
                           f"~/reset_fault clears a fault")
        try:
            self._restart()
        except HalError as exc:
            return False, str(exc)
        self.sync(now_s)
        message = (f"rover back at x_rear = {self.cfg['x_rear_m']:g} m (reset {self.resets}): the odometry pose "
                   f"jumps, the stamps run on")
        self._say("info", message)
        return True, message

    def reset_fault(self) -> tuple[bool, str]:
        """Clear a backend fault if its cause is gone: (success, message)."""
        was = self.backend.fault
        if not self.backend.reset_fault():
            return False, f"fault persists: {self.backend.fault}"
        if was is None:
            return True, "no fault"
        # Wheels move again only on a command sent after the reset.
        self.watchdog_active = True
        self.last_command_s = -math.inf
        message = f"fault cleared ({was}); motors at 0 V until the next command"
        self._say("info", message)
        self._reported_fault = None
        return True, message

    # ----------------------------------------------------------------- loop
    def tick(self, now_s: float) -> tuple[PlantOutputs | None, bool]:
        """One timer tick: (the outputs, or None when the backend could not be read; True on a new fault)."""
        if self._first_tick:  # start the simulated clock at the first tick, not at construction
            self._first_tick = False
            self.sync(now_s)
        self.stats.tick(now_s)
        timeout = self.cfg["command_timeout_s"]
        if not self.watchdog_active and now_s - self.last_command_s > timeout:
            self.watchdog_active = True
            self._say("warning", f"no wheel_voltages for {timeout:g} s: motors at 0 V")
        self._write([0.0] * len(self.wheels) if self.watchdog_active else self.volts)
        if self.simulated:
            capped = self._call("update", self.backend.update, self.clock.target(now_s), self.clock.max_steps())
        else:
            capped = self._call("update", self.backend.update, now_s, CATCH_UP_TICKS)
        if capped:
            self._say("warning", f"physics fell behind its target time ({self.stats.overrun()} overruns)", 5.0,
                      "overrun")
            self.sync(now_s)
        if not self.backend.healthy():
            self._say("error", "the plant blew up (non-finite state): reset to the start")
            self._restart()
            self.sync(now_s)
        fb = self._call("read", self.backend.read)
        if fb is None:
            return None, False
        self.feedback = fb
        new_fault = self._check_fault()
        out = self._outputs.build(fb)
        if out.problem is not None:
            self._say("warning", out.problem, 5.0, "estimate")
        return out, new_fault

    def _write(self, volts: list[float]) -> None:
        if self.backend.state is not State.ACTIVE:  # FAULT: the backend holds 0 V itself
            return
        try:
            self.backend.write(volts)
        except BackendFault:
            pass  # entered the fault inside write: reported by _check_fault
        except HalError as exc:
            self._backend_error("write", exc)

    def _call(self, what: str, method: Callable[..., Any], *args: Any) -> Any:
        """``method(*args)``; a HalError is counted and warned about, and gives None."""
        try:
            return method(*args)
        except HalError as exc:
            self._backend_error(what, exc)
            return None

    def _backend_error(self, what: str, exc: HalError) -> None:
        self.backend_errors += 1
        self._say("warning", f"backend {what} failed ({self.backend_errors} errors so far): {exc}", 2.0, "backend")

    def _check_fault(self) -> bool:
        fault = self.backend.fault
        if fault == self._reported_fault:
            return False
        self._reported_fault = fault
        if fault is None:
            return False
        self._say("error", f"backend fault: {fault}; motors at 0 V until the feedback is back and ~/reset_fault is "
                           f"called")
        return True

    def startup_line(self) -> str:
        """The log line of a node that is up: backend, where it runs, rates."""
        c = self.cfg
        if self.simulated:
            plant = getattr(self.backend, "plant", None)
            equations = f" ({plant.model.engine} equations)" if plant is not None else ""
            where = f"terrain {c['terrain']}, physics {c['physics_rate_hz']:g} Hz"
        else:
            equations = ""
            id_text = getattr(self.backend, "id_text", None)
            ids = id_text() if callable(id_text) else c["can.ids"]
            where = (f"CAN {c['can.interface']}:{c['can.channel']}, ids {ids}, "
                     f"feedback timeout {c['can.feedback_timeout_s']:g} s")
        return (f"plant up: backend {c['backend']}{equations}, {where}, publishing {c['publish_rate_hz']:g} Hz, "
                f"real-time factor {c['real_time_factor']:g}")

    # ----------------------------------------------------------------- status
    def status(self, now_s: float) -> tuple[float, dict[str, Any]]:
        """End the 1 s status window: (its real-time factor, the PlantStatus fields)."""
        t_s, s = self.backend_time(), self.stats
        rtf = s.close_window(now_s, t_s)
        return rtf, {"backend": self.cfg["backend"], "sim_time": t_s, "real_time_factor": max(rtf, 0.0),
                     "commands_accepted": self.accepted, "commands_rejected": self.rejected, "overruns": s.overruns,
                     "watchdog_active": self.watchdog_active, "tick_jitter_p50_ms": s.p50_ms,
                     "tick_jitter_p99_ms": s.p99_ms, "ticks": s.ticks, "ticks_late_2ms": s.late,
                     "command_delay_p50_ms": s.command_p50_ms, "command_delay_p99_ms": s.command_p99_ms}

    def idle_message(self) -> str:
        if self.accepted == 0:
            return "idle: no wheel_voltages yet, motors at 0 V"
        return f"idle: no wheel_voltages for {self.cfg['command_timeout_s']:g} s, motors at 0 V"

    def diagnostics(self, rtf: float) -> tuple[str, str, dict[str, str]]:
        """(level OK | WARN | ERROR, message, key/value pairs) for /diagnostics."""
        fault, overruns = self.backend.fault, self.stats.overruns
        if fault is not None:
            level, message = "ERROR", f"fault: {fault}"
        elif overruns:
            level, message = "WARN", f"physics fell behind its target time ({overruns} overruns)"
        elif self.watchdog_active:  # idle: no commands, 0 V, as it should be
            level, message = "OK", self.idle_message()
        else:
            level, message = "OK", "running"
        values = {"sim_time_s": f"{self.backend_time():.3f}", "real_time_factor": f"{rtf:.3f}",
                  "commands_accepted": str(self.accepted), "commands_rejected": str(self.rejected),
                  "overruns": str(overruns), "watchdog_active": str(self.watchdog_active),
                  "tick_jitter_p99_ms": f"{self.stats.p99_ms:.3f}", "backend_state": self.backend.state.value,
                  "command_delay_p50_ms": f"{self.stats.command_p50_ms:.3f}",
                  "command_delay_p99_ms": f"{self.stats.command_p99_ms:.3f}",
                  "fault": fault or "", "backend_errors": str(self.backend_errors), "resets": str(self.resets)}
        fb = self.feedback
        if fb is not None and not self.simulated:
            for name, w in zip(self.wheels, fb.wheels, strict=True):
                values[f"{name}_feedback_age_s"] = f"{w.age_s:.3f}"
                values[f"{name}_bus_voltage_v"] = f"{w.bus_voltage_v:.2f}"
                values[f"{name}_temperature_c"] = f"{w.temperature_c:.1f}"
                values[f"{name}_fault_flags"] = ",".join(w.fault_flags)
        for key, value in self.backend.diagnostics().items():  # CAN: frame counters, interface, feedback ages
            values.setdefault(f"backend_{key}", value)
        return level, message, values
