"""``rocker-bogie can-emulator``: the rover's CAN motor controllers, emulated over a python-can bus.

This module only defines the arguments (no python-can import: the ``rocker-bogie`` command must
start without it); the emulator is imported when the subcommand runs.

Control on stdin, one command a line (each answered with one line on stdout):
``fault KIND [WHEEL [VALUE]]`` (KIND: silent, no_heartbeat, drop, delay, error, undervoltage,
bus_off; WHEEL: front, middle, rear, all or an id), ``clear``, ``status`` (one JSON object),
``pause`` / ``resume`` (feedback), ``quit``. Once the bus is open and the plant built it prints
``ready can-emulator protocol=... interface=... channel=... ids=...``; on exit ``stopped {...}``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any, NoReturn

from ..params_schema import CAN, bounds, describe
from .can_bus import DEFAULT_CHANNEL

CAN_ARGUMENTS = ("bitrate", "angle_sensor_id")
"""The options whose range, default and help come from the CAN schema (``params_schema.CAN``)."""
RANGES: dict[str, tuple[float, float]] = {
    **{"--" + name.replace("_", "-"): bounds(CAN[name]) for name in CAN_ARGUMENTS},
    "--feedback-rate-hz": (1.0, 1000.0),
    "--heartbeat-rate-hz": (0.1, 1000.0),
    "--x-rear": (-1000.0, 1000.0),
    "--duration": (0.001, 1e9),
}
"""The range of every numeric option (the emulator's loop runs at 1 kHz)."""


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors are one line (no usage), status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _number(option: str, kind: type = float) -> Callable[[str], Any]:
    lo, hi = RANGES[option]

    def parse(text: str) -> Any:
        try:
            value = int(text, 0) if kind is int else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {'an integer' if kind is int else 'a number'}: {text!r}") from None
        if not (math.isfinite(value) and lo <= value <= hi):
            raise argparse.ArgumentTypeError(f"{text!r} is out of range [{lo:g}, {hi:g}]")
        return value

    parse.__name__ = option
    return parse


def _ids(text: str) -> list[int]:
    try:
        return [int(part, 0) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"ids must be comma-separated numbers, got {text!r}") from None


def _fault(text: str) -> tuple[float, str, str, float | None]:
    parts = text.split(":")
    try:
        t = float(parts[0])
        kind = parts[1]
        wheel = parts[2] if len(parts) > 2 and parts[2] else "all"
        value = float(parts[3]) if len(parts) > 3 else None
        if not math.isfinite(t) or t < 0.0 or (value is not None and not math.isfinite(value)):
            raise ValueError(text)
    except (IndexError, ValueError):
        raise argparse.ArgumentTypeError(f"--fault {text!r}: use T:KIND[:WHEEL[:VALUE]], "
                                         "e.g. 5:silent:middle or 3:undervoltage:all:9") from None
    return t, kind, wheel, value


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--protocol", required=True, choices=("vesc", "odrive"), help="controller family to emulate")
    p.add_argument("--model", choices=("planar", "spatial"), default="planar",
                   help="planar (3 drive controllers) or spatial (6 drive and 4 steering controllers, the spatial "
                        "plant; ids from the rover3d config's can: section unless --ids gives 10)")
    p.add_argument("--interface", default="udp_multicast",
                   help="python-can interface: udp_multicast (across processes), virtual, socketcan, ...")
    p.add_argument("--channel", help=f"bus channel ({'; '.join(f'{i}: {c}' for i, c in DEFAULT_CHANNEL.items())})")
    for name in CAN_ARGUMENTS:
        o = CAN[name]
        flag = "--" + name.replace("_", "-")
        p.add_argument(flag, type=_number(flag, int if o.integer else float), default=o.default,
                       metavar="ID" if name.endswith("_id") else None, help=f"{describe(o)}; default {o.default}")
    p.add_argument("--ids", type=_ids, default=list(CAN["ids"].default), metavar="A,B,C",
                   help="controller ids, front, middle, rear (3, or 6 with the other side); default "
                        + ",".join(str(i) for i in CAN["ids"].default)
                        + "; spatial: 6 drive (front_left ... rear_right) then 4 steering ids, default the "
                          "rover3d config's can: ids")
    p.add_argument("--feedback-rate-hz", type=_number("--feedback-rate-hz"), default=100.0,
                   help="cyclic feedback rate (100)")
    p.add_argument("--heartbeat-rate-hz", type=_number("--heartbeat-rate-hz"), default=10.0,
                   help="ODrive heartbeat rate (10, the firmware's)")
    p.add_argument("--terrain", default="flat", metavar="SPEC",
                   help="terrain spec, as for simulate (flat; spatial: the 2.5D specs)")
    p.add_argument("--x-rear", type=_number("--x-rear"), default=0.0, metavar="X", help="rear wheel start x (m)")
    p.add_argument("--config", metavar="FILE",
                   help="rover YAML (default: the packaged config/rover.yaml; spatial: config/rover3d.yaml)")
    p.add_argument("--duration", type=_number("--duration"), metavar="S",
                   help="stop after S seconds (default: run until quit)")
    p.add_argument("--fault", type=_fault, action="append", default=[], metavar="T:KIND[:WHEEL[:VALUE]]",
                   help="inject a fault at T s (KIND clear ends them all); repeatable")
    p.add_argument("--seed", type=int, default=0, help="seed of the frame-drop fault (0)")


def add_command(sub: Any) -> None:
    p = sub.add_parser("can-emulator", help="emulate the rover's VESC or ODrive controllers on a CAN bus",
                       description="Emulate the rover's motor controllers on a python-can bus, driven by the "
                                   "bond-graph plant; control and fault injection on stdin (see docs/can.md).")
    add_arguments(p)
    p.set_defaults(func=_cmd)


def _cmd(args: argparse.Namespace) -> int:
    from .emulator.run import run_cli

    return run_cli(args)
