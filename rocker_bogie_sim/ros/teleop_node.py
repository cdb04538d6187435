"""The ``teleop`` node: drive the rover from the keyboard (teleop_twist_keyboard's keys).

    u i o      i : forward   , : backward   k (or space) : stop
    j k l      j / l : turn left / right on the spot   u / o : forward, turning left / right
    m , .      m / . : backward, turning right / left (as teleop_twist_keyboard)
    q / z : speed and turn up / down by 10 %   w / x : speed only   e / c : turn only   Ctrl-C : quit

Publishes geometry_msgs/Twist on ``cmd_vel`` at 10 Hz while a key was pressed in the last
``key_timeout_s`` (linear.x the speed, angular.z the turn rate); its last message is always a
stop. With ``model`` planar (the default) the turning keys are ignored, the planar rover drives
straight; with ``model`` spatial they turn it (the controller's corner steering).
"""

from __future__ import annotations

import os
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

MOVES = {"i": (1.0, 0.0), ",": (-1.0, 0.0), "k": (0.0, 0.0), " ": (0.0, 0.0), "j": (0.0, 1.0), "l": (0.0, -1.0),
         "u": (1.0, 1.0), "o": (1.0, -1.0), "m": (-1.0, -1.0), ".": (-1.0, 1.0)}
"""(forward, turn) of each key, as teleop_twist_keyboard's moveBindings (x, th)."""
SPEED = {"q": (1.1, 1.1), "z": (0.9, 0.9), "w": (1.1, 1.0), "x": (0.9, 1.0), "e": (1.0, 1.1), "c": (1.0, 0.9)}
TURNS = set("jluom.")
HELP = __doc__.split("\n\n")[1] if __doc__ else ""
LIMITS = {"speed": (0.0, 10.0), "turn": (0.0, 10.0), "key_timeout_s": (0.01, 60.0)}
"""Ranges of the parameters (m/s, rad/s, s)."""
MODELS = ("planar", "spatial")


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
    doc = (__doc__ or "") + ("\nparameters (--ros-args -p NAME:=VALUE): speed (0.16 m/s), turn (0.5 rad/s), "
                             "key_timeout_s (0.6 s), model (planar | spatial)")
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
        turn = parameter(node, "turn", 0.5)
        key_timeout = parameter(node, "key_timeout_s", 0.6)
        model = node.declare_parameter("model", "planar").value
        if model not in MODELS:
            raise ConfigError(f"parameter 'model' = {model!r} is unknown: use planar or spatial")
    except STARTUP_ERRORS as exc:
        print(f"teleop: error: {startup_problem(exc)}", file=sys.stderr)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        return 2
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    fd = sys.stdin.fileno()
    old = termios.tcgetattr(fd) if sys.stdin.isatty() else None
    direction = rotation = 0.0
    last_key = -1e9
    turns = model == "spatial"
    print(HELP.replace("\n", "\r\n") + f"\r\ncurrent speed {speed:.3f} m/s, turn {turn:.3f} rad/s\r", flush=True)
    try:
        if old is not None:
            tty.setraw(fd)
        next_pub = time.monotonic()
        while rclpy.ok():
            ready, _, _ = select.select([sys.stdin], [], [], 0.02)
            if ready:
                # One byte from the descriptor: sys.stdin's buffer would take several keys at once and leave
                # the rest where select() does not see them (a Ctrl-C among them waited for the next key).
                key = os.read(fd, 1).decode(errors="replace")
                if key in ("\x03", ""):
                    break
                if key in TURNS and not turns:
                    print("turning is not possible: the planar rover drives straight (model spatial turns)\r",
                          flush=True)
                elif key in MOVES:
                    (direction, rotation), last_key = MOVES[key], time.monotonic()
                elif key in SPEED:
                    speed *= SPEED[key][0]
                    turn *= SPEED[key][1]
                    print(f"current speed {speed:.3f} m/s, turn {turn:.3f} rad/s\r", flush=True)
            now = time.monotonic()
            if now >= next_pub:
                cmd = Twist()
                if now - last_key <= key_timeout:
                    cmd.linear.x, cmd.angular.z = direction * speed, rotation * turn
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
