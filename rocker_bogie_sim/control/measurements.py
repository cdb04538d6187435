"""What the control laws see: :class:`Measurements`, the readings a real rover has (no rclpy here).

A rover measures its suspension (rocker and bogie encoders), its wheels (encoders, relative to
the link that carries each motor, as in ``joint_states``), its motor currents (``motor_states``)
and its body attitude (an IMU: pitch, pitch rate and the specific force). Nothing else reaches a
law, except the plant's true contact angles through the explicit ``oracle`` field, used only to
compare the estimator against the truth.

Frames: planar, X forward, Y up, angles counter-clockwise (the physics core's frame). The IMU is
at the body CoM G; its specific force is the acceleration less gravity in the body frame,
``R(pitch)^T (a_G + (0, g))``: at rest on flat ground (0, g).

Integrating the IMU: offline, one reading covers exactly one control period, so a law integrates
the specific force over its ``dt``. Over DDS the readings and the controller's ticks are not in
step (a tick may see no new reading, or several; the plant's readings come at uneven intervals
of simulated time when it runs late), so the controller sums each reading's acceleration times its
own interval (the readings' stamps) into ``imu_velocity_m_s``, and a law takes differences of that
(:class:`ImuVelocity`): every reading counts once, over the time it covers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics.params import WHEEL_ORDER
from ..physics.plant import Snapshot

N_WHEELS = len(WHEEL_ORDER)


@dataclass(frozen=True)
class Measurements:
    """One control period's readings (SI units); wheel tuples in WHEEL_ORDER (front, middle, rear)."""

    t_s: float
    target_m_s: float
    """The commanded forward speed (cmd_vel linear.x), m/s."""
    rocker_rad: float
    bogie_rad: float
    """Bogie angle relative to the rocker (rad)."""
    rocker_rate_rad_s: float
    bogie_rate_rad_s: float
    wheel_rel_rad_s: tuple[float, float, float]
    """Wheel speeds relative to their links (encoders; joint_states), forward rolling positive."""
    current_a: tuple[float, float, float]
    """Motor armature currents (motor_states)."""
    pitch_rad: float
    pitch_rate_rad_s: float
    specific_force_m_s2: tuple[float, float] = (0.0, 0.0)
    """IMU specific force in the body frame (x forward, y up), m/s^2."""
    oracle_contact_angle_rad: tuple[float, float, float] | None = None
    """The plant's true contact angles (comparison only; None on a real rover)."""
    imu_velocity_m_s: tuple[float, float] | None = None
    """The IMU's velocity (world x, y; m/s): the running sum of its readings' accelerations (gravity
    removed) each times its own sample interval, from the readings' stamps; only its changes mean
    anything. None: no stamped readings (offline), the law integrates the specific force over dt."""

    def problem(self) -> str | None:
        """Why these readings are unusable (one line naming the field), or None."""
        for name in ("t_s", "target_m_s", "rocker_rad", "bogie_rad", "rocker_rate_rad_s", "bogie_rate_rad_s",
                     "pitch_rad", "pitch_rate_rad_s"):
            v = getattr(self, name)
            if not math.isfinite(v):
                return f"{name} = {v} is not finite"
        for name in ("wheel_rel_rad_s", "current_a", "specific_force_m_s2"):
            values = getattr(self, name)
            for k, v in enumerate(values):
                if not math.isfinite(v):
                    label = WHEEL_ORDER[k] if len(values) == N_WHEELS else "xy"[k]
                    return f"{name}[{label}] = {v} is not finite"
        return None

    def absolute_wheel_rad_s(self) -> tuple[float, float, float]:
        """Absolute wheel speeds: relative speed less the link's rate (bogie: rocker + bogie rate)."""
        bogie = self.rocker_rate_rad_s + self.bogie_rate_rad_s
        a, b, c = self.wheel_rel_rad_s
        return (a - bogie, b - bogie, c - self.rocker_rate_rad_s)


def world_acceleration_m_s2(pitch_rad: float, specific_force_m_s2: tuple[float, float],
                            gravity_m_s2: float) -> np.ndarray:
    """The CoM's world acceleration (x, y) from an IMU reading: R(pitch) f - (0, g)."""
    c, sn = math.cos(pitch_rad), math.sin(pitch_rad)
    fx, fy = specific_force_m_s2
    return np.array([c * fx - sn * fy, sn * fx + c * fy - gravity_m_s2])


class ImuVelocity:
    """The IMU's velocity change from one of a law's readings to its next (world x, y; m/s).

    With ``imu_velocity_m_s`` (the controller node): its difference since the last call, whatever
    number of readings and ticks lay between (0 at the first call). Without it (offline): the
    specific force times ``dt_s``.
    """

    def __init__(self) -> None:
        self._last: np.ndarray | None = None

    def reset(self) -> None:
        self._last = None

    def change(self, m: Measurements, dt_s: float, gravity_m_s2: float) -> np.ndarray:
        if m.imu_velocity_m_s is None:
            self._last = None
            return dt_s * world_acceleration_m_s2(m.pitch_rad, m.specific_force_m_s2, gravity_m_s2)
        v = np.array(m.imu_velocity_m_s, dtype=float)
        dv = np.zeros(2) if self._last is None else v - self._last
        self._last = v
        return dv


def from_snapshot(s: Snapshot, target_m_s: float, accel_m_s2: tuple[float, float], gravity_m_s2: float,
                  oracle: bool = False) -> Measurements:
    """The readings of a simulated rover: ``accel_m_s2`` is the CoM's world acceleration (m/s^2)."""
    c, sn = math.cos(s.pitch), math.sin(s.pitch)
    ax, ay = accel_m_s2[0], accel_m_s2[1] + gravity_m_s2
    f = (c * ax + sn * ay, -sn * ax + c * ay)
    return Measurements(
        t_s=s.t, target_m_s=target_m_s, rocker_rad=s.joint_position[0], bogie_rad=s.joint_position[1],
        rocker_rate_rad_s=s.joint_velocity[0], bogie_rate_rad_s=s.joint_velocity[1],
        wheel_rel_rad_s=(s.joint_velocity[2], s.joint_velocity[3], s.joint_velocity[4]),
        current_a=(s.current[0], s.current[1], s.current[2]), pitch_rad=s.pitch, pitch_rate_rad_s=s.pitch_rate,
        specific_force_m_s2=f,
        oracle_contact_angle_rad=(s.contact_angle[0], s.contact_angle[1], s.contact_angle[2]) if oracle else None)
