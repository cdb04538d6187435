"""AMENT_PREFIX_PATH for installs that were not sourced (no rclpy import here)."""

from __future__ import annotations

import os
from pathlib import Path

from ..prefix import install_prefixes

_MARKER = Path("share") / "ament_index" / "resource_index" / "packages"


def candidate_prefixes() -> list[Path]:
    """Install prefixes that may hold an ament index: this package's own, then Python's."""
    return install_prefixes()


def ensure_ament_environment() -> list[str]:
    """Append missing prefixes with an ament index to AMENT_PREFIX_PATH; return the result."""
    current = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in candidate_prefixes():
        if (prefix / _MARKER).is_dir() and str(prefix) not in current:
            current.append(str(prefix))
    if current:
        os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join(current)
    return current
