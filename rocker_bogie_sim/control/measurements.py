"""What the control laws see: :class:`Measurements`, the readings a real rover has (no rclpy here).

A rover measures its suspension (rocker and bogie encoders), its wheels (encoders, relative to
the link that carries each motor, as in ``joint_states``), its motor currents (``motor_states``)
and its body attitude (an IMU: pitch, pitch rate and the specific force). Nothing else reaches a
law, except the plant's true contact angles through the explicit ``oracle`` field, used only to
compare the estimator against the truth.

Frames: planar, X forward, Y up, angles counter-clockwise (the physics core's frame). The IMU is
at the body CoM G; its specific force is the acceleration less gravity in the body frame,
``R(pitch)^T (a_G + (0, g))``: at rest on flat ground (0, g).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
