"""The controller's logic without ROS (no rclpy here): input checks, the PI loops, the output rule.

``SpeedController`` decides what the ``controller`` node publishes on each tick:

* a ``cmd_vel`` with any non-finite component, or a non-zero angular.z, is rejected and the
  last valid command stays (it times out after ``cmd_timeout_s`` like any other);
* a ``joint_states`` whose wheel joints have a non-finite velocity is rejected whole, and so is
  one without the wheel joints. Positions are not used (the plant publishes NaN for a wheel
  position its motor controller has not reported, e.g. a VESC without STATUS_5 frames).
  From a rejected measurement until the next valid one every wheel is held at 0 V with the
  integrators frozen; the same when the last valid measurement is older than
  ``measurement_timeout_s`` (the plant stopped publishing). A non-finite number never reaches
  the output;
* the integrators, and the timeouts, run on the controller's own clock, which advances at most
  ``MAX_DT_PERIODS`` control periods from one event to the next: a pause of the process
  (SIGSTOP, a swap storm) neither winds the integrators up nor times the command out under
  it, so the first tick after a pause continues from where the controller stopped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

MAX_DT_PERIODS = 5.0
"""The controller's clock advances at most this many control periods from one event to the next."""


class WheelPI:
    """PI speed loop with back-EMF feedforward and clamping anti-windup (volts from rad/s)."""

    def __init__(self, kp: float, ki: float, feedforward_v_per_rad_s: float, limit_v: float) -> None:
        self.kp, self.ki, self.kff, self.limit = kp, ki, feedforward_v_per_rad_s, limit_v
        self.integral = 0.0

    def update(self, target: float, measured: float, dt: float) -> float:
        error = target - measured
        unclamped = self.kff * target + self.kp * error + self.ki * (self.integral + error * dt)
        out = max(-self.limit, min(self.limit, unclamped))
        if out == unclamped or (unclamped > self.limit and error < 0) or (unclamped < -self.limit and error > 0):
            self.integral += error * dt  # integrate only when it does not push further into saturation
        return out


def twist_problem(linear: Sequence[float], angular: Sequence[float]) -> str | None:
    """Why a cmd_vel (linear x, y, z; angular x, y, z) is rejected (one line), or None."""
    for group, values in (("linear", linear), ("angular", angular)):
        for axis, v in zip("xyz", values, strict=True):
            if not math.isfinite(v):
                return f"{group}.{axis} = {v} is not finite"
    if angular[2] != 0.0:
        return f"angular.z = {angular[2]:g}: the planar rover drives straight only"
    return None


def wheel_speeds(names: Sequence[str], velocity: Sequence[float],
                 joints: Sequence[str]) -> tuple[list[float] | None, str | None]:
    """The velocities (rad/s) of ``joints`` from a joint_states message, or (None, why it is rejected)."""
    names = list(names)
    speeds = []
    for joint in joints:
        if joint not in names:
            return None, f"no joint '{joint}' in name"
        k = names.index(joint)
        if k >= len(velocity):
            return None, f"no velocity for '{joint}' ({len(velocity)} velocities for {len(names)} names)"
        v = float(velocity[k])
        if not math.isfinite(v):
            return None, f"velocity of '{joint}' = {v} is not finite"
        speeds.append(v)
    return speeds, None


class SpeedController:
    """Per-wheel PI speed loops fed by validated commands and measurements.

    Every method takes ``now_s``, the caller's monotonic clock (s). The controller keeps its own
    clock from it, which advances by at most ``MAX_DT_PERIODS`` control periods from one event
    (tick or message) to the next: the integrators and the command and measurement timeouts
    count the time the controller ran, so a pause of the process neither winds the integrators
    up nor makes the command time out under it.
    """

    def __init__(self, kp: float, ki: float, feedforward_v_per_rad_s: float, limit_v: float, wheel_radius_m: float,
                 n_wheels: int, period_s: float, cmd_timeout_s: float, measurement_timeout_s: float) -> None:
        self.loops = [WheelPI(kp, ki, feedforward_v_per_rad_s, limit_v) for _ in range(n_wheels)]
        self.radius_m = wheel_radius_m
        self.period_s = period_s
        self.max_dt_s = MAX_DT_PERIODS * period_s
        self.cmd_timeout_s = cmd_timeout_s
        self.measurement_timeout_s = measurement_timeout_s
        self.target_m_s = 0.0
        self.last_cmd_s = -math.inf
        self.speeds: list[float] | None = None
        self.last_measurement_s = -math.inf
        self.measurement_valid = False
        self.cmd_rejected = 0
        self.measurements_rejected = 0
        self.held_ticks = 0
        """Ticks that published 0 V because the measurement was rejected or stale."""
        self.t_s = 0.0
        """The controller's clock (s): the time it ran."""
        self._last_event_s: float | None = None
        self._last_tick_t_s: float | None = None

    def _advance(self, now_s: float) -> float:
        if self._last_event_s is not None:
            self.t_s += min(max(now_s - self._last_event_s, 0.0), self.max_dt_s)
        self._last_event_s = now_s
        return self.t_s

    def command(self, linear: Sequence[float], angular: Sequence[float], now_s: float) -> str | None:
        """Take a cmd_vel; returns why it was rejected, or None."""
        t = self._advance(now_s)
        problem = twist_problem(linear, angular)
        if problem is not None:
            self.cmd_rejected += 1
            return problem
        self.target_m_s = float(linear[0])
        self.last_cmd_s = t
        return None

    def measure(self, names: Sequence[str], velocity: Sequence[float], joints: Sequence[str],
                now_s: float) -> str | None:
        """Take a joint_states; returns why it was rejected, or None."""
        t = self._advance(now_s)
        speeds, problem = wheel_speeds(names, velocity, joints)
        if speeds is None:
            self.measurements_rejected += 1
            self.measurement_valid = False
            return problem
        self.speeds = speeds
        self.last_measurement_s = t
        self.measurement_valid = True
        return None

    def holding(self) -> str | None:
        """Why the wheels are held at 0 V (one line), or None while the loops run (as of the last event)."""
        if self.speeds is None:
            return None
        if not self.measurement_valid:
            return "the last joint_states was rejected"
        age = self.t_s - self.last_measurement_s
        if age > self.measurement_timeout_s:
            return f"no valid joint_states for {age:.3g} s"
        return None

    def tick(self, now_s: float) -> list[float] | None:
        """The wheel voltages to publish now, or None before the first valid measurement."""
        t = self._advance(now_s)
        previous, self._last_tick_t_s = self._last_tick_t_s, t
        if self.speeds is None:
            return None
        if self.holding() is not None:
            self.held_ticks += 1
            return [0.0] * len(self.loops)
        dt = self.period_s if previous is None else min(t - previous, self.max_dt_s)
        v = self.target_m_s if t - self.last_cmd_s <= self.cmd_timeout_s else 0.0
        target = v / self.radius_m
        volts = [loop.update(target, w, dt) for loop, w in zip(self.loops, self.speeds, strict=True)]
        if not all(math.isfinite(u) for u in volts):  # cannot happen with finite inputs; never send one
            self.held_ticks += 1
            return [0.0] * len(self.loops)
        return volts
