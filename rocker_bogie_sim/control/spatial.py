"""The spatial rover's controller without ROS (no rclpy here): cmd_vel (v, yaw rate) to six wheel
voltages and four steering angles, behind the same input rules as the planar ``node_logic``.

Two modes:

* ``speed`` (corner steering): the Open Source Rover's inverse kinematics
  (``physics/spatial/steering.corner_steering``: the ICR on the middle axle's line, turning on the
  spot about the middle axle's midpoint at v = 0) gives the four steering angles and the six wheel
  speeds; a PI loop per wheel (:class:`~.wheel.WheelPI`, back-EMF feedforward, clamping
  anti-windup) drives each wheel to its speed. A cmd_vel whose turn needs a steering angle beyond
  ``steering.angle_limit_rad`` is rejected (the last valid one stays).
* ``skid``: no steering (the four angles 0); the left wheels at (v - w b / 2) / r, the right
  ones at (v + w b / 2) / r, b the track width: the rover turns by the speed difference alone, and
  the wheels slip sideways, so its yaw rate is below w (by how much depends on the ground).

The wheel speeds are the joint_states velocities of the six ``wheel_*`` joints (relative to their
link, as the encoders measure). The rules of ``wheel.py`` hold: a non-finite cmd_vel or a
joint_states without the wheel joints, or with a non-finite wheel velocity, is rejected; from a
rejected joint_states until the next valid one, or when none came for ``joint_states_timeout_s``,
every wheel is held at 0 V (the steering angles stay); the target is 0 after ``cmd_timeout_s``
without cmd_vel; the clock advances at most ``MAX_DT_PERIODS`` periods from one event to the next.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..physics.spatial.params3d import CORNERS, SIDE_SIGN, Rover3DParams
from ..physics.spatial.simplant3d import STEERED_NAMES, WHEEL_NAMES3D
from ..physics.spatial.steering import SteeringError, corner_steering
from .wheel import EventClock, WheelPI, wheel_speeds

SPATIAL_MODES = ("speed", "skid")
WHEEL_JOINTS3D = tuple(f"wheel_{name}" for name in WHEEL_NAMES3D)
WHEELS3D = ("AL", "AR", "BL", "BR", "CL", "CR")  # the order of WHEEL_NAMES3D


class SpatialController(EventClock):
    """cmd_vel and joint_states in, (six volts, four steering angles) out; times on the caller's clock (s)."""

    def __init__(self, params: Rover3DParams, mode: str, period_s: float, cmd_timeout_s: float,
                 joint_states_timeout_s: float, kp: float = 2.0, ki: float = 20.0,
                 voltage_limit_v: float = 12.0) -> None:
        if mode not in SPATIAL_MODES:
            raise ValueError(f"mode '{mode}' is not a spatial mode; use one of {', '.join(SPATIAL_MODES)}")
        super().__init__(period_s, joint_states_timeout_s)
        self.params, self.mode = params, mode
        m = params.planar.motor
        self.kff = m.back_emf_v_s_per_rad * m.gear_ratio
        self.loops = [WheelPI(kp, ki, self.kff, voltage_limit_v) for _ in WHEELS3D]
        self.cmd_timeout_s = cmd_timeout_s
        self.target = (0.0, 0.0)  # v (m/s), yaw rate (rad/s)
        self.last_cmd_s = -math.inf
        self.wheels: list[float] | None = None
        self.cmd_rejected = self.joints_rejected = self.held_ticks = 0
        self.steer_rad = [0.0] * len(CORNERS)

    def set_gains(self, kp: float, ki: float, voltage_limit_v: float) -> None:
        for loop in self.loops:
            loop.kp, loop.ki, loop.limit = kp, ki, voltage_limit_v

    # ----------------------------------------------------------------- inputs
    def command(self, linear: Sequence[float], angular: Sequence[float], now_s: float) -> str | None:
        """Take a cmd_vel (linear.x the forward speed, angular.z the yaw rate); why rejected, or None."""
        t = self._advance(now_s)
        for group, values in (("linear", linear), ("angular", angular)):
            for axis, v in zip("xyz", values, strict=True):
                if not math.isfinite(v):
                    self.cmd_rejected += 1
                    return f"{group}.{axis} = {v} is not finite"
        v, w = float(linear[0]), float(angular[2])
        if self.mode == "speed":
            try:
                corner_steering(self.params, v, w)
            except SteeringError as exc:
                self.cmd_rejected += 1
                return str(exc)
        self.target = (v, w)
        self.last_cmd_s = t
        return None

    def joints(self, names: Sequence[str], velocity: Sequence[float], now_s: float) -> str | None:
        """Take a joint_states (the six wheel joints' velocities); why rejected, or None."""
        t = self._advance(now_s)
        speeds, problem = wheel_speeds(names, velocity, WHEEL_JOINTS3D)
        if speeds is None:
            self.joints_rejected += 1
            self.joints_valid = False
            return problem
        self.wheels, self.last_joints_s, self.joints_valid = speeds, t, True
        return None

    # ----------------------------------------------------------------- output
    def holding(self) -> str | None:
        if self.wheels is None:
            return None
        return self._joints_hold()

    def targets(self) -> tuple[list[float], list[float]]:
        """(six wheel speeds in rad/s, four steering angles in rad) for the current target."""
        v, w = self.target if self.t_s - self.last_cmd_s <= self.cmd_timeout_s else (0.0, 0.0)
        if self.mode == "skid":
            r, half = self.params.planar.wheel_radius_m, self.params.half_track_m
            return [(v - SIDE_SIGN[k[1]] * w * half) / r for k in WHEELS3D], [0.0] * len(CORNERS)
        cmd = corner_steering(self.params, v, w)
        if v == 0.0 and w == 0.0:  # stopped: the servos hold where they are
            return [0.0] * len(WHEELS3D), list(self.steer_rad)
        return [cmd.wheel_speed_rad_s[k] for k in WHEELS3D], [cmd.steer_rad[c] for c in CORNERS]

    def tick(self, now_s: float) -> tuple[list[float], list[float]] | None:
        """(volts in WHEEL_NAMES3D order, steering angles in STEERED_NAMES order), or None before the
        first joint_states."""
        _, dt = self._tick_clock(now_s)
        if self.wheels is None:
            return None
        if self.holding() is not None:
            self.held_ticks += 1
            return [0.0] * len(WHEELS3D), list(self.steer_rad)
        speeds, self.steer_rad = self.targets()
        volts = [loop.update(target, measured, dt)
                 for loop, target, measured in zip(self.loops, speeds, self.wheels, strict=True)]
        return volts, list(self.steer_rad)


__all__ = ["SPATIAL_MODES", "STEERED_NAMES", "WHEEL_JOINTS3D", "WHEEL_NAMES3D", "SpatialController"]
