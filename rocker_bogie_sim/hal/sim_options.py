"""The options of the sim backends (planar and spatial), checked once: their names and ranges."""

from __future__ import annotations

import math
from typing import Any

from ..params_schema import PLANT, bounds
from .errors import BackendConfigError

OPTIONS = ("terrain", "physics_rate_hz", "x_rear_m", "supply_v")


def _number(options: dict[str, Any], key: str, default: float, lo: float, hi: float) -> float:
    value = options.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not lo <= value <= hi:
        raise BackendConfigError(f"sim option '{key}' = {value!r} must be a number in [{lo:g}, {hi:g}]")
    return float(value)


def _option(options: dict[str, Any], key: str) -> float:
    """An option that is also a plant node parameter: its default and range from the schema."""
    return _number(options, key, PLANT[key].default, *bounds(PLANT[key]))
