"""Scenarios: YAML files naming a terrain, a duration, a constant motor voltage and a start."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .loader import clip, load_yaml, show
from .params import default_config_path
from .terrain import Terrain, parse_terrain

SCENARIO_KEYS = {"description", "terrain", "duration_s", "voltage_v", "x_rear_m"}
MAX_DESCRIPTION_CHARS = 1000


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    terrain: Terrain
    duration_s: float
    voltage_v: float
    x_rear_m: float


def scenario_dir() -> Path:
    return default_config_path().parent / "scenarios"


def scenario_names() -> list[str]:
    return sorted(p.stem for p in scenario_dir().glob("*.yaml"))


def _num(tree: Mapping[str, Any], key: str, where: str, lo: float, hi: float) -> float:
    if key not in tree:
        raise ConfigError(f"scenario '{where}' is missing field '{key}'")
    value = tree[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            (isinstance(value, float) and not math.isfinite(value)):
        raise ConfigError(f"scenario '{where}': field '{key}' must be a finite number, got {show(value)}")
    if not lo <= value <= hi:  # exact for any int: no overflow
        raise ConfigError(f"scenario '{where}': field '{key}' = {show(value)} is out of range [{lo}, {hi}]")
    return float(value)


def load_scenario(name_or_path: str) -> Scenario:
    """A scenario by name (config/scenarios/NAME.yaml) or by path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = scenario_dir() / f"{name_or_path}.yaml"
        if not path.is_file():
            raise ConfigError(f"unknown scenario '{clip(name_or_path)}'; allowed: {', '.join(scenario_names())} "
                              f"or a .yaml path")
    tree = load_yaml(path, "scenario", ConfigError)
    if not isinstance(tree, Mapping):
        raise ConfigError(f"scenario '{clip(str(path), 400)}' must be a mapping")
    if any(not isinstance(key, str) for key in tree):
        raise ConfigError(f"scenario '{clip(path.stem)}': field names must be text")
    unknown = sorted(set(tree) - SCENARIO_KEYS)
    if unknown:
        raise ConfigError(f"scenario '{clip(path.stem)}': unknown field '{clip(unknown[0])}'; allowed: "
                          f"{', '.join(sorted(SCENARIO_KEYS))}")
    if not isinstance(tree.get("terrain"), str):
        raise ConfigError(f"scenario '{clip(path.stem)}' needs a terrain spec string in field 'terrain'")
    description = tree.get("description", "")
    if not isinstance(description, str) or len(description) > MAX_DESCRIPTION_CHARS:
        raise ConfigError(f"scenario '{clip(path.stem)}': field 'description' must be text of at most "
                          f"{MAX_DESCRIPTION_CHARS} characters, got {show(description)}")
    return Scenario(name=path.stem, description=description,
                    terrain=parse_terrain(tree["terrain"]),
                    duration_s=_num(tree, "duration_s", path.stem, 0.01, 600.0),
                    voltage_v=_num(tree, "voltage_v", path.stem, -48.0, 48.0),
                    x_rear_m=_num(tree, "x_rear_m", path.stem, -1e3, 1e3))
