"""Settling: every wheel touches where it can; hanging wheels rest on a joint limit and are flagged."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rocker_bogie_sim.errors import PoseError
from rocker_bogie_sim.physics.params import WHEELS, load_params
from rocker_bogie_sim.physics.rover_model import build_model
from rocker_bogie_sim.physics.settle import place_wheel, settle
from rocker_bogie_sim.physics.terrain import ditch, flat, rough, slope, step

PARAMS = load_params()
R = PARAMS.wheel_radius_m
G = PARAMS.geometry


@given(st.floats(-20.0, 20.0))
@settings(max_examples=25, deadline=None)
def test_flat_ground_gives_the_nominal_pose(x):
    s = settle(PARAMS, flat(), x)
    assert math.isclose(s.pose.y_C, R)
    assert abs(s.pose.rho) < 1e-9 and abs(s.pose.beta) < 1e-9
    assert all(s.in_contact.values())


@pytest.mark.parametrize("angle_deg", [-30.0, -10.0, 5.0, 20.0, 30.0])
def test_uniform_slope_tilts_the_whole_rover(angle_deg):
    s = settle(PARAMS, slope(angle_deg, 0.0), 1.0)
    assert math.isclose(s.pose.rho, math.radians(angle_deg), abs_tol=1e-9)
    assert abs(s.pose.beta) < 1e-9
    assert math.isclose(s.pose.phi, s.pose.rho)
    for w in WHEELS:
        assert math.isclose(s.contacts[w].angle_rad, math.radians(angle_deg), abs_tol=1e-9)


TERRAINS = [step(0.05, 1.0), step(0.1, 1.0), step(-0.08, 1.0), step(-1.5, 0.5), step(0.3, 1.0), slope(30.0, 1.0),
            ditch(0.1, 0.4, 1.0), ditch(0.05, 0.15, 1.0)]


@pytest.mark.parametrize("terrain", TERRAINS, ids=lambda t: t.spec)
@given(x=st.floats(-0.5, 1.6))
@settings(max_examples=20, deadline=None)
def test_settled_wheels_touch_or_hang_at_a_limit(terrain, x):
    s = settle(PARAMS, terrain, x)
    lim = PARAMS.limits
    for w in WHEELS:
        assert s.contacts[w].gap_m > -1e-6, f"wheel {w} penetrates"
    if not all(s.in_contact.values()):
        at_stop = (math.isclose(s.pose.rho, lim.rocker_rad[0], abs_tol=1e-9)
                   or math.isclose(s.pose.rho, lim.rocker_rad[1], abs_tol=1e-9)
                   or math.isclose(s.pose.beta, lim.bogie_rad[0], abs_tol=1e-9)
                   or math.isclose(s.pose.beta, lim.bogie_rad[1], abs_tol=1e-9))
        assert at_stop, f"a wheel hangs but no joint is on its stop: {s.pose}"


def test_front_wheel_drops_into_a_deep_ditch_against_its_near_wall():
    s = settle(PARAMS, ditch(0.5, 0.5, 1.0), 1.25 - 0.648)
    assert all(s.in_contact.values())
    assert math.isclose(s.contacts["A"].angle_rad, -math.pi / 2, abs_tol=1e-9)
    assert s.points["A"][1] < 0.0  # below the rim


def test_bogie_over_a_cliff_hangs_with_the_rocker_on_its_stop():
    s = settle(PARAMS, step(-1.5, 0.2), 0.0)
    assert s.in_contact == {"A": False, "B": False, "C": True}
    assert math.isclose(s.pose.rho, PARAMS.limits.rocker_rad[0], abs_tol=1e-12)


def test_bogie_on_one_wheel_turns_onto_its_stop():
    """The middle wheel rests against the cliff face: its load turns the bogie nose-up."""
    s = settle(PARAMS, step(-1.5, 0.3), 0.0)
    assert s.in_contact == {"A": False, "B": True, "C": True}
    assert math.isclose(s.contacts["B"].angle_rad, -math.pi / 2, abs_tol=1e-9)
    assert math.isclose(s.pose.beta, PARAMS.limits.bogie_rad[1], abs_tol=1e-12)


def test_front_wheel_at_the_foot_of_a_wall_touches_it():
    x_rear = 1.0 - R - G.A[0]  # the front wheel just meets the wall
    s = settle(PARAMS, step(0.3, 1.0), x_rear)
    assert all(s.in_contact.values())
    assert math.isclose(s.points["A"][1], R, abs_tol=1e-9)  # still on the floor
    assert math.isclose(s.contacts["A"].angle_rad, math.pi / 2, abs_tol=1e-9)  # the wall carries the contact


def test_past_the_wall_every_wheel_down_beats_a_lower_hanging_pose():
    """Pushed past the foot of a tall wall, no pose has the front wheel against the wall and the
    others down (climbing the wall pulls the rear wheel back); the lowest pose with every wheel
    down has the front wheel on the wall's edge, and is preferred to a lower one with the middle
    wheel hanging."""
    s = settle(PARAMS, step(0.3, 1.0), 1.0 - R - G.A[0] + 0.01)
    assert all(s.in_contact.values())
    assert np.allclose(s.contacts["A"].point, [1.0, 0.3], atol=1e-9)


def test_step_onset_pose_touches_the_edge():
    s = settle(PARAMS, step(0.05, 1.0), 0.3)
    assert all(s.in_contact.values())
    a = s.contacts["A"].angle_rad
    assert 0.0 < a <= math.acos(1 - 0.05 / R) + 1e-9  # on the edge arc


@pytest.mark.parametrize("wheel", WHEELS)
def test_place_wheel_puts_the_wheel_where_asked(wheel):
    centre = np.array([2.0 - R * math.sin(0.4), 0.05 + R * math.cos(0.4)])
    s = place_wheel(PARAMS, step(0.05, 2.0), wheel, centre)
    assert s is not None
    assert np.allclose(s.points[wheel], centre, atol=1e-9)
    assert all(s.in_contact.values())


CASES = [(t, x) for t in [*TERRAINS, flat(), slope(-20.0, 0.5), rough(0.02, 0.3, 3, 6.0), step(-1.5, 0.2),
                             step(-1.5, 0.3), ditch(0.5, 0.5, 1.0)]
         for x in np.linspace(-0.5, 1.6, 8)] + [
    (step(0.3, 1.0), 1.0 - R - G.A[0]), (step(0.3, 1.0), 1.0 - R - G.A[0] + 0.01), (ditch(0.5, 0.5, 1.0), 1.25 - 0.648)]


def test_the_c_search_gives_the_python_pose():
    """With the model's library the first pose's search runs in C (settle.c): the same pose and contacts as
    the Python search, to its tolerance, on every terrain above, the documented special cases included."""
    libraries = {}
    for terrain, x in CASES:
        native = libraries.setdefault(terrain.spec, build_model(PARAMS, terrain).native)
        assert native is not None
        a, b = settle(PARAMS, terrain, float(x)), settle(PARAMS, terrain, float(x), native=native)
        assert a.in_contact == b.in_contact, (terrain.spec, x)
        for k in ("x_C", "y_C", "rho", "psi"):
            assert abs(getattr(a.pose, k) - getattr(b.pose, k)) < 1e-12, (terrain.spec, x, k)


def test_bad_inputs():
    with pytest.raises(PoseError, match="x_rear must be finite"):
        settle(PARAMS, flat(), float("nan"))
    with pytest.raises(PoseError, match="unknown wheel 'D'"):
        place_wheel(PARAMS, flat(), "D", np.zeros(2))
