"""The spatial rover in the node (real processes, real DDS): the plant with ``model: spatial`` and the
controller turning cmd_vel through the corner-steering inverse kinematics."""

from __future__ import annotations

import math
import subprocess
import time
from collections.abc import Iterator
from typing import Any

import pytest

from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.simplant3d import JOINTS3D, STEERED_NAMES, WHEEL_NAMES3D
from rocker_bogie_sim.physics.urdf import spatial_robot, urdf_text3d

from ..conftest import VENV
from .test_plant_node import Harness, start_plant

CONTROLLER = VENV / "lib" / "rocker_bogie_sim" / "controller"
pytestmark = [pytest.mark.dds, pytest.mark.skipif(not CONTROLLER.exists(), reason="run `make setup` first")]


class Harness3D(Harness):
    def __init__(self) -> None:
        super().__init__()
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rocker_bogie_msgs.msg import MotorStates, SteeringAngles
        from sensor_msgs.msg import Imu
        from std_msgs.msg import String

        self.SteeringAngles = SteeringAngles
        self.steer_pub = self.node.create_publisher(SteeringAngles, "steering_angles",
                                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        self.imu: list[Any] = []
        self.motors: list[Any] = []
        self.urdf: list[str] = []
        self.tf: list[Any] = []
        self.tf_static: list[Any] = []
        from tf2_msgs.msg import TFMessage

        self.node.create_subscription(TFMessage, "/tf", self.tf.append, 10)
        self.node.create_subscription(Imu, "imu", self.imu.append, 10)
        self.node.create_subscription(MotorStates, "motor_states", self.motors.append, 10)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(String, "robot_description", lambda m: self.urdf.append(m.data), latched)
        self.node.create_subscription(TFMessage, "/tf_static", self.tf_static.append, latched)

    def steer(self, names: list[str], angles: list[float]) -> None:
        self.steer_pub.publish(self.SteeringAngles(names=names, angles=angles))

    def wait_s(self, seconds: float, every: Any = None) -> None:
        end = time.monotonic() + seconds
        self.spin_until(lambda: time.monotonic() > end, seconds + 5.0, every=every)


@pytest.fixture(scope="module")
def spatial() -> Iterator[tuple[subprocess.Popen[str], Harness3D]]:
    proc = start_plant("model:=spatial", "real_time_factor:=2.0", "command_queue_depth:=1000")
    h = Harness3D()
    try:
        assert h.spin_until(lambda: all((h.odom, h.status, h.contacts, h.motors, h.joints, h.imu)), 90.0), \
            "the spatial plant did not publish every topic"
        yield proc, h
    finally:
        h.close()
        proc.terminate()
        proc.wait(timeout=15)


def test_the_spatial_plant_publishes_six_wheels_and_takes_steering(spatial):
    _, h = spatial
    js, cf, ms = h.joints[-1], h.contacts[-1], h.motors[-1]
    assert list(js.name) == list(JOINTS3D)
    assert [w.wheel for w in cf.wheels] == list(WHEEL_NAMES3D) and list(ms.names) == list(WHEEL_NAMES3D)
    weight = sum(w.normal_force for w in cf.wheels)
    assert math.isclose(weight, load_params3d().weight_n, rel_tol=0.05)  # at rest: the six wheels carry the weight
    assert all(w.in_contact and abs(w.contact_point[2]) < 0.01 for w in cf.wheels)  # flat ground at z = 0
    assert h.spin_until(lambda: bool(h.urdf) and bool(h.tf_static) and bool(h.tf), 10.0)
    assert h.urdf[0] == urdf_text3d(load_params3d())
    # /tf and /tf_static: one tree rooted at odom over every link of the URDF, no frame from two sources
    edges = [(t.header.frame_id, t.child_frame_id) for m in (h.tf[-1], h.tf_static[-1]) for t in m.transforms]
    children = [c for _, c in edges]
    assert len(children) == len(set(children))
    assert set(children) == {link.name for link in spatial_robot(load_params3d()).links} | {"base_link"} - {"odom"}
    parents = dict((c, p) for p, c in edges)
    for frame in children:
        while frame in parents:
            frame = parents[frame]
        assert frame == "odom"
    # Steer the corners, then drive: the rover turns left; odometry and imu agree on the orientation.
    angles = [0.3, 0.3, -0.3, -0.3]
    h.wait_s(2.0, every=lambda: (h.steer(list(STEERED_NAMES), angles), h.send([6.0] * 6, list(WHEEL_NAMES3D))))
    q = dict(zip(h.joints[-1].name, h.joints[-1].position, strict=True))
    assert all(math.isclose(q[f"steer_{n}"], a, abs_tol=0.01) for n, a in zip(STEERED_NAMES, angles, strict=True))
    odom = h.odom[-1]
    assert odom.twist.twist.angular.z > 0.02 and odom.pose.pose.orientation.z > 0.0  # yawing left
    o, i = odom.pose.pose.orientation, h.imu[-1].orientation
    assert math.isclose(abs(o.z * i.z + o.w * i.w + o.x * i.x + o.y * i.y), 1.0, abs_tol=1e-3)
    # Malformed steering commands: rejected whole and counted with the voltage commands; a good one still acts.
    rejected0 = h.status[-1].commands_rejected
    bad = [(["front_left", "bogus"], [0.1, 0.1]), (["front_left"], [math.nan]), (["front_left"], [0.1, 0.2]),
           ([], []), (["front_left", "front_left"], [0.1, 0.1]), (["middle_left"], [0.1])]
    for names, values in bad:
        h.steer(names, values)
    h.send([0.0] * 3, ["front", "middle", "rear"])  # the planar wheels: a malformed voltage command
    h.steer(["front_left"], [0.0])
    n = len(h.status)
    assert h.spin_until(lambda: len(h.status) > n + 1, 10.0)
    assert h.status[-1].commands_rejected - rejected0 == len(bad) + 1
    h.wait_s(0.5)
    q = dict(zip(h.joints[-1].name, h.joints[-1].position, strict=True))
    assert abs(q["steer_front_left"]) < 0.02 and math.isclose(q["steer_front_right"], 0.3, abs_tol=0.01)


def test_cmd_vel_through_corner_steering_gives_the_commanded_yaw_rate(spatial):
    _, h = spatial
    ctrl = subprocess.Popen([str(CONTROLLER), "--ros-args", "-p", "model:=spatial"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        from geometry_msgs.msg import Twist

        pub = h.node.create_publisher(Twist, "cmd_vel", 10)
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = 0.1, 0.2
        last = [0.0]

        def drive() -> None:
            if time.monotonic() - last[0] > 0.05:
                pub.publish(cmd)
                last[0] = time.monotonic()

        from rocker_bogie_msgs.msg import WheelVoltages

        commands: list[Any] = []
        h.node.create_subscription(WheelVoltages, "wheel_voltages", commands.append, 10)
        assert h.spin_until(lambda: any(len(c.names) == 6 and any(c.volts) for c in commands), 30.0, every=drive), \
            "no wheel_voltages from the controller"
        h.wait_s(2.0, every=drive)  # 4 s simulated: steering set, the wheels at their speeds
        n = len(h.odom)
        h.wait_s(1.0, every=drive)
        window = h.odom[n:]
        t = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in window]
        assert len(window) > 5 and t[-1] - t[0] > 1.0  # simulated seconds
        yaw = [2.0 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w) for m in window]
        rate = (yaw[-1] - yaw[0]) / (t[-1] - t[0])  # from the orientation over the window (small roll, pitch)
        assert math.isclose(rate, 0.2, rel_tol=0.05), rate
        speed = math.hypot(window[-1].twist.twist.linear.x, window[-1].twist.twist.linear.y)
        assert speed > 0.05
        js = dict(zip(h.joints[-1].name, h.joints[-1].position, strict=True))
        assert js["steer_front_left"] > 0.0 and js["steer_rear_left"] < 0.0  # corner steering: a left turn
    finally:
        ctrl.terminate()
        ctrl.communicate(timeout=15)


def test_skid_mode_turns_by_the_wheel_speeds_alone_with_the_steering_at_zero(spatial):
    """mode skid: cmd_vel (0.1 m/s, -0.3 rad/s) gives a yaw rate of the commanded sign (below it: the wheels
    slip sideways), the outer (left) wheels faster than the inner ones, and the corners held at 0 rad."""
    _, h = spatial
    ctrl = subprocess.Popen([str(CONTROLLER), "--ros-args", "-p", "model:=spatial", "-p", "mode:=skid"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        from geometry_msgs.msg import Twist
        from rocker_bogie_msgs.msg import SteeringAngles

        pub = h.node.create_publisher(Twist, "cmd_vel", 10)
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = 0.1, -0.3
        last = [0.0]

        def drive() -> None:
            if time.monotonic() - last[0] > 0.05:
                pub.publish(cmd)
                last[0] = time.monotonic()

        from rocker_bogie_msgs.msg import WheelVoltages

        steering: list[Any] = []
        received: list[tuple[float, Any]] = []  # (wall clock at receipt, steering_angles)
        volts: list[Any] = []

        def on_steering(m: Any) -> None:
            steering.append(m)
            received.append((time.time(), m))

        h.node.create_subscription(SteeringAngles, "steering_angles", on_steering, 100)
        h.node.create_subscription(WheelVoltages, "wheel_voltages", volts.append, 100)
        assert h.spin_until(lambda: bool(steering), 30.0, every=drive), "no steering_angles from the skid controller"
        h.wait_s(1.0, every=drive)  # 2 s simulated: the corners back at 0, the wheels at their speeds
        n = len(h.odom)
        h.wait_s(0.7, every=drive)
        window = h.odom[n:]
        t = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in window]
        assert len(window) > 5 and t[-1] - t[0] > 1.0
        yaw = [2.0 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w) for m in window]
        rate = (yaw[-1] - yaw[0]) / (t[-1] - t[0])
        assert -0.3 < rate < -0.02, rate  # the commanded sign, below the command (side slip)
        assert all(a == 0.0 for m in steering for a in m.angles) and len(steering[-1].names) == 4
        # Stamped by the controller's clock (the wall clock here) at its tick, the tick's wheel_voltages alike.
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in steering]
        assert all(s > 0.0 for s in stamps) and stamps == sorted(stamps)
        assert all(0.0 <= t - (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec) < 1.0 for t, m in received)
        volt_stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in volts if len(m.names) == 6}
        same = [m for m in steering if (m.header.stamp.sec, m.header.stamp.nanosec) in volt_stamps]
        assert len(same) >= len(steering) // 2, (len(same), len(steering))
        js = h.joints[-1]
        q = dict(zip(js.name, js.position, strict=True))
        assert all(abs(q[f"steer_{n}"]) < 0.01 for n in STEERED_NAMES), q
        w = dict(zip(js.name, js.velocity, strict=True))
        assert min(w[f"wheel_{s}_left"] for s in ("front", "middle", "rear")) > \
            max(w[f"wheel_{s}_right"] for s in ("front", "middle", "rear"))  # turning right: the left side outer
    finally:
        ctrl.terminate()
        ctrl.communicate(timeout=15)
