"""The controller's building blocks without ROS (no rclpy here): the PI loop and the input checks.

:class:`WheelPI` is the wheel-speed loop of the ``speed`` and ``coordinated`` laws (``laws.py``);
:func:`twist_problem` and :func:`wheel_speeds` check what ``node_logic.LawController`` receives.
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
