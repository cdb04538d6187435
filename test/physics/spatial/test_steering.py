"""Corner steering (OSR convention): closed-form ICR geometry, turning on the spot, straight = planar."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rocker_bogie_sim.physics.kinematics import Pose, point_velocities
from rocker_bogie_sim.physics.spatial.kinematics3d import WHEELS3D, Joints3D, forward_kinematics, rot_z
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.steering import (
    SteeringError,
    corner_steering,
    radius_for_steer,
    wheel_positions,
    yaw_rate_for_radius,
)

P3 = load_params3d()
GEOM = P3.planar.geometry
R_W = P3.planar.wheel_radius_m
W2 = P3.half_track_m


def _fk_velocities(cmd, dt: float = 1e-7) -> tuple[dict[str, np.ndarray], object]:
    """Wheel-centre velocities from the forward kinematics of the body moving with (v, w) for dt
    (a rigid motion of the body: the middle axle's midpoint M advances by v, the body yaws by w)."""
    joints = Joints3D(steer=cmd.steer_rad)
    m_local = np.array([GEOM.B[0] - GEOM.G[0], 0.0, GEOM.B[1] - GEOM.G[1]])
    g0 = -m_local  # M at the origin
    f0 = forward_kinematics(P3, g0, np.eye(3), joints)
    Rz = rot_z(cmd.yaw_rate_rad_s * dt)
    m1 = np.array([cmd.v_m_s * dt, 0.0, 0.0])  # first order in dt: M moves along the old heading
    f1 = forward_kinematics(P3, m1 - Rz @ m_local, Rz, joints)
    return {w: (f1.points[w] - f0.points[w]) / dt for w in WHEELS3D}, f0


@given(st.floats(-1.0, 1.0), st.floats(-1.5, 1.5))
@settings(max_examples=80, deadline=None)
def test_each_wheel_rolls_without_side_slip_about_the_icr(v, w):
    if abs(v) < 1e-3 and abs(w) < 1e-3:
        return
    cmd = corner_steering(P3, v, w)
    vel, f0 = _fk_velocities(cmd)
    pos = wheel_positions(P3)
    for wheel in WHEELS3D:
        u = vel[wheel]
        # The wheel's velocity lies along its rolling direction (no side slip) ...
        heading = f0.heading(wheel)
        assert abs(u[0] * heading[1] - u[1] * heading[0]) < 1e-5
        # ... and the wheel turns at that speed (the planar convention: positive rolls forward).
        assert math.isclose(cmd.wheel_speed_rad_s[wheel] * R_W, float(u @ heading), abs_tol=1e-5)
        if abs(w) > 1e-6:
            # Perpendicular to the line to the ICR, |w| times the distance to it.
            x, y = pos[wheel]
            to_icr = np.array([-x, cmd.icr_y_m - y])
            assert abs(float(u[:2] @ to_icr)) < 1e-5 * max(1.0, float(np.linalg.norm(to_icr)))
            assert math.isclose(abs(cmd.wheel_speed_rad_s[wheel]) * R_W, abs(w) * float(np.linalg.norm(to_icr)),
                                rel_tol=1e-9, abs_tol=1e-12)


def test_turn_of_radius_r_gives_speeds_proportional_to_distance():
    v, radius = 0.16, 1.5
    w = yaw_rate_for_radius(v, radius)
    assert math.isclose(w, v / radius)
    cmd = corner_steering(P3, v, w)
    a = GEOM.A[0] - GEOM.B[0]
    c = GEOM.B[0] - GEOM.C[0]
    expect = {"BL": radius - W2, "BR": radius + W2, "AL": math.hypot(a, radius - W2), "AR": math.hypot(a, radius + W2),
              "CL": math.hypot(c, radius - W2), "CR": math.hypot(c, radius + W2)}
    for wheel, dist in expect.items():
        assert math.isclose(cmd.wheel_speed_rad_s[wheel], w * dist / R_W, rel_tol=1e-12)
    # Front wheels turn into the turn, rear wheels away from it (Ackermann on both axles).
    assert math.isclose(cmd.steer_rad["AL"], math.atan2(a, radius - W2))
    assert math.isclose(cmd.steer_rad["AR"], math.atan2(a, radius + W2))
    assert math.isclose(cmd.steer_rad["CL"], -math.atan2(c, radius - W2))
    assert math.isclose(cmd.steer_rad["CR"], -math.atan2(c, radius + W2))


def test_turning_on_the_spot():
    w = 0.5
    cmd = corner_steering(P3, 0.0, w)
    a = GEOM.A[0] - GEOM.B[0]
    c = GEOM.B[0] - GEOM.C[0]
    assert math.isclose(cmd.steer_rad["AL"], -math.atan2(a, W2))
    assert math.isclose(cmd.steer_rad["AR"], math.atan2(a, W2))
    assert math.isclose(cmd.steer_rad["CL"], math.atan2(c, W2))
    assert math.isclose(cmd.steer_rad["CR"], -math.atan2(c, W2))
    # Left wheels roll backwards, right wheels forwards, each at w times its distance to M.
    for wheel, (x, y) in wheel_positions(P3).items():
        sign = -1.0 if wheel[1] == "L" else 1.0
        assert math.isclose(cmd.wheel_speed_rad_s[wheel], sign * w * math.hypot(x, y) / R_W, rel_tol=1e-12)
    assert cmd.icr_y_m == 0.0


@pytest.mark.parametrize("v", [0.16, -0.3])
def test_straight_driving_is_the_planar_rolling(v):
    cmd = corner_steering(P3, v, 0.0)
    assert all(s == 0.0 for s in cmd.steer_rad.values())
    assert math.isinf(cmd.icr_y_m)
    # Planar: the wheel centres move at the body's speed on flat ground; rolling without slip is v / r.
    vel = point_velocities(GEOM, Pose(0.0, R_W, 0.0, 0.0, 0.0), np.array([v, 0.0, 0.0, 0.0, 0.0]))
    for wheel in WHEELS3D:
        assert math.isclose(cmd.wheel_speed_rad_s[wheel], vel[wheel[0]][0] / R_W, rel_tol=1e-12)
        assert vel[wheel[0]][1] == 0.0


def test_radius_of_a_constant_steering_angle():
    s = 0.3
    radius = radius_for_steer(P3, s)
    assert math.isclose(radius, (GEOM.A[0] - GEOM.B[0]) / math.tan(s))
    cmd = corner_steering(P3, 0.2, yaw_rate_for_radius(0.2, radius))
    # A virtual front wheel on the centre line would be at s; the real ones bracket it.
    assert cmd.steer_rad["AR"] < s < cmd.steer_rad["AL"]


def test_out_of_range_steering_names_the_field():
    narrow = dataclasses.replace(P3, steering=dataclasses.replace(P3.steering, angle_limit_rad=0.5))
    with pytest.raises(SteeringError, match=r"at the front_left wheel, beyond steering\.angle_limit_rad = 0\.5"):
        corner_steering(narrow, 0.0, 1.0)
    with pytest.raises(SteeringError, match="steering yaw_rate_rad_s must be a finite number"):
        corner_steering(P3, 0.1, float("nan"))
    with pytest.raises(SteeringError, match="steering angle 2 rad is out of range"):
        radius_for_steer(P3, 2.0)
    with pytest.raises(SteeringError, match="radius_m must not be 0"):
        yaw_rate_for_radius(0.1, 0.0)
