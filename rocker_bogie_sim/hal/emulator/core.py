"""The emulator proper: the plant, the bus, the fault injection and the scheduling of the feedback.

The protocol's controllers (``CONTROLLERS``) decide what a command does, which voltage reaches the
motor and what each feedback frame holds; this class runs the plant on those voltages, drops,
delays or silences frames as injected, and sends every frame when it is due.
"""

from __future__ import annotations

import heapq
import itertools
import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import can

from ...physics.params import WHEEL_ORDER, RoverParams
from ...physics.plant import SimPlant
from ...physics.terrain import Terrain, parse_terrain
from .. import can_angle
from ..can_bus import CAN_ERR_BUSOFF
from ..can_frames import FrameError
from .base import IDLE_STATUS, EmulatedController, EmulatorError, PlantWheel
from .odrive import OdriveController
from .vesc import VescController

CONTROLLERS: dict[str, type[EmulatedController]] = {cls.PROTOCOL: cls for cls in (VescController, OdriveController)}
PROTOCOLS = tuple(CONTROLLERS)
FAULT_KINDS = ("silent", "no_heartbeat", "drop", "delay", "error", "undervoltage", "bus_off")


@dataclass
class Link:
    """What the emulator keeps of one controller: its injected faults (``clear`` ends them), its schedule."""

    silent: bool = False
    no_heartbeat: bool = False
    drop_p: float = 0.0
    delay_s: float = 0.0
    bus_v: float | None = None  # injected bus voltage
    next_due: dict[str, float] = field(default_factory=dict)  # feedback kind -> when it is due next (s)


class CanEmulator:
    """The emulated controllers of one bus; call ``step(t_s)`` with a non-decreasing time (s)."""

    def __init__(self, protocol: str, bus: can.BusABC, params: RoverParams, ids: Sequence[int], *,
                 terrain: Terrain | str = "flat", x_rear_m: float = 0.0, physics_rate_hz: float = 1000.0,
                 feedback_rate_hz: float = 100.0, heartbeat_rate_hz: float = 10.0, angle_sensor_id: int = -1,
                 command_timeout_s: float = 0.5, seed: int = 0) -> None:
        if protocol not in CONTROLLERS:
            raise EmulatorError(f"protocol '{protocol}' is unknown; use {' or '.join(PROTOCOLS)}")
        cls = CONTROLLERS[protocol]
        self._check_ids(ids, cls.MAX_ID)
        for name, rate in (("feedback_rate_hz", feedback_rate_hz), ("heartbeat_rate_hz", heartbeat_rate_hz),
                           ("physics_rate_hz", physics_rate_hz)):
            if not (math.isfinite(rate) and 0.0 < rate <= 10000.0):
                raise EmulatorError(f"{name} = {rate} must be in (0, 10000]")
        if not -1 <= angle_sensor_id <= can_angle.MAX_ID:
            raise EmulatorError(f"angle_sensor_id = {angle_sensor_id} must be -1 (none) or 0 ... {can_angle.MAX_ID}")
        self.protocol = protocol
        self.controller_class = cls
        self.bus = bus
        self.params = params
        self.feedback_period_s = 1.0 / feedback_rate_hz
        self.heartbeat_period_s = 1.0 / heartbeat_rate_hz
        self.angle_sensor_id = angle_sensor_id
        self.command_timeout_s = command_timeout_s
        self.rng = random.Random(seed)
        self.plant: Any = self._make_plant(terrain, physics_rate_hz, x_rear_m)
        self.controllers: list[EmulatedController] = self._make_controllers(cls, ids)
        self._by_id = {c.cid: c for c in self.controllers}
        self._links = {c.cid: Link() for c in self.controllers}
        self._cyclic = [(kind, self.heartbeat_period_s if kind in cls.AT_HEARTBEAT_RATE else self.feedback_period_s)
                        for kind in cls.CYCLIC]
        self._delayed: list[tuple[float, int, can.Message]] = []
        self._seq = itertools.count()
        self.t_s = 0.0
        self.paused = False
        self.counters: dict[str, int] = {"frames_tx": 0, "frames_dropped": 0, "commands_rx": 0, "bad_frames": 0,
                                         "foreign_frames": 0, "command_timeouts": 0, "send_errors": 0}
        self.sent_by_kind: dict[str, int] = {}
        self._snap_cache: Any = self.plant.snapshot()
        self._angle_due = 0.0

    # ----------------------------------------------------------------- the plant (the spatial emulator overrides)
    WHEEL_Q0: int = 2  # index of the first wheel joint in the snapshot's joint_position
    N_WHEELS: int = 3

    def _check_ids(self, ids: Sequence[int], max_id: int) -> None:
        if len(ids) not in (3, 6) or len(set(ids)) != len(ids) or any(not 0 <= i <= max_id for i in ids):
            raise EmulatorError(f"ids {list(ids)}: give 3 (or 6) different ids 0 ... {max_id}")

    def _make_plant(self, terrain: Any, physics_rate_hz: float, x_rear_m: float) -> Any:
        terrain_obj = parse_terrain(terrain) if isinstance(terrain, str) else terrain
        return SimPlant(self.params, terrain_obj, physics_rate_hz, x_rear_m)

    def _make_controllers(self, cls: type[EmulatedController], ids: Sequence[int]) -> list[EmulatedController]:
        return [cls(cid, k % 3, k < 3, self.params) for k, cid in enumerate(ids)]

    def _named_targets(self) -> dict[str, list[EmulatedController]]:
        """Fault targets by name (besides ``all`` and an id)."""
        return {name: [c for c in self.controllers if c.wheel == k] for k, name in enumerate(WHEEL_ORDER)}

    def _plant_wheel(self, c: EmulatedController) -> PlantWheel:
        s = self._snap
        k = c.wheel
        return PlantWheel(position_rad=float(s.joint_position[self.WHEEL_Q0 + k]),
                          velocity_rad_s=float(s.joint_velocity[self.WHEEL_Q0 + k]),
                          current_a=float(s.current[k]), voltage_v=float(s.voltage[k]))

    def _wheel_speed(self, k: int) -> float:
        """Wheel ``k``'s speed (rad/s) at the newest refresh."""
        return float(self._snap.joint_velocity[self.WHEEL_Q0 + k])

    def _refresh(self) -> None:
        """The plant's state after a hold period of the voltage (what ``_apply_inputs`` reads)."""
        self._snap = self.plant.snapshot()

    def _apply_inputs(self) -> None:
        """The controllers' outputs to the plant's inputs (motor voltages; steering in the spatial emulator)."""
        self.plant.set_voltages(self._motor_voltages())

    # ----------------------------------------------------------------- control
    def _targets(self, wheel: str) -> list[EmulatedController]:
        if wheel == "all":
            return self.controllers
        named = self._named_targets()
        if wheel in named:
            return named[wheel]
        try:
            cid = int(wheel, 0)
        except ValueError:
            raise EmulatorError(f"fault target '{wheel}': use {', '.join(named)}, all or a controller id") from None
        if cid not in self._by_id:
            raise EmulatorError(f"fault target {cid} is not an emulated controller id")
        return [self._by_id[cid]]

    def inject(self, kind: str, wheel: str = "all", value: float | None = None) -> None:
        """Start a fault on ``wheel`` (front, middle, rear, all, or an id); see the package docstring."""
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
                                   data=bytes(8)), "error_frame")
            return
        unsupported = self.controller_class.UNSUPPORTED_FAULTS.get(kind)
        if unsupported is not None:
            raise EmulatorError(f"fault {kind}: {unsupported}")
        for c in targets:
            f = self._links[c.cid]
            if kind == "silent":
                f.silent = True
            elif kind == "no_heartbeat":
                f.no_heartbeat = True
            elif kind == "drop":
                p = 1.0 if value is None else value
                if not 0.0 <= p <= 1.0:
                    raise EmulatorError(f"fault drop: probability {p} must be in [0, 1]")
                f.drop_p = p
            elif kind == "delay":
                d = 0.1 if value is None else value
                if not 0.0 <= d <= 10.0:
                    raise EmulatorError(f"fault delay: {d} s must be in [0, 10]")
                f.delay_s = d
            elif kind == "undervoltage":
                v = self.params.can.min_bus_voltage_v / 2.0 if value is None else value
                if not 0.0 <= v <= 1000.0:
                    raise EmulatorError(f"fault undervoltage: {v} V must be in [0, 1000]")
                f.bus_v = v
            elif kind == "error":
                c.inject_error(None if value is None else int(value), self.t_s)

    def clear(self) -> None:
        """End every injected fault (queued delayed frames are still delivered)."""
        for c in self.controllers:
            f = self._links[c.cid]
            f.silent = f.no_heartbeat = False
            f.drop_p = f.delay_s = 0.0
            f.bus_v = None
            c.clear_error()

    def status(self) -> dict[str, Any]:
        """What the controllers were told and what the plant does (for tests and the ``status`` command)."""
        s = self._snap
        fields = [c.status(float(s.joint_velocity[2 + c.wheel])) for c in self.controllers]
        return {
            "t": round(self.t_s, 6), "protocol": self.protocol, "ids": [c.cid for c in self.controllers],
            **{key: [f[key] for f in fields] for key in IDLE_STATUS},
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
                self._command(msg)
            except FrameError:
                self.counters["bad_frames"] += 1

    def _addressed(self, msg: can.Message) -> tuple[EmulatedController, int] | None:
        """(controller, command or feedback id) of a frame of the protocol to one of the emulated ids."""
        ids = self.controller_class.id_of(msg.arbitration_id, msg.is_extended_id)
        c = None if ids is None else self._by_id.get(ids[0])
        return None if c is None or ids is None else (c, ids[1])

    def _answer_remote(self, msg: can.Message) -> None:
        """A remote (RTR) frame asks for one feedback message now, where the firmware answers it (ODrive)."""
        to = self._addressed(msg)
        kind = None if to is None else to[0].REMOTE.get(to[1])
        if to is None or kind is None:
            self.counters["foreign_frames"] += 1
            return
        self._emit_one(to[0], kind)

    def _command(self, msg: can.Message) -> None:
        to = self._addressed(msg)
        if to is None or to[1] not in to[0].COMMANDS:
            self.counters["foreign_frames"] += 1
            return
        c, cmd = to
        zero = c.on_command(cmd, bytes(msg.data), self.t_s)
        c.mark(self.t_s, zero)
        self.counters["commands_rx"] += 1

    def _bus_voltage(self, c: EmulatedController) -> float:
        bus_v = self._links[c.cid].bus_v
        return self.params.can.supply_voltage_v if bus_v is None else bus_v

    def _motor_voltages(self) -> list[float]:
        volts = [0.0] * self.N_WHEELS
        for c in self.controllers:
            if not c.drives_plant or c.STEER:
                continue
            if c.command_timeout(self.t_s, self.command_timeout_s):
                self.counters["command_timeouts"] += 1
            volts[c.wheel] = c.motor_voltage(self._wheel_speed(c.wheel), self._bus_voltage(c))
        return volts

    def _advance(self) -> None:
        dt = self.plant.dt
        hold_s = self.controller_class.VOLTAGE_HOLD_S
        if hold_s is None:
            self._apply_inputs()
            self.plant.advance_to(self.t_s, max_steps=100000)
        else:
            while self.plant.t + dt <= self.t_s + 1e-9:  # zero-order hold of the voltage for hold_s
                self._apply_inputs()
                target = min(self.t_s, self.plant.t + hold_s)
                n, _ = self.plant.advance_to(target, max_steps=100000)
                if n == 0:
                    break
                self._refresh()
        if not self.plant.healthy():
            raise EmulatorError(f"the plant blew up at t = {self.plant.t:.3f} s")
        self._snap_cache = None  # the full snapshot is taken when a frame or the status needs it

    @property
    def _snap(self) -> Any:
        """The plant's snapshot now (taken on first use after the plant moved)."""
        if self._snap_cache is None:
            self._snap_cache = self.plant.snapshot()
        return self._snap_cache

    @_snap.setter
    def _snap(self, snap: Any) -> None:
        self._snap_cache = snap

    # ----------------------------------------------------------------- feedback
    def _due(self, next_due: dict[str, float], kind: str, period_s: float) -> bool:
        due = next_due.get(kind)
        if due is None:
            next_due[kind] = self.t_s + period_s
            return True
        if self.t_s + 1e-9 < due:
            return False
        next_due[kind] = due + period_s if self.t_s - due < period_s else self.t_s + period_s
        return True

    def _emit(self) -> None:
        for c in self.controllers:
            f = self._links[c.cid]
            for kind, period_s in self._cyclic:
                if self._due(f.next_due, kind, period_s) and not (f.no_heartbeat and kind == c.LIVENESS):
                    self._emit_one(c, kind)
        if self.angle_sensor_id >= 0 and self.t_s + 1e-9 >= self._angle_due:
            self._angle_due = max(self._angle_due + self.feedback_period_s, self.t_s)
            s = self._snap
            data = can_angle.encode_angles(float(s.joint_position[0]), float(s.joint_position[1]))
            self._send(can.Message(arbitration_id=self.angle_sensor_id, data=data, is_extended_id=False),
                       "angle_sensor")

    def _emit_one(self, c: EmulatedController, kind: str) -> None:
        """One feedback frame of ``kind`` from the plant's state now."""
        kind_id, data = c.feedback(kind, self._plant_wheel(c), self._bus_voltage(c))
        f = self._links[c.cid]
        if f.silent:
            return
        msg = can.Message(arbitration_id=c.arbitration_id(kind_id), data=data, is_extended_id=c.IS_EXTENDED_ID)
        if f.drop_p > 0.0 and self.rng.random() < f.drop_p:
            self.counters["frames_dropped"] += 1
            return
        self._send(msg, f"{c.cid}:{kind_id}", f.delay_s)

    def _send(self, msg: can.Message, kind: str, delay_s: float = 0.0) -> None:
        if delay_s > 0.0:
            heapq.heappush(self._delayed, (self.t_s + delay_s, next(self._seq), msg))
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
