"""A backend and the CAN emulator on one python-can ``virtual`` bus, both on one fake clock."""

from __future__ import annotations

import uuid
from typing import Any

import can

from rocker_bogie_sim.hal.emulator import CanEmulator
from rocker_bogie_sim.hal.registry import backend_class

DT_S = 0.001  # the loop step: emulator step, backend update


class Rig:
    def __init__(self, protocol: str, params: Any, *, ids: tuple[int, int, int] = (1, 2, 3),
                 feedback_rate_hz: float = 100.0, heartbeat_rate_hz: float = 100.0, timeout_s: float = 0.015,
                 angle_sensor_id: int = -1, send_rate_hz: float = 100.0, terrain: str = "flat",
                 backend_bus: Any = None) -> None:
        self.t = 0.0
        self.channel = uuid.uuid4().hex
        self.emu_bus = can.Bus(interface="virtual", channel=self.channel)
        self.emu = CanEmulator(protocol, self.emu_bus, params, list(ids), feedback_rate_hz=feedback_rate_hz,
                               heartbeat_rate_hz=heartbeat_rate_hz, angle_sensor_id=angle_sensor_id,
                               terrain=terrain)
        options = {"interface": "virtual", "channel": self.channel, "bitrate": 500000, "ids": list(ids),
                   "feedback_timeout_s": timeout_s, "angle_sensor_id": angle_sensor_id,
                   "send_rate_hz": send_rate_hz}
        kwargs: dict[str, Any] = {"clock": lambda: self.t}
        if backend_bus is not None:
            kwargs["bus"] = backend_bus
        self.backend = backend_class(protocol).from_options(params, options, **kwargs)

    def run(self, duration_s: float, volts: list[float] | None = None, write_period_s: float = 0.01) -> None:
        n = round(duration_s / DT_S)
        next_write = self.t
        for _ in range(n):
            self.t = round(self.t + DT_S, 9)
            self.emu.step(self.t)
            self.backend.update(self.t, 1)
            if volts is not None and self.t + 1e-9 >= next_write:
                next_write += write_period_s
                if self.backend.state.value == "active":
                    self.backend.write(volts)

    def start(self, settle_s: float = 0.05) -> None:
        self.backend.configure()
        self.run(settle_s)
        self.backend.activate()
        self.run(settle_s)

    def close(self) -> None:
        self.backend.close()
        self.emu.step(self.t)
        self.emu_bus.shutdown()
