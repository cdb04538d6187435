"""The plant node's checks, without ROS (no rclpy here): its parameters and its wheel-voltage commands.

Every check returns why a value is refused, as one line naming the parameter or field, or None.
The ranges are those of ``params_schema.PLANT``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from .. import params_schema as schema
from .base import WHEEL_ORDER

SIM_TIME_REFUSED = ("the plant is the clock (its timer runs on the wall clock; with real_time_factor != 1 it "
                    "publishes /clock for the other nodes)")
FIXED_WHILE_RUNNING = tuple(name for name, o in schema.PLANT.items() if o.fixed_while_running)
RANGE_CHECKED = tuple(name for name, o in schema.PLANT.items() if o.ranged)


def out_of_range(name: str, shown: str) -> str:
    return f"parameter '{name}' = {shown} is out of range {schema.range_text(schema.PLANT[name])}"


def range_problem(name: str, value: Any) -> str | None:
    """Why a value of a range-checked parameter is refused (of the wrong kind, not finite, out of range)."""
    o = schema.PLANT[name]
    if not isinstance(value, int if o.integer else float) or not o.in_range(value):
        return out_of_range(name, repr(value))
    return None


def startup_problem(cfg: Mapping[str, Any], backends: Iterable[str]) -> str | None:
    """Why the parameters the node started with are refused; ``backends`` are the names available."""
    for name in RANGE_CHECKED:
        problem = range_problem(name, cfg[name])
        if problem is not None:
            return problem
    if cfg["publish_rate_hz"] > cfg["physics_rate_hz"]:
        return (f"parameter 'publish_rate_hz' = {cfg['publish_rate_hz']:g} must not exceed "
                f"physics_rate_hz = {cfg['physics_rate_hz']:g}")
    names = sorted(backends)
    if cfg["backend"] not in names:
        return f"parameter 'backend' = '{cfg['backend']}' is unknown; available: {', '.join(names)}"
    ids = list(cfg["can.ids"])
    if len(ids) != len(WHEEL_ORDER):
        return f"parameter 'can.ids' has {len(ids)} entries, expected {len(WHEEL_ORDER)} ({', '.join(WHEEL_ORDER)})"
    if len(set(ids)) != len(ids) or min(ids) < 0:
        return f"parameter 'can.ids' = {ids} must be distinct ids >= 0"
    return None


def change_problem(name: str, value: Any) -> str | None:
    """Why a parameter change while the node runs is refused."""
    if name in FIXED_WHILE_RUNNING:
        return f"'{name}' is fixed while the plant runs"
    if name == "use_sim_time" and value is True:
        return f"'use_sim_time' stays false: {SIM_TIME_REFUSED}"
    return range_problem(name, value) if name in RANGE_CHECKED else None


def validate_command(names: list[str], volts: list[float]) -> str | None:
    """Why a WheelVoltages command is malformed (one line), or None if it is fine."""
    if len(names) != len(volts):
        return f"names has {len(names)} entries but volts has {len(volts)}"
    if len(volts) != len(WHEEL_ORDER):
        return f"expected {len(WHEEL_ORDER)} wheels ({', '.join(WHEEL_ORDER)}), got {len(volts)}"
    for name in names:
        if name not in WHEEL_ORDER:
            return f"unknown wheel '{name}'; allowed: {', '.join(WHEEL_ORDER)}"
    if len(set(names)) != len(names):
        return f"wheel names repeat: {', '.join(names)}"
    for k, v in enumerate(volts):
        if not math.isfinite(v):
            return f"volts[{k}] = {v} is not finite"
    return None


def command_volts(names: Sequence[str], volts: Sequence[float], limit_v: float) -> list[float]:
    """A valid command's voltages in WHEEL_ORDER, clamped to +-limit_v."""
    by_name = dict(zip(names, volts, strict=True))
    return [max(-limit_v, min(limit_v, by_name[w])) for w in WHEEL_ORDER]


def backend_options(cfg: Mapping[str, Any], simulated: bool) -> dict[str, Any]:
    """The options the chosen backend is built with, from the node's parameters."""
    if simulated:
        return {"terrain": cfg["terrain"], "physics_rate_hz": cfg["physics_rate_hz"], "x_rear_m": cfg["x_rear_m"],
                "supply_v": cfg["voltage_limit"]}
    options = {key: cfg[schema.CAN_PREFIX + key] for key in schema.CAN}
    options["ids"] = [int(v) for v in options["ids"]]
    return options
