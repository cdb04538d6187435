"""Optimal traction and wheel-speed coordination for a measured pose (no rclpy here).

* :func:`measured_contacts`: a :class:`~rocker_bogie_sim.physics.settle.Settled` from the IMU pitch,
  the bogie angle and contact angles (estimated or true): each contact point one radius below
  its wheel centre along the contact normal.
* :func:`optimal_traction`: the contact forces that need the least friction for the quasi-static
  load of the pose plus an external force at G (what the speed loop asks the wheels for). With
  all three wheels carrying, the optimum puts every wheel at the same ratio k = T_i / N_i; then
  ``E [k N; N] = b`` (:func:`physics.statics.equilibrium_system`, rolling arms included) is four
  equations in N_A, N_B, N_C and k, consistent where det([E_T k + E_N | b]) = 0: a cubic in k,
  whose real root of least |k| with every N_i >= 0 is the answer. When no root qualifies (a wheel
  would have to pull), the linear programs of :func:`physics.statics.solve_statics` decide.
* :func:`coordinated_speeds`: the wheel speeds that the kinematics allow (Thueer & Siegwart):
  every wheel centre moving along its ground tangent, the links turning as the centres require,
  at a mean wheel-centre speed ``v``. Five linear equations in the three wheel-centre speeds and
  the rocker and bogie rates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..physics.kinematics import Pose
from ..physics.params import WHEELS, RoverParams
from ..physics.settle import Settled
from ..physics.statics import equilibrium_system, solve_statics
from ..physics.terrain import Contact
from .estimate import world_points

_ROOT_IMAG_TOL = 1e-7
_RESIDUAL_TOL = 1e-6


@dataclass(frozen=True)
class Traction:
    """Contact forces (N, WHEEL_ORDER) and the friction ratio they need (|T| / N of the worst wheel)."""

    tangential_n: tuple[float, float, float]
    normal_n: tuple[float, float, float]
    ratio: float
    closed_form: bool
    """True: the equal-ratio cubic; False: the linear programs."""


def measured_contacts(params: RoverParams, pitch_rad: float, bogie_rad: float,
                      contact_angle_rad: Sequence[float] | np.ndarray) -> Settled:
    """The pose of the measured angles, rear wheel at the origin, with the given contact angles."""
    pts = world_points(params, pitch_rad, bogie_rad)
    r = params.wheel_radius_m
    contacts = {}
    for w, a in zip(WHEELS, contact_angle_rad, strict=True):
        n = np.array([-math.sin(a), math.cos(a)])
        contacts[w] = Contact(point=pts[w] - r * n, normal=n, angle_rad=float(a), gap_m=0.0)
    pose = Pose(x_C=0.0, y_C=0.0, rho=pitch_rad, beta=bogie_rad, phi=pitch_rad)
    return Settled(pose=pose, points=pts, contacts=contacts)


def optimal_traction(params: RoverParams, settled: Settled, fx_n: float = 0.0, fy_n: float = 0.0,
                     rolling_arm_m: Sequence[float] = (0.0, 0.0, 0.0)) -> Traction:
    """The least-friction contact forces for the pose and an external force (fx, fy) at G (N)."""
    E, b = equilibrium_system(params, settled, fx_n, fy_n, rolling_arm_m=rolling_arm_m)
    ET, EN = E[:, :3], E[:, 3:]

    def det(k: float) -> float:
        return float(np.linalg.det(np.column_stack([ET * k + EN, b])))

    ks = np.array([-1.0, 0.0, 1.0, 2.0])
    coeffs = np.polyfit(ks, [det(k) for k in ks], 3)
    best: tuple[float, np.ndarray] | None = None
    scale = max(float(np.abs(b).max()), 1.0)
    for root in np.roots(coeffs) if np.any(np.abs(coeffs) > 0) else []:
        if abs(root.imag) > _ROOT_IMAG_TOL * max(1.0, abs(root.real)):
            continue
        k = float(root.real)
        M = ET * k + EN
        n, *_ = np.linalg.lstsq(M, b, rcond=None)
        if float(np.abs(M @ n - b).max()) > _RESIDUAL_TOL * scale or float(n.min()) < -_RESIDUAL_TOL * scale:
            continue
        if best is None or abs(k) < abs(best[0]):
            best = (k, np.maximum(n, 0.0))
    if best is not None:
        k, n = best
        t = k * n
        return Traction(tangential_n=(float(t[0]), float(t[1]), float(t[2])),
                        normal_n=(float(n[0]), float(n[1]), float(n[2])), ratio=abs(k), closed_form=True)
    res = solve_statics(params, settled, fx_n, fy_n)
    if res.min_friction is None:
        return Traction(tangential_n=(0.0, 0.0, 0.0), normal_n=(0.0, 0.0, 0.0), ratio=math.inf, closed_form=False)
    tt = tuple(float(res.tangential_n[w] or 0.0) for w in WHEELS)
    nn = tuple(float(res.normal_n[w] or 0.0) for w in WHEELS)
    return Traction(tangential_n=(tt[0], tt[1], tt[2]), normal_n=(nn[0], nn[1], nn[2]),
                    ratio=float(res.min_friction), closed_form=False)


def _perp(v: np.ndarray) -> np.ndarray:
    return np.array([-v[1], v[0]])


@dataclass(frozen=True)
class Coordination:
    """Wheel speeds the kinematics allow: absolute and relative to each wheel's link (rad/s)."""

    absolute_rad_s: tuple[float, float, float]
    relative_rad_s: tuple[float, float, float]
    rocker_rate_rad_s: float
    bogie_abs_rate_rad_s: float


def coordinated_speeds(params: RoverParams, settled: Settled, speed_m_s: float) -> Coordination:
    """Wheel speeds with every centre moving along its ground tangent at mean speed ``speed_m_s``."""
    pts = settled.points
    t = [np.array([math.cos(settled.contacts[w].angle_rad), math.sin(settled.contacts[w].angle_rad)])
         for w in WHEELS]
    M = np.zeros((5, 5))  # unknowns: s_A, s_B, s_C, rho_dot, psi_dot
    M[0:2, 0], M[0:2, 1], M[0:2, 4] = t[0], -t[1], -_perp(pts["A"] - pts["B"])
    M[2:4, 1], M[2:4, 2] = t[1], -t[2]
    M[2:4, 3], M[2:4, 4] = -_perp(pts["K"] - pts["C"]), -_perp(pts["B"] - pts["K"])
    M[4, 0:3] = 1.0 / 3.0
    rhs = np.array([0.0, 0.0, 0.0, 0.0, speed_m_s])
    try:
        x = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        x = np.array([speed_m_s, speed_m_s, speed_m_s, 0.0, 0.0])
    r = params.wheel_radius_m
    w_abs = x[:3] / r
    rho_dot, psi_dot = float(x[3]), float(x[4])
    rel = (float(w_abs[0] + psi_dot), float(w_abs[1] + psi_dot), float(w_abs[2] + rho_dot))
    return Coordination(absolute_rad_s=(float(w_abs[0]), float(w_abs[1]), float(w_abs[2])), relative_rad_s=rel,
                        rocker_rate_rad_s=rho_dot, bogie_abs_rate_rad_s=psi_dot)
