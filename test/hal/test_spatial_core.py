"""The plant core with model spatial (no ROS): six-wheel voltage commands, steering commands and their
checks, and the outputs at rest against closed forms (the weight on the wheels, the IMU's specific force)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from rocker_bogie_sim import params_schema as schema
from rocker_bogie_sim.hal import Backend, BackendConfigError
from rocker_bogie_sim.hal.checks import startup_problem, validate_steering
from rocker_bogie_sim.hal.imu import SpatialImu
from rocker_bogie_sim.hal.outputs import Odometry3D
from rocker_bogie_sim.hal.plant_core import PlantCore, start_backend
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.simplant3d import JOINTS3D, STEERED_NAMES, WHEEL_NAMES3D

STEERED = list(STEERED_NAMES)


@pytest.mark.parametrize(("names", "angles", "why"), [
    (["front_left"], [math.nan], "angles[0] = nan is not finite"),
    (["front_left", "rear_left"], [0.1], "names has 2 entries but angles has 1"),
    ([], [], "no steering angles; send some of front_left, front_right, rear_left, rear_right"),
    (["middle_left"], [0.1], "unknown steered wheel 'middle_left'; allowed: front_left, front_right, rear_left, "
                             "rear_right"),
    (["rear_right", "rear_right"], [0.1, 0.2], "steered wheel names repeat: rear_right, rear_right"),
])
def test_malformed_steering_is_refused_with_one_line(names, angles, why):
    assert validate_steering(names, angles, STEERED) == why


def test_planar_has_no_steering_and_spatial_needs_a_backend_that_drives_it():
    assert validate_steering(["front_left"], [0.1], ()) == "this rover has no steering servos (model planar)"
    cfg = {name: o.default for name, o in schema.PLANT.items()} | {"model": "spatial", "backend": "vesc"}
    assert startup_problem(cfg, ["sim", "vesc"]) is None  # the CAN ids come from the rover3d config
    assert "unknown" in startup_problem(cfg | {"model": "lunar"}, ["sim", "vesc"])

    class PlanarOnly(Backend):  # a backend without from_options3d: refused in one line
        name = "planar_only"

    with pytest.raises(BackendConfigError, match=r"^backend 'planar_only' does not drive the spatial rover"):
        PlanarOnly.from_options3d(load_params3d(), {})


class Log(list):
    def __call__(self, level: str, message: str) -> None:
        self.append((level, message))


def test_spatial_core_takes_six_voltages_and_steering_and_carries_the_weight_at_rest():
    p3 = load_params3d()
    cfg: dict[str, Any] = {name: o.default for name, o in schema.PLANT.items()} | {"model": "spatial"}
    backend = start_backend(p3.planar, cfg, p3)
    log = Log()
    core = PlantCore(p3.planar, cfg, backend, now_s=0.0, log=log)
    try:
        out, _ = core.tick(0.0)
        assert out is not None and out.wheels == WHEEL_NAMES3D and out.joints.names == list(JOINTS3D)
        for k in range(1, 51):  # 0.5 s at rest
            out, _ = core.tick(k * 0.01)
        assert out is not None and out.contacts is not None
        assert math.isclose(sum(out.contacts.normal_n), p3.weight_n, rel_tol=1e-3)  # six wheels carry the weight
        o = out.odometry
        assert isinstance(o, Odometry3D)
        imu = SpatialImu(p3.planar.gravity_m_s2)
        imu.read(0.49, o)
        _, rates, accel = imu.read(0.5, o)  # at rest on flat ground: (0, 0, g), no rates
        assert max(map(abs, rates)) < 1e-6 and math.isclose(accel[2], p3.planar.gravity_m_s2, rel_tol=1e-6)
        # Commands: six names; steering, a subset, with a malformed one counted as a rejected command.
        assert not core.command(["front", "middle", "rear"], [1.0] * 3, 0.5)
        assert core.command(list(WHEEL_NAMES3D), [0.0] * 6, 0.5)
        assert core.steer(["front_left", "rear_right"], [0.3, -10.0], 0.5)  # -10 rad: clamped to the limit
        assert not core.steer(["front_left", "bogus"], [0.1, 0.1], 0.5)
        assert (core.accepted, core.rejected, core.steering_accepted) == (1, 2, 1)
        assert backend.steer_rad == [0.3, 0.0, 0.0, -p3.steering.angle_limit_rad]
        assert any(m.startswith("rejected steering_angles") and "bogus" in m for _, m in log)
        for k in range(51, 151):  # 1 s: the servos reach their commands (rate limit 2 rad/s)
            core.command(list(WHEEL_NAMES3D), [0.0] * 6, k * 0.01)
            out, _ = core.tick(k * 0.01)
        assert out is not None
        q = dict(zip(out.joints.names, out.joints.position, strict=True))
        assert math.isclose(q["steer_front_left"], 0.3, abs_tol=2e-3) and abs(q["steer_front_right"]) < 2e-3
        assert out.steer_command_rad == (0.3, 0.0, 0.0, -p3.steering.angle_limit_rad)
    finally:
        backend.deactivate()
        backend.close()


def test_contact_arrows_resolve_the_traction_along_the_wheels_true_heading_not_the_command():
    """The traction arrow is tangential_force along l = a x n and lateral_force along n x l, with the axle a of
    the wheel as an independent URDF parser puts it at the published joint angles: while the servo is still
    turning towards its command, the arrow follows the wheel, not the command."""
    import numpy as np

    from rocker_bogie_sim.hal.tf import FORCE_SCALE_M_PER_N, Scene3D
    from rocker_bogie_sim.physics.urdf import urdf_text3d

    from ..urdf_fk import homogeneous, link_poses, parse, quaternion_matrix

    p3 = load_params3d()
    cfg: dict[str, Any] = {name: o.default for name, o in schema.PLANT.items()} | {"model": "spatial"}
    backend = start_backend(p3.planar, cfg, p3)
    core = PlantCore(p3.planar, cfg, backend, now_s=0.0, log=Log())
    scene = Scene3D(p3, backend.terrain)
    robot = parse(urdf_text3d(p3))
    try:
        t = 0.0
        for k in range(40):  # 0.4 s driving at 6 V: traction on every wheel
            t = 0.01 * k
            core.command(list(WHEEL_NAMES3D), [6.0] * 6, t)
            out, _ = core.tick(t)
        assert core.steer(["front_left"], [0.5], t)
        for k in range(41, 45):  # 0.04 s: the servo (2 rad/s at most) is still on its way to 0.5 rad
            core.command(list(WHEEL_NAMES3D), [6.0] * 6, 0.01 * k)
            out, _ = core.tick(0.01 * k)
        assert out is not None and out.contacts is not None and isinstance(out.odometry, Odometry3D)
        q = dict(zip(out.joints.names, out.joints.position, strict=True))
        assert 0.02 < q["steer_front_left"] < 0.2
        o = out.odometry
        poses = link_poses(robot, q, homogeneous(quaternion_matrix(o.quaternion_xyzw), o.position_m))
        arrows = {(a.wheel, a.kind): a for a in scene.contact_arrows(out)}
        n = np.array([0.0, 0.0, 1.0])  # flat ground
        for k, name in enumerate(WHEEL_NAMES3D):
            a = arrows[(name, "traction")]
            force = (np.array(a.end) - np.array(a.start)) / FORCE_SCALE_M_PER_N
            axle = poses[f"wheel_{name}"][:3, 1]
            roll = np.cross(axle, n) / np.linalg.norm(np.cross(axle, n))
            c = out.contacts
            assert force @ roll == pytest.approx(c.tangential_n[k], abs=1e-9), name
            assert force @ np.cross(n, roll) == pytest.approx(c.lateral_n[k], abs=1e-9), name
            assert force @ n == pytest.approx(0.0, abs=1e-9)
        assert abs(out.contacts.tangential_n[0]) > 0.3  # a force worth drawing (the rolling resistance)
    finally:
        backend.deactivate()
        backend.close()
