"""The controller's logic without DDS: rejected inputs, held outputs, the bounded integrator step."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from rocker_bogie_sim.control.laws import SpeedLaw
from rocker_bogie_sim.control.node_logic import LawController
from rocker_bogie_sim.control.wheel import MAX_DT_PERIODS, WheelPI, twist_problem, wheel_speeds
from rocker_bogie_sim.physics.params import load_params

from ..conftest import REPO

JOINTS = ("wheel_front", "wheel_middle", "wheel_rear")
NAMES = ["rocker", "bogie", *JOINTS]
PERIOD_S = 0.01
KFF = 0.02341 * 246.0
NAN, INF = math.nan, math.inf


def controller(kp: float = 2.0, ki: float = 20.0) -> LawController:
    """The controller node's logic in its default mode, ``speed``."""
    law = SpeedLaw(load_params(), voltage_limit_v=12.0, kp=kp, ki=ki)
    return LawController(law, PERIOD_S, cmd_timeout_s=0.5, joint_states_timeout_s=0.5, imu_timeout_s=0.5)


def measure(c: LawController, speeds: list[float], t_s: float) -> str | None:
    return c.joints(NAMES, [0.0, 0.0, NAN, NAN, NAN], [0.0, 0.0, *speeds], t_s)


def test_the_module_loads_no_rclpy():
    code = ("import sys, rocker_bogie_sim.control.wheel; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rocker_bogie_msgs')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr


@pytest.mark.parametrize(("speeds", "why"), [
    ([NAN, 0.0, 0.0], "velocity of 'wheel_front' = nan is not finite"),
    ([NAN, NAN, NAN], "velocity of 'wheel_front' = nan is not finite"),
    ([0.0, -INF, 0.0], "velocity of 'wheel_middle' = -inf is not finite"),
    ([0.0, 0.0, INF], "velocity of 'wheel_rear' = inf is not finite"),
])
def test_a_non_finite_measurement_holds_every_wheel_at_zero_volts(speeds, why):
    # The example: no cmd_vel, a NaN wheel speed gave [12.0, 0.0, 0.0].
    c = controller()
    assert measure(c, [0.0, 0.0, 0.0], 0.0) is None
    assert c.tick(0.0) == [0.0, 0.0, 0.0]
    assert measure(c, speeds, 0.005) == why
    for k in range(1, 50):
        assert c.tick(k * PERIOD_S) == [0.0, 0.0, 0.0]
    assert c.measurements_rejected == 1
    assert c.held_ticks == 49
    assert c.holding() == "the last joint_states was rejected"


def test_a_rejected_measurement_overrides_a_running_command_until_a_valid_one():
    c = controller()
    assert c.command((0.16, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0) is None
    measure(c, [0.0, 0.0, 0.0], 0.0)
    assert all(v > 0.0 for v in c.tick(0.0) or [])
    integral = [loop.integral for loop in c.law.loops]
    measure(c, [NAN, 0.0, 0.0], 0.001)
    assert c.tick(0.01) == [0.0, 0.0, 0.0]
    assert [loop.integral for loop in c.law.loops] == integral  # frozen while held
    measure(c, [0.0, 0.0, 0.0], 0.015)
    volts = c.tick(0.02)
    assert volts is not None and all(v > 0.0 for v in volts)


def test_nothing_is_published_before_a_valid_measurement():
    c = controller()
    measure(c, [NAN, NAN, NAN], 0.0)
    assert c.tick(0.0) is None
    assert c.holding() is None


def test_a_stale_measurement_holds_zero_volts():
    # The plant stopped publishing while cmd_vel goes on: 0 V after measurement_timeout_s.
    c = controller()
    measure(c, [1.6, 1.6, 1.6], 0.0)
    for k in range(1, 51):
        c.command((0.16, 0.0, 0.0), (0.0, 0.0, 0.0), k * PERIOD_S - 0.001)
        assert c.tick(k * PERIOD_S) != [0.0, 0.0, 0.0]
    c.tick(0.505)
    assert c.tick(0.51) == [0.0, 0.0, 0.0]
    assert c.holding() == "no valid joint_states for 0.51 s"


@pytest.mark.parametrize(("linear", "angular", "why"), [
    ((NAN, 0.0, 0.0), (0.0, 0.0, 0.0), "linear.x = nan is not finite"),
    ((0.1, INF, 0.0), (0.0, 0.0, 0.0), "linear.y = inf is not finite"),
    ((0.1, 0.0, 0.0), (0.0, 0.0, NAN), "angular.z = nan is not finite"),
    ((0.1, 0.0, 0.0), (0.0, 0.0, 0.5), "angular.z = 0.5: the planar rover drives straight only"),
])
def test_a_rejected_cmd_vel_keeps_the_last_valid_target(linear, angular, why):
    c = controller()
    assert twist_problem(linear, angular) == why
    c.command((0.1, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    assert c.command(linear, angular, 0.1) == why
    assert c.target_m_s == 0.1
    assert c.cmd_rejected == 1


def test_joint_states_without_the_wheel_joints_are_rejected():
    assert wheel_speeds(["rocker"], [0.0], JOINTS) == (None, "no joint 'wheel_front' in name")
    assert wheel_speeds(list(JOINTS), [1.0, 2.0], JOINTS) == \
        (None, "no velocity for 'wheel_rear' (2 velocities for 3 names)")
    assert wheel_speeds(list(JOINTS), [1.0, 2.0, 3.0], JOINTS) == ([1.0, 2.0, 3.0], None)
    # Unknown rocker and bogie rates (nan, from a hardware backend) are not the wheels'.
    assert wheel_speeds(NAMES, [NAN, NAN, 1.0, 2.0, 3.0], JOINTS) == ([1.0, 2.0, 3.0], None)


def test_a_pause_integrates_at_most_max_dt_periods():
    # After SIGSTOP/SIGCONT the first command was -3.19 V while cmd_vel asked +0.16 m/s: the
    # pause timed the command out under the controller. Its clock advances at most
    # MAX_DT_PERIODS periods per event, for the integrators and the timeouts alike.
    kp, ki = 0.0, 20.0
    c = controller(kp=kp, ki=ki)
    c.command((0.16, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    measure(c, [1.0, 1.0, 1.0], 0.0)
    c.tick(0.0)
    before = c.law.loops[0].integral
    volts = c.tick(100.0)  # 100 s later
    error = 0.16 / 0.1 - 1.0
    assert c.law.loops[0].integral - before == pytest.approx(error * MAX_DT_PERIODS * PERIOD_S)
    assert volts is not None and volts[0] == pytest.approx(KFF * 1.6 + ki * c.law.loops[0].integral)
    assert c.holding() is None  # neither the command nor the measurement timed out over the pause
    # A tick on time integrates the time since the previous one.
    before = c.law.loops[0].integral
    c.tick(100.0 + 0.5 * PERIOD_S)
    assert c.law.loops[0].integral - before == pytest.approx(error * 0.5 * PERIOD_S)
    before = c.law.loops[0].integral
    c.tick(99.0)  # a clock that went back integrates nothing
    assert c.law.loops[0].integral == before


def test_a_stopped_process_resumes_where_it_stopped():
    # The SIGSTOP example: the first tick after the pause has the same sign as the command.
    c = controller()
    c.command((0.16, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    measure(c, [1.59, 1.59, 1.59], 0.0)
    first = c.tick(0.01)
    assert first is not None and all(v > 0.0 for v in first)
    after = c.tick(3.0)
    assert after is not None and all(v > 0.0 for v in after)
    # Without new input the controller's own timeouts run out as usual.
    for k in range(1, 200):
        c.tick(3.0 + k * PERIOD_S)
    assert c.holding() == "no valid joint_states for 2.05 s"


def test_the_pi_loop_saturates_without_winding_up():
    loop = WheelPI(2.0, 20.0, KFF, 12.0)
    for _ in range(1000):
        assert loop.update(10.0, 0.0, 0.01) == 12.0
    assert loop.integral == 0.0
