"""The live demo (``make run``): plant + controller + a scripted drive at 0.16 m/s.

Starts ``plant`` (sim backend, a terrain with a slope and a step) and ``controller`` as real
processes, commands 0.16 m/s on cmd_vel, prints a live status line (simulated time, x, speed,
real-time factor), stops everything cleanly after ``--duration`` seconds and writes the
thesis-style plots of the run. Run it inside a loopback-only network namespace.
"""

from __future__ import annotations

import argparse
import math
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from rocker_bogie_sim.ros import ensure_ament_environment

ensure_ament_environment()

import rclpy  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rocker_bogie_msgs.msg import ContactForces, MotorStates, PlantStatus  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from rocker_bogie_sim.analysis.run_data import trajectory_from_messages  # noqa: E402
from rocker_bogie_sim.errors import RockerBogieError  # noqa: E402
from rocker_bogie_sim.physics.params import default_config_path, load_params  # noqa: E402
from rocker_bogie_sim.physics.settle import settle  # noqa: E402
from rocker_bogie_sim.physics.terrain import parse_terrain  # noqa: E402
from rocker_bogie_sim.ros.spin import interrupt  # noqa: E402


def default_terrain() -> str:
    return f"profile:{default_config_path().parent / 'terrains' / 'demo.csv'}"


class Recorder:
    """Every message of the four topics the plots need (joined on their stamps afterwards)."""

    def __init__(self, node: Any) -> None:
        self.odom: list[Any] = []
        self.joints: list[Any] = []
        self.contacts: list[Any] = []
        self.motors: list[Any] = []
        self.status: Any = None
        node.create_subscription(JointState, "joint_states", self.joints.append, 10)
        node.create_subscription(ContactForces, "contact_forces", self.contacts.append, 10)
        node.create_subscription(MotorStates, "motor_states", self.motors.append, 10)
        node.create_subscription(PlantStatus, "plant_status", lambda m: setattr(self, "status", m), 10)
        node.create_subscription(Odometry, "odom", self.odom.append, 10)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="demo", description=__doc__)
    ap.add_argument("--duration", type=float, default=30.0, help="seconds of driving (default 30)")
    ap.add_argument("--speed", type=float, default=0.16, help="commanded speed (m/s)")
    ap.add_argument("--terrain", default=None, help="terrain spec (default: config/terrains/demo.csv)")
    ap.add_argument("--out", default="out/demo", help="folder for the plots")
    ap.add_argument("--record", metavar="DIR", default=None,
                    help="record the run with the recorder to DIR/bag and analyse it into DIR/analysis "
                         "(default: runs/<date-time>)")
    ap.add_argument("--no-record", action="store_true", help="do not record the run")
    ap.add_argument("--backend", choices=("sim", "vesc", "odrive"), default="sim",
                    help="sim: the bond-graph plant in the node; vesc/odrive: the plant node drives the CAN "
                         "emulator's controllers over udp_multicast (hardware in the loop without hardware)")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.duration) and 1.0 <= args.duration <= 3600.0):
        print(f"demo: error: --duration {args.duration} is out of range: use 1 ... 3600 s", file=sys.stderr)
        return 2
    spec = args.terrain or default_terrain()
    try:
        terrain = parse_terrain(spec)
        params = load_params()
    except RockerBogieError as exc:
        print(f"demo: error: {exc}", file=sys.stderr)
        return 2
    record = None if args.no_record else Path(args.record or f"runs/{time.strftime('%Y%m%d-%H%M%S')}")
    recorder = start_recorder(record / "bag", spec) if record is not None else None
    procs: list[subprocess.Popen[str]] = []
    plant_args = ["-p", f"terrain:={spec}"]
    if args.backend != "sim":
        emulator = start_emulator(args.backend, spec)
        if emulator is None:
            return 1
        procs.append(emulator)
        plant_args = ["-p", f"backend:={args.backend}", "-p", "can.interface:=udp_multicast", "-p",
                      f"can.channel:={CAN_CHANNEL}", "-p", "can.ids:=[1,2,3]", "-p",
                      f"can.angle_sensor_id:={ANGLE_SENSOR_ID}", "-p", "can.feedback_timeout_s:=0.5"]
    procs += [subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.plant_node", "--ros-args", *plant_args,
                                "--log-level", "warn"], text=True),
              subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.controller_node", "--ros-args",
                                "--log-level", "warn"], text=True)]
    rclpy.init()
    node = rclpy.create_node("demo_driver")
    rec = Recorder(node)
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    drive = Twist()
    drive.linear.x = args.speed
    tty = sys.stdout.isatty()
    via = "" if args.backend == "sim" else f" over CAN ({args.backend} emulator, udp_multicast)"
    print(f"demo: plant + controller{via} on {terrain.spec}, driving at {args.speed:g} m/s for {args.duration:g} s")
    try:
        start = time.monotonic()
        while not rec.odom and time.monotonic() - start < 60.0:
            rclpy.spin_once(node, timeout_sec=0.05)
        if not rec.odom:
            print("demo: error: the plant did not start (no odometry within 60 s)", file=sys.stderr)
            return 1
        t_start = time.monotonic()
        last_cmd = last_print = 0.0
        while time.monotonic() - t_start < args.duration:
            now = time.monotonic()
            if now - last_cmd >= 0.05:
                pub.publish(drive)
                last_cmd = now
            rclpy.spin_once(node, timeout_sec=0.01)
            if now - last_print >= (0.5 if tty else 5.0) and rec.odom:
                odom = rec.odom[-1]
                st = rec.status
                line = (f"t_sim {st.sim_time if st else 0.0:7.2f} s | x {odom.pose.pose.position.x:6.3f} m | "
                        f"v {100 * odom.twist.twist.linear.x:5.1f} cm/s | rtf {st.real_time_factor if st else 0:4.2f}")
                print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)
                last_print = now
        if tty:
            print()
        for _ in range(5):  # the last command is always a stop
            pub.publish(Twist())
            rclpy.spin_once(node, timeout_sec=0.02)
    except KeyboardInterrupt:
        pub.publish(Twist())
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
        if recorder is not None:
            stop_recorder(recorder)
        node.destroy_node()
        rclpy.try_shutdown()
    origin = (0.0, 0.0)
    if args.backend != "sim":  # wheel odometry starts at 0: put it at the emulated rover's start pose
        g = settle(params, terrain, 0.0).points["G"]
        origin = (float(g[0]), float(g[1]))
    traj, _ = trajectory_from_messages(rec.odom, rec.joints, rec.contacts, rec.motors, params, origin)
    from rocker_bogie_sim.analysis.sim_plots import save_all

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    paths = save_all(traj, params, terrain, out)
    print(f"demo: {traj['t'][-1]:.1f} s recorded, x_G {traj['x_G'][0]:.2f} -> {traj['x_G'][-1]:.2f} m; wrote "
          + ", ".join(str(p) for p in paths))
    if record is not None:
        return analyse_recording(record, params)
    return 0


CAN_CHANNEL = "239.74.163.2"
ANGLE_SENSOR_ID = 0x7F0


def start_emulator(protocol: str, terrain_spec: str) -> subprocess.Popen[str] | None:
    """The CAN emulator of the rover's controllers (the bond-graph plant behind them), once it is ready."""
    proc = subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.hal.emulator", "--protocol", protocol,
                             "--interface", "udp_multicast", "--channel", CAN_CHANNEL, "--ids", "1,2,3",
                             "--angle-sensor-id", hex(ANGLE_SENSOR_ID), "--terrain", terrain_spec],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    ready = proc.stdout.readline()
    if not ready.startswith("ready"):
        print(f"demo: error: the CAN emulator did not start: {ready.strip() or 'no output'}", file=sys.stderr)
        proc.kill()
        return None
    print(f"demo: {ready.strip()}")
    return proc


def start_recorder(bag: Path, terrain_spec: str, scenario: str = "demo",
                   topics: list[str] | None = None) -> subprocess.Popen[str]:
    """The recorder as its own process (``topics``: its default topics if None); returns once it has
    subscribed (it prints a line then)."""
    bag.parent.mkdir(parents=True, exist_ok=True)
    proc = subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.recorder_node", "-o", str(bag), "--meta",
                             f"scenario={scenario}", f"terrain={terrain_spec}",
                             *(["--topics", *topics] if topics else []), "--ros-args", "--log-level", "warn"],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    print(line.rstrip())
    return proc


def stop_recorder(proc: subprocess.Popen[str]) -> None:
    out = interrupt(proc, 60.0)
    if out.strip():
        print(out.rstrip())


def analyse_recording(record: Path, params: Any) -> int:
    from rocker_bogie_sim.analysis.report import analyze
    from rocker_bogie_sim.analysis.run_data import RunLoadError, load_run

    try:
        run = load_run(record / "bag", params)
    except RunLoadError as exc:
        print(f"demo: error: the recording cannot be read: {exc}", file=sys.stderr)
        return 1
    paths, _ = analyze(run, params, record / "analysis")
    print(f"demo: recorded to {record / 'bag'} ({run.report.describe() if run.report else ''}); analysis: "
          f"{len(paths)} files in {record / 'analysis'} (rocker-bogie analyze {record})")
    return 0 if run.report is None or run.report.complete else 1


if __name__ == "__main__":
    sys.exit(main())
