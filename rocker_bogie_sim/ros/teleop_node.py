"""The ``teleop`` node: drive the planar rover from the keyboard (teleop_twist_keyboard's keys).

    i : forward      , : backward      k (or space) : stop
    q / z : speed up / down by 10 %    Ctrl-C : quit

Publishes geometry_msgs/Twist on ``cmd_vel`` at 10 Hz while a key was pressed in the last
``key_timeout_s``; its last message is always a stop. Turning keys (j, l, u, o, m, .) are
ignored: the planar model drives straight.
"""

from __future__ import annotations

import select
import sys
import termios
import time
import tty

from . import ensure_ament_environment

ensure_ament_environment()

import math  # noqa: E402

import rclpy  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from rclpy.executors import ExternalShutdownException  # noqa: E402

from ..errors import ConfigError  # noqa: E402
from .spin import STARTUP_ERRORS, init, node_arguments, startup_problem  # noqa: E402

MOVES = {"i": 1.0, ",": -1.0, "k": 0.0, " ": 0.0}
SPEED = {"q": 1.1, "z": 0.9}
TURNS = set("jluom.")
HELP = __doc__.split("\n\n")[1] if __doc__ else ""
LIMITS = {"speed": (0.0, 10.0), "key_timeout_s": (0.01, 60.0)}
"""Ranges of the parameters (m/s, s)."""


def parameter(node: rclpy.node.Node, name: str, default: float) -> float:
    """A parameter of the teleop, a finite number in its range (else ConfigError, one line)."""
    value = node.declare_parameter(name, default).value
    lo, hi = LIMITS[name]
    if isinstance(value, bool) or not isinstance(value, float | int) or not math.isfinite(value) \
            or not lo <= value <= hi:
        raise ConfigError(f"parameter '{name}' = {value!r} must be a number in [{lo:g}, {hi:g}]")
    return float(value)


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    doc = (__doc__ or "") + "\nparameters (--ros-args -p NAME:=VALUE): speed (0.16 m/s), key_timeout_s (0.6 s)"
    try:
        node_arguments("teleop", doc, argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if not init("teleop", argv):
        return 2
    node = None
    try:
        node = rclpy.create_node("teleop")
        speed = parameter(node, "speed", 0.16)
        key_timeout = parameter(node, "key_timeout_s", 0.6)
    except STARTUP_ERRORS as exc:
        print(f"teleop: error: {startup_problem(exc)}", file=sys.stderr)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        return 2
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    fd = sys.stdin.fileno()
    old = termios.tcgetattr(fd) if sys.stdin.isatty() else None
    direction = 0.0
    last_key = -1e9
    print(HELP + f"\ncurrent speed {speed:.3f} m/s\r", flush=True)
    try:
        if old is not None:
            tty.setraw(fd)
        next_pub = time.monotonic()
        while rclpy.ok():
            ready, _, _ = select.select([sys.stdin], [], [], 0.02)
            if ready:
                key = sys.stdin.read(1)
                if key in ("\x03", ""):
                    break
                if key in MOVES:
                    direction, last_key = MOVES[key], time.monotonic()
                elif key in SPEED:
                    speed *= SPEED[key]
                    print(f"current speed {speed:.3f} m/s\r", flush=True)
                elif key in TURNS:
                    print("turning is not possible: the planar rover drives straight\r", flush=True)
            now = time.monotonic()
            if now >= next_pub:
                cmd = Twist()
                cmd.linear.x = direction * speed if now - last_key <= key_timeout else 0.0
                pub.publish(cmd)
                next_pub = now + 0.1
            rclpy.spin_once(node, timeout_sec=0.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if old is not None:
            termios.tcsetattr(fd, termios.TCSADRAIN, old)
        if rclpy.ok():
            for _ in range(3):  # the last command is always a stop
                pub.publish(Twist())
                time.sleep(0.02)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
