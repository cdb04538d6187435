"""Exception tree of the hardware-abstraction layer. Messages are one line naming the field or wheel."""

from __future__ import annotations

from ..errors import ConfigError, RockerBogieError


class HalError(RockerBogieError):
    """Base of every error a backend raises on purpose."""


class BackendConfigError(HalError, ConfigError):
    """A backend option is missing, malformed or out of range (names the option)."""


class UnknownBackendError(BackendConfigError):
    """No backend is registered under the requested name."""


class LifecycleError(HalError):
    """A call that the backend's current lifecycle state does not allow (e.g. write before activate)."""


class CommunicationError(HalError):
    """The link to the hardware failed (bus error, send failure after the retries)."""


class BackendFault(HalError):
    """The backend is in its fault state: outputs are zeroed until ``reset_fault`` succeeds."""
