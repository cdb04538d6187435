"""End to end over CAN: the plant node with backend:=vesc / odrive drives the CAN emulator's
rover (the bond-graph plant behind emulated motor controllers) over udp_multicast, three real
processes on real DDS, and moves it as backend:=sim does."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

import pytest

from rocker_bogie_sim.physics.motor import wheel_speed_closed_form
from rocker_bogie_sim.physics.params import load_params

from ..conftest import only_loopback
from ..hal.test_can_udp import Emulator
from .test_plant_backends import HardwareHarness, start
from .test_plant_node import PLANT

pytestmark = [pytest.mark.dds, pytest.mark.skipif(not PLANT.exists(), reason="run `make setup` first"),
              pytest.mark.skipif(not only_loopback(), reason="udp_multicast needs the loopback-only namespace")]
PARAMS = load_params()
CHANNEL = "239.74.163.2"


@pytest.fixture(params=["vesc", "odrive"])
def over_can(request: Any) -> Iterator[tuple[str, Emulator, HardwareHarness]]:
    protocol = request.param
    emu = Emulator(protocol, CHANNEL, heartbeat_rate_hz=10.0)  # the firmware's default heartbeat rate
    assert emu.ready.startswith(f"ready can-emulator protocol={protocol}"), emu.ready
    proc = start(None, f"backend:={protocol}", "can.interface:=udp_multicast", f"can.channel:={CHANNEL}",
                 "can.ids:=[1,2,3]", "can.feedback_timeout_s:=0.5", "command_timeout_s:=2.0")
    h = HardwareHarness()
    try:
        assert h.spin_until(lambda: len(h.odom) > 0, 30.0), "the plant published no odometry"
        yield protocol, emu, h
    finally:
        h.close()
        if proc.poll() is None:
            proc.terminate()
            proc.communicate(timeout=15)
        if emu.proc.poll() is None:
            emu.stop()


def test_nominal_voltage_over_can_drives_at_the_motor_law_speed(over_can):
    protocol, _, h = over_can
    v_nom = PARAMS.motor.nominal_voltage_v
    h.drive(v_nom, 6.0)
    # The same closed form the sim backend is held to: the motor's steady state on flat ground
    # under the rolling-resistance load of each wheel's share of the weight.
    rr = PARAMS.ground.rolling_resistance * PARAMS.mass_kg * PARAMS.gravity_m_s2 / 3 * PARAMS.wheel_radius_m
    omega = wheel_speed_closed_form(PARAMS, v_nom, rr)
    js = h.joints[-1]
    assert list(js.name)[-3:] == ["wheel_front", "wheel_middle", "wheel_rear"]
    for v in list(js.velocity)[-3:]:
        assert v == pytest.approx(omega, rel=0.03), protocol
    assert h.odom[-1].twist.twist.linear.x == pytest.approx(omega * PARAMS.wheel_radius_m, rel=0.03)
    cf = h.contacts[-1]
    assert cf.estimated is True
    assert sum(w.normal_force for w in cf.wheels) == pytest.approx(PARAMS.mass_kg * PARAMS.gravity_m_s2, rel=0.01)


def test_a_silent_controller_faults_the_node_to_zero_and_reset_fault_recovers(over_can):
    protocol, emu, h = over_can
    h.drive(6.0, 2.0)
    assert h.joints[-1].velocity[-1] > 0.5
    assert emu.ask("fault silent middle").startswith("ok fault silent middle")
    h.drive(6.0, 2.0)  # commands keep coming; the fault must hold every wheel at zero regardless
    from diagnostic_msgs.msg import DiagnosticStatus

    errors = [s for d in h.diag for s in d.status if s.level == DiagnosticStatus.ERROR]
    assert errors and "middle" in errors[-1].message, "no ERROR naming the middle wheel on /diagnostics"
    keys = {kv.key: kv.value for kv in errors[-1].values}
    assert keys["backend_interface"] == "udp_multicast" and int(keys["backend_frames_tx"]) > 0
    assert all(v == 0.0 for v in h.motors[-1].voltage), list(h.motors[-1].voltage)
    assert h.call("/plant/reset_fault").success is False  # the middle wheel is still silent
    assert emu.ask("clear").startswith("ok clear")
    t_end = time.monotonic() + 1.0
    h.spin_until(lambda: time.monotonic() > t_end, 3.0)
    assert h.call("/plant/reset_fault").success is True
    h.drive(6.0, 3.0)
    assert math.isfinite(h.joints[-1].velocity[-1]) and h.joints[-1].velocity[-1] > 0.5, protocol
