"""End to end over CAN with the spatial rover: the plant node with ``model:=spatial backend:=odrive`` drives
the spatial CAN emulator (six drive and four steering controllers, the spatial plant behind them) over
udp_multicast, three real processes on real DDS: steering_angles reach the four steering servos in
position mode, joint_states reports the measured steering angles and six wheels, and a plant that shuts
down leaves every axis IDLE."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.simplant3d import STEERED_NAMES, WHEEL_NAMES3D

from ..conftest import REPO, only_loopback
from .test_plant_backends import start
from .test_plant_node import PLANT
from .test_spatial_node import Harness3D

pytestmark = [pytest.mark.dds, pytest.mark.skipif(not PLANT.exists(), reason="run `make setup` first"),
              pytest.mark.skipif(not only_loopback(), reason="udp_multicast needs the loopback-only namespace")]
CHANNEL = "239.74.163.13"
ANGLES = [0.3, 0.3, -0.3, -0.3]  # front_left, front_right, rear_left, rear_right: a left turn (rad)


def test_the_spatial_plant_steers_and_drives_the_can_emulators_rover_and_stops_it_on_shutdown():
    emu = subprocess.Popen([sys.executable, "-m", "rocker_bogie_sim.hal.emulator", "--protocol", "odrive", "--model",
                            "spatial", "--interface", "udp_multicast", "--channel", CHANNEL],
                           stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=REPO)
    assert emu.stdin is not None and emu.stdout is not None
    ready = emu.stdout.readline()
    assert ready.startswith("ready can-emulator protocol=odrive model=spatial") and "ids=1,2,3,4,5,6,7,8,9,10" in ready
    proc = start(None, "model:=spatial", "backend:=odrive", "can.interface:=udp_multicast", f"can.channel:={CHANNEL}",
                 "can.feedback_timeout_s:=2.0", "command_timeout_s:=2.0")  # generous: a loaded machine is no fault
    h = Harness3D()
    from diagnostic_msgs.msg import DiagnosticArray

    diag: list[str] = []
    h.node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diag.extend(s.message for s in m.status), 10)
    try:
        assert h.spin_until(lambda: len(h.joints) > 0, 90.0), "the plant published no joint_states"
        names = [f"steer_{n}" for n in STEERED_NAMES] + [f"wheel_{n}" for n in WHEEL_NAMES3D]
        assert list(h.joints[-1].name) == names
        h.steer(list(STEERED_NAMES), ANGLES)

        def steered_and_driving() -> bool:
            js = h.joints[-1]
            q = dict(zip(js.name, js.position, strict=True))
            return all(abs(q[f"steer_{n}"] - a) < 2e-3 for n, a in zip(STEERED_NAMES, ANGLES, strict=True)) \
                and all(v > 0.3 for v in list(js.velocity)[4:]) and bool(h.odom)

        # Until the servos are there and the wheels turn (a second on a quiet machine; a loaded one takes longer).
        h.spin_until(steered_and_driving, 30.0, every=lambda: h.send([4.0] * 6, list(WHEEL_NAMES3D)))
        js = h.joints[-1]
        q = dict(zip(js.name, js.position, strict=True))
        for name, a in zip(STEERED_NAMES, ANGLES, strict=True):
            assert abs(q[f"steer_{name}"] - a) < 2e-3, (name, q[f"steer_{name}"])
        assert all(v > 0.3 for v in list(js.velocity)[4:]), (list(js.velocity), diag[-3:])
        assert h.odom and h.odom[-1].twist.twist.angular.z > 0.0  # a left turn, from the wheel odometry
        emu.stdin.write("status\n")
        emu.stdin.flush()
        st = json.loads(emu.stdout.readline())
        gear = load_params3d().can.steer_gear_ratio
        assert st["axis_state"] == [8] * 10  # every axis in closed loop while the node runs
        for k, a in enumerate(ANGLES):
            assert abs(st["steer_target_rad"][k] - a) < 1e-6 * gear  # Set_Input_Pos in turns, float32
    finally:
        h.close()
        if proc.poll() is None:
            proc.terminate()
            proc.communicate(timeout=15)
    try:
        emu.stdin.write("status\n")
        emu.stdin.flush()
        st = json.loads(emu.stdout.readline())
        assert st["axis_state"] == [1] * 10, st["axis_state"]  # shutdown: every axis IDLE, the steering too
    finally:
        out, _ = emu.communicate("quit\n", timeout=20)
        assert emu.returncode == 0 and "stopped" in out
