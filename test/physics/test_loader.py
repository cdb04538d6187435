"""The input-file reader: every malformed file is one short project error, never another exception.

The examples run in process here; test/test_input_files.py runs them through the real commands.
"""

from __future__ import annotations

import copy
import math
import os
import re
import tempfile
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rocker_bogie_sim.errors import ConfigError, RockerBogieError, TerrainError
from rocker_bogie_sim.physics.loader import MAX_CONFIG_BYTES, MAX_DEPTH, load_yaml, parse_yaml
from rocker_bogie_sim.physics.params import RANGES, default_config_path, load_params, params_from_dict
from rocker_bogie_sim.physics.scenario import load_scenario
from rocker_bogie_sim.physics.terrain import EXTENT_M, parse_terrain, profile

ROVER = default_config_path().read_text()


def _parse(text: str) -> Any:
    return parse_yaml(text, "rover config", "t.yaml", ConfigError)


def _error(text: str) -> str:
    with pytest.raises(ConfigError) as err:
        _parse(text)
    message = str(err.value)
    assert "\n" not in message and len(message) < 200, message
    return message


def test_core_schema_numbers_booleans_and_text():
    doc = _parse("a: 1e-12\nb: -1E+3\nc: 0x1F\nd: 0o17\ne: .inf\nf: 1:30\ng: yes\nh: on\ni: true\nj: ~\nk: 2.0e5\n"
                 "l: '12'\nm: 1_000\n")
    assert doc["a"] == 1e-12 and doc["b"] == -1000.0 and doc["c"] == 31 and doc["d"] == 15
    assert doc["e"] == math.inf and doc["k"] == 2.0e5
    assert doc["f"] == "1:30"  # YAML 1.1 would read 90
    assert doc["g"] == "yes" and doc["h"] == "on" and doc["i"] is True and doc["j"] is None
    assert doc["l"] == "12" and doc["m"] == "1_000"


@pytest.mark.parametrize(("text", "match"), [
    ("a: 1\na: 2\n", "line 2: duplicate key 'a' \\(first at line 1\\)"),
    ("1: 2\n", "line 1: mapping key 1 is not text \\(int\\)"),
    ("? [1, 2]\n: 3\n", "mapping key \\[1, 2\\] is not text"),
    ("a: &x 1\nb: *x\n", "line 1: YAML anchors and aliases"),
    ("a: *x\n", "anchors and aliases"),
    ("a: " + "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1) + "\n", f"nested deeper than {MAX_DEPTH} levels"),
    ("a: !!float 1:30\n", "'1:30' is not a YAML 1.2 number"),
    ("a: !!int 1:30\n", "'1:30' is not a YAML 1.2 integer"),
    ("a: !!bool yes\n", "'yes' is not a YAML 1.2 boolean"),
    ("a: !!binary aGVsbG8=\n", "YAML tag 'tag:yaml.org,2002:binary' is not allowed"),
    ("a: !!python/object:os.system x\n", "is not allowed"),
    ("a: 2001-12-14\nb: !!timestamp 2001-12-14\n", "timestamp' is not allowed"),
    ("a: " + "9" * 5000 + "\n", "an integer of 5000 digits is out of range"),
    ("a: [1, 2\n", "is not valid YAML at line 2"),
    ("a: 1\n---\nb: 2\n", "is not valid YAML"),
    ("a: \x01\n", "is not valid YAML"),
])
def test_yaml_refusals_are_one_short_line(text, match):
    message = _error(text)
    assert re.search(match, message), message


def test_alias_bomb_is_refused_at_its_first_anchor():
    levels = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    levels += [f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 9)}]" for i in range(9)]
    message = _error("\n".join(levels) + "\n")
    assert message == "rover config 't.yaml' line 1: YAML anchors and aliases (&name, *name) are not allowed"


def test_merge_keys_are_plain_text_keys():
    assert _parse("<<: {a: 1}\n") == {"<<": {"a": 1}}


@pytest.mark.parametrize(("data", "match"), [
    ("café: 1\n".encode("latin-1"), "is not UTF-8 text \\(byte 0xe9 at offset 3\\)"),
    ("a: 1\n".encode("utf-16"), "holds NUL bytes: it is binary or UTF-16"),
    (b"\xff\xfe\x00\x01binary", "holds NUL bytes"),
    (b"a: 1\n" + b" " * MAX_CONFIG_BYTES, f"over the limit of {MAX_CONFIG_BYTES} bytes"),
])
def test_files_that_are_not_utf8_yaml_text(tmp_path: Path, data: bytes, match: str):
    path = tmp_path / "c.yaml"
    path.write_bytes(data)
    with pytest.raises(ConfigError, match=match):
        load_yaml(path, "rover config", ConfigError)


def test_utf8_byte_order_mark_is_allowed(tmp_path: Path):
    path = tmp_path / "c.yaml"
    path.write_bytes(b"\xef\xbb\xbf" + ROVER.encode())
    assert load_params(path).mass_kg == 17.5


def test_a_fifo_or_a_folder_is_refused_without_blocking(tmp_path: Path):
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    with pytest.raises(ConfigError, match=r"'.*fifo\.yaml' is not a regular file"):
        load_params(fifo)
    with pytest.raises(TerrainError, match="is not a regular file"):
        profile(tmp_path)


def test_tiny_in_range_values_are_accepted(tmp_path: Path):
    path = tmp_path / "rover.yaml"
    path.write_text(ROVER.replace("rocker_rad: [-0.7, 0.7]", "rocker_rad: [-1e-12, 1e-12]")
                    .replace("stiffness_n_per_m: 2.0e5", "stiffness_n_per_m: 2e5"))
    params = load_params(path)
    assert params.limits.rocker_rad == (-1e-12, 1e-12) and params.ground.stiffness_n_per_m == 2e5


def test_every_rover_field_has_a_type_and_a_range():
    tree = load_yaml(default_config_path(), "rover config", ConfigError)
    leaves = [f"{section}.{key}" if isinstance(value, dict) else section
              for section, value in tree.items() for key in (value if isinstance(value, dict) else [None])]
    numeric = [leaf for leaf in leaves if leaf not in ("motor.part", "can.odrive_control")]
    assert sorted(numeric) == sorted(RANGES)


@pytest.mark.parametrize(("old", "new", "match"), [
    ("mass_kg: 17.5", "mass_kg: " + "9" * 400, r"'body.mass_kg' must be in \(0, 100000\], got 999999999999\.\.\. "
                                                r"\(400 digits\)"),
    ("mass_kg: 17.5", "mass_kg: 1e400", "'body.mass_kg' must be finite"),
    ("mass_kg: 17.5", "mass_kg: 1:30", "'body.mass_kg' must be a number, got '1:30'"),
    ("mass_kg: 17.5", "mass_kg: off", "'body.mass_kg' must be a number, got 'off'"),
    ("mass_kg: 17.5", "mass_kg: true", "'body.mass_kg' must be a number, got True"),
    ("mass_kg: 17.5", "mass_kg: [" + "1, " * 1000 + "1]", r"got \[1, 1, .*\.\.\. \(\d+ characters\)"),
    ("gravity_m_s2: 9.81", "gravity_m_s2: 1000", r"'gravity_m_s2' must be in \(0, 100\]"),
    ("pivot_K: [0.5185, 0.08]", "pivot_K: [0.5185, " + "1" * 30 + "]", r"'geometry.pivot_K\[1\]' must be in"),
    ("bogie_rad: [-0.9, 0.9]", "bogie_rad: [-4, 0.9]", r"'joint_limits.bogie_rad\[0\]' must be in \[-3.14159"),
])
def test_field_types_and_ranges_are_named(tmp_path: Path, old: str, new: str, match: str):
    path = tmp_path / "rover.yaml"
    path.write_text(ROVER.replace(old, new))
    with pytest.raises(ConfigError, match=match) as err:
        load_params(path)
    assert "\n" not in str(err.value) and len(str(err.value)) < 200


def test_params_from_dict_with_integer_keys_is_a_config_error():
    tree = load_yaml(default_config_path(), "rover config", ConfigError)
    tree["body"][1] = 2
    with pytest.raises(ConfigError, match="config field name 1 in 'body' must be text"):
        params_from_dict(tree)


@pytest.mark.parametrize(("text", "match"), [
    ("x,y\n-1e200,0\n0,0\n1e200,0\n", f"line 2: x, y = -1e\\+200, 0 is outside the terrain's extent "
                                      f"\\|x\\|, \\|y\\| <= {EXTENT_M:g} m"),
    ("0,0\n1,20000\n", "line 2: x, y = 1, 20000 is outside"),
    ("0,0\n" + "1" * 200_000 + ",0\n", "line 2: field larger than field limit"),
    ("0,0\n" * 10_001, "has 10001 lines, more than 10000"),
])
def test_profile_refusals(tmp_path: Path, text: str, match: str):
    path = tmp_path / "p.csv"
    path.write_text(text)
    with pytest.raises(TerrainError, match=match) as err:
        profile(path)
    assert "\n" not in str(err.value) and len(str(err.value)) < 300


def test_scenario_files_use_the_same_reader(tmp_path: Path):
    path = tmp_path / "s.yaml"
    path.write_text("terrain: flat\nduration_s: 5\nduration_s: 6\nvoltage_v: 9\nx_rear_m: 0\n")
    with pytest.raises(ConfigError, match="line 3: duplicate key 'duration_s'"):
        load_scenario(str(path))
    path.write_text("terrain: flat\nduration_s: 1:30\nvoltage_v: 9\nx_rear_m: 0\n")
    with pytest.raises(ConfigError, match="field 'duration_s' must be a finite number, got '1:30'"):
        load_scenario(str(path))
    path.write_text("terrain: flat\nduration_s: 6\nvoltage_v: " + "9" * 400 + "\nx_rear_m: 0\n")
    with pytest.raises(ConfigError, match=r"field 'voltage_v' = 999999999999\.\.\. \(400 digits\) is out of range"):
        load_scenario(str(path))


# ------------------------------------------------------------------- fuzzing
_SCALARS = (st.none() | st.booleans() | st.integers() | st.integers(min_value=-10 ** 500, max_value=10 ** 500)
            | st.floats(allow_nan=True) | st.text(max_size=20))
_VALUES = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=4)
                       | st.dictionaries(st.text(max_size=8) | st.integers() | st.booleans(), inner, max_size=4),
                       max_leaves=12)
_TREE = load_yaml(default_config_path(), "rover config", ConfigError)
_PATHS = [(section, None) for section in _TREE] + [(section, key) for section, value in _TREE.items()
                                                   if isinstance(value, dict) for key in value]
_FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@_FUZZ
@given(st.lists(st.tuples(st.sampled_from(_PATHS), _VALUES), min_size=1, max_size=3))
def test_fuzz_params_from_dict_raises_only_config_error(edits: list[tuple[tuple[str, str | None], Any]]):
    tree = copy.deepcopy(_TREE)
    for (section, key), value in edits:
        if key is None or not isinstance(tree.get(section), dict):
            tree[section] = value
        else:
            tree[section][key] = value
    try:
        params_from_dict(tree)
    except ConfigError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 400, str(exc)


_YAML_TOKENS = st.sampled_from(["a", "mass_kg", "1", "1:30", "-1e-12", "yes", "~", ".inf", "0x1F", "!!int", "!!str",
                                "!!python/name:os.system", "&a", "*a", "<<", ":", ": ", "- ", "[", "]", "{", "}", ",",
                                "?", "'", '"', "#", "|", ">", "\n", "\n  ", "\t", " ", "---", "...", "%YAML 1.1",
                                "\x00", "\x85", "\ufeff", "é", "9" * 30])


@_FUZZ
@given(st.one_of(st.lists(_YAML_TOKENS, max_size=40).map("".join),
                 _VALUES.map(lambda v: yaml.safe_dump({"body": {"mass_kg": v}, "gravity_m_s2": v})),
                 st.sampled_from(_PATHS).flatmap(
                     lambda path: _VALUES.map(lambda v: ROVER.replace(f"{path[1] or path[0]}:",
                                                                      f"{path[1] or path[0]}: {yaml.safe_dump(v)}"
                                                                      .rstrip("\n") + " #", 1)))))
def test_fuzz_random_yaml_documents_raise_only_project_errors(text: str):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "doc.yaml"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        for load in (load_params, lambda p: load_scenario(str(p))):
            try:
                load(path)
            except RockerBogieError as exc:
                assert "\n" not in str(exc) and len(str(exc)) < 800, str(exc)


_SPEC_KEYS = st.sampled_from(["angle", "start", "height", "depth", "width", "x", "", " angle "])
_SPEC_VALUES = (st.floats().map(repr) | st.integers(min_value=-10 ** 400, max_value=10 ** 400).map(str)
                | st.sampled_from(["", "nan", "-inf", "1e-300", "1_0", " 5 ", "0x10", "1:30", "yes"])
                | st.text(max_size=6))


@_FUZZ
@given(st.one_of(
    st.text(max_size=40),
    st.tuples(st.sampled_from(["flat", "slope", "step", "ditch", "profile", " slope ", "bump", ""]),
              st.lists(st.tuples(_SPEC_KEYS, st.sampled_from(["=", "==", ""]), _SPEC_VALUES), max_size=4))
    .map(lambda t: t[0] + ":" + ",".join(k + eq + v for k, eq, v in t[1]))))
def test_fuzz_terrain_spec_grammar_raises_only_terrain_error(spec: str):
    try:
        terrain = parse_terrain(spec)
    except TerrainError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 600, str(exc)
        return
    assert math.isfinite(terrain.height(0.0))
    assert float(abs(terrain.vertices).max()) <= EXTENT_M
