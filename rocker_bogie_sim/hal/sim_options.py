"""The options of the sim backends (planar and spatial), checked once: their names and ranges."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

from ..params_schema import PLANT, bounds
from .errors import BackendConfigError

OPTIONS = ("terrain", "physics_rate_hz", "x_rear_m", "supply_v")
T = TypeVar("T")


def _number(options: dict[str, Any], key: str, default: float, lo: float, hi: float) -> float:
    value = options.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not lo <= value <= hi:
        raise BackendConfigError(f"sim option '{key}' = {value!r} must be a number in [{lo:g}, {hi:g}]")
    return float(value)


def _option(options: dict[str, Any], key: str) -> float:
    """An option that is also a plant node parameter: its default and range from the schema."""
    return _number(options, key, PLANT[key].default, *bounds(PLANT[key]))


def check_names(options: dict[str, Any]) -> None:
    """Refuse an option that is not one of :data:`OPTIONS` (the first unknown one, by name)."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise BackendConfigError(f"sim option '{unknown[0]}' is unknown; allowed: {', '.join(OPTIONS)}")


def terrain_option(options: dict[str, Any], kind: type[T], parse: Callable[[str], T],
                   errors: tuple[type[Exception], ...]) -> T:
    """The ``terrain`` option (default ``flat``): a ``kind`` as it is, or a spec string ``parse`` reads
    (its ``errors`` become a BackendConfigError of the same line)."""
    spec = options.get("terrain", "flat")
    if isinstance(spec, kind):
        return spec
    if isinstance(spec, str):
        try:
            return parse(spec)
        except errors as exc:
            raise BackendConfigError(str(exc)) from None
    raise BackendConfigError(f"sim option 'terrain' = {spec!r} must be a terrain spec string")


def plant_options(options: dict[str, Any], nominal_voltage_v: float) -> tuple[float, float, float]:
    """(``physics_rate_hz``, ``x_rear_m``, ``supply_v``), checked; ``supply_v`` defaults to ``nominal_voltage_v``."""
    return (_option(options, "physics_rate_hz"), _option(options, "x_rear_m"),
            _number(options, "supply_v", nominal_voltage_v, 0.0, 1000.0))
