"""What every CAN codec shares: the frame error, and where the DBC files are (no python-can import)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..physics.params import config_file

PROTOCOLS = ("vesc", "odrive", "angle_sensor")


class FrameError(ValueError):
    """A frame that cannot be decoded (wrong length, unknown id, value out of range); counted, never fatal."""


def check_length(name: str, data: bytes, length: int) -> None:
    if len(data) < length:
        raise FrameError(f"{name}: {len(data)} data bytes, expected {length}")


def dbc_path(protocol: str) -> Path:
    """``config/can/<protocol>.dbc`` of the source tree, else the one installed in share/rocker_bogie_sim."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"no DBC file for protocol '{protocol}'; known: {', '.join(PROTOCOLS)}")
    return config_file(Path("can") / f"{protocol}.dbc")


def load_dbc(protocol: str) -> Any:
    """The protocol's DBC file as a ``cantools.database.Database``."""
    import cantools

    return cantools.database.load_file(str(dbc_path(protocol)))
