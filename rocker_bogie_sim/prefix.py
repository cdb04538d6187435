"""Where this package is installed: the prefixes that hold its share/ files (no dependencies)."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def install_prefixes() -> list[Path]:
    """This package's own install prefix (when it is installed in site-packages), then Python's."""
    here = Path(__file__).resolve()
    out = []
    # <prefix>/lib/python3.X/site-packages/rocker_bogie_sim/prefix.py
    if len(here.parents) > 4 and here.parents[2].name.startswith("python"):
        out.append(here.parents[4])
    if Path(sys.prefix) not in out:
        out.append(Path(sys.prefix))
    return out


def search_prefixes() -> list[Path]:
    """AMENT_PREFIX_PATH's prefixes (a sourced ROS install), then :func:`install_prefixes`."""
    out = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return out + [p for p in install_prefixes() if p not in out]
