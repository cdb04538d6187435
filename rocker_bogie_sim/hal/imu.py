"""The simulated IMU the plant node publishes on ``imu`` (sim backend; no rclpy here).

An IMU at the body's CoM G: pitch (counter-clockwise in the rover's plane, nose up), pitch rate,
and the specific force in the body frame (x forward, y up), ``R(pitch)^T (a_G + (0, g))`` (at rest
on flat ground (0, g)). The CoM's acceleration is the change of its velocity from one reading to
the next over the simulated time between them (the first reading, and one after the clock went
back (a reset), reads 0). Each value gets a constant bias and white Gaussian noise (standard
deviations), all 0 by default; the noise is seeded, so a run repeats.

In ROS terms (REP-103, sensor_msgs/Imu in ``base_link``): the planar X is x, Y is z; a nose-up
pitch is a negative rotation about y, so orientation = (0, sin(-pitch/2), 0, cos(-pitch/2)),
angular_velocity.y = -pitch rate, linear_acceleration = (f_x, 0, f_y): :func:`ros_imu_fields`
and its inverse :func:`planar_from_ros`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

NOISE_SEED = 12


@dataclass(frozen=True)
class ImuReading:
    t_s: float
    pitch_rad: float
    pitch_rate_rad_s: float
    specific_force_m_s2: tuple[float, float]


class ImuModel:
    """Readings from the CoM's planar state, with bias and noise."""

    def __init__(self, gravity_m_s2: float, pitch_noise_rad: float = 0.0, rate_noise_rad_s: float = 0.0,
                 accel_noise_m_s2: float = 0.0, pitch_bias_rad: float = 0.0, rate_bias_rad_s: float = 0.0,
                 accel_bias_m_s2: float = 0.0, seed: int = NOISE_SEED) -> None:
        self.g = gravity_m_s2
        self.noise = (pitch_noise_rad, rate_noise_rad_s, accel_noise_m_s2)
        self.bias = (pitch_bias_rad, rate_bias_rad_s, accel_bias_m_s2)
        self.rng = np.random.default_rng(seed)
        self._last: tuple[float, float, float] | None = None  # t, v_x, v_y

    @classmethod
    def from_parameters(cls, gravity_m_s2: float, cfg: dict[str, Any]) -> ImuModel:
        """From the plant node's ``imu_*`` parameters."""
        return cls(gravity_m_s2, cfg["imu_pitch_noise_rad"], cfg["imu_rate_noise_rad_s"], cfg["imu_accel_noise_m_s2"],
                   cfg["imu_pitch_bias_rad"], cfg["imu_rate_bias_rad_s"], cfg["imu_accel_bias_m_s2"])

    def read(self, t_s: float, pitch_rad: float, pitch_rate_rad_s: float, v_world_m_s: tuple[float, float]
             ) -> ImuReading:
        """The reading at simulated time ``t_s`` with the CoM's world velocity ``v_world_m_s``."""
        ax = ay = 0.0
        if self._last is not None and t_s > self._last[0]:
            dt = t_s - self._last[0]
            ax, ay = (v_world_m_s[0] - self._last[1]) / dt, (v_world_m_s[1] - self._last[2]) / dt
        self._last = (t_s, v_world_m_s[0], v_world_m_s[1])
        c, s = math.cos(pitch_rad), math.sin(pitch_rad)
        ay += self.g
        fx, fy = c * ax + s * ay, -s * ax + c * ay
        n_p, n_r, n_a = self.noise
        b_p, b_r, b_a = self.bias
        draw = self.rng.standard_normal(4) if any(self.noise) else np.zeros(4)
        return ImuReading(t_s, pitch_rad + b_p + n_p * float(draw[0]), pitch_rate_rad_s + b_r + n_r * float(draw[1]),
                          (fx + b_a + n_a * float(draw[2]), fy + b_a + n_a * float(draw[3])))


def ros_imu_fields(r: ImuReading) -> tuple[tuple[float, float, float, float], float, tuple[float, float, float]]:
    """(quaternion x, y, z, w), angular_velocity.y and linear_acceleration (x, y, z) of a reading."""
    half = -0.5 * r.pitch_rad
    return ((0.0, math.sin(half), 0.0, math.cos(half)), -r.pitch_rate_rad_s,
            (r.specific_force_m_s2[0], 0.0, r.specific_force_m_s2[1]))


def planar_from_ros(q_xyzw: tuple[float, float, float, float], angular_y: float,
                    accel_xyz: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """(pitch, pitch rate, f_x, f_y) in the rover's plane from a sensor_msgs/Imu's fields."""
    x, y, z, w = q_xyzw
    sin_p = 2.0 * (w * y - z * x)
    pitch = -math.asin(max(-1.0, min(1.0, sin_p))) if math.isfinite(sin_p) else math.nan  # NaN stays NaN
    return pitch, -angular_y, accel_xyz[0], accel_xyz[2]


class SpatialImu:
    """The spatial rover's IMU at G, in ``base_link``: the body orientation (the odometry's quaternion), the
    body rates, and the specific force R^T (a_G + (0, 0, g)) (at rest on flat ground (0, 0, g)), a_G from the
    change of the CoM's world velocity between readings as in :class:`ImuModel` (0 at the first reading and
    after a reset). The ``imu_rate_*`` and ``imu_accel_*`` noise and biases apply per axis. The orientation
    is the true one turned by a small rotation in the body frame, the rotation vector (rad) of a constant
    bias ``imu_orientation_bias_rad`` about each axis plus white noise of standard deviation
    ``imu_orientation_noise_rad`` per axis (the ``imu_pitch_*`` ones are the planar model's); it draws from
    its own seeded generator, so adding it leaves the rates' and accelerations' noise as it was."""

    def __init__(self, gravity_m_s2: float, rate_noise_rad_s: float = 0.0, accel_noise_m_s2: float = 0.0,
                 rate_bias_rad_s: float = 0.0, accel_bias_m_s2: float = 0.0, seed: int = NOISE_SEED,
                 orientation_noise_rad: float = 0.0, orientation_bias_rad: float = 0.0) -> None:
        self.g = gravity_m_s2
        self.noise = (rate_noise_rad_s, accel_noise_m_s2)
        self.bias = (rate_bias_rad_s, accel_bias_m_s2)
        self.orientation_noise_rad = orientation_noise_rad
        self.orientation_bias_rad = orientation_bias_rad
        self.rng = np.random.default_rng(seed)
        self.rng_orientation = np.random.default_rng(seed + 1)
        self._last: tuple[float, np.ndarray] | None = None

    @classmethod
    def from_parameters(cls, gravity_m_s2: float, cfg: dict[str, Any]) -> SpatialImu:
        return cls(gravity_m_s2, cfg["imu_rate_noise_rad_s"], cfg["imu_accel_noise_m_s2"], cfg["imu_rate_bias_rad_s"],
                   cfg["imu_accel_bias_m_s2"], orientation_noise_rad=cfg["imu_orientation_noise_rad"],
                   orientation_bias_rad=cfg["imu_orientation_bias_rad"])

    def orientation_covariance(self) -> list[float]:
        """sensor_msgs/Imu's orientation_covariance (row-major 3 x 3, rad^2): the noise's variance per axis."""
        v = self.orientation_noise_rad ** 2
        return [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v]

    def _orientation(self, q_xyzw: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        """``q_xyzw`` turned by the bias and a noise draw (a rotation vector in the body frame)."""
        if not (self.orientation_noise_rad or self.orientation_bias_rad):
            return q_xyzw
        rv = self.orientation_bias_rad + self.orientation_noise_rad * self.rng_orientation.standard_normal(3)
        angle = float(np.linalg.norm(rv))
        if angle == 0.0:
            return q_xyzw
        ex, ey, ez = (float(c) * math.sin(0.5 * angle) / angle for c in rv)
        ew = math.cos(0.5 * angle)
        x, y, z, w = q_xyzw  # q * e: the error rotation applied in the body frame
        return (w * ex + x * ew + y * ez - z * ey, w * ey - x * ez + y * ew + z * ex,
                w * ez + x * ey - y * ex + z * ew, w * ew - x * ex - y * ey - z * ez)

    def read(self, t_s: float, o: Any) -> tuple[tuple[float, float, float, float], tuple[float, float, float],
                                                 tuple[float, float, float]]:
        """(quaternion x, y, z, w; angular velocity; linear acceleration) of an :class:`~.outputs.Odometry3D`."""
        x, y, z, w = o.quaternion_xyzw
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        v_world = R @ np.asarray(o.velocity_m_s, dtype=float)
        a = np.zeros(3)
        if self._last is not None and t_s > self._last[0]:
            a = (v_world - self._last[1]) / (t_s - self._last[0])
        self._last = (t_s, v_world)
        a[2] += self.g
        f = R.T @ a
        n_r, n_a = self.noise
        b_r, b_a = self.bias
        draw = self.rng.standard_normal(6) if any(self.noise) else np.zeros(6)
        rates = tuple(float(v) + b_r + n_r * float(draw[k]) for k, v in enumerate(o.angular_velocity_rad_s))
        accel = tuple(float(v) + b_a + n_a * float(draw[3 + k]) for k, v in enumerate(f))
        return self._orientation((x, y, z, w)), rates, accel  # type: ignore[return-value]
