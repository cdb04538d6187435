"""The spatial URDF: the shipped file is the generator's, its joints are the spatial plant's
joint_states, and an independent parser's forward kinematics puts every wheel where the spatial
kinematics does (centre and orientation, steering included)."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from rocker_bogie_sim.physics.spatial.kinematics3d import Joints3D, forward_kinematics, rpy_matrix
from rocker_bogie_sim.physics.spatial.params3d import CORNERS, SIDE_SIGN, SIDES, load_params3d
from rocker_bogie_sim.physics.spatial.simplant3d import JOINTS3D
from rocker_bogie_sim.physics.spatial.steering import wheel_name
from rocker_bogie_sim.physics.urdf import spatial_robot, urdf_text3d

from ..conftest import REPO, VENV
from ..urdf_fk import assert_transforms_match_urdf, homogeneous, link_poses, parse

SHIPPED = REPO / "urdf" / "rover3d.urdf"
CLI = VENV / "bin" / "rocker-bogie"
WORDS = {"L": "left", "R": "right"}


@pytest.fixture(scope="module")
def p3():
    return load_params3d()


def test_the_shipped_spatial_urdf_is_the_generators_output(p3):
    assert SHIPPED.read_text() == urdf_text3d(p3), "regenerate: rocker-bogie urdf --model spatial -o urdf/rover3d.urdf"


@pytest.mark.skipif(not CLI.exists(), reason="run `make setup` first")
def test_the_urdf_command_writes_the_spatial_model():
    p = subprocess.run([str(CLI), "urdf", "--model", "spatial"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout == SHIPPED.read_text()


def test_joints_are_the_plants_with_the_configs_limits_and_one_tree(p3):
    robot = parse(SHIPPED.read_text())
    free = [j.name for j in robot.joints if j.type != "fixed"]
    assert sorted(free) == sorted(JOINTS3D) and all(j.mimic is None for j in robot.joints)
    joints = {j.name: j for j in robot.joints}
    lo, hi = p3.planar.limits.rocker_rad
    assert (joints["rocker_left"].limit.lower, joints["rocker_left"].limit.upper) == (lo, hi)
    assert (joints["rocker_right"].limit.lower, joints["rocker_right"].limit.upper) == (-hi, -lo)
    assert (joints["bogie_right"].limit.lower, joints["bogie_right"].limit.upper) == p3.planar.limits.bogie_rad
    limit = p3.steering.angle_limit_rad
    for c in CORNERS:
        j = joints[f"steer_{wheel_name(c)}"]
        assert (j.limit.lower, j.limit.upper, j.limit.velocity) == (-limit, limit, p3.steering.rate_limit_rad_s)
        assert j.child == f"upright_{wheel_name(c)}" and joints[f"wheel_{wheel_name(c)}"].parent == j.child
    children = [j.child for j in robot.joints]
    assert len(children) == len(set(children)) == len(robot.links) - 1 and robot.get_root() == "base_link"
    body = next(link for link in robot.links if link.name == "body")
    assert body.inertial.mass == p3.body.mass_kg and body.inertial.inertia.izz == p3.body.yaw_inertia_kg_m2


@pytest.mark.parametrize("seed", range(3))
def test_forward_kinematics_of_the_parsed_urdf_puts_the_wheels_where_the_spatial_kinematics_does(p3, seed):
    rng = np.random.default_rng(seed)
    robot = parse(SHIPPED.read_text())
    limit = p3.steering.angle_limit_rad
    for _ in range(10):
        delta = float(rng.uniform(*p3.planar.limits.rocker_rad))
        beta = {s: float(rng.uniform(*p3.planar.limits.bogie_rad)) for s in SIDES}
        steer = {c: float(rng.uniform(-limit, limit)) for c in CORNERS}
        G = rng.uniform(-3, 3, 3)
        R = rpy_matrix(*rng.uniform(-0.4, 0.4, 3))
        expected = forward_kinematics(p3, G, R, Joints3D(delta, beta["L"], beta["R"], steer))
        q = {f"rocker_{WORDS[s]}": SIDE_SIGN[s] * delta for s in SIDES}
        q |= {f"bogie_{WORDS[s]}": beta[s] for s in SIDES}
        q |= {f"steer_{wheel_name(c)}": steer[c] for c in CORNERS}
        spins = {w: float(rng.uniform(-10, 10)) for w in expected.wheels}
        q |= {f"wheel_{wheel_name(w)}": spins[w] for w in spins}
        poses = link_poses(robot, q, homogeneous(R, G))
        for w, frame in expected.wheels.items():
            pose = poses[f"wheel_{wheel_name(w)}"]
            assert np.allclose(pose[:3, 3], expected.points[w], atol=1e-9), w
            # the wheel frame turned by its spin about its own axle (+y: rolling forwards)
            c, s = np.cos(spins[w]), np.sin(spins[w])
            spin = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
            assert np.allclose(pose[:3, :3], frame @ spin, atol=1e-9), w


def test_the_plants_own_transforms_equal_the_parsed_urdf(p3):
    q = {name: 0.1 * (k + 1) * (-1) ** k for k, name in enumerate(JOINTS3D)}
    assert_transforms_match_urdf(spatial_robot(p3), q)
