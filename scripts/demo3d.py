"""The spatial live demo (``make run``): the spatial plant + the corner-steering controller, a scripted
drive with turns over a rock (straight, left turn, straight, right turn, on the spot).

    python scripts/demo3d.py [--duration 20] [--out out/demo3d]

Starts ``plant`` (``model:=spatial``) and ``controller`` (``model:=spatial``) as real processes,
sends the cmd_vel script, prints a status line per second and writes ``track.png`` (the path seen
from above with the rock, the commanded and measured yaw rate, the steering angles) and
``track.csv`` from the odometry and joint_states it received. Run it inside a loopback-only network
namespace.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from pathlib import Path

from rocker_bogie_sim.ros import ensure_ament_environment

ensure_ament_environment()

import rclpy  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from rocker_bogie_sim.ros.spin import interrupt  # noqa: E402

ROCK = (1.0, 0.25, 0.05, 0.25)  # x, y, height, radius (m)
TERRAIN = "rock:x={},y={},height={},radius={}".format(*ROCK)
SCRIPT = [(4.0, 0.1, 0.0), (6.0, 0.1, 0.2), (3.0, 0.1, 0.0), (4.0, 0.1, -0.2), (3.0, 0.0, 0.3)]
"""(seconds, v in m/s, yaw rate in rad/s): straight over the rock, left, straight, right, on the spot."""


def command_at(t_s: float) -> tuple[float, float]:
    for duration, v, w in SCRIPT:
        if t_s < duration:
            return v, w
        t_s -= duration
    return 0.0, 0.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=sum(s[0] for s in SCRIPT))
    ap.add_argument("--out", default="out/demo3d")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    procs = [subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.plant_node", "--ros-args", "-p",
                               "model:=spatial", "-p", f"terrain:={TERRAIN}", "--log-level", "warn"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True),
             subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.controller_node", "--ros-args", "-p",
                               "model:=spatial", "--log-level", "warn"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)]
    rclpy.init()
    node = rclpy.create_node("demo3d")
    rows: list[tuple[float, ...]] = []
    steer: dict[str, float] = {}
    commanded = [0.0, 0.0]

    def on_joints(m: JointState) -> None:
        steer.update({n: p for n, p in zip(m.name, m.position, strict=False) if n.startswith("steer_")})

    def on_odom(m: Odometry) -> None:
        p, q, tw = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
        yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
        t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        rows.append((t, p.x, p.y, p.z, yaw, tw.linear.x, tw.angular.z, *commanded,
                     steer.get("steer_front_left", math.nan), steer.get("steer_rear_left", math.nan)))

    node.create_subscription(JointState, "joint_states", on_joints, 10)
    node.create_subscription(Odometry, "odom", on_odom, 10)
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    try:
        deadline = time.monotonic() + 120.0
        while not rows and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if not rows:
            print("demo3d: the spatial plant published no odometry", file=sys.stderr)
            return 1
        rows.clear()
        t0 = time.monotonic()
        next_print = t0
        while (elapsed := time.monotonic() - t0) < args.duration:
            commanded[:] = command_at(elapsed)
            cmd = Twist()
            cmd.linear.x, cmd.angular.z = commanded
            pub.publish(cmd)
            end = time.monotonic() + 0.05
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.01)
            if time.monotonic() >= next_print and rows:
                r = rows[-1]
                print(f"  t {elapsed:5.1f} s  x {r[1]:6.3f} y {r[2]:6.3f} z {r[3]:5.3f} m  yaw "
                      f"{math.degrees(r[4]):7.1f} deg  v {r[5]:5.3f} m/s  yaw rate {r[6]:6.3f} (cmd {r[8]:.2f}) rad/s")
                next_print += 1.0
        pub.publish(Twist())
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for proc in procs:
            interrupt(proc, 15.0)
    header = "t_s,x_m,y_m,z_m,yaw_rad,v_m_s,yaw_rate_rad_s,cmd_v_m_s,cmd_yaw_rate_rad_s,steer_fl_rad,steer_rl_rad"
    (out / "track.csv").write_text(header + "\n" + "\n".join(",".join(f"{v:.6g}" for v in r) for r in rows) + "\n")
    plot(rows, out / "track.png")
    print(f"wrote {out / 'track.csv'} and {out / 'track.png'} ({len(rows)} odometry messages)")
    return 0


def plot(rows: list[tuple[float, ...]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    a = np.array(rows)
    t = a[:, 0] - a[0, 0]
    fig, (top, mid, bottom) = plt.subplots(3, 1, figsize=(7, 9), gridspec_kw={"height_ratios": [2, 1, 1]})
    top.plot(a[:, 1], a[:, 2], color="tab:blue", label="G, from odom")
    x, y, h, r = ROCK
    top.add_patch(plt.Circle((x, y), r, color="tab:brown", alpha=0.3, label=f"rock, {100 * h:.0f} cm high"))
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("spatial rover in the node: corner steering over a rock")
    top.legend(loc="best")
    mid.plot(t, a[:, 6], label="measured yaw rate")
    mid.plot(t, a[:, 8], "--", label="cmd_vel angular.z")
    mid.set_ylabel("yaw rate (rad/s)")
    mid.legend(loc="best")
    bottom.plot(t, np.degrees(a[:, 9]), label="front left")
    bottom.plot(t, np.degrees(a[:, 10]), label="rear left")
    bottom.set_ylabel("steering (deg)")
    bottom.set_xlabel("time (s, simulated)")
    bottom.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
