"""What the plant publishes for viewers, without ROS: transforms, the terrain surface and force arrows.

* ``/tf``: ``odom`` -> ``base_link`` from the odometry (base_link at the body CoM, pitched as the
  body: REP-103, a nose-up pitch is a negative rotation about y), and, with ``publish_link_tf``,
  every movable joint of the URDF (``physics/urdf.py``) at the joint_states values; mimic joints
  follow theirs. A joint that is not measured (a hardware backend without the angle sensor) or
  not finite leaves its transform, and its mimics', out.
* ``/tf_static``: the fixed joints.
* ``terrain_markers``: the terrain profile as a surface across the rover's width, and its line in
  the modelled wheels' plane.
* ``contact_markers``: per wheel of the modelled side, an arrow from the contact point along the
  contact normal for the normal force and one along the tangent for the traction, both
  :data:`FORCE_SCALE_M_PER_N` long per newton.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..physics.kinematics import points, pose_from_body
from ..physics.params import WHEEL_ORDER, WHEELS, RoverParams
from ..physics.spatial.simplant3d import WHEEL_NAMES3D
from ..physics.terrain import Terrain
from ..physics.urdf import WHEEL_Y_M, Robot, Transform, odom_to_base_link, robot, urdf_text
from .outputs import Odometry, Odometry3D, PlantOutputs

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
CONTACT_MARKER_PERIOD_S = 0.1
"""contact_markers at 10 Hz."""
FORCE_SCALE_M_PER_N = 0.002
"""Arrow length per newton (100 N: 0.2 m)."""
TERRAIN_MARGIN_M = 10.0
"""The terrain surface reaches this far beyond its first and last vertex (and the start)."""
TERRAIN_HALF_WIDTH_M = WHEEL_Y_M + 0.5


def base_transform(o: Odometry) -> Transform:
    """odom -> base_link: planar X -> x, planar Y -> z, the pitch about -y."""
    return odom_to_base_link(o.x_m, o.z_m, o.pitch_rad)


@dataclass(frozen=True)
class Arrow:
    wheel: str  # front, middle, rear
    kind: str  # normal, traction
    start: tuple[float, float, float]  # in odom (m)
    end: tuple[float, float, float]


class Scene:
    """The rover's frames and what is drawn around it, for one rover config."""

    def __init__(self, params: RoverParams, model: str = "planar") -> None:
        self.params = params
        self.robot: Robot = robot(params, model)
        self.urdf = urdf_text(params, model)
        self.wheel_names = WHEEL_ORDER

    def static_transforms(self) -> list[Transform]:
        return self.robot.fixed_transforms()

    def transforms(self, out: PlantOutputs, links: bool) -> list[Transform]:
        """``odom`` -> ``base_link`` (when the odometry is known) and, if ``links``, the movable joints."""
        tfs = [base_transform(out.odometry)] if isinstance(out.odometry, Odometry) else []
        if links:
            known = {n: q for n, q in zip(out.joints.names, out.joints.position, strict=True) if math.isfinite(q)}
            tfs += self.robot.joint_transforms(known)
        return tfs

    def wheel_centres(self, out: PlantOutputs) -> dict[str, np.ndarray] | None:
        """Planar (X, Y) of each wheel centre, keyed by WHEEL_ORDER name; None without odometry or angles."""
        if not isinstance(out.odometry, Odometry):
            return None
        q = dict(zip(out.joints.names, out.joints.position, strict=True))
        rho, beta = q.get("rocker", math.nan), q.get("bogie", math.nan)
        if not (math.isfinite(rho) and math.isfinite(beta)):
            return None
        pts = points(self.params.geometry, pose_from_body(self.params.geometry, out.odometry.x_m, out.odometry.z_m,
                                                          rho, beta))
        return {WHEEL_ORDER[k]: pts[w] for k, w in enumerate(WHEELS)}

    def contact_arrows(self, out: PlantOutputs) -> list[Arrow]:
        """The normal and traction arrows of the wheels in contact (none without contacts or a pose)."""
        c = out.contacts
        centres = self.wheel_centres(out)
        if c is None or centres is None:
            return []
        r = self.params.wheel_radius_m
        arrows = []
        for k, name in enumerate(WHEEL_ORDER):
            a = c.contact_angle_rad[k]
            if not (c.in_contact[k] and all(map(math.isfinite, (a, c.normal_n[k], c.tangential_n[k])))):
                continue
            n = np.array([-math.sin(a), math.cos(a)])
            t = np.array([math.cos(a), math.sin(a)])
            p = centres[name] - r * n
            for kind, direction, force in (("normal", n, c.normal_n[k]), ("traction", t, c.tangential_n[k])):
                e = p + FORCE_SCALE_M_PER_N * force * direction
                arrows.append(Arrow(name, kind, _xyz(p), _xyz(e)))
        return arrows


def _xyz(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), WHEEL_Y_M, float(v[1]))


def terrain_profile(terrain: Terrain, x_start_m: float = 0.0) -> list[tuple[float, float]]:
    """(x, z) of the profile in odom: its vertices, and the end rays out to :data:`TERRAIN_MARGIN_M`."""
    lo, hi = terrain.x_range()
    lo, hi = min(lo, x_start_m) - TERRAIN_MARGIN_M, max(hi, x_start_m) + TERRAIN_MARGIN_M
    end_lo, end_hi = terrain.extent()
    lo, hi = max(lo, end_lo), min(hi, end_hi)
    inner = [(float(x), float(y)) for x, y in terrain.vertices if lo < x < hi]
    ends = terrain.heights(np.array([lo, hi]))
    return [(lo, float(ends[0])), *inner, (hi, float(ends[1]))]


def terrain_triangles(profile: list[tuple[float, float]]) -> list[tuple[float, float, float]]:
    """The profile swept across y = +-TERRAIN_HALF_WIDTH_M, two triangles per segment (corners in odom)."""
    w = TERRAIN_HALF_WIDTH_M
    tri: list[tuple[float, float, float]] = []
    for (x0, z0), (x1, z1) in itertools.pairwise(profile):
        a, b, c, d = (x0, -w, z0), (x1, -w, z1), (x1, w, z1), (x0, w, z0)
        tri += [a, b, c, a, c, d]
    return tri


TERRAIN3D_STEP_M = 0.1
"""Grid spacing of the spatial terrain surface in terrain_markers (m)."""
TERRAIN3D_AHEAD_M = 8.0
TERRAIN3D_HALF_WIDTH_M = 3.0


class Scene3D:
    """The spatial rover's frames and drawings: ``odom`` -> ``base_link`` from the 3D odometry; with a
    spatial URDF (``physics/urdf.py``) its joints from joint_states; the contact arrows at each wheel's
    contact point (normal along the terrain's normal there, traction along the tangent-plane force, resolved
    on the wheel's true rolling direction from the published pose and joint angles)."""

    def __init__(self, params3d: Any, terrain: Any) -> None:
        from ..physics.urdf import spatial_robot, urdf_text3d
        self.params3d = params3d
        self.params = params3d.planar
        self.terrain = terrain
        self.robot: Robot = spatial_robot(params3d)
        self.urdf = urdf_text3d(params3d)
        self.wheel_names = WHEEL_NAMES3D

    def static_transforms(self) -> list[Transform]:
        return self.robot.fixed_transforms()

    def transforms(self, out: PlantOutputs, links: bool) -> list[Transform]:
        o = out.odometry
        tfs = []
        if isinstance(o, Odometry3D):
            tfs.append(Transform(ODOM_FRAME, BASE_FRAME, o.position_m, o.quaternion_xyzw))
        if links:
            known = {n: q for n, q in zip(out.joints.names, out.joints.position, strict=True) if math.isfinite(q)}
            tfs += self.robot.joint_transforms(known)
        return tfs

    def contact_arrows(self, out: PlantOutputs) -> list[Arrow]:
        c = out.contacts
        o = out.odometry
        if c is None or c.contact_point_m is None or c.lateral_n is None or not isinstance(o, Odometry3D):
            return []
        from ..physics.spatial.kinematics3d import WHEELS3D, forward_kinematics
        from ..physics.spatial.simplant3d import joints_from_named

        # The wheels' true axles (their link's orientation turned by the measured steering angle), from the
        # kinematics at the published pose and joint angles.
        named = dict(zip(out.joints.names, out.joints.position, strict=True))
        x, y, z, w = o.quaternion_xyzw
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        frames = forward_kinematics(self.params3d, np.asarray(o.position_m, dtype=float), R, joints_from_named(named))
        arrows = []
        for k, name in enumerate(self.wheel_names):
            p = np.asarray(c.contact_point_m[k], dtype=float)
            if not (c.in_contact[k] and np.all(np.isfinite(p))):
                continue
            _, hx, hy = self.terrain.evaluate(np.array([p[0]]), np.array([p[1]]))
            n = np.array([-float(hx[0]), -float(hy[0]), 1.0])
            n /= np.linalg.norm(n)
            # The tangent-plane force as the plant resolves it: along the rolling direction l = a x n (a the
            # wheel's axle) and along n x l.
            l_dir = np.cross(frames.wheels[WHEELS3D[k]][:, 1], n)
            l_dir /= np.linalg.norm(l_dir)
            t_dir = np.cross(n, l_dir)
            force = c.tangential_n[k] * l_dir + c.lateral_n[k] * t_dir
            for kind, vec in (("normal", c.normal_n[k] * n), ("traction", force)):
                e = p + FORCE_SCALE_M_PER_N * vec
                arrows.append(Arrow(name, kind, (float(p[0]), float(p[1]), float(p[2])),
                                    (float(e[0]), float(e[1]), float(e[2]))))
        return arrows


def terrain_grid(terrain: Any, x_start_m: float) -> list[tuple[float, float, float]]:
    """The 2.5D terrain around the start as triangles (corners in odom), :data:`TERRAIN3D_STEP_M` apart."""
    xs = np.arange(x_start_m - 1.0, x_start_m + TERRAIN3D_AHEAD_M + 1e-9, TERRAIN3D_STEP_M)
    ys = np.arange(-TERRAIN3D_HALF_WIDTH_M, TERRAIN3D_HALF_WIDTH_M + 1e-9, TERRAIN3D_STEP_M)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    H, _, _ = terrain.evaluate(X.ravel(), Y.ravel())
    Z = np.asarray(H, dtype=float).reshape(X.shape)
    tri: list[tuple[float, float, float]] = []
    for i in range(len(xs) - 1):
        for j in range(len(ys) - 1):
            a = (float(X[i, j]), float(Y[i, j]), float(Z[i, j]))
            b = (float(X[i + 1, j]), float(Y[i + 1, j]), float(Z[i + 1, j]))
            c = (float(X[i + 1, j + 1]), float(Y[i + 1, j + 1]), float(Z[i + 1, j + 1]))
            d = (float(X[i, j + 1]), float(Y[i, j + 1]), float(Z[i, j + 1]))
            tri += [a, b, c, a, c, d]
    return tri
