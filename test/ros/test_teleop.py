"""The keyboard teleop in a real pseudo-terminal: keys drive cmd_vel; the last message is a stop."""

from __future__ import annotations

import os
import pty
import select
import subprocess
import sys
import time

import pytest

from .test_plant_node import Harness

pytestmark = pytest.mark.dds


def test_keys_drive_and_quitting_sends_a_stop():
    from geometry_msgs.msg import Twist

    h = Harness()
    got: list[float] = []
    h.node.create_subscription(Twist, "cmd_vel", lambda m: got.append(m.linear.x), 100)
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.teleop_node"], stdin=slave,
                            stdout=slave, stderr=subprocess.PIPE, text=True)
    os.close(slave)
    try:
        assert h.spin_until(lambda: len(got) > 0, 30.0), "teleop published nothing"
        end = time.monotonic() + 1.5

        def press_i() -> None:
            os.write(master, b"i")

        h.spin_until(lambda: time.monotonic() > end, 5.0, every=press_i)
        assert max(got) == pytest.approx(0.16)
        os.write(master, b"q")
        end = time.monotonic() + 0.5
        h.spin_until(lambda: time.monotonic() > end, 5.0, every=press_i)
        assert max(got) == pytest.approx(0.176)
        os.write(master, b"\x03")  # Ctrl-C in raw mode
        proc.wait(timeout=15)
        h.spin_until(lambda: False, 0.5)
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
        h.close()
    assert proc.returncode == 0
    assert got[-1] == 0.0


def press(fd: int, key: str) -> None:
    """Press ``key`` in the terminal and read what the teleop printed (a full terminal would block it)."""
    os.write(fd, key.encode())
    while select.select([fd], [], [], 0.0)[0]:
        os.read(fd, 4096)


def test_turning_keys_turn_the_spatial_rover_and_are_ignored_by_the_planar_one():
    from geometry_msgs.msg import Twist

    h = Harness()
    got: list[tuple[float, float]] = []
    h.node.create_subscription(Twist, "cmd_vel", lambda m: got.append((m.linear.x, m.angular.z)), 100)
    procs = []
    try:
        for model in ("spatial", "planar"):
            master, slave = pty.openpty()
            proc = subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.ros.teleop_node", "--ros-args", "-p",
                                     f"model:={model}"], stdin=slave, stdout=slave, stderr=subprocess.PIPE, text=True)
            procs.append((proc, master))
            os.close(slave)
            printed = bytearray()

            def read(fd: int = master, printed: bytearray = printed) -> None:
                while select.select([fd], [], [], 0.0)[0]:
                    printed.extend(os.read(fd, 4096))

            # Up once it printed its keys (then its terminal goes raw) and published: keys sent before are lost.
            assert h.spin_until(lambda out=printed: b"current speed" in out, 30.0, every=read), "teleop printed nothing"
            got.clear()
            assert h.spin_until(lambda: len(got) > 0, 30.0), "teleop published nothing"
            seen: dict[str, set[tuple[float, float]]] = {}
            for key in "ujo.m" if model == "spatial" else "ju":
                got.clear()
                end = time.monotonic() + 0.4
                h.spin_until(lambda end=end: time.monotonic() > end, 5.0,
                             every=lambda key=key, fd=master: press(fd, key))
                seen[key] = {(round(v, 6), round(w, 6)) for v, w in got}
            if model == "spatial":  # teleop_twist_keyboard's (x, th) per key, at 0.16 m/s and 0.5 rad/s
                expected = {"u": (0.16, 0.5), "j": (0.0, 0.5), "o": (0.16, -0.5), ".": (-0.16, 0.5),
                            "m": (-0.16, -0.5)}
                assert all(expected[k] in seen[k] for k in expected), seen
            else:
                assert all(w == 0.0 for s in seen.values() for _, w in s), seen
            os.write(master, b"\x03")
            proc.wait(timeout=15)
            assert proc.returncode == 0
    finally:
        for proc, master in procs:
            if proc.poll() is None:
                proc.kill()
            os.close(master)
        h.close()
