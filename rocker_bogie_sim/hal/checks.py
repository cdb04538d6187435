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
MODELS = ("planar", "spatial")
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
    if cfg.get("model", "planar") not in MODELS:
        return f"parameter 'model' = '{cfg['model']}' is unknown; allowed: {', '.join(MODELS)}"
    if cfg.get("model", "planar") == "spatial":
        return None  # the CAN ids of the spatial rover are in the rover3d config (its can: section)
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


def validate_command(names: list[str], volts: list[float], wheels: Sequence[str] = WHEEL_ORDER) -> str | None:
    """Why a WheelVoltages command for ``wheels`` is malformed (one line), or None if it is fine."""
    if len(names) != len(volts):
        return f"names has {len(names)} entries but volts has {len(volts)}"
    if len(volts) != len(wheels):
        return f"expected {len(wheels)} wheels ({', '.join(wheels)}), got {len(volts)}"
    return _names_problem(names, wheels, "wheel") or _finite_problem(volts, "volts")


def _names_problem(names: Sequence[str], allowed: Sequence[str], what: str) -> str | None:
    for name in names:
        if name not in allowed:
            return f"unknown {what} '{name}'; allowed: {', '.join(allowed)}"
    if len(set(names)) != len(names):
        return f"{what} names repeat: {', '.join(names)}"
    return None


def _finite_problem(values: Sequence[float], field: str) -> str | None:
    for k, v in enumerate(values):
        if not math.isfinite(v):
            return f"{field}[{k}] = {v} is not finite"
    return None


def validate_steering(names: list[str], angles: list[float], steered: Sequence[str]) -> str | None:
    """Why a SteeringAngles command is malformed (one line), or None. A subset of ``steered`` may be
    sent (the others hold); at least one."""
    if not steered:
        return "this rover has no steering servos (model planar)"
    if len(names) != len(angles):
        return f"names has {len(names)} entries but angles has {len(angles)}"
    if not names:
        return f"no steering angles; send some of {', '.join(steered)}"
    return _names_problem(names, steered, "steered wheel") or _finite_problem(angles, "angles")


def command_volts(names: Sequence[str], volts: Sequence[float], limit_v: float,
                  wheels: Sequence[str] = WHEEL_ORDER) -> list[float]:
    """A valid command's voltages in the order of ``wheels``, clamped to +-limit_v."""
    by_name = dict(zip(names, volts, strict=True))
    return [max(-limit_v, min(limit_v, by_name[w])) for w in wheels]


def backend_options(cfg: Mapping[str, Any], simulated: bool) -> dict[str, Any]:
    """The options the chosen backend is built with, from the node's parameters."""
    if simulated:
        return {"terrain": cfg["terrain"], "physics_rate_hz": cfg["physics_rate_hz"], "x_rear_m": cfg["x_rear_m"],
                "supply_v": cfg["voltage_limit"]}
    options = {key: cfg[schema.CAN_PREFIX + key] for key in schema.CAN}
    options["ids"] = [int(v) for v in options["ids"]]
    return options
