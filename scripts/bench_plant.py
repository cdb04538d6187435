"""Benchmark of the plant node at 1 kHz physics and 100 Hz publishing, measured in one run.

    python scripts/bench_plant.py [--seconds 60] [--model planar|spatial]

Starts ``plant`` as a process, drives it with the nominal voltage and prints: the CPU share
of one core (from /proc), the tick jitter (deviation of the tick interval from the 10 ms
period, p50 and p99, measured by the node itself and, as delivery jitter, at a subscriber),
the command delay the plant measures itself (from a command's arrival to the physics step it acts
from, p50 and p99 per 1 s period, on plant_status), the command-to-report latency (a voltage
change until motor_states reports it, p50 and p99: it includes the wait for the next 10 ms
publication) and the overruns the plant counted. Run it inside a loopback-only network namespace.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from typing import Any

from rocker_bogie_sim.ros import ensure_ament_environment

ensure_ament_environment()

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rocker_bogie_msgs.msg import MotorStates, PlantStatus, WheelVoltages  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

WHEELS = {"planar": ["front", "middle", "rear"],
          "spatial": ["front_left", "front_right", "middle_left", "middle_right", "rear_left", "rear_right"]}


def cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                    help="a plant parameter (repeatable), e.g. -p publish_link_tf:=false")
    ap.add_argument("--model", choices=sorted(WHEELS), default="planar",
                    help="the plant's model (spatial: six wheels; default planar)")
    args = ap.parse_args(argv)
    wheels = WHEELS[args.model]
    params = [arg for p in args.param for arg in ("-p", p)]
    if args.model != "planar":
        params += ["-p", f"model:={args.model}"]
    plant = subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.plant_node", "--ros-args", *params,
                              "--log-level", "warn"])
    rclpy.init()
    node = rclpy.create_node("bench_plant")
    pub = node.create_publisher(WheelVoltages, "wheel_voltages", QoSProfile(depth=1,
                                                                         reliability=ReliabilityPolicy.RELIABLE))
    arrivals: list[float] = []
    status: list[PlantStatus] = []
    seen_volts: list[tuple[float, float]] = []
    node.create_subscription(JointState, "joint_states", lambda m: arrivals.append(time.monotonic()), 100)
    node.create_subscription(PlantStatus, "plant_status", status.append, 10)
    def on_motor(m: Any) -> None:
        seen_volts.append((time.monotonic(), float(m.voltage[0])))

    node.create_subscription(MotorStates, "motor_states", on_motor, 100)
    try:
        while not arrivals:
            pub.publish(WheelVoltages(names=wheels, volts=[9.5] * len(wheels)))
            rclpy.spin_once(node, timeout_sec=0.05)
        time.sleep(1.0)
        arrivals.clear()
        cpu0, wall0 = cpu_seconds(plant.pid), time.monotonic()
        latencies: list[float] = []
        level = 9.5
        next_cmd = time.monotonic()
        next_step = time.monotonic() + 0.5
        pending: tuple[float, float] | None = None
        while time.monotonic() - wall0 < args.seconds:
            now = time.monotonic()
            if now >= next_step and pending is None:
                level = 9.0 if level == 9.5 else 9.5  # a voltage step, then measure when it shows
                pending = (now, level)
                seen_volts.clear()
                next_step = now + 0.5
            if now >= next_cmd or (pending is not None and pending[0] == now):
                pub.publish(WheelVoltages(names=wheels, volts=[level] * len(wheels)))
                next_cmd = now + 0.05
            rclpy.spin_once(node, timeout_sec=0.002)
            if pending is not None:
                hit = next((t for t, v in seen_volts if abs(v - pending[1]) < 1e-9), None)
                if hit is not None:
                    latencies.append(hit - pending[0])
                    pending = None
        cpu1, wall1 = cpu_seconds(plant.pid), time.monotonic()
    finally:
        plant.terminate()
        plant.wait(timeout=15)
        node.destroy_node()
        rclpy.try_shutdown()
    gaps = np.diff(np.array(arrivals)) * 1000.0
    jitter = np.abs(gaps - 10.0)
    lat = np.array(latencies) * 1000.0
    overruns = status[-1].overruns if status else -1
    rtf = status[-1].real_time_factor if status else float("nan")
    print(f"plant ({args.model}) at 1 kHz physics / 100 Hz publishing, {wall1 - wall0:.0f} s measured"
          + (f" ({', '.join(args.param)})" if args.param else "") + ":")
    print(f"  CPU: {100 * (cpu1 - cpu0) / (wall1 - wall0):.1f} % of one core")
    ticks = status[2:] or status  # skip the start-up periods
    p99s = [s.tick_jitter_p99_ms for s in ticks]
    print(f"  tick jitter in the node (|tick interval - 10 ms| per 1 s period): p50 "
          f"{np.median([s.tick_jitter_p50_ms for s in ticks]):.3f} ms; p99 median over periods "
          f"{np.median(p99s):.3f} ms, in 95 % of periods <= {np.percentile(p99s, 95):.3f} ms, worst period "
          f"{max(p99s):.3f} ms ({len(ticks)} periods)")
    if status:
        last = status[-1]
        share = 100.0 * last.ticks_late_2ms / max(last.ticks, 1)
        print(f"  whole run: {last.ticks_late_2ms} of {last.ticks} ticks off by more than 2 ms ({share:.3f} %): "
              f"p99 jitter {'<' if share < 1.0 else '>='} 2 ms")
    print(f"  delivery jitter at a subscriber (joint_states inter-arrival - 10 ms): p50 "
          f"{np.percentile(jitter, 50):.3f} ms, p99 {np.percentile(jitter, 99):.3f} ms ({len(gaps)} intervals)")
    timed = [st for st in ticks if st.command_delay_p99_ms > 0.0]  # 0: no command in the period
    if timed:
        d50 = [st.command_delay_p50_ms for st in timed]
        d99 = [st.command_delay_p99_ms for st in timed]
        print(f"  command delay in the plant (arrival to the physics step it acts from, per 1 s period): p50 median "
              f"{np.median(d50):.3f} ms; p99 median {np.median(d99):.3f} ms, worst period {max(d99):.3f} ms "
              f"({len(timed)} periods; one physics period = 1 ms)")
    print(f"  command-to-report latency (until motor_states shows it; publishing every 10 ms): p50 "
          f"{np.percentile(lat, 50):.2f} ms, p99 {np.percentile(lat, 99):.2f} ms ({len(lat)} steps)")
    print(f"  overruns: {overruns}; real-time factor {rtf:.4f}")
    print(f"  load average at the end (1, 5, 15 min): {', '.join(f'{v:.2f}' for v in os.getloadavg())} "
          f"on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
