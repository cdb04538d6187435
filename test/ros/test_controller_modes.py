"""The controller's modes on real DDS: the imu stream, run-time gains, and a law in closed loop."""

from __future__ import annotations

import math
import time
from typing import Any

import pytest

from rocker_bogie_sim.hal.imu import ImuReading, ros_imu_fields
from rocker_bogie_sim.ros.spin import interrupt

from .test_controller import CONTROLLER, ControllerHarness, start_controller, throttled
from .test_plant_node import set_parameter

pytestmark = [pytest.mark.dds, pytest.mark.skipif(not CONTROLLER.exists(), reason="run `make setup` first")]
G = 9.81


class ImuHarness(ControllerHarness):
    """The controller's inputs played by the test: joint_states, cmd_vel and (when ``imu_on``) imu."""

    def __init__(self) -> None:
        super().__init__()
        from sensor_msgs.msg import Imu

        self.Imu = Imu
        self.pub_imu = self.h.node.create_publisher(Imu, "imu", 10)
        self.imu_on = True
        self.pitch = 0.0

    def feed(self) -> None:
        due = time.monotonic() - self._last >= 0.02
        super().feed()
        if due and self.imu_on:
            q, rate_y, acc = ros_imu_fields(ImuReading(0.0, self.pitch, 0.0, (G * math.sin(self.pitch),
                                                                               G * math.cos(self.pitch))))
            m = self.Imu()
            m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = q
            m.angular_velocity.y = rate_y
            m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = acc
            self.pub_imu.publish(m)

    def diag_message(self) -> str:
        return str(self.diag[-1].message) if self.diag else ""


def test_traction_mode_needs_the_imu_and_holds_zero_without_it():
    from diagnostic_msgs.msg import DiagnosticStatus

    ctrl = start_controller("mode:=traction", "imu_timeout_s:=0.3", "voltage_limit:=24.0")
    c = ImuHarness()
    out = ""
    try:
        c.forward, c.wheel_speed = 0.16, [1.6, 1.6, 1.6]
        c.imu_on = False
        # joint_states alone: nothing is published, and /diagnostics says what is missing.
        # 40 s: the node takes 15 s to start on a loaded machine
        assert c.spin_until(lambda: "waiting for imu" in c.diag_message(), 40.0), c.diag_message()
        assert c.volts == []
        c.imu_on = True
        assert c.spin_until(lambda: len(c.volts) > 10 and c.volts[-1][0] > 1.0, 10.0), c.volts[-3:]
        # The imu stream stops: 0 V within the timeout (0.3 s) and a warning on /diagnostics.
        c.imu_on = False
        t_stop = time.monotonic()
        assert c.spin_until(lambda: c.volts[-1] == [0.0, 0.0, 0.0], 5.0)
        assert time.monotonic() - t_stop < 0.3 + 0.5  # the timeout plus DDS and tick latency
        assert c.spin_until(lambda: "no valid imu for" in c.diag_message(), 5.0), c.diag_message()
        assert c.diag[-1].level == DiagnosticStatus.WARN
        # NaN readings: rejected, counted, held at 0 V, warned about at a limited rate.
        c.imu_on = True
        assert c.spin_until(lambda: c.volts[-1][0] > 1.0, 5.0)
        c.pitch = math.nan
        assert c.spin_until(lambda: c.diag_value("imu_rejected") > 20, 10.0)
        n = len(c.volts) + 5
        assert c.spin_until(lambda: len(c.volts) > n + 20, 5.0)
        assert c.volts[n:] == [[0.0, 0.0, 0.0]] * (len(c.volts) - n)
        assert "the last imu reading was rejected" in c.diag_message()
        assert ctrl.poll() is None, "the controller died"
    finally:
        rejected = c.diag_value("imu_rejected")
        c.h.close()
        out = interrupt(ctrl, 15)
    assert "rejected imu (1 so far): imu 'pitch' = nan is not finite" in out, out
    assert 0 < out.count("rejected imu (") < rejected / 5, out


def test_gains_and_mode_set_at_run_time_change_the_output():
    """speed mode, measured speed 1.0 rad/s against a 1.6 rad/s target: V = k_e n 1.6 + kp 0.6 with ki 0;
    open mode: 9.5 V."""
    ctrl = start_controller("ki:=0.0", "kp:=2.0", "voltage_limit:=24.0")
    c = ImuHarness()
    kff = 0.02341 * 246.0
    try:
        c.forward, c.wheel_speed = 0.16, [1.0, 1.0, 1.0]

        def near(v: float) -> Any:
            return lambda: bool(c.volts) and abs(c.volts[-1][0] - v) < 1e-6

        assert c.spin_until(near(kff * 1.6 + 2.0 * 0.6), 40.0), c.volts[-1:]
        assert set_parameter(c.h, "kp", 5.0, node="controller").successful
        assert c.spin_until(near(kff * 1.6 + 5.0 * 0.6), 5.0), c.volts[-1:]
        # The mode at run time: open gives its 9.5 V at 0.16 m/s, an unknown one is refused.
        assert set_parameter(c.h, "mode", "open", node="controller").successful
        assert c.spin_until(near(9.5), 5.0), c.volts[-1:]
        result = set_parameter(c.h, "mode", "fly", node="controller")
        assert not result.successful and "'fly' is unknown" in result.reason and "climb" in result.reason
        assert set_parameter(c.h, "mode", "speed", node="controller").successful
        assert c.spin_until(near(kff * 1.6 + 5.0 * 0.6), 5.0), c.volts[-1:]
        assert c.diag_value("held_ticks") == 0
        assert set_parameter(c.h, "voltage_limit", 3.0, node="controller").successful
        assert c.spin_until(near(3.0), 5.0), c.volts[-1:]
        result = set_parameter(c.h, "kp", -1.0, node="controller")
        assert not result.successful and "kp" in result.reason
        assert c.spin_until(near(3.0), 2.0)  # the refused value changed nothing
    finally:
        c.h.close()
        interrupt(ctrl, 15)


def test_the_plant_publishes_the_imu_at_rest_on_a_slope():
    from sensor_msgs.msg import Imu

    from rocker_bogie_sim.hal.imu import planar_from_ros

    from .test_plant_node import Harness, start_plant

    plant = start_plant("terrain:=slope:angle=20,start=-2.0", "real_time_factor:=2.0")
    h = Harness()
    imu: list[Any] = []
    h.node.create_subscription(Imu, "imu", imu.append, 10)
    try:
        assert h.spin_until(lambda: len(imu) > 20, 30.0), "no imu"
        o, w, a = imu[-1].orientation, imu[-1].angular_velocity, imu[-1].linear_acceleration
        pitch, _rate, fx, fy = planar_from_ros((o.x, o.y, o.z, o.w), w.y, (a.x, a.y, a.z))
        assert imu[-1].header.frame_id == "base_link"
        assert math.degrees(pitch) == pytest.approx(20.0, abs=0.5)  # the rover stands on the slope
        # Nearly at rest (the motors at 0 V brake it): the specific force is gravity in the body frame.
        assert math.hypot(fx, fy) == pytest.approx(G, rel=0.02)
        assert math.degrees(math.atan2(fx, fy)) == pytest.approx(20.0, abs=1.0)
    finally:
        h.close()
        plant.terminate()
        plant.wait(timeout=15)


def test_climb_mode_crosses_a_step_that_speed_mode_stalls_on():
    """0.12 m step, mu 0.6, plant and controller as processes, cmd_vel 0.16 m/s from this test: in
    speed mode the rover stalls with the rear wheel at the face; switched to climb (a run-time mode
    change starts a fresh law) it backs off for a run-up and crosses. Offline (the same laws and
    switch in the offline closed loop): speed stalls from 6 s at x_rear 0.698 m, and climb switched on
    at 8 s crosses at 12.0 s after one back-off. Times are the plant's stamps (simulated time)."""
    from geometry_msgs.msg import Twist
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from rocker_bogie_msgs.msg import WheelVoltages

    from .test_plant_node import Harness, start_plant

    face_x = 0.798
    goal = face_x + 0.1 + 0.02  # the rear wheel's centre past the face by a wheel radius: crossed
    plant = start_plant("terrain:=step:height=0.12,start=0.798", "physics_rate_hz:=4000", "voltage_limit:=24.0")
    ctrl = start_controller("mode:=speed", "voltage_limit:=24.0")
    h = Harness()
    try:
        pub = h.node.create_publisher(Twist, "cmd_vel", 10)
        client = h.node.create_client(SetParameters, "/controller/set_parameters")
        volts: list[Any] = []
        h.node.create_subscription(WheelVoltages, "wheel_voltages", volts.append, 10)
        cmd = Twist()
        cmd.linear.x = 0.16
        drive = throttled(lambda: pub.publish(cmd))

        def stamp() -> float:
            s = h.odom[-1].header.stamp
            return float(s.sec + 1e-9 * s.nanosec)

        def x_rear() -> float:  # the odometry is at the CoM G, 0.344 m ahead of the rear wheel when level
            return float(h.odom[-1].pose.pose.position.x) - 0.344

        def drive_until(t_s: float) -> None:  # simulated time: a loaded machine may run the plant slower
            h.spin_until(lambda: stamp() - t0 > t_s or x_rear() > goal, 3.0 * (t_s - (stamp() - t0)) + 10.0,
                         every=drive)

        assert h.spin_until(lambda: len(h.odom) > 0 and len(volts) > 0 and client.service_is_ready(), 60.0,
                            every=drive), "no controller output"
        t0 = stamp()
        drive_until(6.0)
        x6 = x_rear()
        drive_until(8.0)
        assert x_rear() < face_x - 0.09, x_rear()  # the rear wheel at the face (its centre a radius before it)
        assert abs(x_rear() - x6) < 0.01, (x6, x_rear())  # and stalled there
        future = client.call_async(SetParameters.Request(parameters=[Parameter("mode", value="climb")
                                                                     .to_parameter_msg()]))
        assert h.spin_until(future.done, 10.0, every=drive) and future.result().results[0].successful
        # Offline it crosses 4 s after the switch; up to a second attempt (backoff_s times the attempt).
        drive_until(8.0 + 12.0)
        assert x_rear() > goal, (x_rear(), stamp() - t0)
        assert ctrl.poll() is None and plant.poll() is None
    finally:
        h.close()
        interrupt(ctrl, 15)
        plant.terminate()
        plant.wait(timeout=15)
