"""The parameter schema is the one home of names, defaults and ranges: config/plant.yaml, the README,
the CAN backends and the CAN emulator's command line are held to it."""

from __future__ import annotations

import math
import re
from typing import Any

import pytest
import yaml

from rocker_bogie_sim import params_schema as schema
from rocker_bogie_sim.hal import backend_class
from rocker_bogie_sim.hal.can_backend import DEFAULTS, OPTION_KEYS
from rocker_bogie_sim.hal.can_cli import OneLineParser, add_arguments
from rocker_bogie_sim.hal.errors import BackendConfigError

from .conftest import REPO
from .test_layering import loaded_modules

ROS_OWN = {"use_sim_time"}  # parameters every ROS node has, not in the schema


def _flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def test_plant_yaml_has_every_parameter_with_its_default():
    tree = yaml.safe_load((REPO / "config" / "plant.yaml").read_text())
    values = _flatten(tree["plant"]["ros__parameters"])
    unknown = sorted(set(values) - set(schema.PLANT))
    assert not unknown, f"config/plant.yaml has parameters the schema does not: {unknown}"
    for name, value in values.items():
        default = schema.PLANT[name].default
        assert value == default and type(value) is type(default), (name, value, default)
    # command_queue_depth is left at its default; every other parameter is shown with its value
    assert set(schema.PLANT) - set(values) <= {"command_queue_depth"}


def _paragraphs(prefix: str) -> list[str]:
    """The paragraphs of README.md and docs/*.md that start with ``prefix``."""
    out = []
    for path in [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]:
        out += [p for p in re.split(r"\n\s*\n", path.read_text()) if p.lstrip().startswith(prefix)]
    return out


def _documented(text: str) -> dict[str, Any]:
    """``name`` (default ...) pairs of a parameter paragraph; the default as YAML reads it."""
    text = " ".join(text.split())
    out = {}
    for m in re.finditer(r"`([a-z0-9_.]+)`(?: \((`[^`]*`|[^ ,;:)]+))?", text):
        name, shown = m.group(1), m.group(2)
        out[name] = None if shown is None else yaml.safe_load(shown.strip("`"))
    return out


@pytest.mark.parametrize(("table", "prefixes"), [
    (schema.PLANT, ("Parameters (`config/plant.yaml`", "Hardware backends take")),
    (schema.CONTROLLER, ("Controller parameters:",)),
], ids=["plant", "controller"])
def test_the_readme_lists_every_parameter_with_its_default(table: dict[str, schema.Option],
                                                          prefixes: tuple[str, ...]):
    documented: dict[str, Any] = {}
    for prefix in prefixes:
        found = _paragraphs(prefix)
        assert found, f"no paragraph starting {prefix!r} in README.md or docs/"
        for paragraph in found:
            documented.update(_documented(paragraph))
    documented = {k: v for k, v in documented.items() if k not in ROS_OWN}
    assert sorted(documented) == sorted(table)
    for name, shown in documented.items():
        assert shown == table[name].default, f"{name}: the README says {shown!r}, the schema {table[name].default!r}"


def test_the_can_backends_take_their_options_from_the_schema():
    assert OPTION_KEYS == tuple(schema.CAN)
    assert DEFAULTS == {k: o.default for k, o in schema.CAN.items() if k != "ids"}
    assert [k.removeprefix("can.") for k in schema.PLANT if k.startswith("can.")] == list(schema.CAN)


# The three options the node and the backends disagreed on, at and beyond each limit.
LIMITS = [
    ("bitrate", 10_000, True), ("bitrate", 1_000_000, True), ("bitrate", 9_999, False), ("bitrate", 1000, False),
    ("bitrate", 2_000_000, False), ("bitrate", 8_000_000, False),
    ("send_rate_hz", 1.0, True), ("send_rate_hz", 1000.0, True), ("send_rate_hz", 0.5, False),
    ("send_rate_hz", 5000.0, False), ("send_rate_hz", 0.0, False),
    ("feedback_timeout_s", 0.01, True), ("feedback_timeout_s", 10.0, True), ("feedback_timeout_s", 0.005, False),
    ("feedback_timeout_s", 30.0, False), ("feedback_timeout_s", math.inf, False),
    ("angle_sensor_id", 0x7FF, True), ("angle_sensor_id", 0x800, False), ("angle_sensor_id", -2, False),
]


@pytest.mark.parametrize(("key", "value", "accepted"), LIMITS, ids=lambda v: repr(v))
@pytest.mark.parametrize("protocol", ["vesc", "odrive"])
def test_the_backends_refuse_what_the_schema_refuses(params, protocol: str, key: str, value: Any, accepted: bool):
    options = {"interface": "virtual", "channel": "schema_test", "ids": [1, 2, 3], key: value}
    assert schema.CAN[key].in_range(value) is accepted
    if accepted:
        backend = backend_class(protocol).from_options(params, options)
        assert getattr(backend.options, key) == value
        backend.close()
    else:
        lo_hi = schema.range_text(schema.CAN[key])
        with pytest.raises(BackendConfigError, match=rf"^option '{key}' must be .* in {re.escape(lo_hi)}, got "):
            backend_class(protocol).from_options(params, options)


def _emulator_args(argv: list[str]) -> Any:
    p = OneLineParser(prog="can-emulator")
    add_arguments(p)
    return p.parse_args(["--protocol", "vesc", *argv])


def test_the_emulator_takes_its_can_arguments_from_the_schema(capsys):
    args = _emulator_args([])
    assert (args.bitrate, args.angle_sensor_id, args.ids) == \
        tuple(schema.CAN[k].default for k in ("bitrate", "angle_sensor_id", "ids"))
    assert _emulator_args(["--bitrate", "1000000", "--angle-sensor-id", "0x7ff"]).bitrate == 1_000_000
    for flag, value in (("--bitrate", "2000000"), ("--bitrate", "9999"), ("--angle-sensor-id", "0x800")):
        with pytest.raises(SystemExit) as exc:
            _emulator_args([flag, value])
        assert exc.value.code == 2
        assert f"argument {flag}: '{value}' is out of range" in capsys.readouterr().err


def test_the_schema_module_loads_nothing_else():
    loaded = loaded_modules("rocker_bogie_sim.params_schema")
    assert [m for m in loaded if m.startswith("rocker_bogie_sim")] == \
        ["rocker_bogie_sim", "rocker_bogie_sim.params_schema"]
    assert not [m for m in loaded if m.split(".")[0] in ("rclpy", "can", "numpy")]
