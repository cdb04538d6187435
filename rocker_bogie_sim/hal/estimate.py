"""What a hardware backend's readings say about the rover: odometry, joint states, contact forces (no rclpy).

Pure functions of a :class:`~rocker_bogie_sim.hal.base.Feedback` and the rover parameters:

* **Odometry** from the wheel speeds: forward speed v = r * mean(omega_i), integrated
  (trapezoidal rule) along the body pitch when a rocker angle sensor reports it, else level.
  An encoder measures its wheel relative to the link that carries the motor (the bogie for
  the front and middle wheels, the rocker for the rear); the odometry takes the absolute
  rates, omega_abs = omega_rel - link rate (:func:`absolute_wheel_speeds`), where the angle
  sensors report the link rates.
* **Joint states**: the wheels always; rocker and bogie when angle sensors report them.
* **Contact forces**, estimates: each wheel's tangential force from its motor current through the
  gearhead, T_i = n eta k_t i_i / r less the motor friction and the rolling resistance (the plant's
  drive law, quasi-static); the normal forces from the quasi-static equilibrium
  (``physics.statics.equilibrium_system``) of the measured pose, or of the settled pose on flat
  ground when no angle sensor is configured. The ground under each link is taken as straight
  (the contact angle of A and B is the direction B -> A, that of C the direction C -> B), which
  is exact on flat ground and on a uniform slope. With the tangential forces measured, the four
  equilibrium equations fix the three normal forces and the one force the wheels' net traction
  leaves unbalanced: the D'Alembert force -m a at the CoM G, along the direction C -> A.
  Each motor's stator is bolted to its link, so the link carries the whole drive torque: the
  traction at the contact point and the rolling-resistance torque c N r (the normal force
  acting c r ahead of the contact point, ``statics.equilibrium_system(rolling_arm_m=...)``),
  as in the plant.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..physics.kinematics import Pose, differential_pitch, points
from ..physics.motor import wheel_torque_nm
from ..physics.params import WHEELS, MotorParams, RoverParams
from ..physics.settle import Settled, settle
from ..physics.statics import equilibrium_system
from ..physics.terrain import Contact, flat
from .base import N_WHEELS, WHEEL_ORDER, Feedback

IN_CONTACT_N = 1e-3
"""A wheel whose estimated normal force is above this (N) counts as carried by the ground."""


# ----------------------------------------------------------------- motor law
def drive_force_n(current_a: float, wheel_speed_rad_s: float, params: RoverParams) -> float:
    """Force the drive puts on the ground at the rim, before rolling resistance (N, + forward).

    The plant's drive law, quasi-static (wheel inertia neglected): n k_t i less the motor's
    Coulomb friction n tau_c and the gear loss (1 - eta) n k_t |i|, both against the wheel's
    motion (sign tanh(omega / omega_eps)), over r. Driving forward (i > 0, omega >> omega_eps)
    this is (eta n k_t i - n tau_c) / r.
    """
    m = params.motor
    n = m.gear_ratio
    sign = math.tanh(wheel_speed_rad_s / params.ground.wheel_speed_rad_s)
    losses = (n * m.coulomb_friction_nm + (1.0 - m.gear_efficiency) * n * m.torque_constant_nm_per_a * abs(current_a))
    return (n * m.torque_constant_nm_per_a * current_a - losses * sign) / params.wheel_radius_m


def rolling_coefficient(wheel_speed_rad_s: float, params: RoverParams) -> float:
    """Rolling resistance per newton of normal force, against the wheel's motion: c tanh(omega / omega_eps)."""
    return params.ground.rolling_resistance * math.tanh(wheel_speed_rad_s / params.ground.wheel_speed_rad_s)


# ----------------------------------------------------------------- odometry
def absolute_wheel_speeds(relative_rad_s: Sequence[float], rocker_rate_rad_s: float | None,
                          bogie_rate_rad_s: float | None) -> list[float]:
    """Absolute wheel speeds (rad/s, forward rolling positive) from encoder speeds relative to
    their links, in WHEEL_ORDER (front, middle, rear).

    Wheel speeds count clockwise (forward rolling), link rates counter-clockwise, so
    omega_abs = omega_rel - link rate; the bogie's absolute rate is rocker rate + bogie rate.
    An unknown (None or non-finite) rate counts as 0.
    """
    rho_dot = rocker_rate_rad_s if rocker_rate_rad_s is not None and math.isfinite(rocker_rate_rad_s) else 0.0
    beta_dot = bogie_rate_rad_s if bogie_rate_rad_s is not None and math.isfinite(bogie_rate_rad_s) else 0.0
    links = (rho_dot + beta_dot, rho_dot + beta_dot, rho_dot)
    return [float(w) - link for w, link in zip(relative_rad_s, links, strict=True)]


def forward_speed_m_s(wheel_speeds_rad_s: Sequence[float], wheel_radius_m: float) -> float:
    """Rover speed along its wheels' path: r times the mean wheel speed (m/s)."""
    if not wheel_speeds_rad_s:
        raise ValueError("wheel_speeds_rad_s is empty")
    return wheel_radius_m * sum(wheel_speeds_rad_s) / len(wheel_speeds_rad_s)


@dataclass(frozen=True)
class WheelOdometry:
    """Planar dead reckoning from the wheels: x forward, z up (m), pitch counter-clockwise (rad)."""

    t_s: float
    x_m: float
    z_m: float
    distance_m: float  # signed path length driven
    speed_m_s: float  # along the body
    pitch_rad: float
    pitch_rate_rad_s: float


def integrate_odometry(prev: WheelOdometry | None, t_s: float, wheel_speeds_rad_s: Sequence[float],
                       wheel_radius_m: float, pitch_rad: float | None = None,
                       pitch_rate_rad_s: float | None = None) -> WheelOdometry:
    """Advance the dead reckoning to ``t_s`` (trapezoidal in time). ``pitch_rad`` None: level (0).

    The first call (``prev`` None) starts at the origin. Time that goes backwards is refused.
    """
    v = forward_speed_m_s(wheel_speeds_rad_s, wheel_radius_m)
    pitch = 0.0 if pitch_rad is None else pitch_rad
    rate = 0.0 if pitch_rate_rad_s is None else pitch_rate_rad_s
    if prev is None:
        return WheelOdometry(t_s=t_s, x_m=0.0, z_m=0.0, distance_m=0.0, speed_m_s=v, pitch_rad=pitch,
                             pitch_rate_rad_s=rate)
    dt = t_s - prev.t_s
    if not dt >= 0.0:
        raise ValueError(f"odometry time went backwards: t_s = {t_s} after {prev.t_s}")
    dx = 0.5 * dt * (prev.speed_m_s * math.cos(prev.pitch_rad) + v * math.cos(pitch))
    dz = 0.5 * dt * (prev.speed_m_s * math.sin(prev.pitch_rad) + v * math.sin(pitch))
    return WheelOdometry(t_s=t_s, x_m=prev.x_m + dx, z_m=prev.z_m + dz,
                         distance_m=prev.distance_m + 0.5 * dt * (prev.speed_m_s + v), speed_m_s=v,
                         pitch_rad=pitch, pitch_rate_rad_s=rate)


# ----------------------------------------------------------------- joint states
def joint_states(fb: Feedback, motor: MotorParams) -> tuple[list[str], list[float], list[float], list[float]]:
    """(names, positions rad, velocities rad/s, efforts N m) of the measured joints.

    Rocker and bogie come first when their sensors report (unknown rates and efforts are nan),
    then ``wheel_front``, ``wheel_middle``, ``wheel_rear`` with the motor torque at the wheel.
    """
    names: list[str] = []
    pos: list[float] = []
    vel: list[float] = []
    eff: list[float] = []
    for name, angle, rate in (("rocker", fb.rocker_rad, fb.rocker_rate_rad_s),
                              ("bogie", fb.bogie_rad, fb.bogie_rate_rad_s)):
        if angle is not None:
            names.append(name)
            pos.append(angle)
            vel.append(math.nan if rate is None else rate)
            eff.append(math.nan)
    for name, w in zip(WHEEL_ORDER, fb.wheels, strict=True):
        names.append(f"wheel_{name}")
        pos.append(w.position_rad)
        vel.append(w.velocity_rad_s)
        eff.append(wheel_torque_nm(w.current_a, motor))
    return names, pos, vel, eff


# ----------------------------------------------------------------- contact forces
@lru_cache(maxsize=8)
def _flat_pose(params: RoverParams) -> Settled:
    return settle(params, flat(), 0.0)


def measured_pose(params: RoverParams, rocker_rad: float | None, bogie_rad: float | None) -> Settled:
    """The pose the estimate assumes: settled on flat ground without sensors, else the measured
    angles (a missing one taken as 0) with straight ground under each link."""
    if rocker_rad is None and bogie_rad is None:
        return _flat_pose(params)
    rho = 0.0 if rocker_rad is None else rocker_rad
    beta = 0.0 if bogie_rad is None else bogie_rad
    pose = Pose(x_C=0.0, y_C=0.0, rho=rho, beta=beta, phi=differential_pitch(rho))
    pts = points(params.geometry, pose)
    under = {"A": pts["A"] - pts["B"], "B": pts["A"] - pts["B"], "C": pts["B"] - pts["C"]}
    contacts: dict[str, Contact] = {}
    for w in WHEELS:
        alpha = math.atan2(float(under[w][1]), float(under[w][0]))
        normal = np.array([-math.sin(alpha), math.cos(alpha)])
        contacts[w] = Contact(point=pts[w] - params.wheel_radius_m * normal, normal=normal, angle_rad=alpha,
                              gap_m=0.0)
    return Settled(pose=pose, points=pts, contacts=contacts)


@dataclass(frozen=True)
class ContactEstimate:
    """Estimated contact forces per wheel in WHEEL_ORDER (front, middle, rear), in the contact frame."""

    normal_n: tuple[float, ...]  # >= 0 (a negative solution is a lifted wheel: 0, not in contact)
    tangential_n: tuple[float, ...]
    contact_angle_rad: tuple[float, ...]
    in_contact: tuple[bool, ...]
    inertial_force_n: float  # D'Alembert force -m a at G along C -> A that the net traction leaves (N)


def estimate_contacts(params: RoverParams, currents_a: Sequence[float], wheel_speeds_rad_s: Sequence[float],
                      rocker_rad: float | None = None, bogie_rad: float | None = None) -> ContactEstimate:
    """Contact forces from the motor currents (A) and wheel speeds (rad/s), both in WHEEL_ORDER,
    and the measured suspension angles (None: not measured).

    Tangential force T_i = F_i - c_i N_i: the drive force F_i (:func:`drive_force_n`) less the
    rolling resistance; with the four equilibrium equations that is a 4 x 4 linear system in
    N_A, N_B, N_C and the D'Alembert force.
    """
    for field_name, values in (("currents_a", currents_a), ("wheel_speeds_rad_s", wheel_speeds_rad_s)):
        if len(values) != N_WHEELS:
            raise ValueError(f"{field_name} has {len(values)} entries, expected {N_WHEELS} "
                             f"({', '.join(WHEEL_ORDER)})")
        for k, v in enumerate(values):
            if not math.isfinite(v):
                raise ValueError(f"{field_name}[{k}] ({WHEEL_ORDER[k]}) = {v} is not finite")
    for field_name, angle in (("rocker_rad", rocker_rad), ("bogie_rad", bogie_rad)):
        if angle is not None and not math.isfinite(angle):
            raise ValueError(f"{field_name} = {angle} is not finite")
    settled = measured_pose(params, rocker_rad, bogie_rad)
    drive = np.array([drive_force_n(i, w, params) for i, w in zip(currents_a, wheel_speeds_rad_s, strict=True)])
    rolling = np.array([rolling_coefficient(w, params) for w in wheel_speeds_rad_s])
    r = params.wheel_radius_m
    E, b0 = equilibrium_system(params, settled, rolling_arm_m=[c * r for c in rolling])
    # The load (f u) at G enters b linearly: b(f) = b0 + f db, u the unit vector C -> A.
    ca = settled.points["A"] - settled.points["C"]
    u = ca / float(np.hypot(*ca))
    lever = settled.points["G"] - settled.points["K"]
    db = np.array([-u[0], -u[1], 0.0, -float(lever[0] * u[1] - lever[1] * u[0])])
    M = np.column_stack([E[:, 3:6] - E[:, :3] * rolling, -db])
    solution = np.linalg.solve(M, b0 - E[:, :3] @ drive)
    normal = tuple(max(float(n), 0.0) for n in solution[:3])
    return ContactEstimate(
        normal_n=normal,
        tangential_n=tuple(float(f - c * n) for f, c, n in zip(drive, rolling, normal, strict=True)),
        contact_angle_rad=tuple(settled.contacts[w].angle_rad for w in WHEELS),
        in_contact=tuple(n > IN_CONTACT_N for n in normal),
        inertial_force_n=float(solution[3]),
    )
