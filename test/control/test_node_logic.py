"""The controller node's logic for the laws that need the imu and the suspension angles (no DDS)."""

from __future__ import annotations

import math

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
