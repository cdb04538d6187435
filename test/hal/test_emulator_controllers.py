"""The emulator's controller classes on their own (no bus): commands, the motor voltage, feedback frames."""

from __future__ import annotations

import ast
import math
import uuid

import can
import pytest

from rocker_bogie_sim.hal import can_odrive, can_vesc
from rocker_bogie_sim.hal.emulator import (
    CONTROLLERS,
    PROTOCOLS,
    CanEmulator,
    EmulatorError,
    OdriveController,
    PlantWheel,
    VescController,
)
from rocker_bogie_sim.hal.odrive import motor_torque_for, motor_velocity_setpoint_rev_s

from ..conftest import REPO

WHEEL = PlantWheel(position_rad=1.5, velocity_rad_s=0.8, current_a=2.0, voltage_v=5.0)


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_the_emulator_takes_its_controller_class_from_the_protocol(params, protocol: str):
    bus = can.Bus(interface="virtual", channel=uuid.uuid4().hex)
    emu = CanEmulator(protocol, bus, params, [1, 2, 3, 4, 5, 6])
    assert [type(c) for c in emu.controllers] == [CONTROLLERS[protocol]] * 6
    assert [(c.wheel, c.drives_plant) for c in emu.controllers] == [(0, True), (1, True), (2, True),
                                                                    (0, False), (1, False), (2, False)]
    bus.shutdown()
    with pytest.raises(EmulatorError, match="protocol 'canopen' is unknown; use vesc or odrive"):
        CanEmulator("canopen", bus, params, [1, 2, 3])


def test_the_emulator_core_has_no_protocol_branch():
    for name in ("core.py", "run.py"):
        tree = ast.parse((REPO / "rocker_bogie_sim" / "hal" / "emulator" / name).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Compare):
                operands = [node.left, *node.comparators]
                assert not any(isinstance(o, ast.Constant) and o.value in PROTOCOLS for o in operands), \
                    f"{name}:{node.lineno}: {ast.unparse(node)}"
                assert not any(ast.unparse(o).endswith(".protocol") for o in operands), \
                    f"{name}:{node.lineno}: {ast.unparse(node)}"


def test_vesc_duty_is_the_motor_voltage_until_the_command_timeout(params):
    c = VescController(1, 0, True, params)
    assert not c.on_command(can_vesc.SET_DUTY, can_vesc.encode_set_duty(0.5), 0.1)
    c.mark(0.1, False)
    assert c.motor_voltage(3.0, 24.0) == 12.0 and c.zero_since_s is None
    assert not c.command_timeout(0.6, 0.5)
    assert c.command_timeout(0.61, 0.5)
    assert c.duty == 0.0 and c.zero_since_s == 0.61 and c.motor_voltage(3.0, 24.0) == 0.0
    assert not c.command_timeout(0.7, 0.5)  # already released: counted once
    assert c.on_command(can_vesc.SET_CURRENT, can_vesc.encode_set_current(2.0), 0.8)  # not emulated: released


def test_vesc_status_frames_carry_the_plant_wheel(params):
    m = params.motor
    c = VescController(7, 2, True, params)
    c.on_command(can_vesc.SET_DUTY, can_vesc.encode_set_duty(-0.25), 0.0)
    kind_id, data = c.feedback("STATUS", WHEEL, 24.0)
    status = can_vesc.decode_status(data)
    assert kind_id == can_vesc.STATUS and c.arbitration_id(kind_id) == 7 | can_vesc.STATUS << 8
    assert can_vesc.erpm_to_wheel_rad_s(status.erpm, m.pole_pairs, m.gear_ratio) == pytest.approx(0.8, abs=1e-3)
    assert (status.current_a, status.duty) == (2.0, -0.25)
    assert can_vesc.decode_status_4(c.feedback("STATUS_4", WHEEL, 24.0)[1]).current_in_a == 0.5
    s5 = can_vesc.decode_status_5(c.feedback("STATUS_5", WHEEL, 9.5)[1])
    assert s5.v_in_v == 9.5
    assert can_vesc.tacho_to_wheel_rad(s5.tachometer, m.pole_pairs, m.gear_ratio) == pytest.approx(1.5, abs=0.005)


def armed(params, mode: int) -> OdriveController:
    c = OdriveController(1, 0, True, params)
    c.on_command(can_odrive.SET_CONTROLLER_MODE, can_odrive.encode_set_controller_mode(mode, 1), 0.0)
    c.on_command(can_odrive.SET_AXIS_STATE, can_odrive.encode_set_axis_state(8), 0.0)
    return c


def test_odrive_open_windings_then_velocity_mode_is_the_motor_at_v(params):
    m = params.motor
    c = OdriveController(1, 0, True, params)
    assert c.motor_voltage(0.5, 24.0) == pytest.approx(m.back_emf_v_s_per_rad * m.gear_ratio * 0.5)  # no current
    assert c.motor_voltage(1000.0, 24.0) == 24.0  # clamped to the bus
    c = armed(params, can_odrive.CONTROL_MODE_VELOCITY)
    assert c.on_command(can_odrive.SET_INPUT_VEL, can_odrive.encode_set_input_vel(0.0, 0.0), 0.0)  # zero input
    vel = motor_velocity_setpoint_rev_s(6.0, m)
    assert not c.on_command(can_odrive.SET_INPUT_VEL, can_odrive.encode_set_input_vel(vel, 0.0), 0.0)
    for wheel_rad_s in (-0.5, 0.0, 0.3):  # the backend's velocity setpoint for 6 V: the emulated motor sees 6 V
        assert c.motor_voltage(wheel_rad_s, 24.0) == pytest.approx(6.0, rel=1e-6)
        torque = c.status(wheel_rad_s)["torque_nm"]
        assert torque == pytest.approx(motor_torque_for(6.0, wheel_rad_s, m), rel=1e-6)


def test_odrive_torque_mode_gives_the_torque_through_the_motor_law(params):
    m = params.motor
    c = armed(params, can_odrive.CONTROL_MODE_TORQUE)
    c.on_command(can_odrive.SET_INPUT_TORQUE, can_odrive.encode_set_input_torque(0.01), 0.0)
    v = c.motor_voltage(0.4, 24.0)
    emf = m.back_emf_v_s_per_rad * m.gear_ratio * 0.4
    assert m.torque_constant_nm_per_a * (v - emf) / m.resistance_ohm == pytest.approx(0.01, rel=1e-6)
    setpoint_a, measured_a = can_odrive.decode_iq(c.feedback("iq", WHEEL, 24.0)[1])
    assert setpoint_a == pytest.approx(0.01 / m.torque_constant_nm_per_a, rel=1e-6) and measured_a == 2.0
    bus_v, bus_a = can_odrive.decode_bus_voltage_current(c.feedback("bus", WHEEL, 20.0)[1])
    assert (bus_v, bus_a) == (20.0, pytest.approx(5.0 * 2.0 / 20.0))
    pos_rev, vel_rev_s = can_odrive.decode_encoder_estimates(c.feedback("encoder", WHEEL, 24.0)[1])
    turns_per_rad = m.gear_ratio / (2 * math.pi)
    assert (pos_rev, vel_rev_s) == pytest.approx((1.5 * turns_per_rad, 0.8 * turns_per_rad), rel=1e-6)


def test_odrive_errors_disarm_and_an_injected_one_outlives_clear_errors(params):
    c = armed(params, can_odrive.CONTROL_MODE_TORQUE)
    c.on_command(can_odrive.SET_INPUT_TORQUE, can_odrive.encode_set_input_torque(0.01), 0.0)
    c.mark(0.0, False)
    assert c.on_command(can_odrive.ESTOP, b"", 0.2)
    assert (c.axis_state, c.axis_error, c.zero_since_s) == (can_odrive.AXIS_STATE_IDLE,
                                                            can_odrive.ERROR_ESTOP_REQUESTED, 0.2)
    c.on_command(can_odrive.SET_AXIS_STATE, can_odrive.encode_set_axis_state(8), 0.3)
    assert c.axis_state == can_odrive.AXIS_STATE_IDLE  # refused while in error
    c.inject_error(None, 0.4)
    c.on_command(can_odrive.CLEAR_ERRORS, b"\x00", 0.5)
    assert c.axis_error == can_odrive.ERROR_DRV_FAULT  # the injected error stays
    heartbeat = can_odrive.decode_heartbeat(c.feedback("heartbeat", WHEEL, 24.0)[1])
    assert (heartbeat.axis_error, heartbeat.axis_state) == (can_odrive.ERROR_DRV_FAULT, can_odrive.AXIS_STATE_IDLE)
    c.clear_error()
    c.on_command(can_odrive.CLEAR_ERRORS, b"\x00", 0.6)
    assert not c.on_command(can_odrive.SET_AXIS_STATE, can_odrive.encode_set_axis_state(8), 0.7)
    assert c.axis_state == can_odrive.AXIS_STATE_CLOSED_LOOP_CONTROL
