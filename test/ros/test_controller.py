"""The controller holds the commanded speed on the running plant (real processes, real DDS)."""

from __future__ import annotations

import math
import signal
import subprocess
import time
from collections.abc import Callable
from typing import Any

import pytest

from rocker_bogie_sim.ros.spin import interrupt

from ..conftest import VENV
from .test_plant_node import Harness, set_parameter, start_plant

CONTROLLER = VENV / "lib" / "rocker_bogie_sim" / "controller"
pytestmark = [pytest.mark.dds, pytest.mark.skipif(not CONTROLLER.exists(), reason="run `make setup` first")]


def throttled(action: Callable[[], Any], period_s: float = 0.05) -> Callable[[], None]:
    """``action`` at most once every ``period_s`` (s, monotonic): for a spin loop's ``every`` (a cmd_vel
    publisher at 20 Hz)."""
    last = [0.0]

    def run() -> None:
        if time.monotonic() - last[0] > period_s:
            action()
            last[0] = time.monotonic()

    return run


def test_controller_holds_the_thesis_speed_within_5_percent():
    plant = start_plant("real_time_factor:=2.0")
    ctrl = subprocess.Popen([str(CONTROLLER)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    h = Harness()
    try:
        from geometry_msgs.msg import Twist
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        # A best-effort publisher (as some teleop and navigation nodes use) matches the cmd_vel subscription.
        pub = h.node.create_publisher(Twist, "cmd_vel",
                                      QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        cmd = Twist()
        cmd.linear.x = 0.16
        drive = throttled(lambda: pub.publish(cmd))

        assert h.spin_until(lambda: len(h.odom) > 0, 30.0)
        t_end = time.monotonic() + 4.0
        h.spin_until(lambda: time.monotonic() > t_end, 10.0, every=drive)
        n = len(h.odom)
        t_end = time.monotonic() + 1.0
        h.spin_until(lambda: time.monotonic() > t_end, 5.0, every=drive)
        speeds = [o.twist.twist.linear.x for o in h.odom[n:]]
        assert len(speeds) > 20
        assert all(abs(v - 0.16) < 0.05 * 0.16 for v in speeds), (min(speeds), max(speeds))
        bad = Twist()
        bad.linear.x = 0.16
        bad.angular.z = 0.5
        pub.publish(bad)
        h.spin_until(lambda: False, 0.5, every=drive)
    finally:
        h.close()
        ctrl.terminate()
        out, _ = ctrl.communicate(timeout=15)
        plant.terminate()
        plant.wait(timeout=15)
    assert "rejected cmd_vel (1 so far): angular.z = 0.5" in out, out


class ControllerHarness:
    """The controller alone: this test plays the plant (joint_states) and the driver (cmd_vel)."""

    def __init__(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Twist
        from rocker_bogie_msgs.msg import WheelVoltages
        from sensor_msgs.msg import JointState

        self.h = Harness()
        self.Twist, self.JointState = Twist, JointState
        node = self.h.node
        self.volts: list[list[float]] = []
        self.diag: list[Any] = []
        node.create_subscription(WheelVoltages, "wheel_voltages", lambda m: self.volts.append(list(m.volts)), 100)
        node.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: self.diag.extend(s for s in m.status if s.name == "controller"), 10)
        self.pub_js = node.create_publisher(JointState, "joint_states", 10)
        self.pub_cmd = node.create_publisher(Twist, "cmd_vel", 10)
        self.wheel_speed = [0.0, 0.0, 0.0]
        self.forward = None  # m/s on cmd_vel, or None: no cmd_vel
        self._last = 0.0

    def feed(self) -> None:
        """Every 20 ms: joint_states with ``wheel_speed`` (and cmd_vel when ``forward`` is set)."""
        if time.monotonic() - self._last < 0.02:
            return
        self._last = time.monotonic()
        js = self.JointState(name=["rocker", "bogie", "wheel_front", "wheel_middle", "wheel_rear"],
                             position=[0.0] * 5, velocity=[0.0, 0.0, *self.wheel_speed])
        self.pub_js.publish(js)
        if self.forward is not None:
            cmd = self.Twist()
            cmd.linear.x = self.forward
            self.pub_cmd.publish(cmd)

    def spin_until(self, cond: Any, timeout_s: float) -> bool:
        return self.h.spin_until(cond, timeout_s, every=self.feed)

    def diag_value(self, key: str) -> int:
        if not self.diag:
            return 0
        return int(next(kv.value for kv in self.diag[-1].values if kv.key == key))


def start_controller(*params: str) -> subprocess.Popen[str]:
    args = [str(CONTROLLER)] + (["--ros-args"] + [a for p in params for a in ("-p", p)] if params else [])
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_a_nan_wheel_speed_never_reaches_the_output():
    # The example: no cmd_vel, joint_states with a NaN wheel speed gave [12.0, 0.0, 0.0]
    # (all NaN: 12 V on every wheel).
    from diagnostic_msgs.msg import DiagnosticStatus

    ctrl = start_controller("rate_hz:=100")  # an integer for a floating-point parameter
    c = ControllerHarness()
    out = ""
    try:
        assert c.spin_until(lambda: len(c.volts) > 5, 30.0), "the controller published nothing"
        for bad in ([math.nan, 0.0, 0.0], [math.nan] * 3, [0.0, math.inf, 0.0]):
            c.wheel_speed = bad
            seen = c.diag_value("joint_states_rejected")
            assert c.spin_until(lambda s=seen: c.diag_value("joint_states_rejected") > s, 10.0)
        assert c.diag[-1].level == DiagnosticStatus.WARN
        assert "wheels at 0 V" in c.diag[-1].message
        n_zero = len(c.volts)
        assert all(v == [0.0, 0.0, 0.0] for v in c.volts), [v for v in c.volts if v != [0.0, 0.0, 0.0]][:3]
        # While driving: the last outputs received while only NaN joint_states are sent are all 0 V.
        c.forward, c.wheel_speed = 0.16, [1.0, 1.0, 1.0]
        assert c.spin_until(lambda: len(c.volts) > n_zero and c.volts[-1][0] > 1.0, 10.0)
        c.wheel_speed = [math.nan] * 3
        seen = c.diag_value("joint_states_rejected")
        assert c.spin_until(lambda: c.diag_value("joint_states_rejected") > seen
                            and c.diag[-1].level == DiagnosticStatus.WARN, 10.0)
        n = len(c.volts) + 5  # a few that may have been in flight when the first NaN arrived
        assert c.spin_until(lambda: len(c.volts) >= n + 20, 10.0)
        assert c.volts[n:] == [[0.0, 0.0, 0.0]] * (len(c.volts) - n)
        assert all(math.isfinite(v) for volts in c.volts for v in volts)
        # A gain or limit that is not finite is refused at run time too.
        for name in ("kp", "voltage_limit"):
            result = set_parameter(c.h, name, math.nan, node="controller")
            assert not result.successful and result.reason == f"parameter '{name}' = nan must be a finite number >= 0"
        assert set_parameter(c.h, "voltage_limit", 1, node="controller").successful  # an integer is a number too
        c.wheel_speed = [1.0, 1.0, 1.0]
        assert c.spin_until(lambda: c.volts[-1] == [1.0, 1.0, 1.0], 10.0), c.volts[-1]  # the new limit applies
        assert ctrl.poll() is None, "the controller died"
    finally:
        c.h.close()
        out = interrupt(ctrl, 15)
    assert "rejected joint_states (1 so far): velocity of 'wheel_front' = nan is not finite" in out, out
    warnings = out.count("rejected joint_states (")
    assert 0 < warnings < c.diag_value("joint_states_rejected") / 5, out  # rate-limited, not one per message


def test_after_sigstop_the_controller_continues_in_the_commanded_direction():
    # The example: after SIGSTOP/SIGCONT the first command was -3.19 V while cmd_vel
    # asked for +0.16 m/s (the pause had timed the command out under the controller).
    ctrl = start_controller()
    c = ControllerHarness()
    try:
        c.forward, c.wheel_speed = 0.16, [1.59, 1.59, 1.59]
        assert c.spin_until(lambda: len(c.volts) > 20 and all(v > 0.0 for v in c.volts[-1]), 30.0), c.volts[-3:]
        ctrl.send_signal(signal.SIGSTOP)
        c.spin_until(lambda: False, 1.5)
        n = len(c.volts)
        ctrl.send_signal(signal.SIGCONT)
        assert c.spin_until(lambda: len(c.volts) >= n + 30, 10.0)
        after = c.volts[n:]
        assert all(v >= 0.0 for volts in after for v in volts), after[:5]
        assert all(v > 0.0 for v in after[-1])  # driving again
    finally:
        c.h.close()
        interrupt(ctrl, 15)
