"""hal/tf.py: the transforms, the force arrows and the terrain surface the plant publishes (no ROS)."""

from __future__ import annotations

import math

import numpy as np

from rocker_bogie_sim.hal.outputs import Contacts, Joints, Motors, Odometry, PlantOutputs
from rocker_bogie_sim.hal.tf import FORCE_SCALE_M_PER_N, Scene, base_transform, terrain_profile, terrain_triangles
from rocker_bogie_sim.physics.kinematics import points, pose_from_body
from rocker_bogie_sim.physics.plant import JOINTS
from rocker_bogie_sim.physics.terrain import parse_terrain
from rocker_bogie_sim.physics.urdf import WHEEL_Y_M

from ..urdf_fk import quaternion_matrix


def outputs(params, rho=0.1, beta=-0.2, names=JOINTS, contacts=True, angle=0.3) -> PlantOutputs:
    q = {"rocker": rho, "bogie": beta, "wheel_front": 1.0, "wheel_middle": 2.0, "wheel_rear": 3.0}
    joints = Joints(list(names), [q[n] for n in names], [0.0] * len(names), [0.0] * len(names))
    c = Contacts(False, [40.0, 60.0, 70.0], [5.0, -3.0, 8.0], [angle] * 3, [0.0] * 3, [True, True, False]) \
        if contacts else None
    return PlantOutputs(joints, Odometry(2.0, 0.3, rho, 0.1, 0.0, 0.0), c, Motors([0.0] * 3, [0.0] * 3, [0.0] * 3))


def test_base_link_pitches_nose_up_as_the_odometry_says():
    t = base_transform(Odometry(1.0, 0.5, math.radians(20), 0.0, 0.0, 0.0))
    assert (t.parent, t.child, t.translation) == ("odom", "base_link", (1.0, 0.0, 0.5))
    forward = quaternion_matrix(t.rotation) @ [1.0, 0.0, 0.0]
    assert np.allclose(forward, [math.cos(math.radians(20)), 0.0, math.sin(math.radians(20))])


def test_every_movable_link_and_only_those(params):
    scene = Scene(params)
    tfs = scene.transforms(outputs(params), links=True)
    children = [t.child for t in tfs]
    movable = [j.child for j in scene.robot.joints if j.kind != "fixed"]
    assert children == ["base_link", *movable] and len(set(children)) == len(children)
    assert [t.child for t in scene.static_transforms()] == ["body"]
    assert [t.child for t in scene.transforms(outputs(params), links=False)] == ["base_link"]


def test_an_unmeasured_rocker_leaves_its_subtree_out_and_the_rest_connected(params):
    scene = Scene(params)
    tfs = scene.transforms(outputs(params, names=("wheel_front", "wheel_middle", "wheel_rear")), links=True)
    assert [t.child for t in tfs] == ["base_link"]  # every wheel hangs below the rocker
    no_bogie = scene.transforms(outputs(params, names=("rocker", "wheel_front", "wheel_middle", "wheel_rear")), True)
    frames = {"odom", "body"} | {t.child for t in no_bogie}
    assert all(t.parent in frames for t in no_bogie)
    assert "wheel_rear" in frames and "wheel_front" not in frames and "bogie" not in frames


def test_arrows_start_at_the_contact_point_along_the_normal_and_the_tangent(params):
    scene = Scene(params)
    out = outputs(params)
    arrows = {(a.wheel, a.kind): a for a in scene.contact_arrows(out)}
    assert set(arrows) == {(w, k) for w in ("front", "middle") for k in ("normal", "traction")}  # rear: no contact
    pts = points(params.geometry, pose_from_body(params.geometry, 2.0, 0.3, 0.1, -0.2))
    a = 0.3
    n, t = np.array([-math.sin(a), 0.0, math.cos(a)]), np.array([math.cos(a), 0.0, math.sin(a)])
    for wheel, key, normal, traction in (("front", "A", 40.0, 5.0), ("middle", "B", 60.0, -3.0)):
        contact = np.array([pts[key][0], WHEEL_Y_M, pts[key][1]]) - params.wheel_radius_m * n
        for kind, direction, force in (("normal", n, normal), ("traction", t, traction)):
            arrow = arrows[(wheel, kind)]
            assert np.allclose(arrow.start, contact)
            assert np.allclose(np.subtract(arrow.end, arrow.start), FORCE_SCALE_M_PER_N * force * direction)
    assert scene.contact_arrows(outputs(params, contacts=False)) == []


def test_the_terrain_surface_follows_the_profile():
    step = parse_terrain("step:height=0.1,start=1.0")
    profile = terrain_profile(step, x_start_m=0.0)
    xs = [x for x, _ in profile]
    assert xs == sorted(xs) and xs[0] <= -9.0 and xs[-1] >= 11.0
    assert all(math.isclose(z, step.height(x)) for x, z in profile if not math.isclose(x, 1.0))
    assert {z for x, z in profile if math.isclose(x, 1.0)} == {0.0, 0.1}  # the step's face
    tri = terrain_triangles(profile)
    assert len(tri) == 6 * (len(profile) - 1)
