"""The controller node's logic for the laws that need the imu and the suspension angles (no DDS)."""

from __future__ import annotations

import math

import pytest

from rocker_bogie_sim.control.laws import make_law
from rocker_bogie_sim.control.node_logic import LawController
from rocker_bogie_sim.physics.params import load_params

P = load_params()
NAMES = ["rocker", "bogie", "wheel_front", "wheel_middle", "wheel_rear"]
NAN = math.nan


def traction() -> LawController:
    return LawController(make_law("traction", P), 0.01, cmd_timeout_s=0.5, joint_states_timeout_s=0.5,
                         imu_timeout_s=0.3)


def joints(c: LawController, t: float, rocker: float = 0.0, wheel: float = 1.6) -> str | None:
    return c.joints(NAMES, [rocker, 0.0, NAN, NAN, NAN], [0.0, 0.0, wheel, wheel, wheel], t)


def test_nothing_until_the_imu_then_the_law_runs():
    c = traction()
    c.command((0.16, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    assert joints(c, 0.0) is None
    assert c.tick(0.01) is None and c.waiting() == "waiting for imu"
    assert c.imu(0.0, 0.0, 0.0, 9.81, 0.015) is None
    volts = c.tick(0.02)
    assert volts is not None and all(v > 0.0 for v in volts)


def test_a_stale_imu_holds_zero_volts_and_a_fresh_one_resumes():
    c = traction()
    c.command((0.16, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    joints(c, 0.0)
    c.imu(0.0, 0.0, 0.0, 9.81, 0.0)
    assert c.tick(0.01) != [0.0, 0.0, 0.0]
    for k in range(2, 40):  # joint_states keep coming, the imu stopped at 0
        joints(c, 0.01 * k - 0.005)
        c.command((0.16, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01 * k - 0.004)
        c.tick(0.01 * k)
    assert c.tick(0.4) == [0.0, 0.0, 0.0]
    assert c.holding() is not None and c.holding().startswith("no valid imu for")
    c.imu(0.0, 0.0, 0.0, 9.81, 0.405)
    assert c.tick(0.41) != [0.0, 0.0, 0.0] and c.holding() is None


def test_nan_readings_are_rejected_and_counted():
    c = traction()
    joints(c, 0.0)
    c.imu(0.0, 0.0, 0.0, 9.81, 0.0)
    assert c.imu(0.0, NAN, 0.0, 9.81, 0.01) == "imu 'pitch rate' = nan is not finite"
    assert joints(c, 0.01, rocker=NAN) == "joint 'rocker position' = nan is not finite"
    assert c.motors([1.0, math.inf, 0.0], 0.01) == "current 'middle' = inf is not finite"
    assert (c.imu_rejected, c.joints_rejected, c.motors_rejected) == (1, 1, 1)
    assert c.tick(0.02) == [0.0, 0.0, 0.0]
    assert c.holding() == "the last joint_states was rejected"


def test_the_suspension_joints_are_needed_by_the_estimating_laws_only():
    c = traction()
    assert c.joints(["wheel_front", "wheel_middle", "wheel_rear"], [0.0] * 3, [1.0] * 3, 0.0) == \
        "no joint 'rocker' in name (mode 'traction' needs the rocker and bogie)"
    s = LawController(make_law("speed", P), 0.01, 0.5, 0.5, 0.5)
    assert s.joints(["wheel_front", "wheel_middle", "wheel_rear"], [NAN] * 3, [1.0] * 3, 0.0) is None
    assert s.waiting() is None  # no imu needed


def test_a_law_set_at_run_time_needs_its_own_inputs():
    """open needs no imu; switched to traction, the controller waits for one; back to open, it runs."""
    c = LawController(make_law("open", P), 0.01, 0.5, 0.5, 0.5)
    c.command((0.16, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    assert joints(c, 0.0) is None
    volts = c.tick(0.01)
    assert volts is not None and all(math.isclose(v, 9.5) for v in volts)
    c.set_law(make_law("traction", P))
    assert c.law.name == "traction" and c.needs_imu
    assert c.tick(0.03) is None and c.waiting() == "waiting for imu"
    c.set_law(make_law("open", P))
    volts = c.tick(0.04)
    assert volts is not None and all(math.isclose(v, 9.5) for v in volts)


G = P.gravity_m_s2


def climb(**options: float) -> LawController:
    return LawController(make_law("climb", P, **options), 0.01, cmd_timeout_s=0.5, joint_states_timeout_s=0.5,
                         imu_timeout_s=0.3)


def test_stamped_readings_give_the_law_their_own_time_and_each_imu_interval_once():
    """A constant 0.5 m/s^2 on flat ground, read at uneven stamps, ticks out of step with the readings:
    the IMU velocity is a T (each reading over its own interval), the law's time the stamps' span."""
    a = 0.5
    c = climb(progress_gain_per_s=0.0)
    c.command((0.16, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    stamps = [100.0]
    for gap in [0.01, 0.03, 0.005, 0.015, 0.01, 0.04, 0.01, 0.01, 0.02, 0.01] * 5:
        stamps.append(stamps[-1] + gap)
    wall, ticks = 0.0, 0
    for k, s in enumerate(stamps):
        wall += 0.004
        c.joints(NAMES, [0.0] * 5, [0.0, 0.0, 1.0, 1.0, 1.0], wall, stamp_s=s)
        assert c.imu(0.0, 0.0, a, G, wall, stamp_s=s) is None
        for _ in range(k % 3):  # 0, 1 or 2 ticks per reading
            wall += 0.003
            assert c.tick(wall) is not None
            ticks += 1
    assert c.imu_velocity is not None
    span = stamps[-1] - stamps[0]
    assert c.imu_velocity[0] == pytest.approx(a * span, rel=1e-12)
    assert c.imu_velocity[1] == pytest.approx(0.0, abs=1e-12)
    # The law's time runs from the first tick's stamp (stamps[1]); no drift from the pull to odometry.
    assert c.law_t_s - 0.01 == pytest.approx(stamps[-1] - stamps[1], rel=1e-9)  # the first tick counts a period
    assert c.law.progress_m_s == pytest.approx(a * (stamps[-1] - stamps[1]), rel=1e-9)
    assert ticks > len(stamps) * 0.9


def test_an_interval_past_the_imu_timeout_or_a_stamp_that_went_back_adds_nothing():
    c = climb()
    c.imu(0.0, 0.0, 1.0, G, 0.0, stamp_s=10.0)
    c.imu(0.0, 0.0, 1.0, G, 0.01, stamp_s=10.01)
    assert c.imu_velocity == pytest.approx((0.01, 0.0))
    c.imu(0.0, 0.0, 1.0, G, 0.02, stamp_s=5.0)  # the plant was reset
    c.imu(0.0, 0.0, 1.0, G, 0.5, stamp_s=5.4)  # 0.4 s > imu_timeout_s: the stream had stopped
    assert c.imu_velocity == pytest.approx((0.01, 0.0))
    c.imu(0.0, 0.0, 1.0, G, 0.51, stamp_s=5.41)
    assert c.imu_velocity == pytest.approx((0.02, 0.0))
    c.imu(0.0, 0.0, 1.0, G, 0.52)  # unstamped: the reading is taken, nothing integrated
    assert c.imu_velocity == pytest.approx((0.02, 0.0)) and c.imu_reading == (0.0, 0.0, 1.0, G)


def test_climb_sees_a_stall_whose_impact_came_in_one_late_reading():
    """What failed over DDS: the rover at 0.15 m/s stops against a face within one reading whose
    interval is 34 ms (the plant ran late), while the controller ticks every 10 ms. Integrated over
    the tick (10 ms) that reading left 0.1 m/s of progress, and the stall was never seen; over its
    own interval the progress is 0, and climb backs off after its stall window (1 s)."""
    v0 = 0.15
    c = climb()
    wheel = v0 / P.wheel_radius_m
    stamp, wall = 50.0, 0.0

    def period(dt_stamp: float, accel: float, wheel_rad_s: float) -> None:
        nonlocal stamp, wall
        stamp += dt_stamp
        wall += 0.01
        c.command((0.16, 0.0, 0.0), (0.0, 0.0, 0.0), wall)
        c.joints(NAMES, [0.0] * 5, [0.0, 0.0, wheel_rad_s, wheel_rad_s, wheel_rad_s], wall, stamp_s=stamp)
        c.imu(0.0, 0.0, accel, G, wall, stamp_s=stamp)
        c.tick(wall + 0.002)

    period(0.01, 0.0, wheel)
    c.law.v_world[:] = (v0, 0.0)  # cruising: the progress has converged on the speed
    for _ in range(100):
        period(0.01, 0.0, wheel)
    assert c.law.progress_m_s == pytest.approx(v0, abs=1e-3) and c.law.mode == "drive"
    period(0.034, -v0 / 0.034, 0.2)  # the impact, in one late reading
    assert c.law.progress_m_s == pytest.approx(0.0, abs=2e-3)
    modes = []
    for _ in range(110):  # stopped against the face, the wheels turning slowly
        period(0.01, 0.0, 0.2)
        modes.append(c.law.mode)
    assert modes[90] == "drive" and modes[-1] == "backoff"
