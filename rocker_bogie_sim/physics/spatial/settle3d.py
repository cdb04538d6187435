"""Settling on 2.5D terrain: the start pose of the spatial rover, every wheel touching where the joint limits allow.

The method (also in docs/spatial.md, "Settling"):

* **Given:** the horizontal position (x, y) of the rear axle's midpoint (the mean of the two rear
  wheel centres C) and the body yaw; the terrain and the parameters.
* **Unknown:** the body height, roll and pitch, the differential angle and the two bogie angles:
  six coordinates against six wheel contacts. The body's horizontal position follows from the
  rear axle's (the pose is shifted so that the rear midpoint is where it was asked).
* **Contact:** each wheel is a disc of radius r in its (steered) plane; its clearance is the
  smallest height of a rim point above the ground, min over the rim of z - h(x, y) (sampled
  every 5 degrees, then refined below 1e-11 rad about the lowest sample, the six wheels at once).
  It is zero exactly when the rim touches the ground without entering it, on smooth ground as at
  a step's edge.
* **Step 1, every wheel down:** the six clearances are driven to zero together (a bounded
  least-squares root, the bounds being the joint limits: the differential angle within
  ``joint_limits.rocker_rad``, each bogie within ``joint_limits.bogie_rad``). A root within the
  limits is the pose (the rocker-bogie with its differential is statically determinate on six
  wheels: the pose is unique near the level start).
* **Step 2, at a limit:** if there is no such root, the pose is the lowest body centre of mass
  with no rim below the ground, within the joint limits (SLSQP): the rest of a rover whose only
  mass is its body (massless links, frictionless contacts, as in the planar settle). The wheels
  that do not touch there are flagged ``in_contact = False``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, minimize

from ...errors import PoseError
from .kinematics3d import WHEELS3D, Frames3D, Joints3D, forward_kinematics, matrix_rpy, rpy_matrix
from .params3d import Rover3DParams
from .terrain25d import Terrain25D, normal_from_gradient

CONTACT_TOL_M = 1e-6
"""A wheel whose rim clearance is below this touches the ground (m), as in the planar settle."""
_RIM_SAMPLES = 72
_RIM_REFINE = 21
_RIM_ROUNDS = 11
_ROOT_TOL_M = 1e-10


@dataclass(frozen=True)
class RimContact:
    """The lowest rim point of a wheel over the ground."""

    clearance_m: float  # min over the rim of z - h(x, y); 0 touching, < 0 penetrating
    point: np.ndarray  # the rim point (m)
    normal: np.ndarray  # the terrain's unit normal under it


def rim_contacts(terrain: Terrain25D, centers: np.ndarray, R_wheels: np.ndarray, radius_m: float) -> list[RimContact]:
    """Each wheel's lowest rim point over the ground (the clearance of the module docstring), the wheels
    k (centres (k, 3), orientations (k, 3, 3)) in one terrain query per round: the rim sampled every 5
    degrees, then each wheel's lowest sample refined by :data:`_RIM_ROUNDS` rounds of
    :data:`_RIM_REFINE` samples over the interval of one spacing either side of the best (each round
    narrows it tenfold, to below 1e-11 rad)."""
    c = np.asarray(centers, dtype=float).reshape(-1, 3)
    R = np.asarray(R_wheels, dtype=float).reshape(-1, 3, 3)
    u, w = R[:, :, 0], R[:, :, 2]  # rolling direction and the wheel plane's up

    def rim(theta: np.ndarray) -> np.ndarray:  # theta (k, m) -> points (k, m, 3)
        return c[:, None, :] + radius_m * (np.cos(theta)[..., None] * u[:, None, :]
                                           + np.sin(theta)[..., None] * w[:, None, :])

    def clearance(theta: np.ndarray) -> np.ndarray:
        p = rim(theta)
        return p[..., 2] - terrain.evaluate(p[..., 0].ravel(), p[..., 1].ravel())[0].reshape(theta.shape)

    rows = np.arange(len(c))
    thetas = np.broadcast_to(np.linspace(-math.pi, math.pi, _RIM_SAMPLES, endpoint=False), (len(c), _RIM_SAMPLES))
    values = clearance(thetas)
    k = np.argmin(values, axis=1)
    best_t, best_v = thetas[rows, k].copy(), values[rows, k].copy()
    half = 2.0 * math.pi / _RIM_SAMPLES
    offsets = np.linspace(-1.0, 1.0, _RIM_REFINE)
    for _ in range(_RIM_ROUNDS):
        grid = best_t[:, None] + half * offsets[None, :]
        v = clearance(grid)
        j = np.argmin(v, axis=1)
        better = v[rows, j] < best_v
        best_t = np.where(better, grid[rows, j], best_t)
        best_v = np.where(better, v[rows, j], best_v)
        half *= 2.0 / (_RIM_REFINE - 1)
    points = rim(best_t[:, None])[:, 0, :]
    h, hx, hy = terrain.evaluate(points[:, 0], points[:, 1])  # the heights and normals in one query
    normals = normal_from_gradient(hx, hy)
    return [RimContact(clearance_m=float(p[2] - h[i]), point=p, normal=normals[i]) for i, p in enumerate(points)]


def rim_contact(terrain: Terrain25D, center: np.ndarray, R_wheel: np.ndarray, radius_m: float) -> RimContact:
    """One wheel's lowest rim point over the ground (:func:`rim_contacts`)."""
    return rim_contacts(terrain, np.asarray(center)[None, :], np.asarray(R_wheel)[None, :, :], radius_m)[0]


@dataclass(frozen=True)
class Settled3D:
    """A spatial rover pose with its wheel contacts."""

    position_G: np.ndarray
    R_body: np.ndarray
    joints: Joints3D
    frames: Frames3D
    contacts: dict[str, RimContact]
    method: str  # "all wheels" (step 1) or "limits" (step 2)

    @property
    def rpy(self) -> tuple[float, float, float]:
        return matrix_rpy(self.R_body)

    @property
    def in_contact(self) -> dict[str, bool]:
        return {w: self.contacts[w].clearance_m <= CONTACT_TOL_M for w in WHEELS3D}


class _Settler:
    def __init__(self, params: Rover3DParams, terrain: Terrain25D, x_rear_m: float, y_rear_m: float,
                 yaw_rad: float, steer: dict[str, float]) -> None:
        self.p = params
        self.t = terrain
        self.target = np.array([x_rear_m, y_rear_m])
        self.yaw = yaw_rad
        self.steer = dict(steer)
        lim = params.planar.limits
        self.lo = np.array([-math.inf, -1.2, -1.2, lim.rocker_rad[0], lim.bogie_rad[0], lim.bogie_rad[0]])
        self.hi = np.array([math.inf, 1.2, 1.2, lim.rocker_rad[1], lim.bogie_rad[1], lim.bogie_rad[1]])

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, Joints3D, Frames3D]:
        z, roll, pitch, delta, b_l, b_r = (float(v) for v in q)
        R = rpy_matrix(roll, pitch, self.yaw)
        joints = Joints3D(delta=delta, beta_L=b_l, beta_R=b_r, steer=self.steer)
        f0 = forward_kinematics(self.p, np.array([0.0, 0.0, z]), R, joints)
        rear = 0.5 * (f0.points["CL"] + f0.points["CR"])
        G = np.array([self.target[0] - rear[0], self.target[1] - rear[1], z])
        return G, R, joints, forward_kinematics(self.p, G, R, joints)

    def contacts(self, q: np.ndarray) -> dict[str, RimContact]:
        _, _, _, f = self.pose(q)
        found = rim_contacts(self.t, np.array([f.points[w] for w in WHEELS3D]),
                             np.array([f.wheels[w] for w in WHEELS3D]), self.p.planar.wheel_radius_m)
        return dict(zip(WHEELS3D, found, strict=True))

    def gaps(self, q: np.ndarray) -> np.ndarray:
        c = self.contacts(q)
        return np.array([c[w].clearance_m for w in WHEELS3D])

    def start(self) -> np.ndarray:
        """A level pose, lifted so that no rim is below the ground, tilted like the ground under it."""
        q = np.zeros(6)
        g = self.p.planar.geometry
        _, R, _, f = self.pose(q)
        mid = 0.5 * (f.points["AL"] + f.points["CR"])
        _, hx, hy = self.t.evaluate(mid[0], mid[1])
        # The ground's slope along the body's forward and left axes (level body, this yaw).
        fwd, left = R[:, 0], R[:, 1]
        slope_fwd = float(hx * fwd[0] + hy * fwd[1])
        slope_left = float(hx * left[0] + hy * left[1])
        q[1] = math.atan(slope_left)
        q[2] = -math.atan(slope_fwd)
        q[0] = float(self.t.height(mid[0], mid[1])) + (g.G[1] - g.C[1]) + self.p.planar.wheel_radius_m
        q[0] -= float(self.gaps(q).min())
        return q


def settle3d(params: Rover3DParams, terrain: Terrain25D, x_rear_m: float, y_rear_m: float = 0.0,
             yaw_rad: float = 0.0, steer: dict[str, float] | None = None) -> Settled3D:
    """The resting pose with the rear axle's midpoint at (x_rear_m, y_rear_m) and the body at ``yaw_rad``
    (method in the module docstring)."""
    for name, value in (("x_rear", x_rear_m), ("y_rear", y_rear_m), ("yaw", yaw_rad)):
        if not math.isfinite(value):
            raise PoseError(f"settle: {name} must be finite, got {value}")
    s = _Settler(params, terrain, x_rear_m, y_rear_m, yaw_rad, steer or {})
    q0 = s.start()
    lo, hi = s.lo.copy(), s.hi.copy()
    lo[0], hi[0] = q0[0] - 2.0, q0[0] + 2.0
    sol = least_squares(s.gaps, q0, bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15, method="trf")
    q = sol.x
    method = "all wheels"
    if float(np.max(np.abs(s.gaps(q)))) > _ROOT_TOL_M:
        method = "limits"
        bounds = list(zip(lo.tolist(), hi.tolist(), strict=True))
        res = minimize(lambda v: float(v[0]), q0, method="SLSQP", bounds=bounds,
                       constraints=[{"type": "ineq", "fun": s.gaps}], options={"ftol": 1e-13, "maxiter": 500})
        q = res.x
        if float(s.gaps(q).min()) < -1e-7:
            raise PoseError(f"no pose at x_rear = {x_rear_m:.4g} m, y_rear = {y_rear_m:.4g} m: the wheels cannot clear "
                            f"the terrain within the joint limits")
    G, R, joints, frames = s.pose(q)
    return Settled3D(position_G=G, R_body=R, joints=joints, frames=frames, contacts=s.contacts(q), method=method)
