"""The URDF: the shipped file is the generator's, and an independent parser's forward kinematics at
the joint_states values puts the wheels where the plant's kinematics does."""

from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest

from rocker_bogie_sim.physics.kinematics import points, pose_from_body
from rocker_bogie_sim.physics.params import load_params
from rocker_bogie_sim.physics.plant import JOINTS
from rocker_bogie_sim.physics.urdf import RIGHT, WHEEL_Y_M, planar_robot, urdf_text

from ..conftest import REPO, VENV
from ..urdf_fk import assert_transforms_match_urdf, homogeneous, link_poses, parse, rotation

SHIPPED = REPO / "urdf" / "rover.urdf"
WHEELS = {"A": "wheel_front", "B": "wheel_middle", "C": "wheel_rear"}


def base_pose(x_g: float, y_g: float, phi: float) -> np.ndarray:
    """odom -> base_link as the plant's odometry gives it: planar (X, Y) -> (x, z), a nose-up pitch about -y."""
    return homogeneous(rotation(np.array([0.0, -1.0, 0.0]), phi), [x_g, 0.0, y_g])


def test_the_shipped_urdf_is_the_generators_output(params):
    assert SHIPPED.read_text() == urdf_text(params), "regenerate: rocker-bogie urdf -o urdf/rover.urdf"
    installed = VENV / "share" / "rocker_bogie_sim" / "urdf" / "rover.urdf"
    if installed.exists():
        assert installed.read_text() == SHIPPED.read_text()


def test_joint_names_limits_and_one_tree(params):
    robot = parse(SHIPPED.read_text())
    driven = [j.name for j in robot.joints if j.type != "fixed" and j.mimic is None]
    assert sorted(driven) == sorted(JOINTS)  # joint_states' names, and only they are free
    joints = {j.name: j for j in robot.joints}
    assert (joints["rocker"].limit.lower, joints["rocker"].limit.upper) == params.limits.rocker_rad
    assert (joints["bogie"].limit.lower, joints["bogie"].limit.upper) == params.limits.bogie_rad
    for name in JOINTS:
        assert joints[name + RIGHT].mimic.joint == name and joints[name + RIGHT].mimic.multiplier == 1.0
    children = [j.child for j in robot.joints]
    assert len(children) == len(set(children)) == len(robot.links) - 1
    assert robot.get_root() == "base_link"
    body = next(link for link in robot.links if link.name == "body")
    assert body.inertial.mass == params.mass_kg and body.inertial.inertia.iyy == params.pitch_inertia_kg_m2
    wheels = [link for link in robot.links if link.name.startswith("wheel")]
    assert len(wheels) == 6 and all(w.visual is not None and w.collision is not None for w in wheels)
    assert all(w.visuals[0].geometry.radius == params.wheel_radius_m for w in wheels)


@pytest.mark.parametrize("seed", range(5))
def test_forward_kinematics_of_the_parsed_urdf_puts_the_wheels_where_the_plant_does(params, seed):
    rng = np.random.default_rng(seed)
    robot = parse(SHIPPED.read_text())
    for _ in range(20):
        rho = float(rng.uniform(*params.limits.rocker_rad))
        beta = float(rng.uniform(*params.limits.bogie_rad))
        x_g, y_g = float(rng.uniform(-5, 5)), float(rng.uniform(0, 1))
        pose = pose_from_body(params.geometry, x_g, y_g, rho, beta)
        expected = points(params.geometry, pose)
        q = {"rocker": rho, "bogie": beta, **{n: float(rng.uniform(-10, 10)) for n in WHEELS.values()}}
        poses = link_poses(robot, q, base_pose(x_g, y_g, pose.phi))
        for key, link in WHEELS.items():
            for side, y in (("", WHEEL_Y_M), (RIGHT, -WHEEL_Y_M)):
                centre = poses[link + side][:3, 3]
                assert np.allclose(centre, [expected[key][0], y, expected[key][1]], atol=1e-9), (key, side)
                # the wheel has turned by its joint angle, clockwise in the plane: about +y, relative to its link
                parent = poses[("bogie" if key != "C" else "rocker") + side]
                relative = parent[:3, :3].T @ poses[link + side][:3, :3]
                assert np.allclose(relative, rotation(np.array([0, 1.0, 0]), q[link]), atol=1e-9)
        # the rocker turns with the body (phi = rho): no relative motion, whatever rho
        assert np.allclose(poses["rocker"][:3, :3], poses["base_link"][:3, :3], atol=1e-12)


def test_the_plants_own_transforms_equal_the_parsed_urdf(params):
    q = {"rocker": 0.3, "bogie": -0.5, "wheel_front": 1.0, "wheel_middle": -2.0, "wheel_rear": 4.0}
    assert_transforms_match_urdf(planar_robot(params), q)


def test_the_urdf_follows_the_config(params, tmp_path):
    text = (REPO / "config" / "rover.yaml").read_text().replace("radius_m: 0.1 ", "radius_m: 0.12 ")
    cfg = tmp_path / "big.yaml"
    cfg.write_text(text)
    assert load_params(cfg).wheel_radius_m == 0.12
    wheel = next(link for link in parse(urdf_text(load_params(cfg))).links if link.name == "wheel_front")
    assert math.isclose(wheel.visuals[0].geometry.radius, 0.12)


CLI = VENV / "bin" / "rocker-bogie"


@pytest.mark.skipif(not CLI.exists(), reason="run `make setup` first")
def test_the_urdf_command(tmp_path):
    out = tmp_path / "r.urdf"
    p = subprocess.run([str(CLI), "urdf", "-o", str(out)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert out.read_text() == SHIPPED.read_text()
    p = subprocess.run([str(CLI), "urdf"], capture_output=True, text=True, timeout=60)
    assert p.stdout == SHIPPED.read_text()
    for bad, word in ((["--model", "lunar"], "lunar"), (["-o", str(tmp_path / "x.txt")], ".urdf"),
                      (["-o", str(tmp_path / "nope" / "r.urdf")], "does not exist"),
                      (["--config", str(tmp_path / "missing.yaml")], "missing.yaml")):
        p = subprocess.run([str(CLI), "urdf", *bad], capture_output=True, text=True, timeout=60)
        assert p.returncode == 2 and word in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
