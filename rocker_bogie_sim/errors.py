"""Exception tree. Every message is one line that names the field or value at fault."""


class RockerBogieError(Exception):
    """Base of every error this package raises on purpose (bad input, impossible geometry)."""


class ConfigError(RockerBogieError, ValueError):
    """A configuration file or field is missing, malformed or out of range."""


class TerrainError(RockerBogieError, ValueError):
    """A terrain specification or profile file is invalid."""


class PoseError(RockerBogieError):
    """No rover pose satisfies the contact and joint-limit constraints."""


class PathError(RockerBogieError):
    """An input or output path is of the wrong kind (a device, a FIFO, a file for a folder) or cannot be written."""
