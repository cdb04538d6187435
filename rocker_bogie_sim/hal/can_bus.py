"""What the CAN backends and the CAN emulator share about the bus: opening it, default channels, bus-off.

python-can is imported only when a bus is opened, so that the ``rocker-bogie`` command line can
import this module without it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..params_schema import CAN
from .errors import CommunicationError

if TYPE_CHECKING:
    import can

DEFAULT_CHANNEL = {"udp_multicast": "239.74.163.2", "virtual": "rocker_bogie_can"}
"""The channel each software interface uses when none is given (the emulator's command line)."""
FALLBACK_CHANNEL: str = CAN["channel"].default  # any other interface (socketcan, ...)
CAN_ERR_BUSOFF = 0x40  # SocketCAN error class bit in an error frame's id
NO_BITRATE = ("virtual", "udp_multicast")  # interfaces that take no bitrate


def default_channel(interface: str) -> str:
    return DEFAULT_CHANNEL.get(interface, FALLBACK_CHANNEL)


def open_bus(interface: str, channel: str, bitrate: int) -> can.BusABC:
    """A python-can bus; a failure is one ``CommunicationError`` line naming interface and channel."""
    import can

    kwargs: dict[str, Any] = {"interface": interface, "channel": channel}
    if interface not in NO_BITRATE:
        kwargs["bitrate"] = bitrate
    try:
        return can.Bus(**kwargs)
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CommunicationError(f"cannot open CAN bus interface '{interface}' channel '{channel}': "
                                 f"{detail}") from None
