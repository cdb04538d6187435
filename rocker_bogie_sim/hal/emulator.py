"""CAN emulator: the rover's VESC or ODrive motor controllers on a python-can bus, driven by the plant.

Hardware in the loop without hardware. Each emulated controller answers commands and streams
feedback as its firmware does, and the bond-graph plant (``SimPlant``) turns the commands into
wheel motion:

* VESC: SET_DUTY puts ``duty x V_in`` on the motor (V_in the battery, ``can.supply_voltage_v``, or
  the injected low voltage); no command for ``command_timeout_s`` releases the motor (duty 0), as
  the firmware's timeout does. Streams STATUS, STATUS_4 and STATUS_5 at ``feedback_rate_hz``.
  The emulation has no thermal model: temperatures stay at 25 degC.
* ODrive (CAN Simple 0.6): Set_Axis_State, Set_Controller_Mode, Set_Input_Torque, Set_Input_Vel,
  Clear_Errors, Estop. In CLOSED_LOOP_CONTROL the axis makes a motor torque: the torque command
  (torque control), or ``vel_gain (2 pi vel - w_motor) + torque_ff`` (velocity control, P only,
  with the ODrive configured as ``odrive.py`` says: vel_gain = k_t k_e / R per rad/s). That torque
  is turned back into the motor voltage that gives its current through the plant's motor law:
  ``i = torque / k_t``, ``V = R i + k_e w_motor`` (clamped to the bus voltage),
  recomputed every emulator step (1 ms) from the plant's wheel speed; the plant's own electrical
  state then settles on that current within L/R (0.1 ms). Otherwise the motor is open (zero current:
  ``V = k_e w_motor``). Streams Get_Encoder_Estimates, Get_Iq, Get_Bus_Voltage_Current at
  ``feedback_rate_hz`` and the Heartbeat at ``heartbeat_rate_hz`` (the firmware default is 10 Hz).
* The angle sensor frame (``angle_sensor_id`` >= 0) with the plant's rocker and bogie angles.
* Three ids drive the plant's front, middle and rear wheel; with six, ids 4-6 are the rover's other
  side: they answer and stream the same wheel's state, their commands are recorded but the planar
  plant follows the first three.

Fault injection (``inject``), per controller or all: ``silent`` (no frames at all), ``no_heartbeat``
(ODrive: heartbeat stops; VESC: STATUS stops), ``drop`` (each frame lost with probability VALUE,
default 1), ``delay`` (every frame VALUE s late), ``error`` (ODrive axis error VALUE, default
DRV_FAULT; the axis disarms; Clear_Errors does not clear an injected error until ``clear``),
``undervoltage`` (bus voltage VALUE V), ``bus_off`` (one bus-off error frame); ``clear`` ends them all.
"""

from __future__ import annotations

import heapq
import itertools
import json
import math
import queue
import random
import signal
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import can

from ..physics.params import RoverParams
from ..physics.plant import SimPlant
from ..physics.terrain import Terrain, parse_terrain
from . import can_angle, can_odrive, can_vesc
from .can_cli import DEFAULT_CHANNEL
from .can_frames import FrameError

PROTOCOLS = ("vesc", "odrive")
FAULT_KINDS = ("silent", "no_heartbeat", "drop", "delay", "error", "undervoltage", "bus_off")
WHEELS = ("front", "middle", "rear")
CAN_ERR_BUSOFF = 0x40


class EmulatorError(ValueError):
    """A bad emulator option or control command (one line, names it)."""


@dataclass
class Controller:
    """One emulated motor controller."""

    cid: int
    wheel: int  # plant wheel 0 front, 1 middle, 2 rear
    drives_plant: bool
    duty: float = 0.0
    torque_nm: float = 0.0
    vel_setpoint_rev_s: float = 0.0  # ODrive Set_Input_Vel (motor turns/s) and its torque feed-forward (N m)
    torque_ff_nm: float = 0.0
    last_cmd_s: float = -math.inf
    axis_state: int = can_odrive.AXIS_STATE_IDLE
    axis_error: int = 0
    control_mode: int = 3  # firmware default: position control
    injected_error: int = 0
    silent: bool = False
    no_heartbeat: bool = False
    drop_p: float = 0.0
    delay_s: float = 0.0
    bus_v: float | None = None  # injected bus voltage
    zero_since_s: float | None = 0.0  # since when the commanded output is zero (None: non-zero)
    commands_rx: int = 0
    next_due: dict[str, float] = field(default_factory=dict)


class CanEmulator:
    """The emulated controllers of one bus; call ``step(t_s)`` with a non-decreasing time (s)."""

    def __init__(self, protocol: str, bus: can.BusABC, params: RoverParams, ids: Sequence[int], *,
                 terrain: Terrain | str = "flat", x_rear_m: float = 0.0, physics_rate_hz: float = 1000.0,
                 feedback_rate_hz: float = 100.0, heartbeat_rate_hz: float = 10.0, angle_sensor_id: int = -1,
                 command_timeout_s: float = 0.5, seed: int = 0) -> None:
        if protocol not in PROTOCOLS:
            raise EmulatorError(f"protocol '{protocol}' is unknown; use {' or '.join(PROTOCOLS)}")
        max_id = can_vesc.MAX_CONTROLLER_ID if protocol == "vesc" else can_odrive.MAX_NODE_ID
        if len(ids) not in (3, 6) or len(set(ids)) != len(ids) or any(not 0 <= i <= max_id for i in ids):
            raise EmulatorError(f"ids {list(ids)}: give 3 (or 6) different ids 0 ... {max_id}")
        for name, rate in (("feedback_rate_hz", feedback_rate_hz), ("heartbeat_rate_hz", heartbeat_rate_hz),
                           ("physics_rate_hz", physics_rate_hz)):
            if not (math.isfinite(rate) and 0.0 < rate <= 10000.0):
                raise EmulatorError(f"{name} = {rate} must be in (0, 10000]")
        if not -1 <= angle_sensor_id <= can_angle.MAX_ID:
            raise EmulatorError(f"angle_sensor_id = {angle_sensor_id} must be -1 (none) or 0 ... {can_angle.MAX_ID}")
        self.protocol = protocol
        self.bus = bus
        self.params = params
        self.feedback_period_s = 1.0 / feedback_rate_hz
        self.heartbeat_period_s = 1.0 / heartbeat_rate_hz
        self.angle_sensor_id = angle_sensor_id
        self.command_timeout_s = command_timeout_s
        self.rng = random.Random(seed)
        terrain_obj = parse_terrain(terrain) if isinstance(terrain, str) else terrain
        self.plant = SimPlant(params, terrain_obj, physics_rate_hz, x_rear_m)
        self.controllers = [Controller(cid, k % 3, k < 3) for k, cid in enumerate(ids)]
        self._by_id = {c.cid: c for c in self.controllers}
        self._delayed: list[tuple[float, int, can.Message]] = []
        self._seq = itertools.count()
        self.t_s = 0.0
        self.paused = False
        self.counters: dict[str, int] = {"frames_tx": 0, "frames_dropped": 0, "commands_rx": 0, "bad_frames": 0,
                                         "foreign_frames": 0, "command_timeouts": 0, "send_errors": 0}
        self.sent_by_kind: dict[str, int] = {}
        self._snap = self.plant.snapshot()
        self._angle_due = 0.0

    # ----------------------------------------------------------------- control
    def _targets(self, wheel: str) -> list[Controller]:
        if wheel == "all":
            return self.controllers
        if wheel in WHEELS:
            return [c for c in self.controllers if c.wheel == WHEELS.index(wheel)]
        try:
            cid = int(wheel, 0)
        except ValueError:
            raise EmulatorError(f"fault target '{wheel}': use front, middle, rear, all or a controller id") from None
        if cid not in self._by_id:
            raise EmulatorError(f"fault target {cid} is not an emulated controller id")
        return [self._by_id[cid]]

    def inject(self, kind: str, wheel: str = "all", value: float | None = None) -> None:
        """Start a fault on ``wheel`` (front, middle, rear, all, or an id); see the module docstring."""
        if kind == "clear":
            self.clear()
            return
        if kind not in FAULT_KINDS:
            raise EmulatorError(f"fault '{kind}' is unknown; use {', '.join(FAULT_KINDS)} or clear")
        if value is not None and not math.isfinite(value):
            raise EmulatorError(f"fault {kind}: value {value} is not finite")
        targets = self._targets(wheel)
        if kind == "bus_off":
            self._send(can.Message(arbitration_id=CAN_ERR_BUSOFF, is_error_frame=True, is_extended_id=False,
                                   data=bytes(8)), "error_frame", None)
            return
        if kind == "error" and self.protocol != "odrive":
            raise EmulatorError("fault error: VESC status frames carry no error code; use bus_off, silent, "
                                "undervoltage, drop or delay")
        for c in targets:
            if kind == "silent":
                c.silent = True
            elif kind == "no_heartbeat":
                c.no_heartbeat = True
            elif kind == "drop":
                p = 1.0 if value is None else value
                if not 0.0 <= p <= 1.0:
                    raise EmulatorError(f"fault drop: probability {p} must be in [0, 1]")
                c.drop_p = p
            elif kind == "delay":
                d = 0.1 if value is None else value
                if not 0.0 <= d <= 10.0:
                    raise EmulatorError(f"fault delay: {d} s must be in [0, 10]")
                c.delay_s = d
            elif kind == "undervoltage":
                v = self.params.can.min_bus_voltage_v / 2.0 if value is None else value
                if not 0.0 <= v <= 1000.0:
                    raise EmulatorError(f"fault undervoltage: {v} V must be in [0, 1000]")
                c.bus_v = v
            elif kind == "error":
                bits = can_odrive.ERROR_DRV_FAULT if value is None else int(value)
                c.injected_error = bits
                self._odrive_error(c, bits)

    def clear(self) -> None:
        """End every injected fault (queued delayed frames are still delivered)."""
        for c in self.controllers:
            c.silent = c.no_heartbeat = False
            c.drop_p = c.delay_s = 0.0
            c.bus_v = None
            c.injected_error = 0

    def status(self) -> dict[str, Any]:
        """What the controllers were told and what the plant does (for tests and the ``status`` command)."""
        s = self._snap
        return {
            "t": round(self.t_s, 6), "protocol": self.protocol, "ids": [c.cid for c in self.controllers],
            "duty": [c.duty for c in self.controllers],
            "torque_nm": [self._odrive_torque_nm(c, self.params.motor.gear_ratio * float(s.joint_velocity[2 + c.wheel]))
                          if self._odrive_armed(c) else 0.0 for c in self.controllers],
            "vel_setpoint_rev_s": [c.vel_setpoint_rev_s for c in self.controllers],
            "axis_state": [c.axis_state for c in self.controllers],
            "axis_error": [c.axis_error for c in self.controllers],
            "zero_since_s": [c.zero_since_s for c in self.controllers],
            "motor_voltage_v": [float(v) for v in s.voltage],
            "wheel_rad_s": [float(v) for v in s.joint_velocity[2:]],
            "wheel_rad": [float(v) for v in s.joint_position[2:]],
            "current_a": [float(v) for v in s.current],
            "rocker_rad": float(s.joint_position[0]), "bogie_rad": float(s.joint_position[1]),
            "x_G": float(s.x_G), "counters": dict(self.counters), "sent": dict(self.sent_by_kind),
        }

    # ----------------------------------------------------------------- the step
    def step(self, t_s: float) -> None:
        """Take the received commands, run the plant up to ``t_s`` and send every frame that is due."""
        self.t_s = max(self.t_s, t_s)
        self._receive()
        self._advance()
        if not self.paused:
            self._emit()
        self._release()

    def _receive(self) -> None:
        for _ in range(10000):
            try:
                msg = self.bus.recv(timeout=0.0)
            except (can.CanError, OSError):
                self.counters["bad_frames"] += 1
                return
            if msg is None:
                return
            if msg.is_error_frame:
                continue
            if msg.is_remote_frame:
                self._answer_remote(msg)
                continue
            try:
                if self.protocol == "vesc":
                    self._vesc_command(msg)
                else:
                    self._odrive_command(msg)
            except FrameError:
                self.counters["bad_frames"] += 1

    def _answer_remote(self, msg: can.Message) -> None:
        """ODrive: a remote (RTR) frame asks for one Get_* message now, as the firmware answers it."""
        if self.protocol != "odrive" or msg.is_extended_id:
            self.counters["foreign_frames"] += 1
            return
        nid, cmd = can_odrive.split_id(msg.arbitration_id)
        c = self._by_id.get(nid)
        kind = {can_odrive.HEARTBEAT: "heartbeat", can_odrive.GET_ENCODER_ESTIMATES: "encoder",
                can_odrive.GET_IQ: "iq", can_odrive.GET_BUS_VOLTAGE_CURRENT: "bus"}.get(cmd)
        if c is None or kind is None:
            self.counters["foreign_frames"] += 1
            return
        self._emit_one(c, kind)

    def _mark(self, c: Controller, zero: bool) -> None:
        c.last_cmd_s = self.t_s
        c.commands_rx += 1
        self.counters["commands_rx"] += 1
        if zero:
            if c.zero_since_s is None:
                c.zero_since_s = self.t_s
        else:
            c.zero_since_s = None

    def _vesc_command(self, msg: can.Message) -> None:
        if not msg.is_extended_id:
            self.counters["foreign_frames"] += 1
            return
        cid, packet = can_vesc.split_id(msg.arbitration_id)
        c = self._by_id.get(cid)
        if c is None or packet not in can_vesc.COMMANDS:
            self.counters["foreign_frames"] += 1
            return
        if packet == can_vesc.SET_DUTY:
            c.duty = can_vesc.decode_set_duty(bytes(msg.data))
            self._mark(c, c.duty == 0.0)
        else:  # current and RPM modes are not emulated: release the motor
            c.duty = 0.0
            self._mark(c, True)

    def _odrive_command(self, msg: can.Message) -> None:
        if msg.is_extended_id:
            self.counters["foreign_frames"] += 1
            return
        nid, cmd = can_odrive.split_id(msg.arbitration_id)
        c = self._by_id.get(nid)
        if c is None or cmd not in can_odrive.COMMANDS:
            self.counters["foreign_frames"] += 1
            return
        data = bytes(msg.data)
        if cmd == can_odrive.SET_INPUT_TORQUE:
            c.torque_nm = can_odrive.decode_set_input_torque(data)
        elif cmd == can_odrive.SET_AXIS_STATE:
            state = can_odrive.decode_set_axis_state(data)
            if state == can_odrive.AXIS_STATE_CLOSED_LOOP_CONTROL and c.axis_error == 0:
                c.axis_state = state
            elif state == can_odrive.AXIS_STATE_IDLE:
                c.axis_state = state
        elif cmd == can_odrive.SET_CONTROLLER_MODE:
            c.control_mode, _ = can_odrive.decode_set_controller_mode(data)
        elif cmd == can_odrive.CLEAR_ERRORS:
            c.axis_error = c.injected_error
        elif cmd == can_odrive.ESTOP:
            self._odrive_error(c, can_odrive.ERROR_ESTOP_REQUESTED)
        elif cmd == can_odrive.SET_INPUT_VEL:
            c.vel_setpoint_rev_s, c.torque_ff_nm = can_odrive.decode_set_input_vel(data)
        self._mark(c, self._odrive_output_zero(c))

    def _odrive_error(self, c: Controller, bits: int) -> None:
        c.axis_error |= bits
        c.axis_state = can_odrive.AXIS_STATE_IDLE
        if c.zero_since_s is None:
            c.zero_since_s = self.t_s

    def _odrive_armed(self, c: Controller) -> bool:
        return c.axis_state == can_odrive.AXIS_STATE_CLOSED_LOOP_CONTROL \
            and c.control_mode in (can_odrive.CONTROL_MODE_TORQUE, can_odrive.CONTROL_MODE_VELOCITY)

    def _odrive_output_zero(self, c: Controller) -> bool:
        """The commanded output is zero: disarmed, or a zero torque / zero velocity input."""
        if not self._odrive_armed(c):
            return True
        if c.control_mode == can_odrive.CONTROL_MODE_TORQUE:
            return c.torque_nm == 0.0
        return c.vel_setpoint_rev_s == 0.0 and c.torque_ff_nm == 0.0

    def _odrive_torque_nm(self, c: Controller, w_motor_rad_s: float) -> float:
        """The motor torque an armed axis makes (N m at the motor shaft)."""
        if c.control_mode == can_odrive.CONTROL_MODE_TORQUE:
            return c.torque_nm
        m = self.params.motor
        vel_gain = m.torque_constant_nm_per_a * m.back_emf_v_s_per_rad / m.resistance_ohm  # N m per rad/s
        return vel_gain * (2.0 * math.pi * c.vel_setpoint_rev_s - w_motor_rad_s) + c.torque_ff_nm

    def _bus_voltage(self, c: Controller) -> float:
        return self.params.can.supply_voltage_v if c.bus_v is None else c.bus_v

    def _motor_voltages(self) -> list[float]:
        m = self.params.motor
        volts = [0.0, 0.0, 0.0]
        for c in self.controllers:
            if not c.drives_plant:
                continue
            v_bus = self._bus_voltage(c)
            if self.protocol == "vesc":
                if self.t_s - c.last_cmd_s > self.command_timeout_s and c.duty != 0.0:
                    c.duty = 0.0
                    c.zero_since_s = self.t_s
                    self.counters["command_timeouts"] += 1
                volts[c.wheel] = c.duty * v_bus
                continue
            w_motor = m.gear_ratio * float(self._snap.joint_velocity[2 + c.wheel])
            emf = m.back_emf_v_s_per_rad * w_motor
            if not self._odrive_armed(c):
                v = emf  # open windings: no current
            else:
                i = self._odrive_torque_nm(c, w_motor) / m.torque_constant_nm_per_a
                v = m.resistance_ohm * i + emf
            volts[c.wheel] = max(-v_bus, min(v_bus, v))
        return volts

    def _advance(self) -> None:
        dt = self.plant.dt
        if self.protocol == "vesc":
            self.plant.set_voltages(self._motor_voltages())
            self.plant.advance_to(self.t_s, max_steps=100000)
        else:
            while self.plant.t + dt <= self.t_s + 1e-9:  # the torque loop: 1 ms zero-order hold
                self.plant.set_voltages(self._motor_voltages())
                target = min(self.t_s, self.plant.t + 0.001)
                n, _ = self.plant.advance_to(target, max_steps=100000)
                if n == 0:
                    break
                self._snap = self.plant.snapshot()
        if not self.plant.healthy():
            raise EmulatorError(f"the plant blew up at t = {self.plant.t:.3f} s")
        self._snap = self.plant.snapshot()

    # ----------------------------------------------------------------- feedback
    def _due(self, c: Controller, kind: str, period_s: float) -> bool:
        due = c.next_due.get(kind)
        if due is None:
            c.next_due[kind] = self.t_s + period_s
            return True
        if self.t_s + 1e-9 < due:
            return False
        c.next_due[kind] = due + period_s if self.t_s - due < period_s else self.t_s + period_s
        return True

    def _emit(self) -> None:
        s = self._snap
        m = self.params.motor
        p = self.feedback_period_s
        for c in self.controllers:
            k = c.wheel
            speed = float(s.joint_velocity[2 + k])
            angle = float(s.joint_position[2 + k])
            current = float(s.current[k])
            v_bus = self._bus_voltage(c)
            if self.protocol == "vesc":
                if self._due(c, "STATUS", p) and not c.no_heartbeat:
                    erpm = can_vesc.wheel_rad_s_to_erpm(speed, m.pole_pairs, m.gear_ratio)
                    self._out(c, can_vesc.STATUS, can_vesc.encode_status(can_vesc.Status(erpm, current, c.duty)))
                if self._due(c, "STATUS_4", p):
                    self._out(c, can_vesc.STATUS_4, can_vesc.encode_status_4(
                        can_vesc.Status4(25.0, 25.0, abs(c.duty) * current, 0.0)))
                if self._due(c, "STATUS_5", p):
                    tach = can_vesc.wheel_rad_to_tacho(angle, m.pole_pairs, m.gear_ratio)
                    self._out(c, can_vesc.STATUS_5, can_vesc.encode_status_5(can_vesc.Status5(tach, v_bus)))
                continue
            if self._due(c, "heartbeat", self.heartbeat_period_s) and not c.no_heartbeat:
                self._emit_one(c, "heartbeat")
            for kind in ("encoder", "iq", "bus"):
                if self._due(c, kind, p):
                    self._emit_one(c, kind)
        if self.angle_sensor_id >= 0 and self.t_s + 1e-9 >= self._angle_due:
            self._angle_due = max(self._angle_due + p, self.t_s)
            data = can_angle.encode_angles(float(s.joint_position[0]), float(s.joint_position[1]))
            self._send(can.Message(arbitration_id=self.angle_sensor_id, data=data, is_extended_id=False),
                       "angle_sensor", None)

    def _emit_one(self, c: Controller, kind: str) -> None:
        """One ODrive feedback frame of ``kind`` (heartbeat, encoder, iq, bus) from the plant's state now."""
        s = self._snap
        m = self.params.motor
        k = c.wheel
        current = float(s.current[k])
        if kind == "heartbeat":
            self._out(c, can_odrive.HEARTBEAT, can_odrive.encode_heartbeat(
                can_odrive.Heartbeat(c.axis_error, c.axis_state, 0, False)))
        elif kind == "encoder":
            turns = float(s.joint_position[2 + k]) * m.gear_ratio / (2.0 * math.pi)
            speed = float(s.joint_velocity[2 + k])
            self._out(c, can_odrive.GET_ENCODER_ESTIMATES, can_odrive.encode_encoder_estimates(
                turns, speed * m.gear_ratio / (2.0 * math.pi)))
        elif kind == "iq":
            w_motor = m.gear_ratio * float(s.joint_velocity[2 + k])
            setpoint = self._odrive_torque_nm(c, w_motor) / m.torque_constant_nm_per_a if self._odrive_armed(c) \
                else 0.0
            self._out(c, can_odrive.GET_IQ, can_odrive.encode_iq(setpoint, current))
        elif kind == "bus":
            v_bus = self._bus_voltage(c)
            v_motor = float(s.voltage[k])
            self._out(c, can_odrive.GET_BUS_VOLTAGE_CURRENT, can_odrive.encode_bus_voltage_current(
                v_bus, v_motor * current / v_bus if v_bus > 0.0 else 0.0))

    def _out(self, c: Controller, kind_id: int, data: bytes) -> None:
        if c.silent:
            return
        if self.protocol == "vesc":
            msg = can.Message(arbitration_id=can_vesc.arbitration_id(c.cid, kind_id), data=data, is_extended_id=True)
        else:
            msg = can.Message(arbitration_id=can_odrive.arbitration_id(c.cid, kind_id), data=data,
                              is_extended_id=False)
        if c.drop_p > 0.0 and self.rng.random() < c.drop_p:
            self.counters["frames_dropped"] += 1
            return
        self._send(msg, f"{c.cid}:{kind_id}", c)

    def _send(self, msg: can.Message, kind: str, c: Controller | None) -> None:
        if c is not None and c.delay_s > 0.0:
            heapq.heappush(self._delayed, (self.t_s + c.delay_s, next(self._seq), msg))
            self.sent_by_kind[kind] = self.sent_by_kind.get(kind, 0) + 1
            return
        try:
            self.bus.send(msg, timeout=0.01)
        except (can.CanError, OSError):
            self.counters["send_errors"] += 1
            return
        self.counters["frames_tx"] += 1
        self.sent_by_kind[kind] = self.sent_by_kind.get(kind, 0) + 1

    def _release(self) -> None:
        while self._delayed and self._delayed[0][0] <= self.t_s + 1e-9:
            _, _, msg = heapq.heappop(self._delayed)
            try:
                self.bus.send(msg, timeout=0.01)
                self.counters["frames_tx"] += 1
            except (can.CanError, OSError):
                self.counters["send_errors"] += 1


# --------------------------------------------------------------------- command line
def _open_bus(interface: str, channel: str, bitrate: int) -> can.BusABC:
    kwargs: dict[str, Any] = {"interface": interface, "channel": channel}
    if interface not in ("virtual", "udp_multicast"):
        kwargs["bitrate"] = bitrate
    try:
        return can.Bus(**kwargs)
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as exc:
        raise EmulatorError(f"cannot open CAN bus interface '{interface}' channel '{channel}': "
                            f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None


def _stdin_lines(out: queue.Queue[str | None]) -> None:
    for line in sys.stdin:
        out.put(line.strip())
    out.put(None)


def _control(emu: CanEmulator, line: str) -> tuple[str, bool]:
    """Apply one stdin command; returns (the answer line, whether to stop)."""
    words = line.split()
    if not words:
        return "", False
    cmd = words[0]
    try:
        if cmd == "quit":
            return "ok quit", True
        if cmd == "status":
            return json.dumps(emu.status()), False
        if cmd == "clear":
            emu.clear()
            return f"ok clear t={emu.t_s:.6f}", False
        if cmd in ("pause", "resume"):
            emu.paused = cmd == "pause"
            return f"ok {cmd} t={emu.t_s:.6f}", False
        if cmd == "fault" and len(words) >= 2:
            wheel = words[2] if len(words) > 2 else "all"
            value = float(words[3]) if len(words) > 3 else None
            emu.inject(words[1], wheel, value)
            return f"ok fault {words[1]} {wheel} t={emu.t_s:.6f}", False
    except (EmulatorError, ValueError) as exc:
        return f"error: {exc}", False
    return f"error: unknown command {line!r}; use fault, clear, status, pause, resume, quit", False


def run_cli(args: Any) -> int:
    """``rocker-bogie can-emulator``: run in real time until quit, SIGINT/SIGTERM or --duration."""
    from ..errors import RockerBogieError
    from ..physics.params import load_params

    try:
        params = load_params(args.config)
        channel = args.channel or DEFAULT_CHANNEL.get(args.interface, "can0")
        faults = sorted(args.fault)
        for _, kind, _, _ in faults:
            if kind != "clear" and kind not in FAULT_KINDS:
                raise EmulatorError(f"--fault kind '{kind}' is unknown; use {', '.join(FAULT_KINDS)} or clear")
        bus = _open_bus(args.interface, channel, args.bitrate)
    except (RockerBogieError, EmulatorError) as exc:
        print(f"rocker-bogie can-emulator: error: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()

    def _on_signal(signum: int, frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, _on_signal)
    signal.signal(signal.SIGINT, _on_signal)
    try:
        emu = CanEmulator(args.protocol, bus, params, args.ids, terrain=args.terrain, x_rear_m=args.x_rear,
                          feedback_rate_hz=args.feedback_rate_hz, heartbeat_rate_hz=args.heartbeat_rate_hz,
                          angle_sensor_id=args.angle_sensor_id, seed=args.seed)
    except (RockerBogieError, EmulatorError) as exc:
        bus.shutdown()
        print(f"rocker-bogie can-emulator: error: {exc}", file=sys.stderr)
        return 2
    lines: queue.Queue[str | None] = queue.Queue()
    threading.Thread(target=_stdin_lines, args=(lines,), daemon=True).start()
    print(f"ready can-emulator protocol={args.protocol} interface={args.interface} channel={channel} "
          f"ids={','.join(str(i) for i in args.ids)}", flush=True)
    code = 0
    t0 = time.monotonic()
    tick = 0.001
    try:
        while not stop.is_set():
            now = time.monotonic() - t0
            while faults and faults[0][0] <= now:
                _, kind, wheel, value = faults.pop(0)
                emu.inject(kind, wheel, value)
                print(f"ok fault {kind} {wheel} t={emu.t_s:.6f}", flush=True)
            emu.step(now)
            while True:
                try:
                    line = lines.get_nowait()
                except queue.Empty:
                    break
                if line is None:  # stdin closed: keep running (a pipe may be closed on purpose)
                    break
                answer, quit_now = _control(emu, line)
                if answer:
                    print(answer, flush=True)
                if quit_now:
                    stop.set()
            if args.duration is not None and now >= args.duration:
                break
            time.sleep(max(0.0, tick - (time.monotonic() - t0 - now)))
    except EmulatorError as exc:
        print(f"rocker-bogie can-emulator: error: {exc}", file=sys.stderr)
        code = 1
    finally:
        bus.shutdown()
        print("stopped " + json.dumps({"t": round(emu.t_s, 3), **emu.counters}), flush=True)
    return code


def main(argv: Sequence[str] | None = None) -> int:
    import argparse

    from .can_cli import add_arguments

    parser = argparse.ArgumentParser(prog="python -m rocker_bogie_sim.hal.emulator",
                                     description="Emulate the rover's CAN motor controllers (see can-emulator).")
    add_arguments(parser)
    args = parser.parse_args(argv)
    from ..cli_ranges import check
    from ..errors import RockerBogieError

    try:
        check("can-emulator", args)
    except RockerBogieError as exc:
        print(f"can-emulator: error: {exc}", file=sys.stderr)
        return 2
    return run_cli(args)


if __name__ == "__main__":
    sys.exit(main())
