"""Spatial kinematics: reduces to the planar kinematics per side; rigid links; the differential law."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rocker_bogie_sim.physics.kinematics import points, pose_from_body
from rocker_bogie_sim.physics.spatial.kinematics3d import (
    Joints3D,
    differential_angle,
    differential_pitch,
    forward_kinematics,
    link_pitch,
    matrix_rpy,
    planar_rotation,
    quaternion_matrix,
    rocker_angles,
    rot_x,
    rot_y,
    rot_z,
    rpy_matrix,
)
from rocker_bogie_sim.physics.spatial.params3d import SIDE_SIGN, SIDES, load_params3d

P3 = load_params3d()
GEOM = P3.planar.geometry
W2 = P3.half_track_m
angles = st.floats(-0.6, 0.6)
coords = st.floats(-20.0, 20.0)


@given(coords, coords, angles, angles)
@settings(max_examples=60, deadline=None)
def test_level_symmetric_pose_is_the_planar_kinematics_per_side(x_g, z_g, phi, beta):
    # Body pitched by the planar phi (nose up: pitch = -phi), differential 0, both bogies at beta:
    # each side's points are the planar rover's (x, y) -> (x, z), at y = +-track/2.
    frames = forward_kinematics(P3, np.array([x_g, 0.0, z_g]), planar_rotation(phi),
                                Joints3D(delta=0.0, beta_L=beta, beta_R=beta))
    planar = points(GEOM, pose_from_body(GEOM, x_g, z_g, rho=phi, beta=beta))
    for s in SIDES:
        for name in ("A", "B", "C", "K", "D"):
            p = frames.points[f"{name}{s}"]
            assert np.allclose(p[[0, 2]], planar[name], atol=1e-12)
            assert math.isclose(p[1], SIDE_SIGN[s] * W2, abs_tol=1e-12)
    assert np.allclose(frames.points["G"][[0, 2]], planar["G"], atol=1e-12)


def test_planar_rotation_is_the_planar_convention():
    # Counter-clockwise seen from the right side: +X turns towards +Z; equal to a negative pitch.
    assert np.allclose(planar_rotation(math.pi / 2) @ [1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    assert np.allclose(planar_rotation(0.3), rpy_matrix(0.0, -0.3, 0.0))


@given(coords, coords, coords, angles, angles, st.floats(-3.1, 3.1), angles, angles, angles,
       st.lists(st.floats(-1.5, 1.5), min_size=4, max_size=4))
@settings(max_examples=60, deadline=None)
def test_links_stay_rigid_and_turn_about_the_lateral_axis(x, y, z, roll, pitch, yaw, delta, b_l, b_r, steer):
    R = rpy_matrix(roll, pitch, yaw)
    joints = Joints3D(delta=delta, beta_L=b_l, beta_R=b_r, steer=dict(zip(("AL", "AR", "CL", "CR"), steer,
                                                                          strict=True)))
    f = forward_kinematics(P3, np.array([x, y, z]), R, joints)
    for s in SIDES:
        for a, b in (("C", "K"), ("C", "D"), ("K", "D"), ("K", "A"), ("K", "B"), ("A", "B")):
            assert math.isclose(np.linalg.norm(f.points[f"{a}{s}"] - f.points[f"{b}{s}"]), GEOM.length(a, b),
                                abs_tol=1e-10)
        # Rockers and bogies turn about the body's lateral axis: every point stays in its side's plane.
        for name in ("A", "B", "C", "K", "D"):
            local = R.T @ (f.points[f"{name}{s}"] - f.points["G"])
            assert math.isclose(local[1], SIDE_SIGN[s] * W2, abs_tol=1e-10)
    for w, R_w in f.wheels.items():
        assert np.allclose(R_w.T @ R_w, np.eye(3), atol=1e-12)
        # The steering turns the wheel about its link's vertical axis: the axle stays perpendicular to it.
        link = f.bogies[w[1]] if w[0] in "AB" else f.rockers[w[1]]
        assert abs(float(f.axle(w) @ link[:, 2])) < 1e-12


@given(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
@settings(max_examples=40, deadline=None)
def test_differential_turns_the_rockers_by_plus_and_minus_d(phi, d):
    # Measured from the points: the angle of C -> K against its nominal angle, for each rocker,
    # and of D -> G for the body. The left rocker is at phi + d, the right at phi - d, and the
    # body pitch phi is their mean.
    f = forward_kinematics(P3, np.zeros(3), planar_rotation(phi), Joints3D(delta=d))
    nominal_ck = math.atan2(GEOM.vec("C", "K")[1], GEOM.vec("C", "K")[0])
    nominal_dg = math.atan2(GEOM.vec("D", "G")[1], GEOM.vec("D", "G")[0])

    def angle(v: np.ndarray, nominal: float) -> float:
        return math.remainder(math.atan2(v[2], v[0]) - nominal, 2 * math.pi)

    rho = {s: angle(f.points[f"K{s}"] - f.points[f"C{s}"], nominal_ck) for s in SIDES}
    body = angle(f.points["G"] - f.points["DL"], nominal_dg)
    assert math.isclose(rho["L"], phi + d, abs_tol=1e-12)
    assert math.isclose(rho["R"], phi - d, abs_tol=1e-12)
    assert math.isclose(body, (rho["L"] + rho["R"]) / 2, abs_tol=1e-12)
    assert math.isclose(differential_pitch(rho["L"], rho["R"]), phi, abs_tol=1e-12)
    assert math.isclose(differential_angle(rho["L"], rho["R"]), d, abs_tol=1e-12)
    assert np.allclose(rocker_angles(phi, d), (phi + d, phi - d))
    assert math.isclose(link_pitch(f.rockers["L"]), phi + d, abs_tol=1e-12)
    assert math.isclose(link_pitch(f.rockers["R"], planar_rotation(phi)), -d, abs_tol=1e-12)


def test_steered_wheel_heading_on_a_level_body():
    s = 0.4
    f = forward_kinematics(P3, np.zeros(3), np.eye(3), Joints3D(steer={"AL": s, "CR": -s}))
    assert np.allclose(f.heading("AL"), [math.cos(s), math.sin(s), 0.0])
    assert np.allclose(f.axle("AL"), [-math.sin(s), math.cos(s), 0.0])
    assert np.allclose(f.heading("CR"), [math.cos(s), -math.sin(s), 0.0])
    assert np.allclose(f.heading("BL"), [1.0, 0.0, 0.0])  # the middle wheels are not steered
    assert np.allclose(f.heading("AR"), [1.0, 0.0, 0.0])


def _quat(axis: list[float], angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * a / np.linalg.norm(a)])


def _qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


@given(st.floats(-3.0, 3.0), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
@settings(max_examples=40, deadline=None)
def test_rotations_agree(roll, pitch, yaw):
    # Elementary rotations: Rodrigues' quaternions, composed as z-y-x.
    q = _qmul(_qmul(_quat([0, 0, 1], yaw), _quat([0, 1, 0], pitch)), _quat([1, 0, 0], roll))
    R = rpy_matrix(roll, pitch, yaw)
    assert np.allclose(quaternion_matrix(q), R, atol=1e-12)
    assert np.allclose(rot_z(yaw) @ rot_y(pitch) @ rot_x(roll), R)
    r2, p2, y2 = matrix_rpy(R)
    assert np.allclose(rpy_matrix(r2, p2, y2), R, atol=1e-9)
