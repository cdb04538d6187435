"""The plant node as a real process on real DDS (inside the loopback-only namespace)."""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from ..conftest import VENV

PLANT = VENV / "lib" / "rocker_bogie_sim" / "plant"
pytestmark = [pytest.mark.dds, pytest.mark.skipif(not PLANT.exists(), reason="run `make setup` first")]
WHEELS = ["front", "middle", "rear"]


class Harness:
    """A test node with publishers and subscriptions to the plant's topics."""

    def __init__(self) -> None:
        import rclpy
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rocker_bogie_msgs.msg import ContactForces, PlantStatus, WheelVoltages
        from sensor_msgs.msg import JointState

        import rocker_bogie_sim.ros  # noqa: F401  (AMENT_PREFIX_PATH)

        self.rclpy = rclpy
        self.WheelVoltages = WheelVoltages
        rclpy.init()
        self.node = rclpy.create_node("plant_test")
        self.pub = self.node.create_publisher(WheelVoltages, "wheel_voltages",
                                              QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        self.odom: list[Any] = []
        self.status: list[Any] = []
        self.contacts: list[Any] = []
        self.joints: list[Any] = []
        self.node.create_subscription(Odometry, "odom", self.odom.append, 10)
        self.node.create_subscription(PlantStatus, "plant_status", self.status.append, 10)
        self.node.create_subscription(ContactForces, "contact_forces", self.contacts.append, 10)
        self.node.create_subscription(JointState, "joint_states", self.joints.append, 10)

    def send(self, volts: list[float], names: list[str] | None = None) -> None:
        self.pub.publish(self.WheelVoltages(names=names if names is not None else WHEELS, volts=volts))

    def spin_until(self, cond: Callable[[], bool], timeout_s: float, every: Callable[[], None] | None = None) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if every is not None:
                every()
            self.rclpy.spin_once(self.node, timeout_sec=0.02)
            if cond():
                return True
        return False

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def start_plant(*params: str) -> subprocess.Popen[str]:
    args = [str(PLANT), "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.fixture
def plant_rtf4() -> Iterator[tuple[subprocess.Popen[str], Harness]]:
    proc = start_plant("real_time_factor:=4.0", "command_queue_depth:=1000")
    h = Harness()
    try:
        assert h.spin_until(lambda: len(h.odom) > 0, 30.0), "the plant published no odometry"
        yield proc, h
    finally:
        h.close()
        proc.terminate()
        proc.wait(timeout=15)


def test_nominal_voltage_drives_at_the_thesis_speed_and_forces_carry_the_weight(plant_rtf4):
    _, h = plant_rtf4
    v_nom = 9.5
    sim0 = h.status[-1].sim_time if h.status else 0.0
    h.spin_until(lambda: bool(h.status) and h.status[-1].sim_time > sim0 + 4.0, 20.0, every=lambda: h.send([v_nom] * 3))
    odom = h.odom[-1]
    assert math.isclose(odom.twist.twist.linear.x, 0.16, rel_tol=0.02)
    total = sum(w.normal_force for w in h.contacts[-1].wheels)
    assert math.isclose(total, 17.5 * 9.81, rel_tol=1e-3)
    assert all(w.in_contact for w in h.contacts[-1].wheels)
    js = h.joints[-1]
    assert list(js.name) == ["rocker", "bogie", "wheel_front", "wheel_middle", "wheel_rear"]
    assert all(math.isclose(v, 1.59, rel_tol=0.02) for v in list(js.velocity)[2:])


def test_watchdog_stops_the_rover(plant_rtf4):
    _, h = plant_rtf4
    t_end = time.monotonic() + 2.0
    h.spin_until(lambda: time.monotonic() > t_end, 5.0, every=lambda: h.send([9.5] * 3))
    assert h.odom[-1].twist.twist.linear.x > 0.1
    # No more commands: after command_timeout_s (0.5 s wall) the motors get 0 V and the rover stops.
    h.spin_until(lambda: bool(h.status) and h.status[-1].watchdog_active, 5.0)
    h.spin_until(lambda: abs(h.odom[-1].twist.twist.linear.x) < 0.005, 10.0)
    assert h.status[-1].watchdog_active
    assert abs(h.odom[-1].twist.twist.linear.x) < 0.005


def test_ten_thousand_fuzzed_commands_leave_the_node_alive_and_counted(plant_rtf4):
    proc, h = plant_rtf4
    bad_kinds = [
        ([float("nan"), 1.0, 1.0], None),
        ([float("inf"), 1.0, 1.0], None),
        ([1.0, 1.0], None),
        ([1.0, 1.0, 1.0], ["front", "middle", "left"]),
        ([1.0, 1.0, 1.0], ["front", "front", "rear"]),
        ([1.0, 1.0, 1.0, 1.0], ["front", "middle", "rear", "spare"]),
        ([], []),
    ]
    n_bad = n_good = 0
    base_accepted = h.status[-1].commands_accepted if h.status else 0
    # Sent in chunks of 500 at 2 kHz, each chunk counted before the next: the subscription
    # and the publisher keep the last 1000, so nothing is dropped in transit.
    for chunk in range(20):
        t0 = time.monotonic()
        for j in range(500):
            k = chunk * 500 + j
            while time.monotonic() < t0 + j / 2000.0:
                pass
            if k % 10 == 0:
                h.send([1e9, -1e9, 3.0])  # huge but finite: accepted and clamped to voltage_limit
                n_good += 1
            else:
                volts, names = bad_kinds[k % len(bad_kinds)]
                h.send(volts, names)
                n_bad += 1
        assert h.spin_until(lambda n=n_bad: bool(h.status) and h.status[-1].commands_rejected >= n, 10.0), \
            f"after chunk {chunk}: {h.status[-1].commands_rejected if h.status else None} of {n_bad} counted"
    assert h.spin_until(lambda: bool(h.status) and h.status[-1].commands_rejected >= n_bad, 30.0)
    h.spin_until(lambda: False, 1.5)  # one more status period
    assert proc.poll() is None, "the plant died"
    assert h.status[-1].commands_rejected == n_bad
    assert h.status[-1].commands_accepted - base_accepted == n_good
    n_odom = len(h.odom)
    h.spin_until(lambda: len(h.odom) > n_odom + 10, 5.0)
    assert len(h.odom) > n_odom + 10  # still publishing


def test_a_best_effort_publisher_drives_the_rover(plant_rtf4):
    _, h = plant_rtf4
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    pub = h.node.create_publisher(h.WheelVoltages, "wheel_voltages",
                                  QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    accepted = h.status[-1].commands_accepted if h.status else 0
    assert h.spin_until(lambda: bool(h.status) and h.status[-1].commands_accepted > accepted + 10
                        and h.odom[-1].twist.twist.linear.x > 0.1, 20.0,
                        every=lambda: pub.publish(h.WheelVoltages(names=WHEELS, volts=[9.5] * 3)))


def test_reset_puts_the_rover_back(plant_rtf4):
    _, h = plant_rtf4
    from std_srvs.srv import Trigger

    t_end = time.monotonic() + 1.5
    h.spin_until(lambda: time.monotonic() > t_end, 5.0, every=lambda: h.send([9.5] * 3))
    assert h.odom[-1].pose.pose.position.x > 0.5
    h.spin_until(lambda: bool(h.status) and h.status[-1].watchdog_active, 5.0)  # stopped commanding
    client = h.node.create_client(Trigger, "/plant/reset")
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(Trigger.Request())
    h.spin_until(future.done, 10.0)
    assert future.result().success
    n_odom, n_joints = len(h.odom), len(h.joints)
    h.spin_until(lambda: False, 0.3)
    assert abs(h.odom[-1].pose.pose.position.x - 0.344) < 0.02
    assert h.odom[-1].pose.covariance[0] == h.odom[-1].twist.covariance[35] == 1e-6  # ground truth, not zeros
    assert "reset 1" in future.result().message
    # The pose jumps back, the stamps run on: monotonic across the reset, on odom and joint_states.
    assert len(h.odom) > n_odom and len(h.joints) > n_joints
    for topic in (h.odom, h.joints):
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in topic]
        assert all(b > a for a, b in itertools.pairwise(stamps)), "a stamp went back"


def test_sigterm_is_a_clean_exit():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    proc = start_plant()
    h = Harness()
    diag: list[Any] = []
    h.node.create_subscription(DiagnosticArray, "/diagnostics",
                               lambda m: diag.extend(s for s in m.status if s.name == "plant"), 10)
    try:
        assert h.spin_until(lambda: len(h.odom) > 0 and bool(diag), 30.0)
        # Never commanded: 0 V and idle is normal, OK with a message.
        assert (diag[-1].level, diag[-1].message) == (DiagnosticStatus.OK, "idle: no wheel_voltages yet, motors at 0 V")
    finally:
        h.close()
        proc.terminate()
    out, _ = proc.communicate(timeout=15)
    assert proc.returncode == 0, out
    assert "Traceback" not in out


def _until_up(proc: subprocess.Popen[str]) -> str:
    """The plant's output up to its "plant up" line (or its end)."""
    assert proc.stdout is not None
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if "plant up" in line:
            break
    return "".join(lines)


def _scheduling(pid: int) -> dict[int, tuple[int, int]]:
    """(policy, real-time priority) of each thread of process ``pid``, by thread id (/proc/PID/task/TID/stat)."""
    out = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        out[int(task.name)] = (int(fields[38]), int(fields[37]))  # stat fields 41 and 40
    return out


def test_realtime_priority_puts_the_loop_and_the_executor_on_sched_fifo_and_sigterm_still_exits():
    """realtime_priority 50: the loop thread on SCHED_FIFO 50, the executor's (the main thread) on 49, every
    other thread (DDS, the signal handler) on the normal scheduler; SIGTERM ends it cleanly."""
    proc = start_plant("realtime_priority:=50")
    lines = _until_up(proc)
    try:
        end = time.monotonic() + 10.0
        while True:  # the loop thread sets its own priority when it starts
            threads = _scheduling(proc.pid)
            if sum(policy == os.SCHED_FIFO for policy, _ in threads.values()) >= 2 or time.monotonic() > end:
                break
            time.sleep(0.05)
    finally:
        proc.terminate()
    out, _ = proc.communicate(timeout=15)
    out = lines + out
    assert proc.returncode == 0 and "Traceback" not in out, out
    if "SCHED_FIFO is not permitted" in out:
        pytest.skip("SCHED_FIFO is not permitted here")
    fifo = sorted(prio for policy, prio in threads.values() if policy == os.SCHED_FIFO)
    assert fifo == [49, 50], threads
    assert threads[proc.pid] == (os.SCHED_FIFO, 49)  # the main thread runs the executor
    assert all(policy == os.SCHED_OTHER for policy, prio in threads.values() if prio == 0), threads


def test_sigterm_just_after_start_up_is_a_clean_exit():
    """SIGTERM as soon as the node says it is up (before or while its executor is made): status 0, no traceback
    (it was status 1 with rclpy's "context is not valid" from the executor's guard condition)."""
    proc = start_plant()
    lines = _until_up(proc)
    proc.terminate()
    out, _ = proc.communicate(timeout=15)
    out = lines + out
    assert "plant up" in out and proc.returncode == 0 and "Traceback" not in out, out


@pytest.mark.parametrize(("param", "match"), [
    ("physics_rate_hz:=5.0", "physics_rate_hz"),
    ("terrain:=bump", "unknown terrain kind 'bump'"),
    ("backend:=warp", "parameter 'backend' = 'warp' is unknown"),
    ("voltage_limit:=-3.0", "voltage_limit"),
])
def test_invalid_parameters_are_refused(param, match):
    proc = start_plant(param)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert match in out, out


def run_refused(*args: str) -> tuple[int, list[str]]:
    """Run the plant with ``args`` until it exits: (status, stderr lines)."""
    proc = subprocess.run([str(PLANT), *args], capture_output=True, text=True, timeout=60)
    return proc.returncode, proc.stderr.splitlines()


def test_use_sim_time_at_start_is_refused_in_one_line():
    # The example: `-p use_sim_time:=true` published nothing (the timer waited for /clock).
    code, err = run_refused("--ros-args", "-p", "use_sim_time:=true")
    assert code == 2
    assert err == ["plant: error: parameter 'use_sim_time' = true: the plant is the clock (its timer runs on the "
                   "wall clock; with real_time_factor != 1 it publishes /clock for the other nodes)"], err


def set_parameter(h: Harness, name: str, value: Any, node: str = "plant") -> Any:
    """Set one parameter of a running node through its service; returns the SetParametersResult."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = h.node.create_client(SetParameters, f"/{node}/set_parameters")
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
    assert h.spin_until(future.done, 10.0)
    h.node.destroy_client(client)
    return future.result().results[0]


def test_floating_point_parameters_take_integers_at_start_and_at_run_time():
    # The example: `ros2 param set /plant voltage_limit 10` failed with "expected DOUBLE got INTEGER".
    from rocker_bogie_msgs.msg import MotorStates

    proc = start_plant("voltage_limit:=5", "real_time_factor:=2")
    h = Harness()
    motors: list[Any] = []
    h.node.create_subscription(MotorStates, "motor_states", motors.append, 10)
    try:
        # 20 V commanded: the motors get the integer limit given at start.
        assert h.spin_until(lambda: bool(motors) and list(motors[-1].voltage) == [5.0] * 3, 30.0,
                            every=lambda: h.send([20.0] * 3)), motors[-1].voltage if motors else "no motor_states"
        result = set_parameter(h, "voltage_limit", 10)
        assert result.successful, result.reason
        assert h.spin_until(lambda: list(motors[-1].voltage) == [10.0] * 3, 10.0, every=lambda: h.send([20.0] * 3))
        result = set_parameter(h, "voltage_limit", 49)  # the range holds for integers too
        assert not result.successful
        result = set_parameter(h, "command_timeout_s", "ten")
        assert not result.successful and "command_timeout_s" in result.reason
        assert proc.poll() is None
    finally:
        h.close()
        proc.terminate()
        proc.wait(timeout=15)


def test_clock_parameters_at_run_time_are_refused_and_the_plant_keeps_running():
    # The examples: use_sim_time true at run time froze the timer with 9.5 V applied;
    # real_time_factor 1 -> 50 -> 1 left the stamps 147 s ahead of the wall clock.
    proc = start_plant()
    h = Harness()
    try:
        assert h.spin_until(lambda: len(h.odom) > 0, 30.0), "the plant published no odometry"
        result = set_parameter(h, "use_sim_time", True)
        assert not result.successful
        assert result.reason.startswith("'use_sim_time' stays false: the plant is the clock"), result.reason
        for rtf in (50.0, 1.0):
            result = set_parameter(h, "real_time_factor", rtf)
            assert not result.successful
            assert result.reason == "'real_time_factor' is fixed while the plant runs"
        assert set_parameter(h, "use_sim_time", False).successful
        # Still ticking: commands drive the rover and the watchdog stops it.
        n = len(h.odom)
        h.spin_until(lambda: h.odom[-1].twist.twist.linear.x > 0.1, 10.0, every=lambda: h.send([9.5] * 3))
        assert len(h.odom) > n and h.odom[-1].twist.twist.linear.x > 0.1
        assert h.spin_until(lambda: bool(h.status) and h.status[-1].watchdog_active, 5.0)
        stamp = h.odom[-1].header.stamp
        assert abs(stamp.sec + stamp.nanosec * 1e-9 - time.time()) < 2.0  # wall-clock stamps at factor 1
    finally:
        h.close()
        proc.terminate()
        proc.wait(timeout=15)
