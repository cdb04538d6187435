"""Benchmark of the recorder: joint_states at 1 kHz plus the other plant topics at 100 Hz.

    python scripts/bench_recorder.py [--duration-s 300] [--storage mcap] [--keep DIR]

Starts ``recorder`` as its own process and publishes from this one, paced by a 1 ms timer
(whatever is due is published, so the counts are exact): joint_states at 1 kHz; odom,
contact_forces, motor_states and wheel_voltages at 100 Hz; plant_status and /diagnostics at
1 Hz. Each message carries its sequence number in header.frame_id. At the end the recorder
is stopped with SIGINT and the bag is read back: every published message must be in it, in
order. Prints the recorder's CPU share of one core (from /proc), its peak memory, the drops
it counted and what the bag holds. Exit status 1 if a message is missing or was dropped.
Run it inside a loopback-only network namespace.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from rocker_bogie_sim.ros import ensure_ament_environment

ensure_ament_environment()

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rocker_bogie_msgs.msg import ContactForces, MotorStates, PlantStatus, WheelContact, WheelVoltages  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from rocker_bogie_sim.bag.reader import read_bag  # noqa: E402
from rocker_bogie_sim.ros.spin import interrupt  # noqa: E402

WHEELS = ["front", "middle", "rear"]
JOINTS = ["rocker", "bogie", "wheel_front", "wheel_middle", "wheel_rear"]


def cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mb(pid: int) -> float:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def make_messages() -> dict[str, tuple[Any, float, Any]]:
    """topic -> (class, rate Hz, function seq -> message)."""
    def js(k: int) -> JointState:
        m = JointState(name=JOINTS, position=[0.001 * k] * 5, velocity=[1.0] * 5, effort=[0.5] * 5)
        m.header.frame_id = str(k)
        return m

    def odom(k: int) -> Odometry:
        m = Odometry(child_frame_id="base_link")
        m.header.frame_id = str(k)
        m.pose.pose.position.x = 0.0016 * k
        return m

    def contacts(k: int) -> ContactForces:
        m = ContactForces(wheels=[WheelContact(wheel=w, normal_force=57.0, tangential_force=1.0, contact_angle=0.0,
                                               slip=0.001, in_contact=True) for w in WHEELS])
        m.header.frame_id = str(k)
        return m

    def motors(k: int) -> MotorStates:
        m = MotorStates(names=WHEELS, current=[0.2] * 3, torque=[0.1] * 3, voltage=[9.5] * 3)
        m.header.frame_id = str(k)
        return m

    def volts(k: int) -> WheelVoltages:
        m = WheelVoltages(names=WHEELS, volts=[9.5] * 3)
        m.header.frame_id = str(k)
        return m

    def status(k: int) -> PlantStatus:
        m = PlantStatus(backend="sim", sim_time=float(k), real_time_factor=1.0, ticks=k)
        m.header.frame_id = str(k)
        return m

    def diag(k: int) -> DiagnosticArray:
        m = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.OK, name="plant", message="running",
                                                     values=[KeyValue(key="sim_time_s", value=str(k))])])
        m.header.frame_id = str(k)
        return m

    return {"/joint_states": (JointState, 1000.0, js), "/odom": (Odometry, 100.0, odom),
            "/contact_forces": (ContactForces, 100.0, contacts), "/motor_states": (MotorStates, 100.0, motors),
            "/wheel_voltages": (WheelVoltages, 100.0, volts), "/plant_status": (PlantStatus, 1.0, status),
            "/diagnostics": (DiagnosticArray, 1.0, diag)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration-s", type=float, default=300.0, help="seconds of publishing (default 300)")
    ap.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    ap.add_argument("--keep", metavar="DIR", help="write the bag to DIR/bag and keep it (default: a temp folder)")
    args = ap.parse_args(argv)
    tmp = None if args.keep else tempfile.TemporaryDirectory(prefix="bench_recorder_")
    root = Path(args.keep or tmp.name)  # type: ignore[union-attr]
    bag = root / "bag"
    rec = subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.recorder_node", "-o", str(bag),
                            "--storage", args.storage, "--ros-args", "--log-level", "warn"],
                           stdout=subprocess.PIPE, text=True)
    assert rec.stdout is not None
    rec.stdout.readline()  # "recorder: recording ..."
    rclpy.init()
    node = rclpy.create_node("bench_recorder")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    topics = make_messages()
    pubs = {t: node.create_publisher(cls, t, qos) for t, (cls, _, _) in topics.items()}
    sent = dict.fromkeys(topics, 0)
    out = ""
    try:
        end = time.monotonic() + 30.0
        while any(p.get_subscription_count() == 0 for p in pubs.values()) and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        if any(p.get_subscription_count() == 0 for p in pubs.values()):
            print("bench_recorder: error: the recorder did not subscribe within 30 s", file=sys.stderr)
            return 1
        time.sleep(0.5)  # let every match settle both ways
        t0 = time.monotonic()
        cpu0 = cpu_seconds(rec.pid)
        peak_rss = rss_mb(rec.pid)
        next_rss = t0 + 1.0

        def tick() -> None:
            elapsed = time.monotonic() - t0
            if elapsed > args.duration_s:
                return
            for t, (_, rate, make) in topics.items():
                due = int(elapsed * rate) + 1
                while sent[t] < due:
                    pubs[t].publish(make(sent[t]))
                    sent[t] += 1

        timer = node.create_timer(0.001, tick)
        while time.monotonic() - t0 < args.duration_s:
            rclpy.spin_once(node, timeout_sec=0.01)
            if time.monotonic() >= next_rss:
                peak_rss = max(peak_rss, rss_mb(rec.pid))
                next_rss += 1.0
        wall = time.monotonic() - t0
        cpu = cpu_seconds(rec.pid) - cpu0
        timer.cancel()
        end = time.monotonic() + 1.0
        while time.monotonic() < end:  # deliver what is in flight
            rclpy.spin_once(node, timeout_sec=0.01)
    finally:
        out = interrupt(rec, 120.0)
        node.destroy_node()
        rclpy.try_shutdown()
    msgs, _, report = read_bag(bag)
    total = sum(sent.values())
    print(f"recorder benchmark ({args.storage}), {wall:.0f} s of publishing, {total} messages "
          f"({total / wall:.0f} msg/s):")
    print(f"  recorder CPU: {100 * cpu / wall:.1f} % of one core; peak RSS {peak_rss:.0f} MB")
    print(f"  recorder: {out.strip().splitlines()[-1] if out.strip() else '(no output)'}")
    missing = 0
    for t in topics:
        got = [m.header.frame_id for _, m in msgs.get(t, [])]
        ok = got == [str(k) for k in range(sent[t])]
        lost = sent[t] - len(got)
        missing += max(lost, 0) + (0 if ok else 1)
        print(f"  {t:<16} published {sent[t]:>7} ({sent[t] / wall:7.1f} Hz), in the bag {len(got):>7}"
              + ("" if ok else f"  MISMATCH: {lost} missing or out of order"))
    size = sum(f.stat().st_size for f in report.files)
    print(f"  bag: {size / 1e6:.1f} MB in {len(report.files)} file(s), {report.describe()}")
    drops_ok = "dropped 0;" in out
    print(f"  result: {'no drops, every message in the bag in order' if missing == 0 and drops_ok else 'FAILED'}")
    if tmp is not None:
        tmp.cleanup()
    return 0 if missing == 0 and drops_ok and report.complete else 1


if __name__ == "__main__":
    sys.exit(main())
