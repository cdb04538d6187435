"""What the plant node publishes on each tick, without ROS: :class:`PlantOutputs` (no rclpy here).

One value, built from either source, so that the node has one way to publish:

* the sim backend: the full simulated :class:`~rocker_bogie_sim.physics.plant.Snapshot` (joint
  states, odometry at the body CoM, contact forces, motors);
* a hardware backend: its :class:`~rocker_bogie_sim.hal.base.Feedback`. Joint states are the measured
  ones; odometry integrates the wheel speeds along the measured pitch (none until a reading with
  finite speeds and currents); contact forces are estimated from the motor currents and the
  quasi-static model (``estimated`` true, slip NaN), none when the reading is not finite or the
  model cannot hold the pose (``problem`` says why).

Odometry is planar: ``x_m`` forward, ``z_m`` up, ``pitch_rad`` counter-clockwise in the rover's
plane; velocities in the body frame. Its covariances are 6 x 6, row-major, in the ROS order (x, y,
z, rotation about x, y, z; y is across the rover's plane, z up), diagonal:

* sim: the simulated state is the ground truth, known to the integrator's accuracy:
  :data:`SIM_VARIANCE` (1e-6, a standard deviation of 1 mm or 1 mrad) on every axis, pose and
  twist, so that filters get a small positive value rather than zeros;
* hardware (wheel odometry): the position's standard deviation grows with the path length s
  driven (forwards and back both count): ``WHEEL_BASE_M`` + ``WHEEL_SLIP_FRACTION`` s on x, y and z
  (wheel slip and radius error); the pitch is measured (:data:`WHEEL_PITCH_VARIANCE`); roll and
  yaw are not measured (:data:`UNMEASURED_VARIANCE`). The twist: ``WHEEL_BASE_M_S`` +
  ``WHEEL_SLIP_FRACTION`` |v| on the linear axes, the pitch rate as the pitch, the other rates
  unmeasured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..physics.motor import wheel_torque_nm
from ..physics.plant import JOINTS, Snapshot
from ..physics.spatial.simplant3d import JOINTS3D, WHEEL_NAMES3D, Snapshot3D
from .base import WHEEL_ORDER, Feedback
from .estimate import (
    WheelOdometry,
    absolute_wheel_speeds,
    estimate_contacts,
    integrate_odometry,
    joint_states,
)

if TYPE_CHECKING:
    from ..physics.params import RoverParams
    from ..physics.spatial.params3d import Rover3DParams

IN_CONTACT_N = 1e-3
"""A simulated wheel is in contact when its normal force is above this (N)."""
SIM_VARIANCE = 1e-6
"""Every diagonal entry of the simulated (ground-truth) odometry's covariances (m^2, rad^2, (m/s)^2, (rad/s)^2)."""
WHEEL_BASE_M = 0.01
WHEEL_SLIP_FRACTION = 0.02
"""Wheel odometry: position standard deviation WHEEL_BASE_M + WHEEL_SLIP_FRACTION * path length (m)."""
WHEEL_BASE_M_S = 0.005
"""Wheel odometry: linear-velocity standard deviation WHEEL_BASE_M_S + WHEEL_SLIP_FRACTION * |v| (m/s)."""
WHEEL_PITCH_VARIANCE = 1e-4
"""Wheel odometry: the pitch and its rate, from the suspension sensors (rad^2, (rad/s)^2)."""
UNMEASURED_VARIANCE = 1e6
"""Roll and yaw (and their rates) of the wheel odometry: not measured."""


def diagonal(values: tuple[float, float, float, float, float, float]) -> tuple[float, ...]:
    """A 6 x 6 row-major covariance with ``values`` on its diagonal."""
    return tuple(values[k // 6] if k // 6 == k % 6 else 0.0 for k in range(36))


SIM_COVARIANCE = diagonal((SIM_VARIANCE,) * 6)


def wheel_covariances(path_m: float, speed_m_s: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(pose, twist) covariances of the wheel odometry after ``path_m`` driven, at ``speed_m_s``."""
    p = (WHEEL_BASE_M + WHEEL_SLIP_FRACTION * abs(path_m)) ** 2
    v = (WHEEL_BASE_M_S + WHEEL_SLIP_FRACTION * abs(speed_m_s)) ** 2
    u = UNMEASURED_VARIANCE
    return (diagonal((p, p, p, u, WHEEL_PITCH_VARIANCE, u)), diagonal((v, v, v, u, WHEEL_PITCH_VARIANCE, u)))


@dataclass(frozen=True)
class Joints:
    names: list[str]
    position: list[float]  # rad
    velocity: list[float]  # rad/s
    effort: list[float]  # N m


@dataclass(frozen=True)
class Odometry:
    x_m: float
    z_m: float
    pitch_rad: float
    v_forward_m_s: float  # in the body frame
    v_up_m_s: float
    pitch_rate_rad_s: float
    pose_covariance: tuple[float, ...] = SIM_COVARIANCE  # 6 x 6, row-major, ROS axis order (see above)
    twist_covariance: tuple[float, ...] = SIM_COVARIANCE


@dataclass(frozen=True)
class Odometry3D:
    """The spatial rover's pose (world frame, REP 103) and its twist in the body frame."""

    position_m: tuple[float, float, float]
    quaternion_xyzw: tuple[float, float, float, float]
    velocity_m_s: tuple[float, float, float]  # in the body frame
    angular_velocity_rad_s: tuple[float, float, float]  # in the body frame
    pose_covariance: tuple[float, ...] = SIM_COVARIANCE
    twist_covariance: tuple[float, ...] = SIM_COVARIANCE


@dataclass(frozen=True)
class Contacts:
    """Per wheel in the order of PlantOutputs.wheels."""

    estimated: bool
    normal_n: list[float]
    tangential_n: list[float]
    contact_angle_rad: list[float]
    slip_m_s: list[float]
    in_contact: list[bool]
    lateral_n: list[float] | None = None  # spatial only: along n x t
    contact_point_m: list[tuple[float, float, float]] | None = None  # spatial only: world frame


@dataclass(frozen=True)
class Motors:
    """Per wheel in the order of PlantOutputs.wheels."""

    current_a: list[float]
    torque_nm: list[float]  # at the wheel
    voltage_v: list[float]


@dataclass(frozen=True)
class PlantOutputs:
    """One tick's outputs; ``odometry`` and ``contacts`` may be None (hardware: not known yet)."""

    joints: Joints
    odometry: Odometry | Odometry3D | None
    contacts: Contacts | None
    motors: Motors
    problem: str | None = None  # why a part is missing (a warning for the log), else None
    wheels: tuple[str, ...] = WHEEL_ORDER  # the wheel names of contacts and motors
    steer_command_rad: tuple[float, ...] = ()  # spatial: the four steering commands (STEERED order)


def from_snapshot(s: Snapshot) -> PlantOutputs:
    """The outputs of the simulated plant."""
    c, sn = math.cos(s.pitch), math.sin(s.pitch)
    return PlantOutputs(
        joints=Joints(list(JOINTS), list(s.joint_position), list(s.joint_velocity), list(s.joint_effort)),
        odometry=Odometry(s.x_G, s.y_G, s.pitch, c * s.v_Gx + sn * s.v_Gy, -sn * s.v_Gx + c * s.v_Gy, s.pitch_rate),
        contacts=Contacts(False, list(s.normal_force), list(s.tangential_force), list(s.contact_angle),
                          list(s.slip), [f > IN_CONTACT_N for f in s.normal_force]),
        motors=Motors(list(s.current), list(s.wheel_torque), list(s.voltage)))


def from_snapshot3d(s: Snapshot3D) -> PlantOutputs:
    """The outputs of the simulated spatial plant."""
    R = s.rotation()
    v_body = tuple(float(c) for c in R.T @ np.asarray(s.velocity_m_s))
    normal = list(s.normal_force)
    return PlantOutputs(
        joints=Joints(list(JOINTS3D), list(s.joint_position), list(s.joint_velocity), list(s.joint_effort)),
        odometry=Odometry3D(s.position_m, s.quaternion_xyzw, v_body, s.angular_velocity_rad_s),  # type: ignore[arg-type]
        contacts=Contacts(False, normal, list(s.traction_force), [0.0] * len(normal), list(s.slip),
                          [f > IN_CONTACT_N for f in normal], list(s.lateral_force), list(s.contact_point)),
        motors=Motors(list(s.current), list(s.wheel_torque), list(s.voltage)),
        wheels=WHEEL_NAMES3D, steer_command_rad=tuple(s.steer_command))


def _finite_or_none(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None


def planar_motion(speeds_m_s: list[float], steer_rad: list[float], positions_m: list[tuple[float, float]]
                  ) -> tuple[float, float]:
    """(forward speed of the middle axle's midpoint M (m/s), yaw rate (rad/s)) that best fit the wheels'
    rim speeds ``speeds_m_s`` at steering angles ``steer_rad`` (0 on a fixed wheel), wheel (x, y) from M
    ``positions_m``: least squares of ``s_i = (v - w y_i) cos d_i + w x_i sin d_i``, the rolling speed
    of a wheel without side slip on flat ground when the ICR lies on the middle axle's line (no lateral v)."""
    a = np.array([[math.cos(d), x * math.sin(d) - y * math.cos(d)]
                  for d, (x, y) in zip(steer_rad, positions_m, strict=True)])
    sol, *_ = np.linalg.lstsq(a, np.asarray(speeds_m_s, dtype=float), rcond=None)
    return float(sol[0]), float(sol[1])


class OutputBuilder:
    """Builds the outputs of each reading; keeps the wheel odometry of a hardware backend between readings."""

    def __init__(self, params: RoverParams, wheels: tuple[str, ...] = WHEEL_ORDER,
                 steered: tuple[str, ...] = (), params3d: Rover3DParams | None = None) -> None:
        self.params = params
        self._params3d = params3d
        self.wheels = tuple(wheels)
        self.steered = tuple(steered)
        self.odometry: WheelOdometry | None = None
        self.path_m = 0.0  # path length driven, forwards and back (m)
        self.pose2d: tuple[float, float, float, float] | None = None  # spatial hardware: t, x, y, yaw
        self._wheel_xy: list[tuple[float, float]] | None = None

    def build(self, fb: Feedback) -> PlantOutputs:
        if isinstance(fb.snapshot, Snapshot3D):
            return from_snapshot3d(fb.snapshot)
        if fb.snapshot is not None:
            return from_snapshot(fb.snapshot)
        return self.measured3d(fb) if self.steered else self.measured(fb)

    def measured3d(self, fb: Feedback) -> PlantOutputs:
        """The outputs of a hardware reading of the spatial rover: joint_states of the steering servos and
        the six wheels (the suspension is not measured), motor states, and wheel odometry on flat ground
        (x, y, yaw of M from :func:`planar_motion`; z, roll and pitch unmeasured). No contact estimate."""
        motor = self.params.motor
        steer = list(fb.steer_rad) if len(fb.steer_rad) == len(self.steered) else [math.nan] * len(self.steered)
        rates = list(fb.steer_rate_rad_s) if len(fb.steer_rate_rad_s) == len(self.steered) else \
            [math.nan] * len(self.steered)
        names = [f"steer_{n}" for n in self.steered] + [f"wheel_{n}" for n in self.wheels]
        currents = [w.current_a for w in fb.wheels]
        joints = Joints(names, steer + [w.position_rad for w in fb.wheels],
                        rates + [w.velocity_rad_s for w in fb.wheels],
                        [math.nan] * len(self.steered) + [wheel_torque_nm(i, motor) for i in currents])
        motors = Motors(currents, [wheel_torque_nm(i, motor) for i in currents], list(fb.commanded_v))
        return PlantOutputs(joints, self._odometry3d(fb, steer), None, motors, None, self.wheels,
                            tuple(fb.steer_command_rad))

    def _odometry3d(self, fb: Feedback, steer: list[float]) -> Odometry3D | None:
        if self._wheel_xy is None:
            from ..physics.spatial.params3d import load_params3d
            from ..physics.spatial.steering import wheel_positions
            self._wheel_xy = list(wheel_positions(self._params3d or load_params3d()).values())
        r = self.params.wheel_radius_m
        speeds = [r * w.velocity_rad_s for w in fb.wheels]
        by_name = dict(zip(self.steered, steer, strict=True))
        deltas = [by_name.get(n, 0.0) for n in self.wheels]
        if not all(math.isfinite(v) for v in speeds + deltas):
            return None if self.pose2d is None else self._odometry_msg(0.0, 0.0)
        v, yaw_rate = planar_motion(speeds, deltas, self._wheel_xy)
        if self.pose2d is None:
            self.pose2d = (fb.t_s, 0.0, 0.0, 0.0)
        t0, x, y, yaw = self.pose2d
        dt = max(0.0, fb.t_s - t0)
        mid = yaw + 0.5 * yaw_rate * dt  # midpoint rule over the interval
        x, y, yaw = x + v * math.cos(mid) * dt, y + v * math.sin(mid) * dt, yaw + yaw_rate * dt
        self.pose2d = (max(t0, fb.t_s), x, y, yaw)
        self.path_m += abs(v) * dt
        return self._odometry_msg(v, yaw_rate)

    def _odometry_msg(self, v: float, yaw_rate: float) -> Odometry3D:
        assert self.pose2d is not None
        _, x, y, yaw = self.pose2d
        p = (WHEEL_BASE_M + WHEEL_SLIP_FRACTION * self.path_m) ** 2
        q = (WHEEL_BASE_M_S + WHEEL_SLIP_FRACTION * abs(v)) ** 2
        u = UNMEASURED_VARIANCE
        return Odometry3D((x, y, 0.0), (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)), (v, 0.0, 0.0),
                          (0.0, 0.0, yaw_rate), diagonal((p, p, u, u, u, p)), diagonal((q, q, u, u, u, q)))

    def measured(self, fb: Feedback) -> PlantOutputs:
        """The outputs of a hardware reading (advances the odometry when the reading is finite and not older)."""
        motor = self.params.motor
        names, position, velocity, effort = joint_states(fb, motor)
        speeds = [w.velocity_rad_s for w in fb.wheels]
        currents = [w.current_a for w in fb.wheels]
        finite = all(math.isfinite(v) for v in speeds + currents)
        if finite and (self.odometry is None or fb.t_s >= self.odometry.t_s):
            absolute = absolute_wheel_speeds(speeds, fb.rocker_rate_rad_s, fb.bogie_rate_rad_s)
            before = self.odometry
            self.odometry = integrate_odometry(self.odometry, fb.t_s, absolute, self.params.wheel_radius_m,
                                               _finite_or_none(fb.rocker_rad), _finite_or_none(fb.rocker_rate_rad_s))
            if before is not None:
                self.path_m += abs(self.odometry.distance_m - before.distance_m)
        o = self.odometry
        odometry = None
        if o is not None:
            pose_cov, twist_cov = wheel_covariances(self.path_m, o.speed_m_s)
            odometry = Odometry(o.x_m, o.z_m, o.pitch_rad, o.speed_m_s, 0.0, o.pitch_rate_rad_s, pose_cov, twist_cov)
        contacts = problem = None
        if finite:
            try:
                est = estimate_contacts(self.params, currents, speeds, fb.rocker_rad, fb.bogie_rad)
            except ValueError as exc:  # a non-finite angle, a pose the model cannot hold
                problem = f"no contact-force estimate: {exc}"
            else:
                contacts = Contacts(True, list(est.normal_n), list(est.tangential_n), list(est.contact_angle_rad),
                                    [math.nan] * len(WHEEL_ORDER), list(est.in_contact))
        motors = Motors(currents, [wheel_torque_nm(i, motor) for i in currents], list(fb.commanded_v))
        return PlantOutputs(Joints(names, position, velocity, effort), odometry, contacts, motors, problem)
