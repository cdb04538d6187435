"""The controller's building blocks without ROS (no rclpy here): the PI loop and the input checks.

:class:`WheelPI` is the wheel-speed loop of the ``speed`` and ``coordinated`` laws (``laws.py``);
:func:`twist_problem` and :func:`wheel_speeds` check what ``node_logic.LawController`` receives;
:class:`EventClock` is the clock (and the joint_states hold) of both controllers, planar and spatial.
Its rules, which the controller node follows:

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


class EventClock:
    """The controller's own clock (``t_s``, s), which every input and tick advances by the time
    since the previous event on the caller's monotonic clock, at most ``MAX_DT_PERIODS`` periods
    (a clock that went back advances nothing); and the joint_states hold that runs on it.
    Shared by the planar (``node_logic.LawController``) and the spatial (``spatial.SpatialController``)
    controllers."""

    def __init__(self, period_s: float, joint_states_timeout_s: float) -> None:
        self.period_s = period_s
        self.max_dt_s = MAX_DT_PERIODS * period_s
        self.joint_states_timeout_s = joint_states_timeout_s
        self.t_s = 0.0
        self._last_event_s: float | None = None
        self._last_tick_t_s: float | None = None
        self.last_joints_s = -math.inf
        self.joints_valid = False

    def _advance(self, now_s: float) -> float:
        """Advance the clock to the event at ``now_s`` (s, the caller's clock); returns ``t_s``."""
        if self._last_event_s is not None:
            self.t_s += min(max(now_s - self._last_event_s, 0.0), self.max_dt_s)
        self._last_event_s = now_s
        return self.t_s

    def _tick_clock(self, now_s: float) -> tuple[float, float]:
        """Advance to a tick at ``now_s``: (``t_s``, the time since the previous tick on this clock, at
        most ``max_dt_s``; one period at the first tick)."""
        t = self._advance(now_s)
        previous, self._last_tick_t_s = self._last_tick_t_s, t
        return t, self.period_s if previous is None else min(t - previous, self.max_dt_s)

    def _input_hold(self, valid: bool, last_s: float, timeout_s: float, reading: str, name: str) -> str | None:
        """Why the wheels are held for one input (the last ``reading`` was rejected, or no valid ``name``
        came for ``timeout_s`` on this clock), or None."""
        if not valid:
            return f"the last {reading} was rejected"
        age = self.t_s - last_s
        return f"no valid {name} for {age:.3g} s" if age > timeout_s else None

    def _joints_hold(self) -> str | None:
        """Why the wheels are held for the joint_states, or None."""
        return self._input_hold(self.joints_valid, self.last_joints_s, self.joint_states_timeout_s,
                                "joint_states", "joint_states")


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
