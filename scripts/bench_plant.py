"""Benchmark of the plant node at 1 kHz physics and 100 Hz publishing, measured in one run.

    python scripts/bench_plant.py [--seconds 60] [--model planar|spatial] [-p NAME:=VALUE ...]
                                  [--floor] [--probe] [--env NAME=VALUE ...]
                                  [--alternate "LABEL:OPTIONS" --alternate ... --rounds N]

Starts ``plant`` as a process, drives it with the nominal voltage and prints: the CPU share
of one core (from /proc), the tick jitter (deviation of the tick interval from the 10 ms
period, p50 and p99, measured by the node itself and, as delivery jitter, at a subscriber),
the command delay the plant measures itself (from a command's arrival to the physics step it acts
from, p50 and p99 per 1 s period, on plant_status), the command-to-report latency (a voltage
change until motor_states reports it, p50 and p99: it includes the wait for the next 10 ms
publication) and the overruns the plant counted. Run it inside a loopback-only network namespace.

``--floor``: the machine's floor, side by side: a bare 100 Hz absolute-deadline sleep loop in Python
without ROS (``tick_floor.py``) runs in a process of its own during the plant's measurement, and
after it, the same loop while a second Python thread busy-loops (the GIL hand-off), at the default
and at a 0.5 ms switch interval. With ``-p realtime_priority:=N`` the loop beside the plant runs on
SCHED_FIFO N as the plant's loop thread does.
``--probe``: the plant's loop sleeps in the C probe of ``tick_floor.py`` (``plant_probe.py``), which
splits each tick's lateness into the kernel's wake-up and the wait for the GIL after it.
``--env NAME=VALUE``: an environment variable of the plant process (``plant_probe.py`` reads some).
``--alternate``: run each variant in turn, ``--rounds`` times (A, B, A, B ...), each with the base
options plus its own, and print the late-tick share of each round and the ratio of the variants'
medians, e.g.
``--alternate "si5:-p switch_interval_ms:=5" --alternate "si0.5:-p switch_interval_ms:=0.5"``.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from rocker_bogie_sim.ros import ensure_ament_environment

ensure_ament_environment()

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rocker_bogie_msgs.msg import MotorStates, PlantStatus, WheelVoltages  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tick_floor  # noqa: E402

WHEELS = {"planar": ["front", "middle", "rear"],
          "spatial": ["front_left", "front_right", "middle_left", "middle_right", "rear_left", "rear_right"]}


def cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                    help="a plant parameter (repeatable), e.g. -p publish_link_tf:=false")
    ap.add_argument("--model", choices=sorted(WHEELS), default="planar",
                    help="the plant's model (spatial: six wheels; default planar)")
    ap.add_argument("--floor", action="store_true",
                    help="measure the bare 100 Hz Python loop alongside (and with a busy thread after)")
    ap.add_argument("--probe", action="store_true", help="split the plant loop's lateness into wake-up and GIL wait")
    ap.add_argument("--env", action="append", default=[], metavar="NAME=VALUE",
                    help="an environment variable of the plant process (repeatable)")
    ap.add_argument("--alternate", action="append", default=[], metavar="LABEL:OPTIONS",
                    help="a variant: its label, a colon, and options added to the base ones (repeatable)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of the --alternate variants (default 3)")
    return ap


def measure(args: argparse.Namespace) -> dict[str, Any]:
    """One run of the plant node (and of the floor loop beside it, with --floor); returns the figures."""
    wheels = WHEELS[args.model]
    params = [arg for p in args.param for arg in ("-p", p)]
    if args.model != "planar":
        params += ["-p", f"model:={args.model}"]
    env = dict(os.environ) | dict(e.partition("=")[::2] for e in args.env)
    probe_file = None
    if args.probe:
        probe_file = Path(tempfile.mkstemp(prefix="rbs_probe_", suffix=".json")[1])
        env["RBS_PROBE_OUT"] = str(probe_file)
        command = [sys.executable, str(Path(__file__).resolve().parent / "plant_probe.py")]
    else:
        command = [sys.executable, "-m", "rocker_bogie_sim.ros.plant_node"]
    plant = subprocess.Popen([*command, "--ros-args", *params, "--log-level", "warn"], env=env)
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
    floor: subprocess.Popen[str] | None = None
    try:
        while not arrivals:
            pub.publish(WheelVoltages(names=wheels, volts=[9.5] * len(wheels)))
            rclpy.spin_once(node, timeout_sec=0.05)
        time.sleep(1.0)
        if args.floor:  # the bare loop in a process of its own, over the same seconds as the plant
            floor = subprocess.Popen([sys.executable, str(Path(tick_floor.__file__)), "--json",
                                      "--seconds", str(args.seconds), *_fifo(args)], stdout=subprocess.PIPE, text=True)
        arrivals.clear()
        status.clear()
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
    result: dict[str, Any] = {"args": args, "arrivals": arrivals, "status": status, "latencies": latencies,
                              "cpu_share": (cpu1 - cpu0) / (wall1 - wall0), "wall_s": wall1 - wall0}
    if floor is not None:
        out, _ = floor.communicate(timeout=args.seconds + 30)
        result["floor"] = json.loads(out)
        result["floor_busy"] = [tick_floor_run(min(args.seconds, 10.0), si) for si in (None, 0.5)]
    if probe_file is not None:
        data = json.loads(probe_file.read_text() or "{}")
        probe_file.unlink()
        if data:  # the ticks of the measured seconds
            inside = [k for k, r in enumerate(data["runs"]) if wall0 <= r <= wall1]
            first, last = inside[0], inside[-1] + 1
            runs = data["runs"][first:last]
            result["probe"] = tick_floor.summarize(data["deadline"][first:last], data["woke"][first:last], runs)
            work = [(e - r) * 1e3 for r, e in zip(runs, data["end"][first:last], strict=False)]
            result["probe"]["work"] = {"p50": float(np.percentile(work, 50)), "p99": float(np.percentile(work, 99)),
                                       "max": max(work)}
            result["probe"]["switch_interval_ms"] = data["switch_interval_ms"]
            result["probe"]["threads"] = data.get("threads", {})
            rq = data["wake_runqueue_ms"][first:last]
            result["probe"]["wake_runqueue"] = {"p50": float(np.percentile(rq, 50)),
                                                "p99": float(np.percentile(rq, 99)), "max": max(rq)}
            result["probe"]["phases"] = {k: v[first:last] for k, v in data.get("phases", {}).items()}
    return result


def _fifo(args: argparse.Namespace) -> list[str]:
    """The floor loop's SCHED_FIFO option: the plant's realtime_priority, if one is given."""
    prio = [p.split(":=", 1)[1] for p in args.param if p.startswith("realtime_priority:=")]
    return ["--fifo", prio[-1]] if prio and int(prio[-1]) > 0 else []


def tick_floor_run(seconds: float, switch_interval_ms: float | None) -> dict[str, Any]:
    """The floor loop with a busy Python thread beside it, in a process of its own."""
    extra = [] if switch_interval_ms is None else ["--switch-interval-ms", str(switch_interval_ms)]
    out = subprocess.run([sys.executable, str(Path(tick_floor.__file__)), "--json", "--busy-thread",
                          "--seconds", str(seconds), *extra], capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def late_share(result: dict[str, Any]) -> float:
    """The share of the plant's ticks more than 2 ms off their period (whole run, from plant_status)."""
    status = result["status"]
    if not status:
        return float("nan")
    first, last = status[0], status[-1]
    ticks = last.ticks - first.ticks
    return (last.ticks_late_2ms - first.ticks_late_2ms) / ticks if ticks > 0 else float("nan")


def report(result: dict[str, Any]) -> None:
    args = result["args"]
    status, arrivals, latencies = result["status"], result["arrivals"], result["latencies"]
    gaps = np.diff(np.array(arrivals)) * 1000.0
    jitter = np.abs(gaps - 10.0)
    lat = np.array(latencies) * 1000.0
    overruns = status[-1].overruns if status else -1
    rtf = status[-1].real_time_factor if status else float("nan")
    options = list(args.param) + list(args.env)
    print(f"plant ({args.model}) at 1 kHz physics / 100 Hz publishing, {result['wall_s']:.0f} s measured"
          + (f" ({', '.join(options)})" if options else "") + ":")
    print(f"  CPU: {100 * result['cpu_share']:.1f} % of one core")
    ticks = status[1:] or status  # the first period may hold the start-up
    p99s = [s.tick_jitter_p99_ms for s in ticks]
    print(f"  tick jitter in the node (|tick interval - 10 ms| per 1 s period): p50 "
          f"{np.median([s.tick_jitter_p50_ms for s in ticks]):.3f} ms; p99 median over periods "
          f"{np.median(p99s):.3f} ms, in 95 % of periods <= {np.percentile(p99s, 95):.3f} ms, worst period "
          f"{max(p99s):.3f} ms ({len(ticks)} periods)")
    if len(status) > 1:
        share = 100.0 * late_share(result)
        n = status[-1].ticks - status[0].ticks
        print(f"  measured seconds: {round(share * n / 100)} of {n} ticks off by more than 2 ms ({share:.3f} %): "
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
    if len(lat):
        print(f"  command-to-report latency (until motor_states shows it; publishing every 10 ms): p50 "
              f"{np.percentile(lat, 50):.2f} ms, p99 {np.percentile(lat, 99):.2f} ms ({len(lat)} steps)")
    print(f"  overruns: {overruns}; real-time factor {rtf:.4f}")
    if "probe" in result:
        pr = result["probe"]
        print(f"  the plant loop's ticks, probed (switch interval {pr['switch_interval_ms']:.2f} ms):")
        print(_indent(tick_floor.describe(pr)))
        q = pr["wake_runqueue"]
        print(f"    of the lateness, waiting on a run queue (preempted): p50 {q['p50']:.3f}, p99 {q['p99']:.3f}, "
              f"max {q['max']:.3f} ms")
        w = pr["work"]
        print(f"    work per tick (physics and publishing): p50 {w['p50']:.3f}, p99 {w['p99']:.3f}, "
              f"max {w['max']:.3f} ms")
        threads = sorted(pr.get("threads", {}).items(), key=lambda kv: -kv[1])
        busy = [f"{name} {cpu:.2f}" for name, cpu in threads if cpu > 0.0]
        print(f"    CPU seconds of the plant's threads (whole process life): {', '.join(busy)}")
        phases = pr.get("phases", {})
        if phases.get("tick"):
            tick = np.array(phases["tick"])
            slow = tick >= np.percentile(tick, 99)
            print(f"    the tick's parts (ms): p50 / p99 / mean of the slowest 1 % of ticks ({int(slow.sum())}):")
            for name, values in phases.items():
                v = np.array(values[:len(tick)])
                print(f"      {name:10s} {np.percentile(v, 50):7.3f} {np.percentile(v, 99):7.3f} "
                      f"{v[slow[:len(v)]].mean():7.3f}")
    if "floor" in result:
        fifo = result["floor"].get("fifo") or 0
        print("  the machine's floor, bare 100 Hz Python loop (no ROS) in a process beside the plant, same seconds"
              + (f", on SCHED_FIFO {fifo} as the plant's loop:" if fifo else ":"))
        print(_indent(tick_floor.describe(result["floor"])))
        for busy in result["floor_busy"]:
            print(f"  the same loop after the plant, with a busy Python thread beside it, switch interval "
                  f"{busy['switch_interval_ms']:.2f} ms ({busy['ticks']} ticks):")
            print(_indent(tick_floor.describe(busy)))
    print(f"  load average at the end (1, 5, 15 min): {', '.join(f'{v:.2f}' for v in os.getloadavg())} "
          f"on {os.cpu_count()} cores")


def _indent(text: str) -> str:
    return "\n".join("    " + line for line in text.splitlines())


def main(argv: list[str] | None = None) -> int:
    ap = parser()
    args = ap.parse_args(argv)
    variants: list[tuple[str, argparse.Namespace]] = []
    base = list(sys.argv[1:] if argv is None else argv)
    base = [a for i, a in enumerate(base) if a != "--alternate" and (i == 0 or base[i - 1] != "--alternate")]
    for spec in args.alternate:
        label, sep, extra = spec.partition(":")
        if not sep or not label:
            ap.error(f"--alternate {spec!r}: expected LABEL:OPTIONS")
        v = ap.parse_args(base + shlex.split(extra))
        variants.append((label, v))
    rclpy.init()
    try:
        if not variants:
            report(measure(args))
            return 0
        shares: dict[str, list[float]] = {label: [] for label, _ in variants}
        for r in range(args.rounds):
            for label, v in variants:
                result = measure(v)
                print(f"-- round {r + 1} of {args.rounds}, variant {label}")
                report(result)
                shares[label].append(late_share(result))
        print(f"alternating {len(variants)} variants, {args.rounds} rounds of {args.seconds:.0f} s each "
              f"(load average now {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores):")
        medians = {label: float(np.median(s)) for label, s in shares.items()}
        for label, s in shares.items():
            print(f"  {label}: ticks over 2 ms per round {', '.join(f'{100 * x:.2f} %' for x in s)}; "
                  f"median {100 * medians[label]:.2f} %")
        first = variants[0][0]
        for label in list(shares)[1:]:
            ratio = medians[first] / medians[label] if medians[label] > 0 else float("inf")
            print(f"  ratio of medians, {first} / {label}: {ratio:.2f}")
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
