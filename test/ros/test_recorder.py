"""The recorder as a real process on real DDS, recording a live plant (loopback-only namespace).

Every message a test subscriber received is compared with the bag, read by the project's
reader and by the independent one (mcap + mcap-ros2-support; sqlite3 + its CDR decoder).
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from ..conftest import VENV
from ..independent import read_bag_dir, read_mcap

LIB = VENV / "lib" / "rocker_bogie_sim"
PLANT, RECORDER = LIB / "plant", LIB / "recorder"
pytestmark = [pytest.mark.dds, pytest.mark.skipif(not RECORDER.exists(), reason="run `make setup` first")]
WHEELS = ["front", "middle", "rear"]
STREAMS = ("/joint_states", "/odom", "/contact_forces", "/motor_states")


def rclpy_plain(msg: Any) -> Any:
    """An rclpy message as dicts and lists (the same shape as the readers' plain forms)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {k: rclpy_plain(getattr(msg, k)) for k in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ == "array":
        return [rclpy_plain(x) for x in msg]
    if hasattr(msg, "tolist"):
        return msg.tolist()
    if isinstance(msg, bytes) and len(msg) == 1:
        return msg[0]
    return msg


class Proc:
    """A node process whose output is collected by a thread (so it never blocks on a full pipe)."""

    def __init__(self, args: list[str]) -> None:
        self.p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self) -> None:
        assert self.p.stdout is not None
        for line in self.p.stdout:
            self.lines.append(line)

    def wait_for(self, text: str, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if any(text in line for line in self.lines):
                return True
            if self.p.poll() is not None:
                break
            time.sleep(0.05)
        return any(text in line for line in self.lines)

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 20.0) -> int:
        if self.p.poll() is None:
            self.p.send_signal(sig)
        rc = self.p.wait(timeout=timeout_s)
        self._t.join(timeout=5)
        return rc

    @property
    def output(self) -> str:
        return "".join(self.lines)


class Harness:
    def __init__(self) -> None:
        import rclpy
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rocker_bogie_msgs.msg import ContactForces, MotorStates, WheelVoltages
        from sensor_msgs.msg import JointState

        import rocker_bogie_sim.ros  # noqa: F401  (AMENT_PREFIX_PATH)

        self.rclpy = rclpy
        self.WheelVoltages = WheelVoltages
        rclpy.init()
        self.node = rclpy.create_node("recorder_test")
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.node.create_publisher(WheelVoltages, "wheel_voltages", qos)
        self.got: dict[str, list[tuple[float, Any]]] = {t: [] for t in STREAMS}
        for topic, cls in zip(STREAMS, (JointState, Odometry, ContactForces, MotorStates), strict=True):
            self.node.create_subscription(cls, topic, lambda m, t=topic: self.got[t].append((time.monotonic(), m)),
                                          qos)

    def spin_for(self, seconds: float, volts: float | None = None) -> None:
        end = time.monotonic() + seconds
        last = 0.0
        while time.monotonic() < end:
            if volts is not None and time.monotonic() - last > 0.05:
                self.pub.publish(self.WheelVoltages(names=WHEELS, volts=[volts] * 3))
                last = time.monotonic()
            self.rclpy.spin_once(self.node, timeout_sec=0.01)

    def drive(self, seconds: float, volts: float | None = 9.5) -> None:
        """Wait for the plant's first joint state (30 s at most), then spin ``seconds`` more."""
        end = time.monotonic() + 30.0
        while not self.got["/joint_states"] and time.monotonic() < end:
            self.spin_for(0.05, volts)
        assert self.got["/joint_states"], "the plant published nothing"
        self.spin_for(seconds, volts)

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


@pytest.fixture(autouse=True)
def _own_domain(monkeypatch: pytest.MonkeyPatch) -> None:
    # /dev/shm is shared with other network namespaces on this machine: a domain of this run's
    # own keeps Fast DDS' shared-memory ports apart from any other DDS run at the same time.
    monkeypatch.setenv("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))


@pytest.fixture
def harness(_own_domain: None) -> Iterator[Harness]:
    h = Harness()
    try:
        yield h
    finally:
        h.close()


def start_recorder(out: Path, *args: str) -> Proc:
    rec = Proc([str(RECORDER), "-o", str(out), *args])
    assert rec.wait_for("recorder: recording", 30.0), rec.output
    return rec


def start_plant() -> Proc:
    return Proc([str(PLANT), "--ros-args", "-p", "command_timeout_s:=5.0", "--log-level", "warn"])


def stamp_ns(msg: Any) -> int:
    s = msg["header"]["stamp"]
    return s["sec"] * 1_000_000_000 + s["nanosec"]


def aligned(got: list[Any], bag: list[Any]) -> tuple[list[Any], list[Any]]:
    """Both sequences from the first message both have (discovery may lose the first few)."""
    bag_stamps = [stamp_ns(m) for m in bag]
    first = next(i for i, m in enumerate(got) if stamp_ns(m) in set(bag_stamps))
    j = bag_stamps.index(stamp_ns(got[first]))
    return got[first:], bag[j:]


def project_reader(path: Path) -> dict[str, list[Any]]:
    from rocker_bogie_sim.bag.convert import to_plain
    from rocker_bogie_sim.bag.reader import read_bag

    msgs, _, report = read_bag(path)
    assert report.complete, report.problems
    return {t: [to_plain(m) for _, m in v] for t, v in msgs.items()}


def test_round_trip_every_message_in_order_with_the_same_values(tmp_path, harness):
    bag = tmp_path / "bag"
    rec = start_recorder(bag, "--split-duration", "1")
    plant = start_plant()
    try:
        # 4 s: the recorder's subscriptions may match the plant's publishers a second or two after the test's
        # own (the plant has a dozen publishers to discover); 150 aligned messages are still there.
        harness.drive(4.0)
        assert any(harness.got[t] for t in STREAMS), plant.output
    finally:
        assert plant.stop() == 0, plant.output
    harness.spin_for(0.5)
    assert rec.stop() == 0, rec.output
    assert "dropped 0" in rec.output, rec.output
    assert len(list(bag.glob("bag_*.mcap"))) >= 3  # split every second, one metadata.yaml for all
    ours = project_reader(bag)
    other = {t: [m for _, m in v] for t, v in read_bag_dir(bag).items()}
    for topic in STREAMS:
        got = [rclpy_plain(m) for _, m in harness.got[topic]]
        assert len(got) > 150, f"{topic}: only {len(got)} received"
        g, b = aligned(got, ours[topic])
        # Discovery decides when each subscriber's stream starts; from there on nothing may be missing.
        assert len(g) >= 150, f"{topic}: the bag starts {len(got) - len(g)} messages late"
        assert g == b, f"{topic}: the bag differs from what was published"
        assert ours[topic] == other[topic], f"{topic}: the independent reader decodes other values"
    # The commands the test sent are there too, and the plant's 1 Hz topics.
    assert len(ours["/wheel_voltages"]) > 20
    assert ours["/wheel_voltages"][-1]["volts"] == [9.5] * 3
    assert ours["/plant_status"] and ours["/diagnostics"]
    assert other["/plant_status"] == ours["/plant_status"]


def test_sqlite3_storage_and_a_discovered_topic(tmp_path, harness):
    from geometry_msgs.msg import Twist

    bag = tmp_path / "bag"
    rec = start_recorder(bag, "--storage", "sqlite3", "--topics", "joint_states", "cmd_vel")
    pub = harness.node.create_publisher(Twist, "cmd_vel", 10)
    plant = start_plant()
    try:
        harness.drive(0.5, None)
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            t = Twist()
            t.linear.x = 0.16
            pub.publish(t)
            harness.spin_for(0.05)
    finally:
        assert plant.stop() == 0, plant.output
    harness.spin_for(0.3)
    assert rec.stop(signal.SIGTERM) == 0, rec.output
    assert sorted(p.name for p in bag.iterdir()) == ["bag_0.db3", "metadata.yaml"]
    ours = project_reader(bag)
    other = {t: [m for _, m in v] for t, v in read_bag_dir(bag).items()}
    assert set(ours) == {"/joint_states", "/cmd_vel"}
    assert ours == other
    assert ours["/cmd_vel"][-1]["linear"]["x"] == 0.16
    got = [rclpy_plain(m) for _, m in harness.got["/joint_states"]]
    g, b = aligned(got, ours["/joint_states"])
    assert g == b and len(g) > 150


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_leaves_a_readable_bag_losing_at_most_one_message_per_topic(tmp_path, harness, sig):
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "bag"
    rec = start_recorder(bag)
    plant = start_plant()
    try:
        harness.drive(3.0)
        t_signal = time.monotonic()
        rc = rec.stop(sig)
        harness.spin_for(0.3)
    finally:
        plant.stop()
    assert rc == 0, rec.output
    assert "Traceback" not in rec.output, rec.output
    assert (bag / "metadata.yaml").is_file()
    with AnyReader([bag]) as reader:  # rosbags' own reader: metadata, summary and index are whole
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert sum(1 for _ in reader.messages()) == sum(counts.values())
    ours = project_reader(bag)
    for topic in STREAMS:
        before = [rclpy_plain(m) for t, m in harness.got[topic] if t < t_signal]
        g, b = aligned(before, ours[topic])
        assert counts[topic] == len(ours[topic])
        bag_stamps = {stamp_ns(m) for m in b}
        missing = [m for m in g if stamp_ns(m) not in bag_stamps]
        assert len(missing) <= 1, f"{topic}: {len(missing)} messages received before the signal are not in the bag"


def test_sigkill_keeps_what_was_flushed(tmp_path, harness):
    from rocker_bogie_sim.bag.convert import to_plain
    from rocker_bogie_sim.bag.reader import read_bag
    from rocker_bogie_sim.bag.repair import reindex

    bag = tmp_path / "bag"
    rec = start_recorder(bag, "--flush-interval", "0.5")
    plant = start_plant()
    try:
        harness.drive(3.0)
        t_kill = time.monotonic()
        rec.stop(signal.SIGKILL)
        harness.spin_for(0.2)
    finally:
        plant.stop()
    assert not (bag / "metadata.yaml").exists()
    msgs, _, report = read_bag(bag)
    assert not report.complete and any("metadata.yaml" in p for p in report.problems), report.problems
    files = list(bag.rglob("*.mcap"))
    assert len(files) == 1
    other, clean = read_mcap(files[0])  # the independent reader reads the same part, then finds the cut
    assert not clean
    for topic in STREAMS:
        ours = [to_plain(m) for _, m in msgs[topic]]
        assert ours == [m for _, m in other[topic]]
        got = [rclpy_plain(m) for t, m in harness.got[topic]]
        g, b = aligned(got, ours)
        assert g[:len(b)] == b, f"{topic}: what the bag kept is not what was published"
        # Documented loss: at most the last flush interval (0.5 s) and the queue; 0.5 s more allowed.
        old = [rclpy_plain(m) for t, m in harness.got[topic] if t < t_kill - 1.0]
        assert old[len(got) - len(g):] == b[:len(old) - (len(got) - len(g))], f"{topic}: lost more than 1 s"
    meta = reindex(bag).meta  # whole again: rosbags' own reader and the independent one read it to the end
    assert meta["rosbag2_bagfile_information"]["message_count"] == sum(len(v) for v in msgs.values())
    again, _, report = read_bag(bag)
    assert report.complete, report.problems
    assert {t: len(v) for t, v in again.items()} == {t: len(v) for t, v in msgs.items()}
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == sum(len(v) for v in msgs.values())
    assert read_mcap(bag / "bag_0.mcap")[1]


def test_benchmark_short_run_loses_nothing(tmp_path):
    """The benchmark's correctness checks on 3 s (joint_states 1 kHz + 100 Hz topics); no timing asserted."""
    import sys

    script = Path(__file__).resolve().parents[2] / "scripts" / "bench_recorder.py"
    p = subprocess.run([sys.executable, str(script), "--duration-s", "3",
                        "--keep", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "no drops, every message in the bag in order" in p.stdout, p.stdout
    import re

    rows = re.findall(r"^\s*(/\w+)\s+published\s+(\d+) \(.*\), in the bag\s+(\d+)$", p.stdout, re.M)
    assert {t for t, _, _ in rows} >= {"/joint_states", "/odom", "/plant_status"}, p.stdout
    for topic, published, kept in rows:  # how many a loaded machine publishes varies; the bag keeps them all
        assert int(published) > 0 and kept == published, (topic, p.stdout)


@pytest.mark.parametrize(("args", "match"), [
    (["--queue-size", "0"], "--queue-size must be at least 1"),
    (["--split-size", "-1"], "--split-size must be positive"),
    (["--storage", "zip"], "invalid choice"),
    (["--meta", "novalue"], "use KEY=VALUE"),
])
def test_bad_options_are_refused(tmp_path, args, match):
    p = subprocess.run([str(RECORDER), "-o", str(tmp_path / "bag"), *args], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and match in p.stderr, p.stderr


def test_a_non_empty_output_folder_is_refused(tmp_path):
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "x").write_text("")
    p = subprocess.run([str(RECORDER), "-o", str(tmp_path / "bag")], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "not empty" in p.stderr and "Traceback" not in p.stderr, p.stderr
