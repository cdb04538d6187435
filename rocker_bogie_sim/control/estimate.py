"""Contact angles from what the rover measures: joint angles and rates, IMU pitch, wheel speeds.

Without slip a wheel's centre moves along the ground's tangent at its contact point, so a
wheel's contact angle is the direction of its centre's velocity (Iagnemma & Dubowsky). Two
estimators of that velocity are here:

* :class:`ContactAngleEstimator` (the one the laws use): the CoM's velocity from the IMU (its
  specific force rotated by the pitch, gravity added back, integrated), pulled slowly towards the
  wheel odometry's speed (``odometry_gain_per_s``: the magnitude only, so a bias does not grow
  without bound; and only while the three rim speeds agree within ``ODOMETRY_SPREAD``: a wheel
  spinning at a face would pull the velocity towards a speed the rover does not have, and the
  error, added along the climb's steep direction, would stay as a tilt of the estimate); each
  wheel centre's velocity follows from it through the rigid links and the measured rates:
  ``v_C = v_G - rho_dot perp(G - C)``, ``v_B = v_C + rho_dot perp(K - C) + psi_dot perp(B - K)``,
  and A like B (``rho = pitch``, the planar differential; ``psi = pitch + beta``;
  ``perp(x, y) = (-y, x)``). Wheel slip does not enter the direction. A wheel centre
  slower than ``min_speed_m_s``, or than 30 % of its rim speed (a spinning wheel), keeps its last
  angle (a standing or stalled rover shows none); a wheel rolling backwards moves against its
  tangent. A centre moving more than 100 degrees from forward (a recoil off a face) is not taken,
  a direction is clamped to the possible +-90 degrees (a centre going up and back at a face is
  the face), and a direction more than 100 degrees from the last estimate (a bounce) is ignored
  unless it lasts 0.1 s. Without these rules the estimate ran away in closed loop with
  ``traction`` on the 0.1 m step at mu = 0.6 (docs/control.md). It starts
  from the chord under each link (B -> A for the front and middle wheels, C -> B for the rear),
  exact on flat ground and on a uniform slope.
* :class:`WheelSpeedEstimator`: Iagnemma & Dubowsky's kinematic equations with the wheel speeds
  as the centres' speeds, ``v_i = r omega_i t(alpha_i)``, and the links' rigidity:
  ``v_A - v_B = psi_dot perp(A - B)``, ``v_B - v_C = rho_dot perp(K - C) + psi_dot perp(B - K)``:
  four equations in three angles, solved by Gauss-Newton with weak priors (the previous
  estimate, and the chord). With the rover translating rigidly the equations fix only the angles'
  differences, and a few per cent of slip difference between two wheels turns the common part
  by tens of degrees: kept for comparison (docs/control.md has the figures).
"""

from __future__ import annotations

import math

import numpy as np

from ..physics.kinematics import Pose, points
from ..physics.params import RoverParams
from .measurements import ImuVelocity, Measurements

PRIOR_WEIGHT_M_S = 0.02
"""Weight of the previous estimate (m/s per rad of change)."""
CHORD_WEIGHT_M_S = 0.001
"""Weight of the chord under each link (m/s per rad)."""
GAUSS_NEWTON_ITERATIONS = 4


def _perp(v: np.ndarray) -> np.ndarray:
    return np.array([-v[1], v[0]])


def world_points(params: RoverParams, pitch_rad: float, bogie_rad: float) -> dict[str, np.ndarray]:
    """Wheel centres, pivot K and CoM G (m) with the rear wheel at the origin, from IMU pitch and bogie angle."""
    return points(params.geometry, Pose(x_C=0.0, y_C=0.0, rho=pitch_rad, beta=bogie_rad, phi=pitch_rad))


def chord_angles(pts: dict[str, np.ndarray]) -> np.ndarray:
    """The direction of the chord under each link (rad): B -> A for A and B, C -> B for C."""
    ba, cb = pts["A"] - pts["B"], pts["B"] - pts["C"]
    a = math.atan2(float(ba[1]), float(ba[0]))
    return np.array([a, a, math.atan2(float(cb[1]), float(cb[0]))])


class WheelSpeedEstimator:
    """Kinematic contact-angle estimate from the wheel speeds, one ``update`` per control period (rad, WHEEL_ORDER)."""

    def __init__(self, params: RoverParams, prior_weight_m_s: float = PRIOR_WEIGHT_M_S,
                 chord_weight_m_s: float = CHORD_WEIGHT_M_S) -> None:
        for name, v in (("prior_weight_m_s", prior_weight_m_s), ("chord_weight_m_s", chord_weight_m_s)):
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} = {v} must be a finite number > 0")
        self.params = params
        self.prior_weight = prior_weight_m_s
        self.chord_weight = chord_weight_m_s
        self.angles_rad: np.ndarray | None = None

    def reset(self) -> None:
        self.angles_rad = None

    def update(self, m: Measurements) -> np.ndarray:
        """The contact angles (rad) after these readings."""
        pts = world_points(self.params, m.pitch_rad, m.bogie_rad)
        chord = chord_angles(pts)
        if self.angles_rad is None:
            self.angles_rad = chord.copy()
        r = self.params.wheel_radius_m
        s = r * np.array(m.absolute_wheel_rad_s())
        rho_dot = m.pitch_rate_rad_s
        psi_dot = m.pitch_rate_rad_s + m.bogie_rate_rad_s
        d_ab = psi_dot * _perp(pts["A"] - pts["B"])
        d_bc = rho_dot * _perp(pts["K"] - pts["C"]) + psi_dot * _perp(pts["B"] - pts["K"])
        prev = self.angles_rad.copy()
        a = prev.copy()
        wp, wc = self.prior_weight, self.chord_weight
        for _ in range(GAUSS_NEWTON_ITERATIONS):
            c, sn = np.cos(a), np.sin(a)
            t = np.stack([c, sn], axis=1)
            dt = np.stack([-sn, c], axis=1)  # d t / d alpha
            res = np.concatenate([s[0] * t[0] - s[1] * t[1] - d_ab, s[1] * t[1] - s[2] * t[2] - d_bc,
                                  wp * (a - prev), wc * (a - chord)])
            J = np.zeros((10, 3))
            J[0:2, 0], J[0:2, 1] = s[0] * dt[0], -s[1] * dt[1]
            J[2:4, 1], J[2:4, 2] = s[1] * dt[1], -s[2] * dt[2]
            J[4:7] = wp * np.eye(3)
            J[7:10] = wc * np.eye(3)
            step = np.linalg.solve(J.T @ J, -J.T @ res)
            a = a + np.clip(step, -0.5, 0.5)
            if float(np.max(np.abs(step))) < 1e-9:
                break
        self.angles_rad = a
        return a.copy()


ODOMETRY_GAIN_PER_S = 0.05
"""How fast the IMU velocity's magnitude is pulled towards the wheel odometry's speed (1/s)."""
ODOMETRY_SPREAD = 0.2
"""The odometry pulls the velocity only while the three rim speeds r omega differ by less than this
fraction of their mean (plus ``min_speed_m_s``): the wheels roll alike."""
MIN_SPEED_M_S = 0.01
"""A wheel centre slower than this keeps its last contact angle (m/s)."""
MIN_ROLLING_FRACTION = 0.3
"""A wheel centre slower than this fraction of its rim speed r |omega| keeps its last angle: the wheel
spins (a stalled rover's centres only shake, and their direction says nothing about the ground)."""
MAX_TURN_COS = math.cos(math.radians(100.0))
"""A direction more than 100 degrees from the last estimate is a bounce (the centre moving back), not
ground: the estimate holds (a step's face turns the front wheel's angle by 90 degrees at most)."""
BOUNCE_READINGS = 10
"""... unless the turned direction lasts this many readings in a row (0.1 s at 100 Hz): then it is taken."""
MAX_ANGLE_RAD = 0.5 * math.pi
"""The physically possible range of a contact angle, +-90 degrees: the ground under a wheel is a height
profile with at most vertical faces, so its tangent never points backwards."""
BACKWARD_COS = math.cos(math.radians(100.0))
"""A centre moving more than 100 degrees away from forward (world x, in the direction its wheel rolls)
recoils or bounces: no ground has that tangent, and the reading is not taken."""


class ContactAngleEstimator:
    """Contact angles from the IMU's velocity carried to each wheel centre (rad, WHEEL_ORDER)."""

    def __init__(self, params: RoverParams, odometry_gain_per_s: float = ODOMETRY_GAIN_PER_S,
                 min_speed_m_s: float = MIN_SPEED_M_S) -> None:
        for name, v in (("odometry_gain_per_s", odometry_gain_per_s), ("min_speed_m_s", min_speed_m_s)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} = {v} must be a finite number >= 0")
        self.params = params
        self.odometry_gain = odometry_gain_per_s
        self.min_speed = min_speed_m_s
        self.angles_rad: np.ndarray | None = None
        self.velocity_m_s = np.zeros(2)
        """The CoM's estimated world velocity (m/s)."""
        self._t_s: float | None = None
        self._turned = [0, 0, 0]
        self._imu = ImuVelocity()

    def reset(self) -> None:
        self.angles_rad = None
        self.velocity_m_s = np.zeros(2)
        self._t_s = None
        self._turned = [0, 0, 0]
        self._imu.reset()

    def update(self, m: Measurements) -> np.ndarray:
        """The contact angles (rad) after these readings (the time step from ``m.t_s``)."""
        p = self.params
        pts = world_points(p, m.pitch_rad, m.bogie_rad)
        if self.angles_rad is None:
            self.angles_rad = chord_angles(pts)
        dt = 0.0 if self._t_s is None else max(m.t_s - self._t_s, 0.0)
        self._t_s = m.t_s
        c, sn = math.cos(m.pitch_rad), math.sin(m.pitch_rad)
        v = self.velocity_m_s + self._imu.change(m, dt, p.gravity_m_s2)
        rims = p.wheel_radius_m * np.array(m.absolute_wheel_rad_s())
        odo = float(np.mean(rims))
        speed = float(np.hypot(*v))
        direction = v / speed if speed > 1e-9 else np.array([c, sn])
        if float(np.ptp(rims)) <= ODOMETRY_SPREAD * abs(odo) + self.min_speed:
            # the wheels roll alike: the odometry is worth trusting (a wheel spinning at a face, or one
            # stopped, would pull the velocity towards a speed the rover does not have)
            v = v + dt * self.odometry_gain * (odo * direction - (v if speed > 1e-9 else 0.0))
        self.velocity_m_s = v
        rho_dot = m.pitch_rate_rad_s
        psi_dot = m.pitch_rate_rad_s + m.bogie_rate_rad_s
        v_c = v - rho_dot * _perp(pts["G"] - pts["C"])
        v_k = v_c + rho_dot * _perp(pts["K"] - pts["C"])
        centres = (v_k + psi_dot * _perp(pts["A"] - pts["K"]), v_k + psi_dot * _perp(pts["B"] - pts["K"]), v_c)
        a = self.angles_rad.copy()
        omega = m.absolute_wheel_rad_s()
        for j, vj in enumerate(centres):
            speed_j = float(np.hypot(*vj))
            if speed_j > max(self.min_speed, MIN_ROLLING_FRACTION * p.wheel_radius_m * abs(omega[j])):
                sign = -1.0 if omega[j] < 0.0 else 1.0  # a wheel rolling backwards moves against its tangent
                ang = math.atan2(sign * float(vj[1]), sign * float(vj[0]))
                if math.cos(ang) < BACKWARD_COS:
                    self._turned[j] = 0  # the centre recoils against its rolling: no ground says that
                    continue
                ang = max(-MAX_ANGLE_RAD, min(MAX_ANGLE_RAD, ang))
                if math.cos(ang - a[j]) > MAX_TURN_COS or self._turned[j] >= BOUNCE_READINGS:
                    a[j] = ang
                    self._turned[j] = 0
                else:  # a bounce (the centre moves back, the ground stays) unless it lasts
                    self._turned[j] += 1
        self.angles_rad = a
        return a.copy()
