"""Forward kinematics of a URDF read by an independent parser (urdf-parser-py), for the checks.

Nothing here comes from rocker_bogie_sim: the joint origins (xyz, rpy), axes and mimics are the
parsed file's, composed with numpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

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


def assert_transforms_match_urdf(robot: Any, positions: Mapping[str, float]) -> None:
    """A robot model's own transforms (``fixed_transforms()`` and ``joint_transforms(positions)``: parent,
    child, rotation x y z w, translation), composed from base_link, put every link where the forward
    kinematics of its URDF (``to_urdf()``, parsed here) does; one transform a joint."""
    parsed = parse(robot.to_urdf())
    expected = link_poses(parsed, positions, np.eye(4))
    poses = {"base_link": np.eye(4)}
    pending = robot.fixed_transforms() + robot.joint_transforms(positions)
    assert len(pending) == len(parsed.joints)
    while pending:
        t = next(t for t in pending if t.parent in poses)
        pending.remove(t)
        poses[t.child] = poses[t.parent] @ homogeneous(quaternion_matrix(t.rotation), t.translation)
    for name, pose in expected.items():
        assert np.allclose(poses[name], pose, atol=1e-12), name


def _key(header: dict) -> tuple[int, int]:
    return header["stamp"]["sec"], header["stamp"]["nanosec"]


def _pose(t: dict) -> np.ndarray:
    tr, q = t["transform"]["translation"], t["transform"]["rotation"]
    return homogeneous(quaternion_matrix((q["x"], q["y"], q["z"], q["w"])), [tr["x"], tr["y"], tr["z"]])


def bag_wheel_errors(topics: dict[str, list[tuple[int, Any]]], wheel_centres: Any, every: int = 1) -> list[float]:
    """For every ``every``-th joint_states of a bag read by the independent reader: the distance (m)
    between each wheel centre of the recorded URDF's forward kinematics, rooted at the recorded
    odom -> base_link transform, and the same centre from ``wheel_centres(odom, joint_states)`` (the
    plant's own kinematics, a dict wheel link -> (x, z) for the planar rover, (x, y, z) for the
    spatial one); and between the forward kinematics and the
    recorded link transforms composed from odom."""
    robot = parse(topics["/robot_description"][0][1]["data"])
    static = {t["child_frame_id"]: t for _, m in topics["/tf_static"] for t in m["transforms"]}
    tf_by_stamp = {}
    for _, m in topics["/tf"]:
        if m["transforms"]:
            tf_by_stamp[_key(m["transforms"][0]["header"])] = {t["child_frame_id"]: t for t in m["transforms"]}
    odom_by_stamp = {_key(m["header"]): m for _, m in topics["/odom"]}
    errors = []
    for _, js in topics["/joint_states"][::every]:
        key = _key(js["header"])
        frames, odom = tf_by_stamp.get(key), odom_by_stamp.get(key)
        if frames is None or odom is None:
            continue
        q = dict(zip(js["name"], js["position"], strict=True))
        poses = link_poses(robot, q, _pose(frames["base_link"]))
        for link, centre in wheel_centres(odom, q).items():
            if len(centre) == 2:  # planar: (x, z)
                errors.append(float(np.hypot(poses[link][0, 3] - centre[0], poses[link][2, 3] - centre[1])))
            else:
                errors.append(float(np.linalg.norm(poses[link][:3, 3] - np.asarray(centre))))
        chain = {**static, **frames}
        for link, pose in poses.items():
            composed, frame = np.eye(4), link
            while frame != "odom":
                composed = _pose(chain[frame]) @ composed
                frame = chain[frame]["header"]["frame_id"]
            errors.append(float(np.linalg.norm(composed[:3, 3] - pose[:3, 3])))
    return errors
