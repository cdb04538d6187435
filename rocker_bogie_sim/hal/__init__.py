"""Hardware-abstraction layer: one backend interface, a registry, sim and CAN backends (no rclpy)."""

from .base import WHEEL_ORDER, Backend, Feedback, State, WheelFeedback
from .errors import (
    BackendConfigError,
    BackendFault,
    CommunicationError,
    HalError,
    LifecycleError,
    UnknownBackendError,
)
from .registry import ENTRY_POINT_GROUP, available, backend_class, create_backend

__all__ = [
    "ENTRY_POINT_GROUP", "WHEEL_ORDER", "Backend", "BackendConfigError", "BackendFault", "CommunicationError",
    "Feedback", "HalError", "LifecycleError", "State", "UnknownBackendError", "WheelFeedback", "available",
    "backend_class", "create_backend",
]
