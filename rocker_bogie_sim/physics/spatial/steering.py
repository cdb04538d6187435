"""Corner steering: the Open Source Rover's inverse kinematics, in the body frame on level ground.

The instantaneous centre of rotation (ICR) lies on the line of the middle axle (the middle
wheels B are not steered). The command is (v, yaw rate): v (m/s) is the forward speed of the
middle axle's midpoint M, the yaw rate w (rad/s) counter-clockwise seen from above. The ICR is
at M + (0, v / w) (left of the rover for v / w > 0); w = 0 drives straight; v = 0 with w != 0
turns on the spot about M.

Each wheel i, at (x_i, y_i) from M in the body frame, moves with the rigid body: its centre's
velocity is (v - w y_i, w x_i) = w z x (p_i - ICR), perpendicular to its line to the ICR, of
magnitude |w| times its distance to the ICR. Its steering angle points its rolling direction
along that velocity (folded into (-90, 90] degrees: a wheel may roll backwards), and its wheel
speed (rad/s, the planar convention: positive rolls forward) is the velocity's component along
the rolling direction over the wheel radius. A wheel exactly at the ICR keeps angle 0, speed 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...errors import RockerBogieError
from ..params import WHEEL_NAMES
from .kinematics3d import WHEELS3D
from .params3d import CORNERS, SIDE_SIGN, Rover3DParams


class SteeringError(RockerBogieError, ValueError):
    """A steering command is out of range (names the field)."""


SIDE_NAMES = {"L": "left", "R": "right"}


def wheel_name(wheel: str) -> str:
    """``AL`` -> ``front_left``."""
    return f"{WHEEL_NAMES[wheel[0]]}_{SIDE_NAMES[wheel[1]]}"


@dataclass(frozen=True)
class SteeringCommand:
    """Four corner-steering angles (rad) and six wheel speeds (rad/s) for one (v, yaw rate)."""

    v_m_s: float
    yaw_rate_rad_s: float
    steer_rad: dict[str, float]  # AL, AR, CL, CR
    wheel_speed_rad_s: dict[str, float]  # AL, AR, BL, BR, CL, CR

    @property
    def icr_y_m(self) -> float:
        """Lateral position of the ICR from the middle axle's midpoint (m); inf when driving straight."""
        return self.v_m_s / self.yaw_rate_rad_s if self.yaw_rate_rad_s != 0.0 else math.inf


def wheel_positions(params: Rover3DParams) -> dict[str, tuple[float, float]]:
    """Each wheel's (x, y) from the middle axle's midpoint M in the body frame, nominal pose (m)."""
    g = params.planar.geometry
    out = {}
    for w in WHEELS3D:
        x = getattr(g, w[0])[0] - g.B[0]
        out[w] = (float(x), SIDE_SIGN[w[1]] * params.half_track_m)
    return out


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SteeringError(f"steering {name} must be a finite number, got {value!r}")
    return float(value)


def corner_steering(params: Rover3DParams, v_m_s: float, yaw_rate_rad_s: float) -> SteeringCommand:
    """The four steering angles and six wheel speeds for (v, yaw rate) (module docstring).

    A command that needs a steering angle beyond ``steering.angle_limit_rad`` raises
    :class:`SteeringError` naming the wheel.
    """
    v = _finite("v_m_s", v_m_s)
    w = _finite("yaw_rate_rad_s", yaw_rate_rad_s)
    r = params.planar.wheel_radius_m
    limit = params.steering.angle_limit_rad
    steer: dict[str, float] = {}
    speed: dict[str, float] = {}
    for wheel, (x, y) in wheel_positions(params).items():
        vx, vy = v - w * y, w * x
        if vx == 0.0 and vy == 0.0:
            sigma = 0.0
        else:
            sigma = math.atan2(vy, vx)
            if sigma > 0.5 * math.pi:
                sigma -= math.pi
            elif sigma <= -0.5 * math.pi:
                sigma += math.pi
        if wheel in CORNERS:
            if abs(sigma) > limit + 1e-12:
                raise SteeringError(f"steering: v = {v:g} m/s at yaw rate {w:g} rad/s needs {sigma:.4g} rad at the "
                                    f"{wheel_name(wheel)} wheel, beyond steering.angle_limit_rad = {limit:g}")
            steer[wheel] = sigma
        speed[wheel] = (vx * math.cos(sigma) + vy * math.sin(sigma)) / r
    return SteeringCommand(v_m_s=v, yaw_rate_rad_s=w, steer_rad=steer, wheel_speed_rad_s=speed)


def yaw_rate_for_radius(v_m_s: float, radius_m: float) -> float:
    """The yaw rate (rad/s) of a turn of radius R (m, about a centre on the middle axle's line; R > 0 left)."""
    radius = _finite("radius_m", radius_m)
    if radius == 0.0:
        raise SteeringError("steering radius_m must not be 0 (turning on the spot is v = 0 with a yaw rate)")
    return _finite("v_m_s", v_m_s) / radius


def radius_for_steer(params: Rover3DParams, steer_rad: float) -> float:
    """The turning radius (m, from the middle axle's midpoint) of a constant steering angle, taken as the
    angle of a virtual front wheel on the rover's centre line (the bicycle model): R = (x_A - x_B) / tan."""
    s = _finite("steer_rad", steer_rad)
    limit = params.steering.angle_limit_rad
    if s == 0.0 or abs(s) >= min(limit, 0.5 * math.pi):
        raise SteeringError(f"steering angle {s:g} rad is out of range: use 0 < |steer| < {min(limit, 0.5 * math.pi):g}"
                            f" (0 drives straight)")
    g = params.planar.geometry
    return (g.A[0] - g.B[0]) / math.tan(s)
