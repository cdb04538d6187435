"""Spatial kinematics: every joint and wheel centre from the body pose and the joint angles.

Frames (REP 103): X forward, Y left, Z up. The body frame's origin is the CoM G; the body's
orientation is R = Rz(yaw) Ry(pitch) Rx(roll) (or any rotation matrix, e.g. from a quaternion).

Joint angles, in the planar model's convention (counter-clockwise seen from the rover's right
side, i.e. about -Y; :func:`planar_rotation`):

* ``delta``: the differential angle. The left rocker turns by +delta relative to the body, the
  right one by -delta (:func:`rocker_angles`): the differential (MER's bar, or a gear) makes the
  two rockers' angles relative to the body opposite, so the body pitch is the mean of the two
  rocker angles (:func:`differential_pitch`).
* ``beta_L``, ``beta_R``: each bogie's angle relative to its rocker (the planar ``beta``).
* ``steer``: the corner-steering angles of the front (A, on the bogie) and rear (C, on the rocker)
  wheels, ``AL``, ``AR``, ``CL``, ``CR``, about the link's own vertical axis through the wheel
  centre, counter-clockwise seen from above (towards a left turn).

Each side is the planar rover's geometry (design points of ``config/rover.yaml``) in the plane
y = +-track/2 of the body frame: the rocker carries C, K (and turns about D on the body), the
bogie carries A, B (and turns about K). In the nominal pose (level body, every angle zero) the
spatial point P of side s is (P_x - G_x, s track / 2, P_y - G_y) from G.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..params import WHEELS
from .params3d import CORNERS, SIDE_SIGN, SIDES, Rover3DParams

POINTS3D = ("A", "B", "C", "K", "D")
"""Points of each side: wheel centres A, B, C, the bogie pivot K, the rocker pivot D."""
WHEELS3D = tuple(f"{w}{s}" for w in WHEELS for s in SIDES)
"""The six wheels: AL, AR, BL, BR, CL, CR (front, middle, rear; left, right)."""


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def planar_rotation(angle_rad: float) -> np.ndarray:
    """A planar (counter-clockwise, seen from the right side) angle as a rotation: about -Y.

    It maps (x, 0, z) as the planar rotation R(angle) maps (x, y): X forward, planar y = Z.
    """
    return rot_y(-angle_rad)


def rpy_matrix(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (body to world)."""
    return rot_z(yaw_rad) @ rot_y(pitch_rad) @ rot_x(roll_rad)


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of a rotation matrix, the inverse of :func:`rpy_matrix` (|pitch| < 90 deg)."""
    pitch = math.asin(max(-1.0, min(1.0, -float(R[2, 0]))))
    return math.atan2(float(R[2, 1]), float(R[2, 2])), pitch, math.atan2(float(R[1, 0]), float(R[0, 0]))


def quaternion_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z) (normalised first)."""
    w, x, y, z = np.asarray(q, dtype=float) / float(np.linalg.norm(q))
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rocker_angles(phi_rad: float, delta_rad: float) -> tuple[float, float]:
    """The left and right rockers' pitch angles (planar convention) for body pitch phi and differential delta."""
    return phi_rad + delta_rad, phi_rad - delta_rad


def differential_pitch(rho_left_rad: float, rho_right_rad: float) -> float:
    """The differential's law: the body pitch is the mean of the two rocker angles."""
    return 0.5 * (rho_left_rad + rho_right_rad)


def differential_angle(rho_left_rad: float, rho_right_rad: float) -> float:
    """The differential angle delta of two rocker angles: half their difference."""
    return 0.5 * (rho_left_rad - rho_right_rad)


@dataclass(frozen=True)
class Joints3D:
    """Joint angles (rad): differential, bogies, corner steering (module docstring)."""

    delta: float = 0.0
    beta_L: float = 0.0
    beta_R: float = 0.0
    steer: dict[str, float] = field(default_factory=dict)  # AL, AR, CL, CR; missing ones are 0

    def beta(self, side: str) -> float:
        return self.beta_L if side == "L" else self.beta_R

    def rocker_rel(self, side: str) -> float:
        """The rocker's angle relative to the body: +delta left, -delta right."""
        return self.delta if side == "L" else -self.delta

    def steer_of(self, wheel: str) -> float:
        return self.steer.get(wheel, 0.0) if wheel in CORNERS else 0.0


@dataclass(frozen=True)
class Frames3D:
    """The result of :func:`forward_kinematics`: world positions and link/wheel orientations."""

    points: dict[str, np.ndarray]  # "G", and "AL", "KR", "DL", ... (point + side)
    rockers: dict[str, np.ndarray]  # side -> rotation of the rocker (body to world x rocker)
    bogies: dict[str, np.ndarray]  # side -> rotation of the bogie
    wheels: dict[str, np.ndarray]  # wheel (AL, ...) -> rotation of the wheel frame (X rolling, Y axle)

    def axle(self, wheel: str) -> np.ndarray:
        """The wheel's spin axis (unit, world)."""
        return self.wheels[wheel][:, 1]

    def heading(self, wheel: str) -> np.ndarray:
        """The wheel's rolling direction (unit, world): the steered forward axis."""
        return self.wheels[wheel][:, 0]


def nominal_point(params: Rover3DParams, name: str, side: str) -> np.ndarray:
    """Design point ``name`` of ``side`` in the body frame, from G, in the nominal pose (m)."""
    g = params.planar.geometry
    v = g.vec("G", name)
    return np.array([float(v[0]), SIDE_SIGN[side] * params.half_track_m, float(v[1])])


def forward_kinematics(params: Rover3DParams, position_G: np.ndarray, R_body: np.ndarray,
                       joints: Joints3D) -> Frames3D:
    """World positions of G and of every joint and wheel centre; link and wheel orientations."""
    G = np.asarray(position_G, dtype=float)
    R_b = np.asarray(R_body, dtype=float)
    pts: dict[str, np.ndarray] = {"G": G.copy()}
    rockers, bogies, wheels = {}, {}, {}
    for s in SIDES:
        nom = {n: nominal_point(params, n, s) for n in POINTS3D}
        R_r = R_b @ planar_rotation(joints.rocker_rel(s))
        R_g = R_r @ planar_rotation(joints.beta(s))
        D = G + R_b @ nom["D"]
        K = D + R_r @ (nom["K"] - nom["D"])
        pts[f"D{s}"] = D
        pts[f"K{s}"] = K
        pts[f"C{s}"] = D + R_r @ (nom["C"] - nom["D"])
        pts[f"A{s}"] = K + R_g @ (nom["A"] - nom["K"])
        pts[f"B{s}"] = K + R_g @ (nom["B"] - nom["K"])
        rockers[s], bogies[s] = R_r, R_g
        for w, link in (("A", R_g), ("B", R_g), ("C", R_r)):
            wheels[f"{w}{s}"] = link @ rot_z(joints.steer_of(f"{w}{s}"))
    return Frames3D(points=pts, rockers=rockers, bogies=bogies, wheels=wheels)


def link_pitch(R_link: np.ndarray, R_ref: np.ndarray | None = None) -> float:
    """The planar angle (counter-clockwise about -Y) of a link's forward axis in the X-Z plane of
    the frame ``R_ref`` (default the world): the planar model's rho (rocker) or psi (bogie)."""
    f = (R_ref.T @ R_link[:, 0]) if R_ref is not None else R_link[:, 0]
    return math.atan2(float(f[2]), float(f[0]))
