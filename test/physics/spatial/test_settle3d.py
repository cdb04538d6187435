"""Settling on 2.5D terrain: the planar settle per side (terrain uniform in y), a lateral slope, the differential."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from rocker_bogie_sim.errors import PoseError
from rocker_bogie_sim.physics.settle import settle
from rocker_bogie_sim.physics.spatial.kinematics3d import WHEELS3D, link_pitch, planar_rotation
from rocker_bogie_sim.physics.spatial.params3d import SIDES, load_params3d
from rocker_bogie_sim.physics.spatial.settle3d import rim_contact, settle3d
from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d
from rocker_bogie_sim.physics.terrain import parse_terrain

P3 = load_params3d()
R_W = P3.planar.wheel_radius_m
W2 = P3.half_track_m


@pytest.mark.parametrize(("spec", "x_rear"), [("flat", 0.3), ("slope:angle=20,start=0.3", 0.0),
                                              ("slope:angle=-15,start=0.2", 0.0), ("slope:angle=30,start=0", 0.5),
                                              # a front wheel on the step's edge, a middle wheel on the ditch's
                                              ("step:height=0.1,start=0.5", 0.0),
                                              ("ditch:depth=0.1,start=0.4,width=0.3", 0.0)])
def test_terrain_uniform_in_y_gives_the_planar_settle_per_side(spec, x_rear):
    s = settle3d(P3, parse_terrain25d(spec), x_rear)
    planar = settle(P3.side_params(), parse_terrain(spec), x_rear)
    assert s.method == "all wheels" and all(s.in_contact.values())
    roll, pitch, yaw = s.rpy
    assert abs(roll) < 1e-9 and abs(yaw) < 1e-12 and abs(s.joints.delta) < 1e-9
    assert math.isclose(-pitch, planar.pose.rho, abs_tol=1e-9)  # the planar phi = rho, nose up
    for side in SIDES:
        assert math.isclose(s.joints.beta(side), planar.pose.beta, abs_tol=1e-9)
        for name in ("A", "B", "C", "K", "D"):
            p = s.frames.points[f"{name}{side}"]
            assert np.allclose(p[[0, 2]], planar.points[name], atol=1e-9)
            assert math.isclose(p[1], W2 if side == "L" else -W2, abs_tol=1e-9)


def _plane(tmp_path: Path, gx: float, gy: float) -> str:
    """A heightmap of the plane z = gx x + gy y (bilinear: exact), 10 m x 10 m about the origin."""
    res = 0.1
    n = 101
    i = np.arange(n) * res - 5.0
    grid = gx * i[None, :] + gy * i[:, None]
    np.save(tmp_path / "plane.npy", grid)
    return f"heightmap:{tmp_path / 'plane.npy'},resolution={res},origin_x=-5,origin_y=-5"


@pytest.mark.parametrize("gamma_deg", [10.0, 25.0])
def test_lateral_slope_rolls_the_rover_by_its_angle(tmp_path: Path, gamma_deg):
    # Terrain tilted about X: z = y tan(gamma). The rover rests on it rigidly: roll = gamma, no pitch,
    # no differential or bogie angle, every wheel centre r along the normal from the plane:
    # z_c = y_c tan(gamma) + r / cos(gamma).
    g = math.radians(gamma_deg)
    s = settle3d(P3, parse_terrain25d(_plane(tmp_path, 0.0, math.tan(g))), -0.3, 0.0)
    roll, pitch, _ = s.rpy
    assert math.isclose(roll, g, abs_tol=1e-8) and abs(pitch) < 1e-8
    assert abs(s.joints.delta) < 1e-8 and abs(s.joints.beta_L) < 1e-8 and abs(s.joints.beta_R) < 1e-8
    for w in WHEELS3D:
        c = s.frames.points[w]
        assert math.isclose(c[2], c[1] * math.tan(g) + R_W / math.cos(g), abs_tol=1e-8)
        # The contact is the rim point r below the centre along the normal.
        n = s.contacts[w].normal
        assert np.allclose(s.contacts[w].point, c - R_W * n, atol=1e-6)
    assert all(s.in_contact.values())


def test_sideways_on_a_slope_is_the_lateral_slope(tmp_path: Path):
    # The same plane met with the rover turned by 90 degrees: rising along world X, i.e. towards
    # the rover's right: the rover rolls left side down.
    g = math.radians(15.0)
    s = settle3d(P3, parse_terrain25d(_plane(tmp_path, math.tan(g), 0.0)), 0.0, -0.3, yaw_rad=math.pi / 2)
    roll, pitch, yaw = s.rpy
    assert math.isclose(roll, -g, abs_tol=1e-8) and abs(pitch) < 1e-8 and math.isclose(yaw, math.pi / 2)


def _rock(y: float) -> str:
    return f"flat+rock:x=0.70,y={y},height=0.06,radius=0.25"


def test_rock_under_the_front_left_wheel_works_the_differential():
    left = settle3d(P3, parse_terrain25d(_rock(W2)), 0.0)
    right = settle3d(P3, parse_terrain25d(_rock(-W2)), 0.0)
    assert left.method == "all wheels" and all(left.in_contact.values()) and all(right.in_contact.values())
    # The left rocker turns by +d against the body, the right one by -d; the body pitch (planar phi,
    # nose up) is the mean of the two rocker angles, measured from the links' own axes.
    roll, pitch, _ = left.rpy
    level = planar_rotation(0.0)
    rho_l = link_pitch(left.frames.rockers["L"], level)
    rho_r = link_pitch(left.frames.rockers["R"], level)
    d = left.joints.delta
    assert d > 0.01  # the left rocker lifts its bogie onto the rock
    assert math.isclose(link_pitch(left.frames.rockers["L"], left.R_body), d, abs_tol=1e-9)
    assert math.isclose(link_pitch(left.frames.rockers["R"], left.R_body), -d, abs_tol=1e-9)
    assert math.isclose(-pitch, (rho_l + rho_r) / 2, abs_tol=1e-3 * abs(d))  # small roll: nearly exact
    assert roll > 0.0  # the left side is up
    assert left.frames.points["AL"][2] > left.frames.points["AR"][2] + 0.03
    # Mirror symmetry: the rock under the front-right wheel mirrors every angle.
    r_roll, r_pitch, _ = right.rpy
    assert math.isclose(right.joints.delta, -d, abs_tol=1e-9)
    assert math.isclose(r_roll, -roll, abs_tol=1e-9) and math.isclose(r_pitch, pitch, abs_tol=1e-9)
    assert math.isclose(right.joints.beta_R, left.joints.beta_L, abs_tol=1e-9)
    assert math.isclose(right.joints.beta_L, left.joints.beta_R, abs_tol=1e-9)


def test_a_bogie_on_its_stop_leaves_a_wheel_hanging():
    # Bogie travel of +-0.05 rad: the rock needs about 0.17 rad, so the left bogie rests on its stop
    # and one of its wheels hangs; no rim is below the ground.
    lim = dataclasses.replace(P3.planar.limits, bogie_rad=(-0.05, 0.05))
    narrow = dataclasses.replace(P3, planar=dataclasses.replace(P3.planar, limits=lim))
    s = settle3d(narrow, parse_terrain25d(_rock(W2)), 0.0)
    assert s.method == "limits"
    assert math.isclose(abs(s.joints.beta_L), 0.05, abs_tol=1e-7)
    assert min(c.clearance_m for c in s.contacts.values()) > -1e-7
    assert not all(s.in_contact.values())


def test_rim_clearance_of_a_tilted_wheel_on_flat_ground():
    # A disc tilted by t about its rolling direction: its lowest rim point is r cos(t) below the centre.
    t = 0.4
    R = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(t), -math.sin(t)], [0.0, math.sin(t), math.cos(t)]])
    c = rim_contact(parse_terrain25d("flat"), np.array([0.0, 0.0, 0.5]), R, R_W)
    assert math.isclose(c.clearance_m, 0.5 - R_W * math.cos(t), abs_tol=1e-12)


def test_bad_start_is_named():
    with pytest.raises(PoseError, match="settle: x_rear must be finite"):
        settle3d(P3, parse_terrain25d("flat"), math.nan)
