"""The range of every numeric option of every ``rocker-bogie`` command, in one table (can-emulator's
come from ``hal/can_cli.py``, which checks them as they are parsed).

:func:`check` runs after the arguments are parsed and before the command starts; a value out
of its range (NaN and infinities included) is one line naming the option, the value and the
range. :func:`document` appends each range to the option's ``--help`` text.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from typing import Any

from ..errors import RockerBogieError
from ..hal.can_cli import RANGES as CAN_RANGES

TERRAIN_EXTENT_M = 1.0e4
"""The terrain is defined for |x| <= this (physics/terrain.py)."""


@dataclass(frozen=True)
class Range:
    lo: float
    hi: float
    lo_open: bool = False
    unit: str = ""
    integer: bool = False
    symbol: str = ""  # the option's metavar (default: its name, as argparse makes it)

    def contains(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        return (self.lo < value if self.lo_open else self.lo <= value) and value <= self.hi

    def text(self, option: str) -> str:
        symbol = self.symbol or _dest(option).upper()
        lo = f"{self.lo:g} {'<' if self.lo_open else '<='} {symbol} <= {self.hi:g}"
        return lo + (f" {self.unit}" if self.unit else "") + (", a whole number" if self.integer else "")


X = Range(-TERRAIN_EXTENT_M, TERRAIN_EXTENT_M, unit="m", symbol="X")

RANGES: dict[str, dict[str, Range]] = {
    "statics": {
        "--x-rear": X,
        "--fx": Range(-1e4, 1e4, unit="N", symbol="N"),
        "--fy": Range(-1e4, 1e4, unit="N", symbol="N"),
        "--moment": Range(-1e4, 1e4, unit="N m", symbol="NM"),
    },
    "climb": {
        # the climb itself limits the height to 2.5 wheel radii
        "--height": Range(0.0, 10.0, lo_open=True, unit="m", symbol="H"),
        "--points": Range(3, 10000, integer=True, symbol="N"),
    },
    "simulate": {
        "--duration": Range(0.0, 600.0, lo_open=True, unit="s", symbol="S"),
        "--voltage": Range(-48.0, 48.0, unit="V", symbol="V"),
        "--friction": Range(0.0, 5.0, lo_open=True, symbol="MU"),
        "--rtol": Range(1e-12, 0.1, symbol="R"),  # run_offline's bounds
        "--speed": Range(-2.0, 2.0, unit="m/s", symbol="M_S"),
        "--voltage-limit": Range(0.0, 48.0, lo_open=True, unit="V", symbol="V"),
        "--control-rate": Range(1.0, 1000.0, unit="Hz", symbol="HZ"),
        "--steer": Range(-89.0, 89.0, unit="deg", symbol="DEG"),
        "--yaw-rate": Range(-10.0, 10.0, unit="rad/s", symbol="RAD_S"),
    },
    "climbmap": {
        "--voltage": Range(-48.0, 48.0, unit="V", symbol="V"),
        "--width": Range(0.0, 20.0, lo_open=True, unit="m", symbol="M"),  # the ditch's range (terrain.py)
        "--workers": Range(1, 256, integer=True, symbol="N"),
        "--speed": Range(0.0, 2.0, lo_open=True, unit="m/s", symbol="M_S"),
        "--voltage-limit": Range(0.0, 48.0, lo_open=True, unit="V", symbol="V"),
    },
    "sweep": {
        "--workers": Range(1, 256, integer=True, symbol="N"),
        "--limit": Range(1, 1_000_000, integer=True, symbol="N"),
    },
    "optimize": {
        "--workers": Range(1, 256, integer=True, symbol="N"),
    },
    "bench": {
        "--stepper-seconds": Range(0.01, 600.0, unit="s", symbol="S"),  # ten 1 ms steps at least
        "--max-step": Range(0.0, 1.0, lo_open=True, unit="s", symbol="S"),
        "--repeat": Range(1, 100, integer=True, symbol="N"),
        "--rtol": Range(1e-12, 0.1, symbol="R"),
    },
    "can-emulator": {  # checked as they are parsed (hal/can_cli.py's table); here for --help and --seed
        **{option: Range(lo, hi, integer=option in ("--bitrate", "--angle-sensor-id"))
           for option, (lo, hi) in CAN_RANGES.items()},
        "--seed": Range(0, 2**32 - 1, integer=True, symbol="SEED"),
    },
}


def _dest(option: str) -> str:
    return option.lstrip("-").replace("-", "_")


def check(command: str, args: argparse.Namespace) -> None:
    """Raise :class:`RockerBogieError` for the first option of ``command`` whose value is out of range."""
    for option, rng in RANGES.get(command, {}).items():
        value = getattr(args, _dest(option), None)
        if value is None or isinstance(value, bool):
            continue
        if not rng.contains(float(value)):
            raise RockerBogieError(f"{option} {value} is out of range: use {rng.text(option)}")


def document(subparsers: Any) -> None:
    """Append each range to its option's ``--help`` text."""
    for command, parser in subparsers.choices.items():
        table = RANGES.get(command, {})
        for action in parser._actions:
            for option in action.option_strings:
                if option in table:
                    action.help = f"{action.help or ''} [{table[option].text(option)}]".strip()
