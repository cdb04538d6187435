"""The backends against the CAN emulator in another process, over udp_multicast (loopback-only namespace)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest

from rocker_bogie_sim.hal import State
from rocker_bogie_sim.hal.registry import create_backend

from ..conftest import REPO, only_loopback

# udp_multicast sends multicast: like DDS it must stay inside the loopback-only namespace (`make test`)
pytestmark = [pytest.mark.dds,
              pytest.mark.skipif(not only_loopback(), reason="udp_multicast needs the loopback-only namespace")]

PERIOD_S = 0.01  # emulator feedback at 100 Hz
TIMEOUT_S = 0.3  # feedback timeout: 30 periods, so that a process descheduled on a busy machine is no fault
GROUPS = {"vesc": "239.74.163.11", "odrive": "239.74.163.12"}


class Emulator:
    """``rocker-bogie can-emulator`` as a subprocess on udp_multicast, driven through its stdin."""

    def __init__(self, protocol: str, channel: str | None = None, heartbeat_rate_hz: float = 100.0) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "rocker_bogie_sim.hal.emulator", "--protocol", protocol, "--interface",
             "udp_multicast", "--channel", channel or GROUPS[protocol], "--ids", "1,2,3", "--heartbeat-rate-hz",
             str(heartbeat_rate_hz)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=REPO)
        assert self.proc.stdout is not None and self.proc.stdin is not None
        self.ready = self.proc.stdout.readline()

    def ask(self, line: str) -> str:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline()

    def status(self) -> dict:
        return json.loads(self.ask("status"))

    def stop(self) -> str:
        out, _ = self.proc.communicate("quit\n", timeout=20)
        return out


@pytest.fixture(params=["vesc", "odrive"])
def pair(request: pytest.FixtureRequest, params) -> Iterator[tuple[Emulator, object]]:
    emu = Emulator(request.param)
    assert emu.ready.startswith(f"ready can-emulator protocol={request.param} interface=udp_multicast"), emu.ready
    backend = create_backend(request.param, params, {
        "interface": "udp_multicast", "channel": GROUPS[request.param], "bitrate": 500000, "ids": [1, 2, 3],
        "feedback_timeout_s": TIMEOUT_S, "angle_sensor_id": -1, "send_rate_hz": 100.0})
    try:
        yield emu, backend
    finally:
        backend.close()
        out = emu.stop()
        assert emu.proc.returncode == 0 and "stopped" in out


def drive(backend, seconds: float, volts: list[float] | None, until=None) -> None:
    """The control loop as a node runs it: update every 1 ms, write every 10 ms (wall clock)."""
    t_end = time.monotonic() + seconds
    next_write = time.monotonic()
    while time.monotonic() < t_end:
        backend.update(0.0, 1)
        if until is not None and until():
            return
        if volts is not None and time.monotonic() >= next_write and backend.state is State.ACTIVE:
            backend.write(volts)
            next_write += 0.01
        time.sleep(0.001)


@pytest.mark.parametrize("fault", ["silent", "undervoltage"])
def test_backend_drives_the_emulator_and_faults_to_zero(pair, params, fault):
    emu, backend = pair
    backend.configure()
    drive(backend, 0.3, None)
    backend.activate()
    drive(backend, 1.5, [6.0, 6.0, 6.0])
    assert backend.state is State.ACTIVE, backend.fault
    st = emu.status()
    m = params.motor
    fb = backend.read()
    for k in range(3):
        if st["protocol"] == "vesc":
            assert st["duty"][k] == pytest.approx(6.0 / params.can.supply_voltage_v, abs=1e-5)
        else:
            w = st["wheel_rad_s"][k]
            law = m.torque_constant_nm_per_a * \
                (6.0 - m.back_emf_v_s_per_rad * m.gear_ratio * w) / m.resistance_ohm
            assert st["torque_nm"][k] == pytest.approx(law, rel=0.02)
        assert fb.wheels[k].velocity_rad_s == pytest.approx(st["wheel_rad_s"][k], abs=2e-3)
        assert fb.wheels[k].velocity_rad_s > 0.5
    answer = emu.ask(f"fault {fault} middle")
    assert answer.startswith(f"ok fault {fault} middle t="), answer
    t_fault = float(answer.rsplit("t=", 1)[1])
    drive(backend, 3.0, [6.0, 6.0, 6.0], until=lambda: backend.state is State.FAULT)
    assert backend.state is State.FAULT and "middle" in (backend.fault or "")
    drive(backend, 0.1, None)
    st = emu.status()
    detect_s = TIMEOUT_S if fault == "silent" else 0.0  # a silent wheel is only known after the timeout
    for z in st["zero_since_s"]:
        assert z is not None and z - t_fault <= detect_s + 2 * PERIOD_S, (z, t_fault)
