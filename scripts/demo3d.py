"""The spatial live demo (``make run``): the spatial plant + the corner-steering controller, a scripted
drive with turns over a rock on rough ground (straight, left turn, straight, right turn, on the spot),
recorded to a bag.

    python scripts/demo3d.py [--duration 20] [--out out/demo3d] [--record DIR | --no-record] [--no-gif]

Starts ``plant`` (``model:=spatial``), ``controller`` (``model:=spatial``) and the ``recorder`` as real
processes, sends the cmd_vel script and prints a status line per second. The run is recorded to
``DIR/bag`` (default ``runs/<date-time>-3d``: the plant's topics, ``steering_angles`` and ``cmd_vel``);
the plots are made from that bag afterwards, read back with the bag reader: ``track.png`` (the path
seen from above over the terrain, the commanded and measured yaw rate and speed, the commanded and
measured steering angles), ``track.csv`` and ``animation.gif`` (the rover in 3D from a chase view)
in ``--out``. With ``--no-record`` the run is not recorded and nothing is plotted. Run it inside a
loopback-only network namespace.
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
from demo import start_recorder, stop_recorder  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402

from rocker_bogie_sim.bag.types import PLANT_TOPICS  # noqa: E402
from rocker_bogie_sim.ros.spin import interrupt  # noqa: E402

ROCK = (1.0, 0.25, 0.05, 0.25)  # x, y, height, radius (m)
ROUGH = "rough:rms=0.01,correlation=0.4,seed=2"
TERRAIN = ROUGH + "+rock:x={},y={},height={},radius={}".format(*ROCK)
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
    ap.add_argument("--record", metavar="DIR", default=None, help="record to DIR/bag (default: runs/<date-time>-3d)")
    ap.add_argument("--no-record", action="store_true", help="do not record (and plot nothing)")
    ap.add_argument("--no-gif", action="store_true", help="no animation.gif (the track plot only)")
    ap.add_argument("--gif-fps", type=float, default=5.0, help="frames per simulated second of the GIF (5)")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.duration) and 1.0 <= args.duration <= 3600.0):
        print(f"demo3d: error: --duration {args.duration} is out of range: use 1 ... 3600 s", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    record = None if args.no_record else Path(args.record or f"runs/{time.strftime('%Y%m%d-%H%M%S')}-3d")
    recorder = start_recorder(record / "bag", TERRAIN, "demo3d", [*PLANT_TOPICS, "/cmd_vel"]) \
        if record is not None else None
    procs = [subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.plant_node", "--ros-args", "-p",
                               "model:=spatial", "-p", f"terrain:={TERRAIN}", "--log-level", "warn"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True),
             subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.controller_node", "--ros-args", "-p",
                               "model:=spatial", "--log-level", "warn"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)]
    rclpy.init()
    node = rclpy.create_node("demo3d")
    last: list[Odometry] = []
    commanded = [0.0, 0.0]

    def on_odom(m: Odometry) -> None:
        last[:] = [m]

    node.create_subscription(Odometry, "odom", on_odom, 10)
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    print(f"demo3d: spatial plant + corner-steering controller on {TERRAIN}, {args.duration:g} s")
    try:
        deadline = time.monotonic() + 120.0
        while not last and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if not last:
            print("demo3d: error: the spatial plant published no odometry", file=sys.stderr)
            return 1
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
            if time.monotonic() >= next_print and last:
                m = last[0]
                p, q, tw = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
                yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
                print(f"  t {elapsed:5.1f} s  x {p.x:6.3f} y {p.y:6.3f} z {p.z:5.3f} m  yaw "
                      f"{math.degrees(yaw):7.1f} deg  v {tw.linear.x:5.3f} m/s  yaw rate {tw.angular.z:6.3f} "
                      f"(cmd {commanded[1]:.2f}) rad/s", flush=True)
                next_print += 1.0
        for _ in range(5):  # the last command is always a stop
            pub.publish(Twist())
            rclpy.spin_once(node, timeout_sec=0.02)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for proc in procs:
            interrupt(proc, 15.0)
        if recorder is not None:
            stop_recorder(recorder)
    if record is None:
        return 0
    return plot_bag(record / "bag", out, None if args.no_gif else args.gif_fps)


def plot_bag(bag: Path, out: Path, gif_fps: float | None) -> int:
    """track.png, track.csv and (``gif_fps``) animation.gif in ``out``, from the recorded bag alone."""
    import numpy as np

    from rocker_bogie_sim.analysis.spatial_anim import save_poses_gif
    from rocker_bogie_sim.analysis.spatial_bag import SpatialBagError, save_track_plot, track_from_bag
    from rocker_bogie_sim.physics.spatial.params3d import load_params3d
    from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d

    try:
        track = track_from_bag(bag)
    except SpatialBagError as exc:
        print(f"demo3d: error: {exc}", file=sys.stderr)
        return 1
    terrain = parse_terrain25d(track.custom_data.get("terrain", TERRAIN))
    save_track_plot(track, terrain, out / "track.png", "spatial rover in the node over a rock on rough ground "
                    "(from the bag)")
    G = track.poses.position_m
    yaw = np.array([math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) for w, x, y, z in
                    track.poses.quaternion_wxyz])
    cols = np.column_stack([track.t_s, G, yaw, track.speed_m_s, track.yaw_rate_rad_s, track.steer_rad["front_left"],
                            track.steer_rad["rear_left"]])
    header = "t_s,x_m,y_m,z_m,yaw_rad,v_m_s,yaw_rate_rad_s,steer_fl_rad,steer_rl_rad"
    np.savetxt(out / "track.csv", cols, delimiter=",", header=header, comments="", fmt="%.6g")
    written = [out / "track.png", out / "track.csv"]
    if gif_fps is not None:
        save_poses_gif(track.poses, load_params3d(), terrain, out / "animation.gif", fps=gif_fps)
        written.append(out / "animation.gif")
    print(f"demo3d: from the bag {bag} ({len(track.t_s)} poses, {len(track.cmd_t_s)} cmd_vel, "
          f"{len(track.steer_cmd_t_s)} steering_angles): wrote {', '.join(str(p) for p in written)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
