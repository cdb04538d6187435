"""Rover parameters: defaults from the thesis, and one clear error per bad field."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest

from rocker_bogie_sim.errors import ConfigError
from rocker_bogie_sim.physics.loader import load_yaml
from rocker_bogie_sim.physics.params import default_config_path, load_params, params_from_dict


def _tree() -> dict:
    return load_yaml(default_config_path(), "rover config", ConfigError)


def without_field(tree: dict, path: str) -> dict:
    """``tree`` with its field at the dotted ``path`` (``body.mass_kg``) deleted, in place."""
    node = tree
    *parents, leaf = path.split(".")
    for part in parents:
        node = node[part]
    del node[leaf]
    return tree


def test_defaults_follow_thesis_table_6_1(params):
    g = params.geometry
    assert params.mass_kg == 17.5
    assert params.wheel_radius_m == 0.1  # 0.2 m diameter
    assert math.isclose(g.B[0] - g.C[0], 0.389)  # s1
    assert math.isclose(g.A[0] - g.B[0], 0.259)  # s2
    assert g.D == (0.344, 0.229) and g.G == (0.344, 0.220)


def test_params_are_frozen(params):
    with pytest.raises(AttributeError):
        params.mass_kg = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("path", ["body.mass_kg", "geometry.pivot_K", "wheel.radius_m", "joint_limits.bogie_rad",
                                  "gravity_m_s2"])
def test_missing_field_is_named(path):
    tree = without_field(_tree(), path)
    with pytest.raises(ConfigError, match=f"missing config field '{path}'"):
        params_from_dict(tree)


@pytest.mark.parametrize(("path", "value", "match"), [
    ("body.mass_kg", -1.0, "body.mass_kg' must be > 0"),
    ("body.mass_kg", float("nan"), "body.mass_kg' must be finite"),
    ("body.mass_kg", "heavy", "body.mass_kg. must be a number"),
    ("motor.gear_efficiency", 1.5, "must be in \\(0, 1\\]"),
    ("ground.friction_coefficient", -0.1, "ground.friction_coefficient. must be > 0"),
    ("wheel.radius_m", 0.0, "wheel.radius_m' must be > 0"),
    ("geometry.pivot_K", [0.5], r"geometry.pivot_K' must be a list of two numbers"),
    ("geometry.pivot_K", [0.5, float("inf")], r"geometry.pivot_K\[1\]' must be finite"),
    ("joint_limits.rocker_rad", [0.1, 0.5], "joint_limits.rocker_rad' must be"),
    ("geometry.pivot_K", [0.2, 0.08], "pivot_K must lie between"),
    ("geometry.front_wheel_A", [0.648, 0.05], "must have the same y"),
    ("geometry.middle_wheel_B", [0.15, 0.0], "at least 2 r"),
])
def test_bad_value_is_named(path, value, match):
    tree = copy.deepcopy(_tree())
    section, leaf = path.split(".") if "." in path else ("", path)
    (tree[section] if section else tree)[leaf] = value
    with pytest.raises(ConfigError, match=match) as err:
        params_from_dict(tree)
    assert "\n" not in str(err.value)


def test_unknown_field_is_named():
    tree = _tree()
    tree["body"]["mass_lb"] = 38.0
    with pytest.raises(ConfigError, match=r"unknown config field 'body\.mass_lb'"):
        params_from_dict(tree)


def test_corrupt_and_missing_files(tmp_path: Path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("geometry: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_params(bad)
    with pytest.raises(ConfigError, match="cannot read rover config"):
        load_params(tmp_path / "nope.yaml")
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match="must be a mapping"):
        load_params(empty)


def test_motor_pole_pairs_and_can_section(params):
    assert params.motor.pole_pairs == 1  # brushed DC: the VESC counts one pole pair
    assert params.can.min_bus_voltage_v < params.can.supply_voltage_v
    assert 0.0 < params.can.max_duty <= 1.0
    tree = _tree()
    del tree["can"], tree["motor"]["pole_pairs"]
    defaults = params_from_dict(tree)  # both optional
    assert defaults.motor.pole_pairs == 1 and defaults.can.max_duty == 0.95


@pytest.mark.parametrize(("section", "leaf", "value", "match"), [
    ("motor", "pole_pairs", 0, "motor.pole_pairs' must be a whole number"),
    ("motor", "pole_pairs", 2.5, "motor.pole_pairs' must be a whole number"),
    ("can", "max_duty", 1.2, r"can.max_duty' must be in \(0, 1\]"),
    ("can", "min_bus_voltage_v", 30.0, "can.min_bus_voltage_v' .* must be below"),
    ("can", "supply_voltage_v", -1.0, "can.supply_voltage_v' must be > 0"),
    ("can", "bitrate", 500000, r"unknown config field 'can\.bitrate'"),
    ("can", "odrive_control", "current", r"can.odrive_control' = 'current' is unknown; allowed: velocity, torque"),
])
def test_bad_can_fields_are_named(section, leaf, value, match):
    tree = copy.deepcopy(_tree())
    tree[section][leaf] = value
    with pytest.raises(ConfigError, match=match):
        params_from_dict(tree)
