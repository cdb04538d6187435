"""CAN frame codecs: the published examples, round trips, and agreement with the DBC files."""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rocker_bogie_sim.hal import can_angle, can_odrive, can_vesc
from rocker_bogie_sim.hal.can_frames import FrameError, load_dbc


@pytest.fixture(scope="module")
def vesc_db():
    return load_dbc("vesc")


@pytest.fixture(scope="module")
def odrive_db():
    return load_dbc("odrive")


@pytest.fixture(scope="module")
def angle_db():
    return load_dbc("angle_sensor")


def test_published_vesc_example(vesc_db):
    # SET_DUTY 0.25 to controller 5 -> extended id 0x005, data 00 00 61 a8
    assert can_vesc.arbitration_id(5, can_vesc.SET_DUTY) == 0x005
    assert can_vesc.encode_set_duty(0.25) == bytes.fromhex("000061a8")
    msg = vesc_db.get_message_by_name("SET_DUTY")
    assert msg.is_extended_frame and msg.frame_id == 0
    assert msg.encode({"duty": 0.25}) == bytes.fromhex("000061a8")


def test_published_odrive_example(odrive_db):
    # node 1, Set_Input_Vel(-2.5, 0.25) -> id 0x02D, data 00 00 20 c0 00 00 80 3e
    assert can_odrive.arbitration_id(1, can_odrive.SET_INPUT_VEL) == 0x02D
    assert can_odrive.encode_set_input_vel(-2.5, 0.25) == bytes.fromhex("000020c00000803e")
    msg = odrive_db.get_message_by_name("Set_Input_Vel")
    assert not msg.is_extended_frame and msg.frame_id == can_odrive.SET_INPUT_VEL
    assert msg.encode({"Input_Vel": -2.5, "Input_Torque_FF": 0.25}) == bytes.fromhex("000020c00000803e")


def test_dbc_ids_match_the_codec(vesc_db, odrive_db):
    for name, packet in (("SET_DUTY", 0), ("SET_CURRENT", 1), ("SET_CURRENT_BRAKE", 2), ("SET_RPM", 3),
                         ("SET_POS", 4), ("STATUS", 9), ("STATUS_4", 16), ("STATUS_5", 27)):
        assert vesc_db.get_message_by_name(name).frame_id == can_vesc.arbitration_id(0, packet)
    for name, cmd in (("Heartbeat", 0x001), ("Estop", 0x002), ("Get_Error", 0x003), ("Set_Axis_State", 0x007),
                      ("Get_Encoder_Estimates", 0x009), ("Set_Controller_Mode", 0x00B), ("Set_Input_Pos", 0x00C),
                      ("Set_Input_Vel", 0x00D),
                      ("Set_Input_Torque", 0x00E), ("Get_Iq", 0x014), ("Get_Bus_Voltage_Current", 0x017),
                      ("Clear_Errors", 0x018), ("Get_Torques", 0x01C)):
        assert odrive_db.get_message_by_name(name).frame_id == can_odrive.arbitration_id(0, cmd)


def test_vesc_ids_split():
    assert can_vesc.split_id(can_vesc.arbitration_id(77, can_vesc.STATUS_5)) == (77, 27)
    assert can_vesc.arbitration_id(3, can_vesc.STATUS) == 0x903


@given(st.floats(-1.0, 1.0))
def test_set_duty_against_dbc(duty):
    db = load_dbc("vesc")
    data = can_vesc.encode_set_duty(duty)
    assert db.get_message_by_name("SET_DUTY").decode(data)["duty"] == pytest.approx(round(duty * 1e5) * 1e-5)
    assert can_vesc.decode_set_duty(data) == pytest.approx(duty, abs=5e-6)


@given(st.integers(-2**31, 2**31 - 1), st.integers(-32768, 32767), st.integers(-1000, 1000))
def test_vesc_status_against_dbc(erpm, cur_raw, duty_raw):
    db = load_dbc("vesc")
    s = can_vesc.Status(float(erpm), cur_raw / 10.0, duty_raw / 1000.0)
    data = can_vesc.encode_status(s)
    dec = db.get_message_by_name("STATUS").decode(data)
    assert dec["erpm"] == erpm
    assert dec["current"] == pytest.approx(cur_raw / 10.0)
    assert dec["duty"] == pytest.approx(duty_raw / 1000.0)
    assert can_vesc.decode_status(data) == s


@given(st.integers(-2**31, 2**31 - 1), st.integers(0, 32767), st.lists(st.integers(-32768, 32767), min_size=4,
                                                                       max_size=4))
def test_vesc_status_4_5_against_dbc(tach, vin_raw, raw4):
    db = load_dbc("vesc")
    s5 = can_vesc.Status5(tach, vin_raw / 10.0)
    d5 = can_vesc.encode_status_5(s5)
    assert db.get_message_by_name("STATUS_5").decode(d5)["tachometer"] == tach
    assert db.get_message_by_name("STATUS_5").decode(d5)["v_in"] == pytest.approx(vin_raw / 10.0)
    assert can_vesc.decode_status_5(d5) == s5
    s4 = can_vesc.Status4(raw4[0] / 10.0, raw4[1] / 10.0, raw4[2] / 10.0, raw4[3] / 50.0)
    d4 = can_vesc.encode_status_4(s4)
    dec = db.get_message_by_name("STATUS_4").decode(d4)
    assert dec["temp_motor"] == pytest.approx(raw4[1] / 10.0) and dec["pid_pos"] == pytest.approx(raw4[3] / 50.0)
    assert can_vesc.decode_status_4(d4) == s4


f32 = st.floats(-1e6, 1e6, width=32)


@given(f32, f32)
def test_odrive_float_frames_against_dbc(a, b):
    db = load_dbc("odrive")
    for name, enc, dec, sig in (
            ("Get_Encoder_Estimates", can_odrive.encode_encoder_estimates, can_odrive.decode_encoder_estimates,
             ("Pos_Estimate", "Vel_Estimate")),
            ("Get_Iq", can_odrive.encode_iq, can_odrive.decode_iq, ("Iq_Setpoint", "Iq_Measured")),
            ("Get_Bus_Voltage_Current", can_odrive.encode_bus_voltage_current, can_odrive.decode_bus_voltage_current,
             ("Bus_Voltage", "Bus_Current")),
            ("Set_Input_Vel", can_odrive.encode_set_input_vel, can_odrive.decode_set_input_vel,
             ("Input_Vel", "Input_Torque_FF")),
            ("Get_Torques", can_odrive.encode_torques, can_odrive.decode_torques,
             ("Torque_Target", "Torque_Estimate"))):
        data = enc(a, b)
        got = db.get_message_by_name(name).decode(data)
        assert (got[sig[0]], got[sig[1]]) == (a, b)
        assert dec(data) == (a, b)
        assert db.get_message_by_name(name).encode({sig[0]: a, sig[1]: b}) == data
    data = can_odrive.encode_set_input_torque(a)
    assert db.get_message_by_name("Set_Input_Torque").decode(data)["Input_Torque"] == a
    assert can_odrive.decode_set_input_torque(data) == a


def test_odrive_pair_frames_name_the_dbc_signals():
    db = load_dbc("odrive")
    frames = [f for f in vars(can_odrive).values() if isinstance(f, can_odrive.PairFrame)]
    assert {f.name for f in frames} == {"Set_Input_Vel", "Get_Encoder_Estimates", "Get_Iq",
                                        "Get_Bus_Voltage_Current", "Get_Torques"}
    for f in frames:
        assert tuple(sig.name for sig in db.get_message_by_name(f.name).signals) == f.signals


@given(st.integers(0, 2**32 - 1), st.integers(0, 255), st.integers(0, 255), st.booleans())
def test_odrive_heartbeat_against_dbc(err, state, result, done):
    db = load_dbc("odrive")
    hb = can_odrive.Heartbeat(err, state, result, done)
    data = can_odrive.encode_heartbeat(hb)
    dec = db.get_message_by_name("Heartbeat").decode(data)
    assert (dec["Axis_Error"], dec["Axis_State"], dec["Procedure_Result"], dec["Trajectory_Done_Flag"]) == \
        (err, state, result, int(done))
    assert can_odrive.decode_heartbeat(data) == hb


def test_odrive_command_frames_against_dbc(odrive_db):
    assert odrive_db.get_message_by_name("Set_Axis_State").decode(can_odrive.encode_set_axis_state(8)) == \
        {"Axis_Requested_State": 8}
    dec = odrive_db.get_message_by_name("Set_Controller_Mode").decode(can_odrive.encode_set_controller_mode(1, 1))
    assert dec == {"Control_Mode": 1, "Input_Mode": 1}
    assert odrive_db.get_message_by_name("Clear_Errors").decode(can_odrive.encode_clear_errors(0)) == {"Identify": 0}
    assert odrive_db.get_message_by_name("Estop").length == 0
    assert can_odrive.split_id(0x02D) == (1, 0x00D)


@given(st.integers(-32768, 32767), st.integers(-32768, 32767))
def test_angle_sensor_against_dbc(r_raw, b_raw):
    db = load_dbc("angle_sensor")
    data = can_angle.encode_angles(r_raw * 1e-4, b_raw * 1e-4)
    assert data == struct.pack("<hh", r_raw, b_raw)
    dec = db.get_message_by_name("Suspension_Angles").decode(data)
    assert dec["Rocker_Angle"] == pytest.approx(r_raw * 1e-4) and dec["Bogie_Angle"] == pytest.approx(b_raw * 1e-4)
    assert can_angle.decode_angles(data) == pytest.approx((r_raw * 1e-4, b_raw * 1e-4))


def test_angle_sensor_layout():
    # rocker 0.1 rad = 1000 = e8 03, bogie -0.25 rad = -2500 = 3c f6 (int16 little-endian, 1e-4 rad)
    assert can_angle.encode_angles(0.1, -0.25) == bytes.fromhex("e8033cf6")


@pytest.mark.parametrize(("fn", "data"), [
    (can_vesc.decode_status, b"\x00" * 7), (can_vesc.decode_status_5, b"\x00" * 5),
    (can_vesc.decode_set_duty, b"\x00"), (can_odrive.decode_heartbeat, b""),
    (can_odrive.decode_encoder_estimates, b"\x00" * 4), (can_angle.decode_angles, b"\x00\x00"),
    (can_odrive.decode_iq, struct.pack("<ff", math.nan, 0.0)),
])
def test_bad_frames_raise_frame_error(fn, data):
    with pytest.raises(FrameError):
        fn(data)


@pytest.mark.parametrize(("fn", "arg"), [(can_vesc.encode_set_duty, 1.5), (can_vesc.encode_set_duty, math.nan),
                                         (can_odrive.encode_set_input_torque, math.inf),
                                         (lambda v: can_angle.encode_angles(v, 0.0), 4.0)])
def test_unencodable_values_raise(fn, arg):
    with pytest.raises(FrameError):
        fn(arg)


def test_erpm_and_tachometer_conversions_closed_form():
    # wheel rad/s = ERPM 2 pi / 60 / (pole pairs x gear ratio)
    assert can_vesc.erpm_to_wheel_rad_s(24600.0, 1, 246.0) == pytest.approx(24600.0 * 2 * math.pi / 60 / 246.0)
    assert can_vesc.erpm_to_wheel_rad_s(7000.0, 7, 10.0) == pytest.approx(7000.0 * 2 * math.pi / 60 / 70.0)
    # one wheel revolution with 7 pole pairs and gear 10 is 70 electrical revolutions = 420 tachometer counts
    assert can_vesc.tacho_to_wheel_rad(420, 7, 10.0) == pytest.approx(2 * math.pi)
    assert can_vesc.wheel_rad_to_tacho(2 * math.pi + 1e-9, 7, 10.0) == 420


def test_steering_position_commands_against_dbc(odrive_db, vesc_db):
    """The docs' examples: 0.3 rad with the steering gear ratio 50 on ODrive node 7 (Set_Input_Pos, turns) and
    on VESC 7 (SET_POS, degrees); and the angle <-> PID position (0 ... 360 degrees) round trip."""
    turns = 0.3 * 50 / (2 * math.pi)
    assert can_odrive.arbitration_id(7, can_odrive.SET_INPUT_POS) == 0x0EC
    data = can_odrive.encode_set_input_pos(turns)
    assert data == bytes.fromhex("ebc9184000000000")
    msg = odrive_db.get_message_by_name("Set_Input_Pos")
    assert msg.frame_id == can_odrive.SET_INPUT_POS and msg.encode(
        {"Input_Pos": turns, "Vel_FF": 0.0, "Torque_FF": 0.0}) == data
    assert msg.decode(can_odrive.encode_set_input_pos(-1.5, 0.25, -0.125)) == pytest.approx(
        {"Input_Pos": -1.5, "Vel_FF": 0.25, "Torque_FF": -0.125})
    assert can_odrive.decode_set_input_pos(data)[0] == pytest.approx(turns, rel=1e-7)
    deg = math.degrees(0.3)
    assert can_vesc.arbitration_id(7, can_vesc.SET_POS) == 0x407
    assert can_vesc.encode_set_pos(deg) == bytes.fromhex("0106477e")
    vmsg = vesc_db.get_message_by_name("SET_POS")
    assert vmsg.is_extended_frame and vmsg.frame_id == can_vesc.arbitration_id(0, can_vesc.SET_POS)
    assert vmsg.decode(can_vesc.encode_set_pos(deg))["pos"] == pytest.approx(deg, abs=1e-6)
    for a in (0.0, 0.3, -0.3, 1.5708, -1.5708, math.pi):
        pos = can_vesc.angle_to_pid_pos_deg(a)
        assert 0.0 <= pos < 360.0
        assert can_vesc.pid_pos_deg_to_angle(pos) == pytest.approx(a if a != -math.pi else math.pi, abs=1e-12)
    assert can_vesc.angle_to_pid_pos_deg(-0.3) == pytest.approx(360.0 - deg)
    with pytest.raises(FrameError):
        can_odrive.encode_set_input_pos(1.0, 40.0)  # 40 rev/s does not fit int16 x 0.001
    with pytest.raises(FrameError):
        can_vesc.encode_set_pos(math.nan)
