"""Forward kinematics of a URDF read by an independent parser (urdf-parser-py), for the checks.

Nothing here comes from rocker_bogie_sim: the joint origins (xyz, rpy), axes and mimics are the
parsed file's, composed with numpy.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from urdf_parser_py.urdf import URDF


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` about the unit ``axis``."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def rpy_matrix(rpy: list[float] | None) -> np.ndarray:
    r, p, y = rpy or (0.0, 0.0, 0.0)
    return rotation(np.array([0, 0, 1.0]), y) @ rotation(np.array([0, 1.0, 0]), p) @ rotation(np.array([1.0, 0, 0]), r)


def quaternion_matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def homogeneous(rot: np.ndarray, xyz: np.ndarray | list[float]) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = rot, xyz
    return t


def parse(text: str) -> URDF:
    return URDF.from_xml_string(text)


def link_poses(robot: URDF, positions: Mapping[str, float], root_pose: np.ndarray) -> dict[str, np.ndarray]:
    """4 x 4 pose of every link, the root at ``root_pose``; mimic joints follow theirs."""
    by_child = {j.child: j for j in robot.joints}
    poses: dict[str, np.ndarray] = {}

    def value(joint) -> float:
        if joint.mimic is not None:
            return (joint.mimic.multiplier or 1.0) * positions[joint.mimic.joint] + (joint.mimic.offset or 0.0)
        return positions[joint.name] if joint.type != "fixed" else 0.0

    def pose(link: str) -> np.ndarray:
        if link not in poses:
            j = by_child.get(link)
            if j is None:
                poses[link] = root_pose
            else:
                origin = homogeneous(rpy_matrix(j.origin.rpy), j.origin.xyz)
                turn = np.eye(3) if j.type == "fixed" else rotation(np.array(j.axis), value(j))
                motion = homogeneous(turn, [0, 0, 0])
                poses[link] = pose(j.parent) @ origin @ motion
        return poses[link]

    for link in robot.links:
        pose(link.name)
    return poses
