"""The spatial rover's CAN backends (six drive and four steering controllers) against the spatial CAN
emulator on a real python-can ``virtual`` bus, one process, one fake clock. The frames on the wire are
decoded with cantools from the DBC files (config/can/*.dbc), not with the codecs under test."""

from __future__ import annotations

import dataclasses
import math
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import can
import pytest
import yaml

from rocker_bogie_sim.errors import ConfigError
from rocker_bogie_sim.hal import BackendConfigError, State
from rocker_bogie_sim.hal.can_frames import load_dbc
from rocker_bogie_sim.hal.emulator.spatial import SpatialCanEmulator, default_ids
from rocker_bogie_sim.hal.outputs import OutputBuilder, planar_motion
from rocker_bogie_sim.hal.registry import backend_class
from rocker_bogie_sim.physics.motor import wheel_speed_closed_form
from rocker_bogie_sim.physics.params import config_file
from rocker_bogie_sim.physics.spatial.params3d import load_params3d, params3d_from_dict
from rocker_bogie_sim.physics.spatial.simplant3d import STEERED_NAMES, WHEEL_NAMES3D
from rocker_bogie_sim.physics.spatial.steering import CORNERS, corner_steering, wheel_positions

DT_S = 0.001
P3 = load_params3d()
GEAR = 50.0  # can.steer_gear_ratio of config/rover3d.yaml
ANGLES = [0.3, -0.2, -0.3, 0.2]  # front_left, front_right, rear_left, rear_right (rad)


class Rig3D:
    """Backend, emulator and a listening bus on one virtual channel; every frame the backend sends is kept."""

    def __init__(self, protocol: str, params3d: Any = P3, timeout_s: float = 0.05) -> None:
        self.t = 0.0
        self.protocol = protocol
        channel = uuid.uuid4().hex
        self.emu_bus = can.Bus(interface="virtual", channel=channel)
        self.sniff = can.Bus(interface="virtual", channel=channel)
        self.emu = SpatialCanEmulator(protocol, self.emu_bus, params3d, default_ids(params3d), heartbeat_rate_hz=100.0)
        options = {"interface": "virtual", "channel": channel, "bitrate": 500000, "ids": [1, 2, 3],
                   "feedback_timeout_s": timeout_s, "angle_sensor_id": -1, "send_rate_hz": 100.0}
        self.backend = backend_class(protocol).from_options3d(params3d, options, clock=lambda: self.t)
        self.frames: list[can.Message] = []

    def run(self, duration_s: float, volts: list[float] | None = None) -> None:
        next_write = self.t
        for _ in range(round(duration_s / DT_S)):
            self.t = round(self.t + DT_S, 9)
            self.emu.step(self.t)
            self.backend.update(self.t, 1)
            if volts is not None and self.t + 1e-9 >= next_write:
                next_write += 0.01
                if self.backend.state is State.ACTIVE:
                    self.backend.write(volts)
            self.drain()

    def drain(self) -> None:
        while (msg := self.sniff.recv(timeout=0.0)) is not None:
            if self._from_backend(msg):
                self.frames.append(msg)

    def _from_backend(self, msg: can.Message) -> bool:
        if self.protocol == "vesc":  # commands: packets 0-4; the emulator sends 9, 16, 27
            return msg.is_extended_id and (msg.arbitration_id >> 8) <= 4
        return not msg.is_extended_id and (msg.arbitration_id & 0x1F) in (0x002, 0x007, 0x00B, 0x00C, 0x00D,
                                                                           0x00E, 0x018)

    def start(self) -> None:
        self.backend.configure()
        self.run(0.05)
        self.backend.activate()
        self.run(0.05)

    def decoded(self, name: str) -> dict[int, dict[str, float]]:
        """The newest frame of message ``name`` per controller id, decoded with the DBC file."""
        db = load_dbc(self.protocol)
        msg_def = db.get_message_by_name(name)
        out: dict[int, dict[str, float]] = {}
        for m in self.frames:
            if self.protocol == "vesc":
                cid, kind = m.arbitration_id & 0xFF, m.arbitration_id & ~0xFF
            else:
                cid, kind = m.arbitration_id >> 5, m.arbitration_id & 0x1F
            if kind == (msg_def.frame_id & 0x1FFFFFFF):
                out[cid] = msg_def.decode(bytes(m.data))
        return out

    def close(self) -> None:
        self.backend.close()
        self.emu.step(self.t)
        self.sniff.shutdown()
        self.emu_bus.shutdown()


@pytest.fixture(params=["vesc", "odrive"])
def rig(request: pytest.FixtureRequest) -> Iterator[Rig3D]:
    r = Rig3D(request.param)
    r.start()
    yield r
    r.close()


def test_steering_goes_out_as_position_commands_and_comes_back_from_the_controllers(rig):
    """ODrive: position control, Set_Input_Pos = angle x gear / 2 pi turns; VESC: SET_POS = the angle in degrees
    (0 ... 360). The servos reach the angles (the plant's servo model) and the feedback reports them."""
    b, emu = rig.backend, rig.emu
    assert b.wheel_names == WHEEL_NAMES3D and b.steered == STEERED_NAMES
    b.steer(ANGLES)
    rig.run(0.6, [0.0] * 6)  # 0.3 rad at the servo's 2 rad/s (0.15 s), then settled
    steer_ids = P3.can.steer_ids
    if rig.protocol == "odrive":
        modes = rig.decoded("Set_Controller_Mode")
        assert [modes[i]["Control_Mode"] for i in P3.can.drive_ids] == [2] * 6  # velocity
        assert [modes[i]["Control_Mode"] for i in steer_ids] == [3] * 4  # position
        pos = rig.decoded("Set_Input_Pos")
        for i, a in zip(steer_ids, ANGLES, strict=True):
            assert pos[i]["Input_Pos"] == pytest.approx(a * GEAR / (2 * math.pi), rel=1e-6)
            assert pos[i]["Vel_FF"] == 0 and pos[i]["Torque_FF"] == 0
        tol = 1e-5  # float32 turns
    else:
        pos = rig.decoded("SET_POS")
        for i, a in zip(steer_ids, ANGLES, strict=True):
            assert pos[i]["pos"] == pytest.approx(math.degrees(a) % 360.0, abs=1e-6)
        assert set(rig.decoded("SET_DUTY")) == set(P3.can.drive_ids)
        tol = math.radians(0.02)  # STATUS_4's PID position: int16 x 50 degrees
    st = emu.status()
    fb = b.read()
    for k, a in enumerate(ANGLES):
        assert st["steer_rad"][k] == pytest.approx(a, abs=2e-3)  # the servo has reached its command
        assert fb.steer_rad[k] == pytest.approx(st["steer_rad"][k], abs=tol)
    assert fb.steer_command_rad == tuple(ANGLES)


@pytest.fixture
def odrive_rig() -> Iterator[Rig3D]:
    """The ODrive rig only, for the slower runs (the VESC's drive path is the planar one, tested there)."""
    r = Rig3D("odrive")
    r.start()
    yield r
    r.close()


def test_six_drive_wheels_reach_the_motor_laws_steady_speed(odrive_rig):
    """Flat ground, 6 V on all six wheels: the motor law is linear in the speed, so the mean wheel speed is
    the law's steady speed under the mean rolling-resistance load, c_rr m g r / 6 (the wheels' shares differ)."""
    rig = odrive_rig
    rig.run(1.0, [6.0] * 6)
    pl = P3.planar
    rr = pl.ground.rolling_resistance * P3.body.mass_kg * pl.gravity_m_s2 / 6 * pl.wheel_radius_m
    omega = wheel_speed_closed_form(pl, 6.0, rr)
    fb = rig.backend.read()
    assert rig.backend.state is State.ACTIVE, rig.backend.fault
    mean = sum(w.velocity_rad_s for w in fb.wheels) / 6
    assert mean == pytest.approx(omega, rel=0.01)
    assert [w.velocity_rad_s for w in fb.wheels] == pytest.approx(rig.emu.status()["wheel_rad_s"], abs=2e-3)


def test_steering_beyond_the_limit_is_clamped_and_counted(rig):
    limit = P3.steering.angle_limit_rad
    rig.backend.steer([2.0, -2.0, 0.0, 0.1])
    rig.run(0.05, [0.0] * 6)
    assert rig.backend.steer_rad == [limit, -limit, 0.0, 0.1]
    assert rig.backend.counters["steer_clamped"] == 2
    with pytest.raises(ValueError, match="steering needs 4 finite angles"):
        rig.backend.steer([0.1, math.nan, 0.0, 0.0])
    if rig.protocol == "odrive":
        sent = rig.decoded("Set_Input_Pos")[P3.can.steer_ids[1]]["Input_Pos"]
        assert sent == pytest.approx(-limit * GEAR / (2 * math.pi), rel=1e-6)
    else:
        assert rig.decoded("SET_POS")[P3.can.steer_ids[1]]["pos"] == pytest.approx(360.0 - math.degrees(limit))


def test_a_silent_steering_controller_stops_every_axis_until_reset(rig):
    b, emu = rig.backend, rig.emu
    b.steer(ANGLES)
    rig.run(0.3, [6.0] * 6)
    emu.inject("silent", "steer_rear_left")
    rig.run(0.2, [6.0] * 6)
    assert b.state is State.FAULT and "steer_rear_left" in (b.fault or ""), b.fault
    st = emu.status()
    if rig.protocol == "odrive":
        assert st["axis_state"] == [1] * 10  # IDLE on every axis, the steering ones too (released)
        assert all(t == 0.0 for t in st["torque_nm"])
    else:
        assert st["duty"] == [0.0] * 10
        assert all(c.pos_deg is None for c in emu.controllers[6:])  # SET_CURRENT 0: released
    assert b.reset_fault() is False  # still silent
    emu.clear()
    rig.run(0.1)
    assert b.reset_fault() is True
    rig.run(0.3, [6.0] * 6)
    assert b.state is State.ACTIVE and rig.emu.status()["steer_rad"][2] == pytest.approx(ANGLES[2], abs=2e-3)


def test_close_stops_and_releases_every_axis():
    for protocol in ("vesc", "odrive"):
        r = Rig3D(protocol)
        r.start()
        r.backend.steer(ANGLES)
        r.run(0.05, [6.0] * 6)
        r.backend.close()
        r.emu.step(r.t + DT_S)
        st = r.emu.status()
        if protocol == "odrive":
            assert st["axis_state"] == [1] * 10
        else:
            assert st["duty"] == [0.0] * 10 and all(c.pos_deg is None for c in r.emu.controllers[6:])
        r.sniff.shutdown()
        r.emu_bus.shutdown()


def test_a_released_steering_servo_goes_limp_and_the_wheel_turns_on_freely():
    """Released mid-slew (close: ODrive IDLE, VESC SET_CURRENT 0), a servo has no holding torque: with the
    contact point on the steering axis (flat ground) nothing brakes the wheel, so it keeps the slew rate
    (the rate limit) as a free rotor does; a servo holding its angle would stop within milliseconds."""
    rate_limit = P3.steering.rate_limit_rad_s
    for protocol in ("vesc", "odrive"):
        r = Rig3D(protocol)
        r.start()
        r.backend.steer([1.2] * 4)  # far: the servos slew at their rate limit
        r.run(0.2, [0.0] * 6)
        a0 = r.emu.status()["steer_rad"]
        r.run(0.01, [0.0] * 6)
        a1 = r.emu.status()["steer_rad"]
        assert all((y - x) / 0.01 == pytest.approx(rate_limit, rel=0.02) for x, y in zip(a0, a1, strict=True))
        assert all(x < 1.0 for x in a1)  # still on the way
        r.backend.close()
        r.emu.step(r.t + DT_S)
        st = r.emu.status()
        assert st["steer_target_rad"] == [None] * 4, protocol  # released: limp
        a2 = st["steer_rad"]
        r.emu.step(r.t + DT_S + 0.1)
        a3 = r.emu.status()["steer_rad"]
        for x, y in zip(a2, a3, strict=True):
            assert (y - x) / 0.1 == pytest.approx(rate_limit, rel=0.1), (protocol, x, y)
        r.sniff.shutdown()
        r.emu_bus.shutdown()


# ----------------------------------------------------------------- config: the can: section of rover3d.yaml
def tree_with(**can: Any) -> dict[str, Any]:
    tree = yaml.safe_load(config_file("rover3d.yaml").read_text())
    tree["can"] = {**tree["can"], **can}
    return tree


def load(tree: dict[str, Any]) -> Any:
    return params3d_from_dict(tree, Path(config_file("rover3d.yaml")).parent)


@pytest.mark.parametrize(("change", "message"), [
    ({"drive_ids": {**dict(zip(WHEEL_NAMES3D, range(1, 7), strict=True)), "middle": 12}},
     "unknown config field 'can.drive_ids.middle'"),
    ({"steer_ids": {"front_left": 7, "front_right": 8, "rear_left": 9}},
     "missing config field 'can.steer_ids.rear_right'"),
    ({"steer_ids": {"front_left": 7, "front_right": 8, "rear_left": 9, "rear_right": 3}},
     "config field 'can.steer_ids.rear_right' = 3: the id is already used by 'can.drive_ids.middle_left'"),
    ({"steer_ids": {"front_left": 7, "front_right": 8, "rear_left": 9, "rear_right": "x"}},
     "config field 'can.steer_ids.rear_right' must be a controller id 0 ... 253"),
    ({"steer_gear_ratio": -1.0}, "config field 'can.steer_gear_ratio' must be > 0"),
    ({"servo_ids": {}}, "unknown config field 'can.servo_ids'"),
])
def test_bad_can_sections_are_refused_in_one_line_naming_the_field(change, message):
    with pytest.raises(ConfigError) as err:
        load(tree_with(**change))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_missing_fields_and_protocol_ranges_name_the_field():
    tree = tree_with()
    del tree["can"]["steer_gear_ratio"]
    with pytest.raises(ConfigError, match=r"^missing config field 'can.steer_gear_ratio'$"):
        load(tree)
    options = {"interface": "virtual", "channel": "x", "ids": [1, 2, 3]}
    no_can = dataclasses.replace(P3, can=None)
    with pytest.raises(BackendConfigError, match=r"^missing config field 'can' in the rover3d config"):
        backend_class("odrive").from_options3d(no_can, options)
    big = load(tree_with(steer_ids={"front_left": 7, "front_right": 8, "rear_left": 9, "rear_right": 70}))
    with pytest.raises(BackendConfigError, match=r"'can.steer_ids.rear_right' = 70 must be a odrive node id 0 ... 63"):
        backend_class("odrive").from_options3d(big, options)
    backend_class("vesc").from_options3d(big, options).close()  # a VESC takes ids up to 253


# ----------------------------------------------------------------- odometry of the spatial rover on hardware
def test_wheel_odometry_recovers_the_corner_steering_kinematics():
    """The inverse kinematics' wheel speeds and angles for (v, yaw rate) give back (v, yaw rate) exactly."""
    positions = list(wheel_positions(P3).values())
    r = P3.planar.wheel_radius_m
    for v, w in ((0.1, 0.2), (0.0, 0.5), (-0.2, 0.1), (0.3, 0.0)):
        cmd = corner_steering(P3, v, w)
        steer = [cmd.steer_rad.get(k, 0.0) for k in cmd.wheel_speed_rad_s]
        speeds = [r * s for s in cmd.wheel_speed_rad_s.values()]
        assert planar_motion(speeds, steer, positions) == pytest.approx((v, w), abs=1e-12)
    assert list(cmd.wheel_speed_rad_s) == [f"{a}{s}" for a in "ABC" for s in "LR"] and list(CORNERS) == \
        ["AL", "AR", "CL", "CR"]


def test_the_hardware_outputs_publish_steering_joints_and_integrate_the_turn(odrive_rig):
    """Through the plant core's output builder: steer_* and wheel_* joints; the odometry's yaw after turning
    at the corner-steering angles for R = 1 m follows yaw rate = v / R of its own measured v, and the
    emulator plant's true yaw rate."""
    rig = odrive_rig
    cmd = corner_steering(P3, 0.1, 0.1)
    angles = [cmd.steer_rad[c] for c in CORNERS]
    rig.backend.steer(angles)
    builder = OutputBuilder(P3.planar, WHEEL_NAMES3D, STEERED_NAMES, P3)
    rig.run(0.5, [0.0] * 6)  # the servos turn the wheels first (rate limit 2 rad/s)
    volts = [4.0 * cmd.wheel_speed_rad_s[w] / cmd.wheel_speed_rad_s["BL"] for w in cmd.wheel_speed_rad_s]
    odo = []
    for _ in range(50):
        rig.run(0.02, volts)
        out = builder.build(rig.backend.read())
        odo.append(out.odometry)
    assert out.joints.names == [f"steer_{n}" for n in STEERED_NAMES] + [f"wheel_{n}" for n in WHEEL_NAMES3D]
    assert out.joints.position[:4] == pytest.approx(angles, abs=1e-3)  # the servos under the drive's load
    assert out.contacts is None and out.wheels == WHEEL_NAMES3D
    last = odo[-1]
    v, yaw_rate = last.velocity_m_s[0], last.angular_velocity_rad_s[2]
    true = rig.emu.plant.snapshot()  # the emulator's plant: the rover's true motion
    assert v > 0.05 and yaw_rate == pytest.approx(v / 1.0, rel=0.05)  # ICR 1 m left of the middle axle
    assert yaw_rate == pytest.approx(true.angular_velocity_rad_s[2], rel=0.05)
    yaw = 2 * math.atan2(last.quaternion_xyzw[2], last.quaternion_xyzw[3])
    assert yaw > 0.0
