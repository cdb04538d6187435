"""A hardware-like backend for the node tests: wheels that follow an unloaded DC motor's first-order law.

It runs on the monotonic clock like a motor-controller backend, takes the plant node's ``can.*``
options, and reports a feedback timeout as a fault. The tests steer it through files named by
environment variables (it lives in another process, the plant node):

* ``HAL_TEST_SILENCE``: while this file exists no feedback arrives (its age grows);
* ``HAL_TEST_SEND_FAIL``: while this file exists a write fails: the backend enters its fault
  state and raises BackendFault;
* ``HAL_TEST_LOG``: lifecycle events and changed commands are appended to this file, one a line.

Motor law per wheel (no load, wheel and reflected rotor inertia J): J domega/dt = n k_t i,
i = (V - n k_t omega) / R, so omega relaxes to V / (n k_t) with the time constant
tau = J R / (n k_t)^2, integrated exactly over each update.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

from rocker_bogie_sim.hal import Backend, BackendConfigError, BackendFault, Feedback, WheelFeedback
from rocker_bogie_sim.physics.params import RoverParams

OPTIONS = ("interface", "channel", "bitrate", "ids", "feedback_timeout_s", "angle_sensor_id", "send_rate_hz")


def _path(variable: str) -> Path | None:
    value = os.environ.get(variable)
    return Path(value) if value else None


class FirstOrderBackend(Backend):
    name = "firstorder"
    simulated = False

    def __init__(self, params: RoverParams, feedback_timeout_s: float, angle_sensor: bool) -> None:
        super().__init__()
        m = params.motor
        self.k_n = m.torque_constant_nm_per_a * m.gear_ratio  # V s/rad at the wheel
        self.r_ohm = m.resistance_ohm
        j_eq = params.wheel_inertia_kg_m2 + m.gear_ratio ** 2 * m.rotor_inertia_kg_m2
        self.tau_s = j_eq * m.resistance_ohm / self.k_n ** 2
        self.timeout_s = feedback_timeout_s
        self.angle_sensor = angle_sensor
        self.silence, self.send_fail, self.log_path = (_path("HAL_TEST_SILENCE"), _path("HAL_TEST_SEND_FAIL"),
                                                       _path("HAL_TEST_LOG"))
        self.cmd = (0.0, 0.0, 0.0)
        self.omega = [0.0, 0.0, 0.0]
        self.theta = [0.0, 0.0, 0.0]
        self.t_last = self.t_feedback = time.monotonic()
        self.reading: tuple[WheelFeedback, ...] = ()

    @classmethod
    def from_options(cls, params: RoverParams, options: dict[str, Any]) -> FirstOrderBackend:
        unknown = sorted(set(options) - set(OPTIONS))
        if unknown:
            raise BackendConfigError(f"firstorder option '{unknown[0]}' is unknown")
        return cls(params, float(options.get("feedback_timeout_s", 0.2)), int(options.get("angle_sensor_id", -1)) >= 0)

    def _log(self, line: str) -> None:
        if self.log_path is not None:
            with self.log_path.open("a") as f:
                f.write(line + "\n")

    def _configure(self) -> None:
        self.t_last = self.t_feedback = time.monotonic()
        self._sample(self.t_last)
        self._log("configure")

    def _activate(self) -> None:
        self._log("activate")

    def _deactivate(self) -> None:
        self._zero_outputs()
        self._log("deactivate")

    def _close(self) -> None:
        self._log("close")

    def _write(self, volts: tuple[float, ...]) -> None:
        if self.send_fail is not None and self.send_fail.exists():
            self._enter_fault("send failed: no acknowledgement from the bus")
            raise BackendFault("send failed: no acknowledgement from the bus")
        if volts != self.cmd:
            self._log("write " + " ".join(f"{v:g}" for v in volts))
        self.cmd = volts

    def _zero_outputs(self) -> None:
        self.cmd = (0.0, 0.0, 0.0)
        self._log("zero")

    def _update(self, t_s: float, max_steps: int) -> bool:
        now = time.monotonic()
        dt = max(now - self.t_last, 0.0)
        self.t_last = now
        decay = math.exp(-dt / self.tau_s)
        for k in range(3):
            target = self.cmd[k] / self.k_n
            new = target + (self.omega[k] - target) * decay
            # Exact integral of omega over dt: target dt + (omega0 - target) tau (1 - decay).
            self.theta[k] += target * dt + (self.omega[k] - target) * self.tau_s * (1.0 - decay)
            self.omega[k] = new
        if self.silence is None or not self.silence.exists():
            self.t_feedback = now
            self._sample(now)
        age = now - self.t_feedback
        if self.fault is None and age > self.timeout_s and self.state.value == "active":
            self._enter_fault(f"no feedback from the wheel controllers for {age:.2f} s "
                              f"(timeout {self.timeout_s:g} s)")
        return False

    def _sample(self, now: float) -> None:
        self.reading = tuple(
            WheelFeedback(position_rad=self.theta[k], velocity_rad_s=self.omega[k],
                          current_a=(self.cmd[k] - self.k_n * self.omega[k]) / self.r_ohm, bus_voltage_v=24.0,
                          temperature_c=30.0)
            for k in range(3))

    def _read(self) -> Feedback:
        age = time.monotonic() - self.t_feedback
        wheels = tuple(WheelFeedback(position_rad=w.position_rad, velocity_rad_s=w.velocity_rad_s,
                                     current_a=w.current_a, bus_voltage_v=w.bus_voltage_v,
                                     temperature_c=w.temperature_c,
                                     fault_flags=("timeout",) if age > self.timeout_s else (), age_s=age)
                       for w in self.reading)
        angle = 0.0 if self.angle_sensor else None
        return Feedback(t_s=self.t_feedback, wheels=wheels, rocker_rad=angle, bogie_rad=angle, fault=self.fault,
                        commanded_v=self.cmd)

    def _can_recover(self) -> bool:
        fresh = time.monotonic() - self.t_feedback <= self.timeout_s
        return fresh and (self.send_fail is None or not self.send_fail.exists())

    def _time(self) -> float:
        return time.monotonic()
