"""Spatial rover parameters: the documented choices, the planar side, one clear error per bad field."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest

from rocker_bogie_sim.errors import ConfigError
from rocker_bogie_sim.physics.loader import load_yaml
from rocker_bogie_sim.physics.params import config_file, load_params
from rocker_bogie_sim.physics.spatial.params3d import load_params3d, params3d_from_dict

from ..test_params import without_field

CONFIG = config_file("rover3d.yaml")


def _tree() -> dict:
    return load_yaml(CONFIG, "rover3d config", ConfigError)


def test_each_side_is_the_planar_rover():
    p = load_params3d()
    planar = load_params()
    assert p.planar == planar  # geometry, wheel, limits, motor, ground: config/rover.yaml's
    side = p.side_params()
    assert side.mass_kg == p.body.mass_kg / 2
    assert side.pitch_inertia_kg_m2 == p.body.pitch_inertia_kg_m2 / 2 + p.links.rocker_inertia_kg_m2
    assert side.geometry == planar.geometry and side.motor == planar.motor


def test_box_inertias_are_the_documented_box():
    # A 0.6 x 0.4 x 0.25 m box of the body mass: m (a^2 + b^2) / 12 about each axis.
    p = load_params3d()
    m = p.body.mass_kg
    a, w, h = 0.6, 0.4, 0.25
    assert math.isclose(p.body.roll_inertia_kg_m2, m * (w * w + h * h) / 12, rel_tol=1e-3)
    assert math.isclose(p.body.pitch_inertia_kg_m2, m * (a * a + h * h) / 12, rel_tol=1e-3)
    assert math.isclose(p.body.yaw_inertia_kg_m2, m * (a * a + w * w) / 12, rel_tol=1e-3)
    assert p.half_track_m == p.track_width_m / 2


@pytest.mark.parametrize("path", ["track_width_m", "planar", "body.mass_kg", "body.yaw_inertia_kg_m2",
                                  "links.rocker_inertia_kg_m2", "steering.rate_limit_rad_s",
                                  "steering.torque_limit_nm"])
def test_missing_field_is_named(path):
    tree = without_field(_tree(), path)
    with pytest.raises(ConfigError, match=f"missing config field '{path}'"):
        params3d_from_dict(tree, CONFIG.parent)


@pytest.mark.parametrize(("path", "value", "match"), [
    ("track_width_m", -0.5, "'track_width_m' must be > 0"),
    ("track_width_m", 0.1, "'track_width_m' .* at least the wheel diameter"),
    ("track_width_m", True, "'track_width_m' must be a number"),
    ("body.mass_kg", float("nan"), "'body.mass_kg' must be finite"),
    ("body.roll_inertia_kg_m2", "big", "'body.roll_inertia_kg_m2' must be a number"),
    ("steering.angle_limit_rad", 2.0, r"'steering.angle_limit_rad' must be in \(0, 1.5708\]"),
    ("steering.rate_limit_rad_s", 0, "'steering.rate_limit_rad_s' must be > 0"),
    ("steering.torque_limit_nm", float("inf"), "'steering.torque_limit_nm' must be finite"),
])
def test_bad_value_is_named(path, value, match):
    tree = copy.deepcopy(_tree())
    node = tree
    *parents, leaf = path.split(".")
    for part in parents:
        node = node[part]
    node[leaf] = value
    with pytest.raises(ConfigError, match=match) as info:
        params3d_from_dict(tree, CONFIG.parent)
    assert "\n" not in str(info.value)


def test_unknown_fields_are_named():
    tree = _tree()
    tree["steering"]["rate_limit_deg_s"] = 100
    with pytest.raises(ConfigError, match=r"unknown config field 'steering\.rate_limit_deg_s'"):
        params3d_from_dict(tree, CONFIG.parent)
    tree = _tree()
    tree["wheelbase_m"] = 1.0
    with pytest.raises(ConfigError, match="unknown config field 'wheelbase_m' in the top level"):
        params3d_from_dict(tree, CONFIG.parent)


def test_bad_planar_reference_is_named(tmp_path: Path):
    tree = _tree()
    tree["planar"] = "no_such_rover.yaml"
    with pytest.raises(ConfigError, match=r"config field 'planar' \(no_such_rover\.yaml\): cannot read"):
        params3d_from_dict(tree, tmp_path)
    tree["planar"] = 3
    with pytest.raises(ConfigError, match="config field 'planar' must be the path"):
        params3d_from_dict(tree, tmp_path)
    # A planar config with a bad field: the planar loader's message, prefixed with the reference.
    bad = tmp_path / "rover.yaml"
    bad.write_text(Path(config_file("rover.yaml")).read_text().replace("mass_kg: 17.5", "mass_kg: -1"))
    tree["planar"] = "rover.yaml"
    with pytest.raises(ConfigError, match=r"'planar' \(rover\.yaml\): config field 'body\.mass_kg' must be > 0"):
        params3d_from_dict(tree, tmp_path)


def test_file_relative_planar_reference(tmp_path: Path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "side.yaml").write_text(Path(config_file("rover.yaml")).read_text())
    text = CONFIG.read_text().replace("planar: rover.yaml", "planar: sub/side.yaml")
    (tmp_path / "r3.yaml").write_text(text)
    assert load_params3d(tmp_path / "r3.yaml").planar == load_params()
