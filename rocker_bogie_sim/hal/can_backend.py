"""What the VESC and ODrive backends share: options, the python-can bus, safe sending, feedback age.

* Options (keys exactly, as the plant node passes them): ``interface``, ``channel``, ``bitrate``,
  ``ids`` (one controller id per wheel, front, middle, rear), ``feedback_timeout_s`` (0.2),
  ``angle_sensor_id`` (-1: none), ``send_rate_hz`` (the highest command rate); their defaults and
  ranges are in ``rocker_bogie_sim.params_schema.CAN``.
* Sending: only to the configured ids (anything else is refused before it reaches the bus); at most
  ``send_rate_hz`` command ticks a second (a token bucket two ticks deep; a command that has to wait
  goes out at the next ``update``); a failed send (``CanOperationError``, a full transmit buffer,
  ``OSError``) is retried ``SEND_ATTEMPTS`` times, then the backend enters FAULT.
* Receiving: ``update`` drains the bus without blocking. A frame that does not decode is counted
  (``bad_frames``), never raised; an error frame is counted and a bus-off error frame is a fault.
* Safety: feedback older than ``feedback_timeout_s`` on any wheel, a bus voltage below
  ``can.min_bus_voltage_v`` of the rover config, a bus-off or a failed send puts an ACTIVE backend in
  FAULT: zero commands go to every wheel (and again every ``ZERO_RESEND_S`` while in FAULT), the
  reason is logged and reported in ``read().fault`` and ``diagnostics()``; ``reset_fault`` succeeds
  only when every wheel reports fresh feedback and the cause is gone.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from abc import abstractmethod
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import can

from .. import params_schema as schema
from . import can_angle
from .base import WHEEL_ORDER, Backend, Feedback, State, WheelFeedback
from .can_bus import CAN_ERR_BUSOFF, open_bus
from .can_frames import FrameError
from .errors import BackendConfigError

OPTION_KEYS = tuple(schema.CAN)
DEFAULTS: dict[str, Any] = {name: o.default for name, o in schema.CAN.items() if name != "ids"}
SEND_ATTEMPTS = 3  # a send that fails this many times in a row is a fault
SEND_RETRY_PAUSE_S = 0.0005
SEND_TIMEOUT_S = 0.002
RECV_ERRORS_FOR_FAULT = 3  # consecutive receive errors that make a fault
MAX_FRAMES_PER_UPDATE = 5000
ZERO_RESEND_S = 0.1  # in FAULT the zero commands are repeated at this period

if TYPE_CHECKING:
    from ..physics.params import RoverParams
    from ..physics.spatial.params3d import Rover3DParams

Clock = Callable[[], float]


@dataclass(frozen=True)
class CanOptions:
    interface: str
    channel: str
    bitrate: int
    ids: tuple[int, ...]  # one drive controller per wheel, in the backend's wheel_names order
    feedback_timeout_s: float = 0.2
    angle_sensor_id: int = -1
    send_rate_hz: float = 100.0
    steer_ids: tuple[int, ...] = ()  # one steering controller per steered wheel (model spatial), steered order


def _number(options: Mapping[str, Any], key: str) -> Any:
    """The option's value, checked against its range in the schema (a whole number for an integer option)."""
    o = schema.CAN[key]
    value = options[key]
    if not o.in_range(value):
        kind = "a whole number" if o.integer else "a number"
        raise BackendConfigError(f"option '{key}' must be {kind} in {schema.range_text(o)}, got {value!r}")
    return value if o.integer else float(value)


def _text(options: Mapping[str, Any], key: str) -> str:
    value = options[key]
    if not isinstance(value, str) or not value.strip():
        raise BackendConfigError(f"option '{key}' must be a non-empty string, got {value!r}")
    return value.strip()


def parse_options(options: Mapping[str, Any], max_id: int, what: str,
                  wheels: tuple[str, ...] = WHEEL_ORDER) -> CanOptions:
    """Validate the backend options; errors name the option. ``what`` names the ids (controller, node);
    ``ids`` holds one per name of ``wheels``."""
    unknown = sorted(set(options) - set(OPTION_KEYS))
    if unknown:
        raise BackendConfigError(f"unknown option '{unknown[0]}'; allowed: {', '.join(OPTION_KEYS)}")
    merged = {**DEFAULTS, **options}
    n = len(wheels)
    if "ids" not in merged:
        raise BackendConfigError(f"option 'ids' is missing: one {what} id per wheel ({', '.join(wheels)})")
    ids = merged["ids"]
    if not isinstance(ids, (list, tuple)) or len(ids) != n:
        raise BackendConfigError(f"option 'ids' must be a list of {n} {what} ids "
                                 f"({', '.join(wheels)}), got {ids!r}")
    for k, i in enumerate(ids):
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i <= max_id:
            raise BackendConfigError(f"option 'ids[{k}]' ({wheels[k]}) must be a {what} id 0 ... {max_id}, "
                                     f"got {i!r}")
    if len(set(ids)) != n:
        raise BackendConfigError(f"option 'ids' must name {n} different {what} ids, got {list(ids)!r}")
    return CanOptions(
        interface=_text(merged, "interface"),
        channel=_text(merged, "channel"),
        bitrate=_number(merged, "bitrate"),
        ids=tuple(int(i) for i in ids),
        feedback_timeout_s=_number(merged, "feedback_timeout_s"),
        angle_sensor_id=_number(merged, "angle_sensor_id"),
        send_rate_hz=_number(merged, "send_rate_hz"),
    )


class SendFailed(Exception):
    """A frame could not be sent after SEND_ATTEMPTS attempts (internal: turned into a fault)."""


@dataclass
class WheelState:
    """The newest decoded feedback of one wheel (SI units at the wheel)."""

    position_rad: float = math.nan
    velocity_rad_s: float = math.nan
    current_a: float = math.nan
    bus_voltage_v: float = math.nan
    temperature_c: float = math.nan
    flags: tuple[str, ...] = ()
    last_rx_s: dict[str, float] = field(default_factory=dict)  # feedback kind -> time of the newest frame


class CanBackend(Backend):
    """Common part of the CAN backends; subclasses decode their protocol and build their commands."""

    ID_WHAT: ClassVar[str] = "controller"
    MAX_ID: ClassVar[int] = 255
    REQUIRED: ClassVar[tuple[str, ...]] = ()  # feedback kinds every wheel must keep fresh
    REQUIRED_STEER: ClassVar[tuple[str, ...]] = ()  # feedback kinds every steering controller must keep fresh
    EXTENDED_IDS: ClassVar[bool] = False  # the protocol's arbitration ids are 29-bit (extended)
    FEEDBACK_PACKETS: ClassVar[tuple[int, ...]] = ()  # the packet (command) ids of the feedback it decodes

    def __init__(self, params: RoverParams, options: CanOptions, *, clock: Clock = time.monotonic,
                 bus: can.BusABC | None = None) -> None:
        super().__init__()
        self.params = params
        self.options = options
        self._clock = clock
        self._bus = bus
        self._own_bus = bus is None
        self.log = logging.getLogger(f"rocker_bogie_sim.hal.{self.name}")
        if len(options.ids) != len(self.wheel_names) or len(options.steer_ids) != len(self.steered):
            raise BackendConfigError(f"backend '{self.name}' needs {len(self.wheel_names)} drive and "
                                     f"{len(self.steered)} steering ids, got {len(options.ids)} and "
                                     f"{len(options.steer_ids)}")
        self.n_drive = len(self.wheel_names)
        self.axis_names = tuple(self.wheel_names) + tuple(f"steer_{n}" for n in self.steered)
        """Every controller: the drive wheels, then the steering servos (``steer_front_left`` ...)."""
        self.axis_ids = tuple(options.ids) + tuple(options.steer_ids)
        self._index = {cid: k for k, cid in enumerate(self.axis_ids)}  # controller id -> axis
        self.wheels = [WheelState() for _ in self.axis_ids]  # per controller (axis), drive then steering
        self.steer_limit_rad = math.inf  # model spatial: steering.angle_limit_rad of the rover3d config
        self.steer_gear_ratio = 1.0  # model spatial: can.steer_gear_ratio (steering motor turns per axis turn)
        self.counters: dict[str, int] = {k: 0 for k in (
            "frames_rx", "feedback_frames", "bad_frames", "foreign_frames", "error_frames", "frames_tx",
            "send_retries", "send_failures", "recv_errors", "commands_deferred", "faults", "steer_commands",
            "steer_clamped")}
        self._allowed_ids: set[int] = set()
        self._tokens = 2.0
        self._token_t = -math.inf
        self._pending: tuple[float, ...] | None = None
        self._last_zero_s = -math.inf
        self._started_s = 0.0
        self._bus_error: str | None = None
        self._recv_errors_in_row = 0
        self._angles: tuple[float, float] | None = None
        self._angles_rx_s = -math.inf
        self.last_fault: str | None = None

    @classmethod
    def from_options(cls, params: RoverParams, options: dict[str, Any], **kwargs: Any) -> CanBackend:
        return cls(params, parse_options(options, cls.MAX_ID, cls.ID_WHAT), **kwargs)

    @classmethod
    def spatial_class(cls) -> type[CanBackend]:
        """The class of this protocol for the spatial rover (six drive and four steering controllers)."""
        raise BackendConfigError(f"backend '{cls.name}' does not drive the spatial rover")

    @classmethod
    def from_options3d(cls, params3d: Rover3DParams, options: dict[str, Any], **kwargs: Any) -> CanBackend:
        """The spatial rover on this protocol: the ids come from the rover3d config's ``can:`` section
        (``drive_ids``, ``steer_ids`` by wheel name; the node's ``can.ids`` is not used), the steering
        range from ``steering.angle_limit_rad``; the other options as for the planar rover."""
        spatial = cls.spatial_class()
        c = params3d.can
        if c is None:
            raise BackendConfigError(f"missing config field 'can' in the rover3d config (drive_ids, steer_ids, "
                                     f"steer_gear_ratio): backend '{cls.name}' needs the controllers' ids")
        for key, names, ids in (("drive_ids", spatial.wheel_names, c.drive_ids),
                                ("steer_ids", spatial.steered, c.steer_ids)):
            for name, cid in zip(names, ids, strict=True):
                if cid > cls.MAX_ID:
                    raise BackendConfigError(f"config field 'can.{key}.{name}' = {cid} must be a {cls.name} "
                                             f"{cls.ID_WHAT} id 0 ... {cls.MAX_ID}")
        opts = parse_options({**options, "ids": list(c.drive_ids)}, cls.MAX_ID, cls.ID_WHAT, spatial.wheel_names)
        backend = spatial(params3d.planar, dataclasses.replace(opts, steer_ids=tuple(c.steer_ids)), **kwargs)
        backend.steer_limit_rad = params3d.steering.angle_limit_rad
        backend.steer_gear_ratio = c.steer_gear_ratio
        return backend

    def id_text(self) -> str:
        """The controllers' ids for the start-up line: ``[1, 2, 3]``, or drive and steering ids."""
        if not self.steered:
            return str(list(self.options.ids))
        return f"drive {list(self.options.ids)}, steering {list(self.options.steer_ids)}"

    def is_steer(self, k: int) -> bool:
        """Whether controller ``k`` (an index of ``axis_ids``) is a steering servo."""
        return k >= self.n_drive

    # ----------------------------------------------------------------- steering (model spatial)
    def steer(self, angles_rad: Sequence[float]) -> None:
        """Command the steering servos (rad, ``steered`` order), clamped to +-``steer_limit_rad`` (each clamp
        counted in ``steer_clamped`` and warned about). ACTIVE: sent now (with the drive command of the tick,
        within the send rate); INACTIVE or FAULT: kept, sent once commands are accepted again."""
        if not self.steered:
            super().steer(angles_rad)
            return
        if len(angles_rad) != len(self.steered) or not all(math.isfinite(a) for a in angles_rad):
            raise ValueError(f"steering needs {len(self.steered)} finite angles ({', '.join(self.steered)}), "
                             f"got {list(angles_rad)!r}")
        limit = self.steer_limit_rad
        clamped = [max(-limit, min(limit, float(a))) for a in angles_rad]
        for name, a, c in zip(self.steered, angles_rad, clamped, strict=True):
            if a != c:
                self.counters["steer_clamped"] += 1
                if self.counters["steer_clamped"] <= 3:
                    self.log.warning("%s: steering %s = %.4f rad clamped to the angle limit %.4f rad", self.name,
                                     name, a, c)
        self.steer_rad = clamped
        self.counters["steer_commands"] += 1
        if self._state is State.ACTIVE:
            if self._pending is None:
                self._pending = self._volts
            self._flush(self._clock())

    # ----------------------------------------------------------------- protocol hooks
    @abstractmethod
    def _allowed_arbitration_ids(self) -> Iterable[int]:
        """Every arbitration id this backend may send to (built from the configured ids only)."""

    @staticmethod
    @abstractmethod
    def _split_id(arbitration_id: int) -> tuple[int, int]:
        """(controller id, packet id) of one of the protocol's arbitration ids."""

    def _on_frame(self, msg: can.Message, now_s: float) -> bool:
        """Decode one protocol frame; True if it was feedback (``FEEDBACK_PACKETS``) of a configured controller.
        May raise FrameError."""
        if msg.is_extended_id != self.EXTENDED_IDS:
            return False
        cid, packet = self._split_id(msg.arbitration_id)
        k = self._index.get(cid)
        if k is None or packet not in self.FEEDBACK_PACKETS:
            return False
        self._on_feedback(k, packet, bytes(msg.data), now_s)
        return True

    @abstractmethod
    def _on_feedback(self, k: int, packet: int, data: bytes, now_s: float) -> None:
        """Decode feedback ``packet`` (``data``, received at ``now_s``) of controller ``k`` (an index of
        ``axis_ids``) into ``wheels[k]``. May raise FrameError."""

    @abstractmethod
    def _command_frames(self, volts: tuple[float, ...]) -> list[can.Message]:
        """The frames of one command tick."""

    @abstractmethod
    def _zero_frames(self) -> list[can.Message]:
        """The frames that stop every wheel."""

    def _protocol_health(self, now_s: float) -> str | None:
        """A protocol-specific reason to fault (controller error, wrong state), else None."""
        return None

    def _rearm(self) -> None:
        """Bring the controllers back after a fault (ODrive: clear errors, closed loop)."""
        return

    # ----------------------------------------------------------------- lifecycle hooks
    def _time(self) -> float:
        return self._clock()

    def _configure(self) -> None:
        o = self.options
        self._allowed_ids = set(self._allowed_arbitration_ids())
        if o.angle_sensor_id in self._allowed_ids:
            raise BackendConfigError(f"option 'angle_sensor_id' = {o.angle_sensor_id} (0x{o.angle_sensor_id:x}) "
                                     f"collides with a frame id of the configured {self.ID_WHAT}s")
        if self._bus is None:
            self._bus = open_bus(o.interface, o.channel, o.bitrate)
        self._started_s = self._clock()
        self._poll(self._started_s)

    def _deactivate(self) -> None:
        self._pending = None
        self._zero_outputs()

    def _close(self) -> None:
        if self._bus is not None and self._own_bus:
            try:
                self._bus.shutdown()
            except (can.CanError, OSError) as exc:
                self.log.warning("CAN bus shutdown: %s", exc)
        self._bus = None

    def _activate(self) -> None:
        self._pending = None
        self._tokens = 2.0
        self._token_t = self._clock()

    def _can_recover(self) -> bool:
        now = self._clock()
        self._bus_error = None  # a bus that is still off fails again: new error frames, failed sends
        self._recv_errors_in_row = 0
        self._poll(now)
        reason = self._health(now, ignore_protocol=True)
        if reason is not None:
            self.log.warning("%s: fault not reset: %s", self.name, reason)
            return False
        try:
            self._rearm()
        except SendFailed as exc:
            self.log.warning("%s: fault not reset: %s", self.name, exc)
            return False
        self._pending = None
        self.log.warning("%s: fault reset (was: %s)", self.name, self._fault)
        return True

    # ----------------------------------------------------------------- cycle hooks
    def _write(self, volts: tuple[float, ...]) -> None:
        now = self._clock()
        self._poll(now)  # the newest feedback first: a command computed from it (ODrive torque) is no older
        self._pending = volts
        self._flush(now)

    def _update(self, t_s: float, max_steps: int) -> bool:
        now = self._clock()
        capped = self._poll(now)
        if self._state is State.ACTIVE:
            reason = self._health(now)
            if reason is not None:
                self._fault_now(reason)
        if self._state is State.ACTIVE:
            self._flush(now)
        elif self._state is State.FAULT and now - self._last_zero_s >= ZERO_RESEND_S:
            self._zero_outputs()
        return capped

    def _zero_outputs(self) -> None:
        self._last_zero_s = self._clock()
        for msg in self._zero_frames():
            try:
                self._send(msg)
            except SendFailed as exc:  # keep going: the other wheels must still get their zero
                self.log.error("%s: zero command not sent: %s", self.name, exc)

    def _read(self) -> Feedback:
        now = self._clock()
        out = []
        for k, w in enumerate(self.wheels[:self.n_drive]):
            out.append(WheelFeedback(position_rad=w.position_rad, velocity_rad_s=w.velocity_rad_s,
                                     current_a=w.current_a, bus_voltage_v=w.bus_voltage_v,
                                     temperature_c=w.temperature_c, fault_flags=w.flags + self._age_flags(k, now),
                                     age_s=self._age(k, now)))
        rocker = bogie = None
        if self._angles is not None and now - self._angles_rx_s <= self.options.feedback_timeout_s:
            rocker, bogie = self._angles
        steer = self.wheels[self.n_drive:]
        return Feedback(t_s=now, wheels=tuple(out), rocker_rad=rocker, bogie_rad=bogie, fault=self._fault,
                        commanded_v=self._volts, steer_rad=tuple(w.position_rad for w in steer),
                        steer_rate_rad_s=tuple(w.velocity_rad_s for w in steer),
                        steer_command_rad=tuple(self.steer_rad))

    # ----------------------------------------------------------------- helpers
    def diagnostics(self) -> dict[str, str]:
        """Key/value pairs for /diagnostics: state, fault, counters, per-wheel feedback age."""
        now = self._clock()
        out = {"state": self._state.value, "fault": self._fault or "", "last_fault": self.last_fault or "",
               "interface": self.options.interface, "channel": self.options.channel}
        out.update({k: str(v) for k, v in self.counters.items()})
        for k in range(len(self.wheels)):
            out[f"{self.axis_names[k]}_age_s"] = f"{self._age(k, now):.3f}"
        return out

    def _wheel_name(self, k: int) -> str:
        return f"{self.axis_names[k]} ({self.ID_WHAT} {self.axis_ids[k]})"

    def _required(self, k: int) -> tuple[str, ...]:
        return self.REQUIRED_STEER if self.is_steer(k) else self.REQUIRED

    def _age(self, k: int, now_s: float) -> float:
        w = self.wheels[k]
        ages = [now_s - w.last_rx_s[kind] if kind in w.last_rx_s else math.inf for kind in self._required(k)]
        return max(ages) if ages else 0.0

    def _age_flags(self, k: int, now_s: float) -> tuple[str, ...]:
        w = self.wheels[k]
        stale = [kind for kind in self._required(k)
                 if now_s - w.last_rx_s.get(kind, -math.inf) > self.options.feedback_timeout_s]
        return tuple(f"{kind}_lost" for kind in stale)

    def _health(self, now_s: float, ignore_protocol: bool = False) -> str | None:
        timeout = self.options.feedback_timeout_s
        if self._bus_error is not None:
            return self._bus_error
        for k, w in enumerate(self.wheels):
            for kind in self._required(k):
                last = w.last_rx_s.get(kind)
                if last is None:
                    if now_s - self._started_s > timeout:
                        return f"{self._wheel_name(k)}: no {kind} received ({timeout:g} s timeout)"
                elif now_s - last > timeout:
                    return f"{self._wheel_name(k)}: {kind} is {now_s - last:.3f} s old (timeout {timeout:g} s)"
            v = w.bus_voltage_v
            if math.isfinite(v) and v < self.params.can.min_bus_voltage_v:
                return f"{self._wheel_name(k)}: bus voltage {v:.1f} V is below {self.params.can.min_bus_voltage_v:g} V"
        return None if ignore_protocol else self._protocol_health(now_s)

    def _fault_now(self, reason: str) -> None:
        if self._state is State.FAULT:
            return
        self.counters["faults"] += 1
        self.last_fault = reason
        self.log.error("%s: FAULT: %s; zero commands sent to every wheel", self.name, reason)
        self._pending = None
        self._enter_fault(reason)

    def _flush(self, now_s: float) -> None:
        if self._pending is None:
            return
        rate = self.options.send_rate_hz
        self._tokens = min(2.0, self._tokens + (now_s - self._token_t) * rate)
        self._token_t = now_s
        if self._tokens < 1.0:
            self.counters["commands_deferred"] += 1
            return
        self._tokens -= 1.0
        volts, self._pending = self._pending, None
        try:
            for msg in self._command_frames(volts):
                self._send(msg)
        except SendFailed as exc:
            self._fault_now(str(exc))

    def _send(self, msg: can.Message) -> None:
        if msg.arbitration_id not in self._allowed_ids:  # never write to an id that was not configured
            raise AssertionError(f"{self.name}: refusing to send to id 0x{msg.arbitration_id:x}")
        if self._bus is None:
            raise SendFailed(f"CAN send to id 0x{msg.arbitration_id:x}: the bus is closed")
        error: Exception | None = None
        for attempt in range(SEND_ATTEMPTS):
            try:
                self._bus.send(msg, timeout=SEND_TIMEOUT_S)
                self.counters["frames_tx"] += 1
                return
            except (can.CanError, OSError) as exc:  # CanOperationError, ENOBUFS, a full transmit buffer
                error = exc
                self.counters["send_retries" if attempt + 1 < SEND_ATTEMPTS else "send_failures"] += 1
                if attempt + 1 < SEND_ATTEMPTS:
                    time.sleep(SEND_RETRY_PAUSE_S * (attempt + 1))
        detail = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise SendFailed(f"CAN send to id 0x{msg.arbitration_id:x} failed {SEND_ATTEMPTS} times: {detail}")

    def _poll(self, now_s: float) -> bool:
        """Drain the bus without blocking; True if MAX_FRAMES_PER_UPDATE capped it."""
        if self._bus is None:
            return False
        for _ in range(MAX_FRAMES_PER_UPDATE):
            try:
                msg = self._bus.recv(timeout=0.0)
            except (can.CanError, OSError) as exc:
                self.counters["recv_errors"] += 1
                self._recv_errors_in_row += 1
                if self._recv_errors_in_row >= RECV_ERRORS_FOR_FAULT:
                    detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                    self._bus_error = f"CAN receive failed {self._recv_errors_in_row} times in a row: {detail}"
                return False
            self._recv_errors_in_row = 0
            if msg is None:
                return False
            self._handle(msg, now_s)
        return True

    def _handle(self, msg: can.Message, now_s: float) -> None:
        self.counters["frames_rx"] += 1
        if msg.is_error_frame:
            self.counters["error_frames"] += 1
            if msg.arbitration_id & CAN_ERR_BUSOFF:
                self._bus_error = "CAN bus-off (error frame)"
            return
        if msg.is_remote_frame:
            self.counters["foreign_frames"] += 1
            return
        try:
            if not msg.is_extended_id and msg.arbitration_id == self.options.angle_sensor_id:
                self._angles = can_angle.decode_angles(bytes(msg.data))
                self._angles_rx_s = now_s
                return
            if self._on_frame(msg, now_s):
                self.counters["feedback_frames"] += 1
            else:
                self.counters["foreign_frames"] += 1
        except FrameError as exc:
            self.counters["bad_frames"] += 1
            if self.counters["bad_frames"] <= 3:
                self.log.warning("%s: bad frame 0x%x: %s", self.name, msg.arbitration_id, exc)
