"""VESC and ODrive backends against the CAN emulator on a virtual bus (one process, one fake clock)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import can
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rocker_bogie_sim.hal import BackendConfigError, BackendFault, State, can_odrive, can_vesc
from rocker_bogie_sim.hal.can_backend import SEND_ATTEMPTS
from rocker_bogie_sim.hal.odrive import motor_torque_for, motor_velocity_setpoint_rev_s, vel_gain_nm_per_rev_s
from rocker_bogie_sim.hal.registry import backend_class
from rocker_bogie_sim.hal.vesc import duty_for
from rocker_bogie_sim.physics.motor import wheel_speed_closed_form

from .rig import Rig

PERIOD_S = 0.01  # feedback period of the emulator (100 Hz)
ERPM_STEP_RAD_S = 2 * math.pi / 60 / 246.0  # one ERPM at the wheel (gear 246, one pole pair)


@pytest.fixture(params=["vesc", "odrive"])
def rig(request: pytest.FixtureRequest, params) -> Iterator[Rig]:
    r = Rig(request.param, params)
    r.start()
    yield r
    r.close()


def test_vesc_duty_is_voltage_over_v_in(params):
    r = Rig("vesc", params)
    r.start()
    volts = [6.0, -3.0, 9.5]
    r.run(0.1, volts)
    v_in = params.can.supply_voltage_v
    for k, v in enumerate(volts):
        assert r.backend.last_duty[k] == v / v_in  # duty = V / V_in exactly
        assert r.emu.controllers[k].duty == pytest.approx(v / v_in, abs=0.5e-5)  # int32 x 1e5 on the wire
    r.run(0.02, [30.0, -30.0, 0.0])  # beyond V_in x max_duty: clamped
    assert [c.duty for c in r.emu.controllers] == [params.can.max_duty, -params.can.max_duty, 0.0]
    r.close()


def test_vesc_feedback_is_erpm_over_pole_pairs_and_gear(params):
    r = Rig("vesc", params)
    r.start()
    r.run(1.0, [6.0, 6.0, 6.0])
    fb = r.backend.read()
    m = params.motor
    for k, w in enumerate(fb.wheels):
        plant_rad_s = r.emu.status()["wheel_rad_s"][k]
        erpm = round(plant_rad_s * m.pole_pairs * m.gear_ratio * 60 / (2 * math.pi))
        assert w.velocity_rad_s == pytest.approx(erpm * 2 * math.pi / 60 / (m.pole_pairs * m.gear_ratio))
        assert abs(w.velocity_rad_s - plant_rad_s) < ERPM_STEP_RAD_S + 1e-4
        assert abs(w.position_rad - r.emu.status()["wheel_rad"][k]) < 2 * math.pi / (6 * 246) + PERIOD_S * 1.0
        assert w.bus_voltage_v == pytest.approx(params.can.supply_voltage_v)
        assert w.temperature_c == 25.0 and w.age_s <= PERIOD_S
        assert w.current_a == pytest.approx(r.emu.status()["current_a"][k], abs=0.06)
    assert fb.wheels[0].velocity_rad_s > 0.5  # it drives
    r.close()


def torque_mode(params):
    return dataclasses.replace(params, can=dataclasses.replace(params.can, odrive_control="torque"))


def test_odrive_velocity_mode_runs_the_motor_law_in_the_odrive(params):
    """Default mode: Set_Input_Vel(V / k_e); the ODrive's P loop (vel_gain k_t k_e / R) is the DC motor,
    so the wheels settle at the motor law's steady speed under their rolling-resistance load."""
    m = params.motor
    assert vel_gain_nm_per_rev_s(m) == pytest.approx(
        2 * math.pi * m.torque_constant_nm_per_a * m.back_emf_v_s_per_rad / m.resistance_ohm, rel=1e-15)
    r = Rig("odrive", params)
    r.start()
    assert [c.control_mode for c in r.emu.controllers] == [can_odrive.CONTROL_MODE_VELOCITY] * 3
    volts = m.nominal_voltage_v
    r.run(3.0, [volts] * 3)
    load_nm = params.ground.rolling_resistance * params.mass_kg * params.gravity_m_s2 / 3 * params.wheel_radius_m
    omega = wheel_speed_closed_form(params, volts, load_nm)
    for k, c in enumerate(r.emu.controllers):
        assert c.vel_setpoint_rev_s == pytest.approx(volts / m.back_emf_v_s_per_rad / (2 * math.pi), rel=1e-6)
        assert motor_velocity_setpoint_rev_s(volts, m) * 2 * math.pi * m.back_emf_v_s_per_rad == \
            pytest.approx(volts, rel=1e-12)
        assert r.backend.read().wheels[k].velocity_rad_s == pytest.approx(omega, rel=0.02)
    r.close()


def test_odrive_velocity_mode_fault_sends_zero_velocity_idle_estop(params):
    r = Rig("odrive", params)
    spy = RecordingBus(r.channel)
    r.backend._bus = spy
    r.start()
    r.run(0.1, [6.0, 6.0, 6.0])
    before = len(spy.sent)
    r.emu.inject("error", "front")
    r.run(2 * PERIOD_S, [6.0, 6.0, 6.0])
    assert r.backend.state is State.FAULT
    after = [(m.arbitration_id >> 5, m.arbitration_id & 0x1F, bytes(m.data)) for m in spy.sent[before:]]
    first_estop = next(i for i, f in enumerate(after) if f[1] == can_odrive.ESTOP)
    zero = can_odrive.encode_set_input_vel(0.0, 0.0)
    assert after[first_estop - 6:first_estop - 3] == [(n, can_odrive.SET_INPUT_VEL, zero) for n in (1, 2, 3)]
    assert all(not r.emu.controllers[k].vel_setpoint_rev_s for k in range(3))
    r.close()


def test_odrive_torque_mode_at_200_hz_reaches_the_motor_law_speed(params):
    """Torque mode as the plant node drives it: write, then update, once per 5 ms tick; write
    drains the bus first, so the torque comes from the newest speed, and the wheels settle at the
    motor law's speed (from the previous tick's speed they oscillate). With the stator's
    reaction on the links, the law sampled at 100 Hz oscillates (the wheels swing between -1.0
    and 3.9 rad/s): torque mode needs the node at 200 Hz or more."""
    r = Rig("odrive", torque_mode(params), timeout_s=0.5)
    r.start()
    m = params.motor
    speeds = []
    for i in range(3000):
        r.t = round(r.t + 0.001, 9)
        r.emu.step(r.t)
        if i % 5 == 4:  # the node's order: write the command, then update (poll, check health)
            r.backend.write([m.nominal_voltage_v] * 3)
            r.backend.update(r.t, 1)
        if i >= 2000:
            speeds.append(r.emu.status()["wheel_rad_s"])
    load_nm = params.ground.rolling_resistance * params.mass_kg * params.gravity_m_s2 / 3 * params.wheel_radius_m
    omega = wheel_speed_closed_form(params, m.nominal_voltage_v, load_nm)
    assert np.min(speeds) == pytest.approx(omega, rel=0.02) and np.max(speeds) == pytest.approx(omega, rel=0.02)
    r.close()


def test_odrive_torque_is_the_motor_law(params):
    params = torque_mode(params)
    r = Rig("odrive", params)
    r.start()
    assert [c.axis_state for c in r.emu.controllers] == [can_odrive.AXIS_STATE_CLOSED_LOOP_CONTROL] * 3
    assert [c.control_mode for c in r.emu.controllers] == [can_odrive.CONTROL_MODE_TORQUE] * 3
    r.run(0.5, [6.0, 4.0, -2.0])
    m = params.motor
    r.backend.write([6.0, 4.0, -2.0])  # the torque now, from the speeds the backend holds now
    for k, v in enumerate([6.0, 4.0, -2.0]):
        w = r.backend.wheels[k].velocity_rad_s
        closed_form = m.torque_constant_nm_per_a * \
            (v - m.back_emf_v_s_per_rad * m.gear_ratio * w) / m.resistance_ohm
        assert r.backend.last_torque_nm[k] == pytest.approx(closed_form, rel=1e-12)
        assert motor_torque_for(v, w, m) == pytest.approx(closed_form, rel=1e-12)
    r.emu.step(r.t)
    for k in range(3):
        assert r.emu.controllers[k].torque_nm == pytest.approx(r.backend.last_torque_nm[k], rel=1e-6)  # float32
    r.run(1.0, [6.0, 6.0, 6.0])
    fb = r.backend.read()
    for k, w in enumerate(fb.wheels):  # turns/s of the motor -> rad/s at the wheel
        assert w.velocity_rad_s == pytest.approx(r.emu.status()["wheel_rad_s"][k], abs=1e-3)
        assert w.bus_voltage_v == pytest.approx(params.can.supply_voltage_v)
    assert fb.wheels[0].velocity_rad_s > 0.5
    r.close()


def test_odrive_speed_matches_the_vesc_speed(params):
    """The same voltage command gives the same wheel speed through either protocol (same motor law)."""
    speeds = {}
    for proto in ("vesc", "odrive"):
        r = Rig(proto, params)
        r.start()
        r.run(1.5, [6.0, 6.0, 6.0])
        speeds[proto] = r.emu.status()["wheel_rad_s"]
        r.close()
    # the ODrive's torque law includes the gear efficiency as a factor; the plant models it as a loss
    # torque, so the two agree to a few percent, not exactly
    for a, b in zip(speeds["vesc"], speeds["odrive"], strict=True):
        assert a == pytest.approx(b, rel=0.1)


FAULTS = [("silent", None), ("no_heartbeat", None), ("drop", 1.0), ("delay", 0.05), ("undervoltage", 6.0),
          ("bus_off", None), ("error", None)]


CASES = [(p, k, v) for p in ("vesc", "odrive") for k, v in FAULTS if not (p == "vesc" and k == "error")]  # VESC
# status frames carry no error code


@pytest.mark.parametrize(("protocol", "kind", "value"), CASES, ids=[f"{p}-{k}" for p, k, _ in CASES])
def test_every_fault_zeroes_every_wheel_within_two_feedback_periods(params, protocol, kind, value):
    r = Rig(protocol, params)
    r.start()
    r.run(0.2, [6.0, 6.0, 6.0])
    assert all(c.zero_since_s is None for c in r.emu.controllers)
    t0 = r.t
    r.emu.inject(kind, "middle", value)
    r.run(2 * PERIOD_S, [6.0, 6.0, 6.0])
    assert r.backend.state is State.FAULT, kind
    assert r.backend.fault and "\n" not in r.backend.fault
    for c in r.emu.controllers:
        assert c.zero_since_s is not None and c.zero_since_s - t0 <= 2 * PERIOD_S + 1e-9
        if protocol == "odrive":
            assert c.axis_state == can_odrive.AXIS_STATE_IDLE
    with pytest.raises(BackendFault):
        r.backend.write([1.0, 1.0, 1.0])
    r.close()


@pytest.mark.parametrize("kind", ["silent", "undervoltage", "bus_off"])
@pytest.mark.parametrize("protocol", ["vesc", "odrive"])
def test_fault_recovers_only_when_feedback_returns_and_reset_is_asked(params, protocol, kind):
    r = Rig(protocol, params)
    r.start()
    r.run(0.1, [6.0, 6.0, 6.0])
    r.emu.inject(kind, "front")
    r.run(0.1, [6.0, 6.0, 6.0])
    assert r.backend.state is State.FAULT
    if kind == "bus_off":
        assert r.backend.fault == "CAN bus-off (error frame)"
    else:
        assert "front" in (r.backend.fault or "")
        assert r.backend.reset_fault() is False  # the cause is still there
    if kind == "silent":
        assert r.backend.read().wheels[0].fault_flags  # and the wheel says so
    r.emu.clear()
    r.run(0.05)
    assert r.backend.state is State.FAULT  # no reset asked: stays in FAULT
    assert r.backend.reset_fault() is True
    r.run(0.3, [6.0, 6.0, 6.0])
    assert r.backend.state is State.ACTIVE
    assert all(c.zero_since_s is None for c in r.emu.controllers)  # commands flow again
    if protocol == "odrive":
        assert [c.axis_state for c in r.emu.controllers] == [can_odrive.AXIS_STATE_CLOSED_LOOP_CONTROL] * 3
    r.close()


def test_deactivate_and_close_send_zero_first(rig):
    rig.run(0.1, [6.0, 6.0, 6.0])
    assert all(c.zero_since_s is None for c in rig.emu.controllers)
    rig.backend.deactivate()
    rig.emu.step(rig.t)
    assert all(c.zero_since_s == rig.t for c in rig.emu.controllers)
    rig.backend.activate()
    rig.run(0.1, [6.0, 6.0, 6.0])
    assert all(c.zero_since_s is None for c in rig.emu.controllers)
    rig.backend.close()
    rig.emu.step(rig.t)
    assert all(c.zero_since_s == rig.t for c in rig.emu.controllers)
    if rig.emu.protocol == "odrive":
        assert all(c.axis_state == can_odrive.AXIS_STATE_IDLE for c in rig.emu.controllers)


class RecordingBus(can.BusABC):
    """A virtual bus that records what is sent and can fail the first ``fail`` sends."""

    def __init__(self, channel: str, fail: int = 0) -> None:
        self._inner = can.Bus(interface="virtual", channel=channel)
        self.sent: list[can.Message] = []
        self.fail = fail
        self.attempts = 0
        super().__init__(channel=channel)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.attempts += 1
        if self.fail > 0:
            self.fail -= 1
            raise can.CanOperationError("Failed to transmit: [Errno 105] No buffer space available")
        self.sent.append(msg)
        self._inner.send(msg, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self._inner.recv(timeout), False

    def shutdown(self) -> None:
        self._inner.shutdown()
        super().shutdown()


@pytest.mark.parametrize("protocol", ["vesc", "odrive"])
def test_only_configured_ids_are_written(params, protocol):
    ids = (7, 9, 12)
    r = Rig(protocol, params, ids=ids)
    spy = RecordingBus(r.channel)
    r.backend._bus = spy
    r.backend._own_bus = True
    r.start()
    r.run(0.2, [6.0, 6.0, 6.0])
    r.emu.inject("silent", "rear")
    r.run(0.2, [6.0, 6.0, 6.0])
    assert r.backend.reset_fault() is False
    r.close()
    if protocol == "vesc":
        allowed = {cid | (can_vesc.SET_DUTY << 8) for cid in ids}
    else:
        allowed = {(nid << 5) | cmd for nid in ids for cmd in (0x002, 0x007, 0x00B, 0x00D, 0x00E, 0x018)}
    assert spy.sent and {m.arbitration_id for m in spy.sent} <= allowed
    assert all(m.is_extended_id == (protocol == "vesc") for m in spy.sent)


def test_sends_are_rate_limited(params):
    r = Rig("vesc", params, send_rate_hz=50.0)
    spy = RecordingBus(r.channel)
    r.backend._bus = spy
    r.start()
    before = len(spy.sent)
    for _ in range(100):  # 100 writes at one instant: the bucket holds two command ticks
        r.backend.write([1.0, 1.0, 1.0])
    assert len(spy.sent) - before == 2 * 3
    before = len(spy.sent)
    r.run(1.0, [2.0, 2.0, 2.0], write_period_s=0.001)  # 1000 writes in one second at 50 Hz
    ticks = (len(spy.sent) - before) / 3
    assert 49 <= ticks <= 51
    assert r.backend.counters["commands_deferred"] > 900
    r.close()


def test_send_errors_retry_then_fault_never_raise(params):
    r = Rig("vesc", params)
    spy = RecordingBus(r.channel, fail=SEND_ATTEMPTS - 1)  # fails twice, then works: retried, no fault
    r.backend._bus = spy
    r.start()
    r.run(0.05, [6.0, 6.0, 6.0])
    assert r.backend.state is State.ACTIVE and r.backend.counters["send_retries"] == SEND_ATTEMPTS - 1
    spy.fail = 10 ** 6  # the transmit buffer stays full
    r.backend.write([6.0, 6.0, 6.0])  # does not raise
    r.run(0.05, [6.0, 6.0, 6.0])
    assert r.backend.state is State.FAULT and "failed 3 times" in (r.backend.fault or "")
    assert r.backend.counters["send_failures"] >= 1
    r.close()  # closing with a dead bus does not raise either


def test_bad_and_foreign_frames_are_counted(params):
    r = Rig("vesc", params)
    r.start()
    inject = can.Bus(interface="virtual", channel=r.channel)
    inject.send(can.Message(arbitration_id=can_vesc.arbitration_id(1, can_vesc.STATUS), data=b"\x01\x02",
                            is_extended_id=True))
    inject.send(can.Message(arbitration_id=can_vesc.arbitration_id(99, can_vesc.STATUS), data=bytes(8),
                            is_extended_id=True))
    r.run(0.02, [1.0, 1.0, 1.0])
    assert r.backend.counters["bad_frames"] == 1 and r.backend.counters["foreign_frames"] >= 1
    assert r.backend.state is State.ACTIVE
    inject.shutdown()
    r.close()


@pytest.mark.parametrize("protocol", ["vesc", "odrive"])
def test_angle_sensor_frames_become_rocker_and_bogie(params, protocol):
    r = Rig(protocol, params, angle_sensor_id=0x7F0, terrain="slope:angle=10,start=-2")
    r.start()
    r.run(0.3)
    fb = r.backend.read()
    st = r.emu.status()
    assert abs(st["rocker_rad"]) > 0.1  # on the slope
    assert fb.rocker_rad == pytest.approx(st["rocker_rad"], abs=0.6e-4 + 1e-3)
    assert fb.bogie_rad == pytest.approx(st["bogie_rad"], abs=0.6e-4 + 1e-3)
    r.close()


def test_no_angle_sensor_gives_none(rig):
    fb = rig.backend.read()
    assert fb.rocker_rad is None and fb.bogie_rad is None


@pytest.mark.parametrize(("options", "match"), [
    ({"ids": [1, 2, 3], "speed": 1}, "unknown option 'speed'"),
    ({"ids": [1, 2]}, "option 'ids' must be a list of 3"),
    ({"ids": [1, 2, 2]}, "option 'ids' must name 3 different"),
    ({"ids": [1, 2, 300]}, r"option 'ids\[2\]' \(rear\)"),
    ({"ids": [1, 2, 3], "bitrate": "fast"}, "option 'bitrate'"),
    ({"ids": [1, 2, 3], "feedback_timeout_s": 0.0}, "option 'feedback_timeout_s'"),
    ({"ids": [1, 2, 3], "send_rate_hz": math.nan}, "option 'send_rate_hz'"),
    ({"ids": [1, 2, 3], "angle_sensor_id": 4096}, "option 'angle_sensor_id'"),
    ({"ids": [1, 2, 3], "interface": ""}, "option 'interface'"),
])
@pytest.mark.parametrize("protocol", ["vesc", "odrive"])
def test_bad_options_are_named(params, protocol, options, match):
    with pytest.raises(BackendConfigError, match=match):
        backend_class(protocol).from_options(params, {"interface": "virtual", "channel": "x", **options})


def test_odrive_node_ids_and_angle_sensor_collision(params):
    with pytest.raises(BackendConfigError, match=r"option 'ids\[0\]' \(front\) must be a node id 0 ... 63"):
        backend_class("odrive").from_options(params, {"ids": [64, 1, 2]})
    b = backend_class("odrive").from_options(params, {"interface": "virtual", "channel": "collide",
                                                      "ids": [1, 2, 3], "angle_sensor_id": (2 << 5) | 0x0E})
    with pytest.raises(BackendConfigError, match=r"option 'angle_sensor_id'.*collides"):
        b.configure()
    b.close()


def test_odrive_emulator_answers_remote_frames(params):
    r = Rig("odrive", params, feedback_rate_hz=1.0, heartbeat_rate_hz=1.0)
    r.backend.configure()
    r.run(0.01)
    host = can.Bus(interface="virtual", channel=r.channel)
    host.send(can.Message(arbitration_id=can_odrive.arbitration_id(2, can_odrive.GET_BUS_VOLTAGE_CURRENT),
                          is_remote_frame=True, is_extended_id=False, dlc=8))
    r.emu.step(r.t)
    got = [m for m in iter(lambda: host.recv(0.0), None)
           if m.arbitration_id == can_odrive.arbitration_id(2, can_odrive.GET_BUS_VOLTAGE_CURRENT)]
    assert len(got) == 1 and not got[0].is_remote_frame
    assert can_odrive.decode_bus_voltage_current(bytes(got[0].data))[0] == pytest.approx(params.can.supply_voltage_v)
    host.shutdown()
    r.close()


def test_odrive_fault_sequence_is_torque_zero_then_idle_then_estop(params):
    r = Rig("odrive", torque_mode(params))
    spy = RecordingBus(r.channel)
    r.backend._bus = spy
    r.start()
    r.run(0.1, [6.0, 6.0, 6.0])
    before = len(spy.sent)
    r.emu.inject("error", "rear")  # DRV_FAULT: the rear axis disarms and says so in its heartbeat
    r.run(2 * PERIOD_S, [6.0, 6.0, 6.0])
    assert r.backend.state is State.FAULT and "rear (node 3): axis error DRV_FAULT" in (r.backend.fault or "")
    assert "DRV_FAULT" in r.backend.read().wheels[2].fault_flags
    after = [(m.arbitration_id >> 5, m.arbitration_id & 0x1F, bytes(m.data)) for m in spy.sent[before:]]
    first_estop = next(i for i, f in enumerate(after) if f[1] == can_odrive.ESTOP)
    stop = after[first_estop - 6:first_estop + 3]  # the fault's frames: 3 x torque 0, 3 x IDLE, 3 x Estop
    zero = can_odrive.encode_set_input_torque(0.0)
    assert stop[:3] == [(n, can_odrive.SET_INPUT_TORQUE, zero) for n in (1, 2, 3)]
    assert stop[3:6] == [(n, can_odrive.SET_AXIS_STATE, can_odrive.encode_set_axis_state(1)) for n in (1, 2, 3)]
    assert stop[6:9] == [(n, can_odrive.ESTOP, b"") for n in (1, 2, 3)]
    r.close()


@given(st.floats(-100.0, 100.0), st.floats(0.5, 60.0))
def test_duty_is_v_over_v_in_clamped(volts, v_in):
    duty = duty_for(volts, v_in, 0.95)
    if abs(volts / v_in) <= 0.95:
        assert duty == volts / v_in
    else:
        assert duty == math.copysign(0.95, volts)
    assert duty_for(volts, math.nan, 0.95) == 0.0 and duty_for(volts, 0.0, 0.95) == 0.0


def test_vesc_emulator_releases_the_motor_after_its_command_timeout(params):
    r = Rig("vesc", params, timeout_s=5.0)
    r.start()
    r.run(0.1, [6.0, 6.0, 6.0])
    assert r.emu.controllers[0].duty == 0.25
    r.run(r.emu.command_timeout_s + 0.01)  # no more commands: the firmware's timeout stops the motor
    assert [c.duty for c in r.emu.controllers] == [0.0, 0.0, 0.0]
    assert r.emu.counters["command_timeouts"] == 3
    r.close()


def test_stale_feedback_before_activate_is_flagged_not_a_fault(params):
    r = Rig("vesc", params)
    r.backend.configure()
    r.emu.inject("silent", "all")
    r.run(0.1)
    fb = r.backend.read()
    assert r.backend.state is State.INACTIVE
    assert all(w.age_s == math.inf and "STATUS_lost" in w.fault_flags for w in fb.wheels)
    r.backend.activate()
    r.run(0.002)
    assert r.backend.state is State.FAULT and "no STATUS received" in (r.backend.fault or "")
    r.close()
