"""The contact-angle estimator against the plant's true angles, in closed loop with the plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rocker_bogie_sim.control.estimate import ContactAngleEstimator, WheelSpeedEstimator, chord_angles, world_points
from rocker_bogie_sim.control.laws import make_law
from rocker_bogie_sim.control.offline import estimator_error_deg, run_closed_loop
from rocker_bogie_sim.physics.params import load_params
from rocker_bogie_sim.physics.terrain import parse_terrain

from .test_laws import steady

P = load_params()


def test_chord_of_a_level_rover_is_level_and_of_a_pitched_one_its_pitch() -> None:
    assert chord_angles(world_points(P, 0.0, 0.0)) == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert chord_angles(world_points(P, 0.3, 0.0)) == pytest.approx([0.3, 0.3, 0.3], abs=1e-12)


def test_rigid_translation_along_a_slope_is_the_slope() -> None:
    for est in (ContactAngleEstimator(P), WheelSpeedEstimator(P)):
        for k in range(20):
            m = steady(math.radians(12.0))
            angles = est.update(type(m)(**{**m.__dict__, "t_s": 0.01 * k}))
        assert np.degrees(angles) == pytest.approx([12.0] * 3, abs=1e-9)


def test_estimate_within_one_degree_in_steady_state_after_driving_onto_a_slope() -> None:
    """Flat ground, then a 15-degree slope: once every wheel is on the slope (and before), the
    estimate is within 1 degree of the plant's contact angles."""
    terrain = parse_terrain("slope:angle=15,start=0.75")
    res = run_closed_loop(P, terrain, make_law("speed", P), 6.0, 0.25)
    assert not res.error
    t = res.traj["t"]
    on_slope = res.traj["x_C"] > 0.75 + 0.1
    assert on_slope.any(), "the rear wheel never reached the slope"
    late = on_slope & (t > t[np.argmax(on_slope)] + 0.5)
    err = np.degrees(np.abs(res.estimate_rad - res.truth_rad))
    assert late.sum() > 20
    assert err[:, late].max() < 1.0
    assert np.degrees(res.truth_rad[:, late]) == pytest.approx(15.0, abs=0.5)  # it is the slope
    flat = res.traj["x_A"] < 0.72  # the front wheel touches the slope at x_A = 0.75 - r tan(7.5 deg) = 0.737
    assert err[:, flat & (t > 0.25)].max() < 1.0
    report = estimator_error_deg(res)
    assert set(report) == {"front", "middle", "rear"}
    assert all(r["max_deg"] >= r["rms_deg"] >= 0.0 for r in report.values())


def test_a_climb_map_cell_of_open_stalls_where_climb_crosses():
    """0.12 m step at mu 0.6: open (9.5 V) stalls with its rear wheel at the face; climb backs off and
    crosses (the benchmark's map has the whole picture)."""
    from rocker_bogie_sim.control.climbmap import run_law_cell

    open_cell = run_law_cell(P, "step", 0.12, 0.6, "open", 0.16, 24.0)
    climb_cell = run_law_cell(P, "step", 0.12, 0.6, "climb", 0.16, 24.0)
    assert open_cell.outcome == "stalled" and open_cell.wheel == "rear"
    assert climb_cell.outcome == "crossed"


def test_a_recoil_is_not_ground_a_face_is_at_most_vertical_and_a_spinning_wheel_does_not_pull() -> None:
    """The closed-loop rules: the centres moving back while the wheels roll forward (a recoil off a
    face) keep the estimate; a centre going up and slightly back is at a face (90 degrees, not
    more); a front wheel spinning with the rover stopped does not pull the velocity."""
    est = ContactAngleEstimator(P)
    m = steady()
    est.update(m)
    est.velocity_m_s = np.array([-0.1, 0.05])
    a = est.update(type(m)(**{**m.__dict__, "t_s": 0.01}))
    assert np.degrees(a) == pytest.approx([0.0] * 3, abs=1e-9)
    est.velocity_m_s = np.array([-0.01, 0.2])
    a = est.update(type(m)(**{**m.__dict__, "t_s": 0.02}))
    assert np.degrees(a) == pytest.approx([90.0] * 3, abs=1e-9)
    still = ContactAngleEstimator(P)
    spin = type(m)(**{**m.__dict__, "wheel_rel_rad_s": (3.0, 0.0, 0.0)})
    for k in range(200):
        still.update(type(m)(**{**spin.__dict__, "t_s": 0.01 * k}))
    assert np.hypot(*still.velocity_m_s) == 0.0
    rolling = ContactAngleEstimator(P)
    for k in range(200):
        rolling.update(type(m)(**{**m.__dict__, "t_s": 0.01 * k}))
    assert np.hypot(*rolling.velocity_m_s) > 0.01  # alike: the odometry pulls (0.05 /s towards 0.16 m/s)
