"""``main()`` of a node: init, build, spin, and on Ctrl-C or SIGTERM a clean stop and teardown."""

from __future__ import annotations

import signal
import subprocess
import sys
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException

from ..errors import RockerBogieError


def interrupt(proc: subprocess.Popen[str], timeout_s: float) -> str:
    """Ctrl-C a child process as a user would, wait up to ``timeout_s`` (then kill), return its stdout."""
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ""


def run_node(make: Callable[[], Any], prog: str, args: list[str] | None = None) -> int:
    """Spin the node ``make()`` builds; bad parameters print one line and give status 2.

    On shutdown the node's ``stop()`` runs first (zero commands), then it is destroyed.
    """
    rclpy.init(args=args)
    try:
        node = make()
    except (RockerBogieError, ValueError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A signal shut the context down while a callback was publishing: that callback's
        # error is part of the shutdown. Any other error is real.
        if node.context.ok():
            raise
    finally:
        try:
            node.stop()
        except Exception:  # the context may be gone already: nothing more to send
            pass
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
