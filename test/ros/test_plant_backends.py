"""The plant node's backend parameter: the sim backend through the registry, and a hardware-like
backend from an entry point (test/ros/hal_test_backend.py), each in a real node process on real DDS."""

from __future__ import annotations

import math
import os
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from rocker_bogie_sim.physics.params import load_params

from ..conftest import REPO
from .test_plant_node import PLANT, Harness

pytestmark = [pytest.mark.dds, pytest.mark.skipif(not PLANT.exists(), reason="run `make setup` first")]
PARAMS = load_params()
TIMEOUT_S = 1.0  # feedback timeout of the test backend: well above a descheduled tick on a busy machine


class Files:
    def __init__(self, root: Path) -> None:
        self.site = root / "site"
        self.silence = root / "silence"
        self.send_fail = root / "send_fail"
        self.log = root / "backend.log"


def backend_env(files: Files) -> dict[str, str]:
    """An installed distribution that registers the test backend under the name 'firstorder'."""
    info = files.site / "hal_test_backend-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: hal_test_backend\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[rocker_bogie_sim.backends]\n"
                                           "firstorder = hal_test_backend:FirstOrderBackend\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(files.site), str(REPO / "test" / "ros")])
    env.update(HAL_TEST_SILENCE=str(files.silence), HAL_TEST_SEND_FAIL=str(files.send_fail),
               HAL_TEST_LOG=str(files.log))
    return env


def start(env: dict[str, str] | None, *params: str) -> subprocess.Popen[str]:
    args = [str(PLANT), "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)


class HardwareHarness(Harness):
    def __init__(self) -> None:
        super().__init__()
        from diagnostic_msgs.msg import DiagnosticArray
        from rocker_bogie_msgs.msg import MotorStates

        self.diag: list[Any] = []
        self.motors: list[Any] = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, 10)
        self.node.create_subscription(MotorStates, "motor_states", self.motors.append, 10)

    def call(self, service: str) -> Any:
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, service)
        assert client.wait_for_service(timeout_sec=10.0), service
        future = client.call_async(Trigger.Request())
        assert self.spin_until(future.done, 10.0), f"{service} did not answer"
        return future.result()

    def drive(self, volts: float, seconds: float) -> None:
        end = time.monotonic() + seconds
        self.spin_until(lambda: time.monotonic() > end, seconds + 5.0, every=lambda: self.send([volts] * 3))


@pytest.fixture
def hardware(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[str], HardwareHarness, Files]]:
    files = Files(tmp_path)
    proc = start(backend_env(files), "backend:=firstorder", f"can.feedback_timeout_s:={TIMEOUT_S}",
                 "can.angle_sensor_id:=7", "command_timeout_s:=2.0")
    h = HardwareHarness()
    try:
        assert h.spin_until(lambda: len(h.odom) > 0, 30.0), "the plant published no odometry"
        yield proc, h, files
    finally:
        h.close()
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=15)


def test_sim_backend_through_the_registry_reports_its_name_and_simulated_contacts():
    proc = start(None, "backend:=sim", "real_time_factor:=4.0")
    h = Harness()
    try:
        assert h.spin_until(lambda: bool(h.status) and bool(h.contacts), 30.0)
        assert h.status[-1].backend == "sim"
        assert h.contacts[-1].estimated is False
        assert len(h.joints[-1].name) == 5
    finally:
        h.close()
        proc.terminate()
        proc.wait(timeout=15)


def test_hardware_backend_publishes_measured_states_odometry_and_estimated_forces(hardware):
    proc, h, files = hardware
    m, r, v = PARAMS.motor, PARAMS.wheel_radius_m, 6.0
    h.drive(v, 2.0)  # the motor time constant J R / (n k_t)^2 is about 0.1 s: steady after 2 s
    omega = v / (m.torque_constant_nm_per_a * m.gear_ratio)  # no load: back EMF = V
    js = h.joints[-1]
    assert list(js.name) == ["rocker", "bogie", "wheel_front", "wheel_middle", "wheel_rear"]
    assert list(js.position)[:2] == [0.0, 0.0]
    assert list(js.velocity)[2:] == pytest.approx([omega] * 3, rel=1e-3)
    odom = h.odom[-1]
    assert odom.twist.twist.linear.x == pytest.approx(omega * r, rel=1e-3)  # v = omega r
    assert odom.pose.pose.position.x > 1.0 * omega * r
    cf = h.contacts[-1]
    assert cf.estimated is True
    assert [w.wheel for w in cf.wheels] == ["front", "middle", "rear"]
    assert sum(w.normal_force for w in cf.wheels) == pytest.approx(PARAMS.weight_n, rel=1e-9)  # flat, level
    assert all(math.isnan(w.slip) for w in cf.wheels)
    assert list(h.motors[-1].voltage) == [v, v, v]
    assert h.spin_until(lambda: bool(h.status), 5.0)
    assert h.status[-1].backend == "firstorder"
    reply = h.call("/plant/reset")
    assert reply.success is False
    assert "drives real wheels" in reply.message
    # Shutdown: zero commands reach the controllers before the bus is closed.
    proc.terminate()
    out, _ = proc.communicate(timeout=15)
    assert proc.returncode == 0, out
    events = files.log.read_text().splitlines()
    assert events[:2] == ["configure", "activate"]
    assert events[-3:] == ["zero", "deactivate", "close"]
    assert f"write {v:g} {v:g} {v:g}" in events


def _diag_error(h: HardwareHarness) -> str | None:
    from diagnostic_msgs.msg import DiagnosticStatus

    for msg in reversed(h.diag[-3:]):
        for s in msg.status:
            if s.level == DiagnosticStatus.ERROR:
                return str(s.message)
    return None


def test_feedback_loss_is_a_fault_until_feedback_returns_and_a_reset_is_requested(hardware):
    proc, h, files = hardware
    h.drive(6.0, 1.0)
    files.silence.touch()
    assert h.spin_until(lambda: _diag_error(h) is not None, 10.0, every=lambda: h.send([6.0] * 3))
    assert "no feedback from the wheel controllers" in (_diag_error(h) or "")
    h.drive(6.0, 0.3)
    assert list(h.motors[-1].voltage) == [0.0, 0.0, 0.0]  # held at 0 V while commands keep coming
    refused = h.call("/plant/reset_fault")
    assert refused.success is False and "fault persists" in refused.message
    files.silence.unlink()
    h.drive(6.0, 0.3)
    assert list(h.motors[-1].voltage) == [0.0, 0.0, 0.0]  # feedback alone does not clear the fault
    cleared = h.call("/plant/reset_fault")
    assert cleared.success is True, cleared.message
    h.drive(6.0, 0.5)
    assert list(h.motors[-1].voltage) == [6.0, 6.0, 6.0]
    assert h.spin_until(lambda: bool(h.diag) and _diag_error(h) is None, 5.0)
    proc.terminate()
    out, _ = proc.communicate(timeout=15)
    assert "backend fault: no feedback from the wheel controllers" in out
    assert "Traceback" not in out


def test_a_failing_write_is_a_fault_not_a_crash(hardware):
    proc, h, files = hardware
    files.send_fail.touch()
    assert h.spin_until(lambda: _diag_error(h) is not None, 10.0, every=lambda: h.send([3.0] * 3))
    assert "send failed" in (_diag_error(h) or "")
    h.drive(3.0, 0.5)
    assert proc.poll() is None
    files.send_fail.unlink()
    assert h.call("/plant/reset_fault").success is True
    h.drive(3.0, 0.5)
    assert list(h.motors[-1].voltage) == [3.0, 3.0, 3.0]


def _refused(*params: str, env: dict[str, str] | None = None) -> str:
    proc = start(env, *params)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2, out
    lines = out.strip().splitlines()
    assert len(lines) == 1, out
    return lines[0]


def test_an_unknown_backend_is_exit_status_2_and_one_line_naming_it_and_the_available_ones():
    line = _refused("backend:=warp")
    assert line.startswith("plant: error: parameter 'backend' = 'warp' is unknown; available: ")
    assert {"sim", "vesc", "odrive"} <= set(line.split("available: ")[1].split(", "))


@pytest.mark.parametrize(("param", "match"), [
    ("can.ids:=[1,2]", "parameter 'can.ids' has 2 entries, expected 3 (front, middle, rear)"),
    ("can.ids:=[1,1,2]", "parameter 'can.ids' = [1, 1, 2] must be distinct ids >= 0"),
    ("can.bitrate:=5", "parameter 'can.bitrate' = 5 is out of range [10000, 1000000]"),
    ("can.feedback_timeout_s:=0.0", "parameter 'can.feedback_timeout_s' = 0.0 is out of range [0.01, 10]"),
    ("physics_rate_hz:=5.0", "parameter 'physics_rate_hz' = 5.0 is out of range [100, 10000]"),
    ("can.ids:=[a]", "parameter 'can.ids': Trying to set parameter 'can.ids' to '['a']' of type 'STRING_ARRAY', "
                     "expecting type 'INTEGER_ARRAY'"),
])
def test_bad_can_parameters_are_refused_in_one_line(param, match):
    assert match in _refused(param)


def test_a_hardware_backend_runs_in_real_time_only(tmp_path):
    line = _refused("backend:=firstorder", "real_time_factor:=4.0", env=backend_env(Files(tmp_path)))
    assert "parameter 'real_time_factor' = 4: backend 'firstorder' runs in real time" in line
