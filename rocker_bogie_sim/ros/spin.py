"""``main()`` of a node: init, build, spin, and on Ctrl-C or SIGTERM a clean stop and teardown.

Start-up problems (an unknown argument, malformed ROS arguments, a params file that cannot
be read, a parameter rclpy or the node refuses) print one line and give status 2.
"""

from __future__ import annotations

import argparse
import faulthandler
import re
import signal
import subprocess
import sys
from collections.abc import Callable
from typing import Any, NoReturn

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.utilities import remove_ros_args

from ..errors import RockerBogieError

SPIN_WAKE_S = 0.25
"""The executor's longest wait (s). rclpy's signal handler shuts the context down and wakes the
executor's wait, but a wake-up can be lost (measured: 1 plant in 12 never returned from an unbounded
wait after SIGTERM, its context already shut down); a bounded wait sees the shut-down context within
this time."""

STARTUP_ERRORS = (RockerBogieError, ParameterException, NameValidationException, RCLError)
"""What building a node raises on bad arguments or parameters."""


def startup_problem(exc: BaseException) -> str:
    """One line for a start-up error: rcl's source locations and its "error not set" dropped."""
    text = str(exc)
    text = re.sub(r", at [^,]*:\d+", "", text.splitlines()[0] if text else type(exc).__name__)
    named = re.search(r"parameter '([^']+)'", text)
    if named is not None:  # rclpy appends ": NAME" to its parameter messages
        text = text.removesuffix(f": {named.group(1)}")
    return text.replace(". Error: error not set", "").strip().rstrip(":")


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors are one line (no usage), status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def without_ros_args(prog: str, argv: list[str]) -> list[str]:
    """``argv[1:]`` without the ROS arguments; malformed ones exit 2 with one line."""
    try:
        return remove_ros_args(argv)[1:]
    except RCLError as exc:
        print(f"{prog}: error: {startup_problem(exc)}", file=sys.stderr)
        raise SystemExit(2) from None


def node_arguments(prog: str, doc: str | None, argv: list[str]) -> list[str]:
    """``argv`` without the ROS arguments, checked: ``--help`` prints ``doc`` and exits 0; any other
    argument, or malformed ROS arguments, exit 2 with one line."""
    rest = without_ros_args(prog, argv)
    parser = OneLineParser(prog=prog, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter,
                           usage=f"{prog} [--ros-args ...]")
    parser.parse_args(rest)
    return rest


def init(prog: str, argv: list[str], **kwargs: Any) -> bool:
    """rclpy.init on ``argv``; False (after one line on stderr) when rcl refuses the arguments."""
    try:
        rclpy.init(args=argv, **kwargs)
    except RCLError as exc:
        print(f"{prog}: error: {startup_problem(exc)}", file=sys.stderr)
        return False
    return True


def interrupt(proc: subprocess.Popen[str], timeout_s: float) -> str:
    """Ctrl-C a child process as a user would, wait up to ``timeout_s`` (then kill), return its stdout."""
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ""


def run_node(make: Callable[[], Any], prog: str, args: list[str] | None = None, doc: str | None = None) -> int:
    """Spin the node ``make()`` builds; bad arguments or parameters print one line and give status 2.

    On shutdown the node's ``stop()`` runs first (zero commands), then it is destroyed.
    """
    argv = list(sys.argv if args is None else args)
    try:
        node_arguments(prog, doc, argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if not init(prog, argv):
        return 2
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # `kill -USR1 PID`: every thread's stack on stderr
    try:
        node = make()
    except STARTUP_ERRORS as exc:
        if not rclpy.ok():  # SIGINT or SIGTERM while the node was being built: a stop, not a bad start
            rclpy.try_shutdown()
            return 0
        print(f"{prog}: error: {startup_problem(exc)}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor: SingleThreadedExecutor | None = None
    try:
        if node.context.ok():  # a signal since make(): no executor (rclpy's half-made one complains when collected)
            executor = SingleThreadedExecutor(context=node.context)  # raises if a signal comes just now
            executor.add_node(node)
            while node.context.ok():
                executor.spin_once(timeout_sec=SPIN_WAKE_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A signal shut the context down while a callback was publishing (or before the executor
        # was made): that error is part of the shutdown. Any other error is real.
        if node.context.ok():
            raise
    finally:
        try:
            node.stop()
        except Exception:  # the context may be gone already: nothing more to send
            pass
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
