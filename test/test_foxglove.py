"""The Foxglove layouts (config/foxglove/rover.json, rover3d.json for the spatial rover): their panels exist,
and every topic and message path they show is one the plant or controller publishes, with fields its message
types have (checked against the typestore); the spatial one's indices are the six wheels' and the steering's."""

from __future__ import annotations

import json
import re
from typing import Any

import pytest

from rocker_bogie_sim.bag.types import PLANT_TOPICS, default_typestore
from rocker_bogie_sim.physics.spatial.simplant3d import JOINTS3D, STEERED_NAMES, WHEEL_NAMES3D

from .conftest import REPO

LAYOUT = REPO / "config" / "foxglove" / "rover.json"
LAYOUT3D = REPO / "config" / "foxglove" / "rover3d.json"


def _panels(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _panels(node["first"]) + _panels(node["second"])


def _field_type(store: Any, msgtype: str, path: str) -> None:
    """Walk ``path`` (``wheels[0].normal_force``) through the typestore's definition of ``msgtype``."""
    from rosbags.interfaces import Nodetype

    current = msgtype
    parts = path.split(".")
    for i, part in enumerate(parts):
        m = re.fullmatch(r"([a-z_]+)(\[\d+\])?", part)
        assert m, part
        fields = dict(store.fielddefs[current][1])
        assert m.group(1) in fields, f"{current} has no field {m.group(1)}"
        kind, rest = fields[m.group(1)]
        if m.group(2):
            assert kind in (Nodetype.ARRAY, Nodetype.SEQUENCE), f"{part}: not an array"
            kind, rest = rest[0]
        if i < len(parts) - 1:
            assert kind == Nodetype.NAME, f"{part} has no fields"
            current = rest
        else:
            assert kind == Nodetype.BASE and rest[0] in ("float64", "float32"), f"{path}: not a number"


@pytest.mark.parametrize("path", [LAYOUT, LAYOUT3D], ids=["planar", "spatial"])
def test_the_layout_shows_the_rover_from_the_plants_topics(path):
    layout = json.loads(path.read_text())
    config = layout["configById"]
    assert sorted(_panels(layout["layout"])) == sorted(config)
    three_d = config["3D!rover"]
    urdf = [layer for layer in three_d["layers"].values() if layer["layerId"] == "foxglove.Urdf"]
    assert [(u["sourceType"], u["topic"]) for u in urdf] == [("topic", "/robot_description")]
    assert three_d["followTf"] == "base_link"
    assert set(three_d["topics"]) == {"/terrain_markers", "/contact_markers"} <= set(PLANT_TOPICS)
    store = default_typestore()
    plotted = set()
    for panel_id, panel in config.items():
        if not panel_id.startswith("Plot!"):
            continue
        for p in panel["paths"]:
            topic, field = p["value"].split(".", 1)
            assert topic in PLANT_TOPICS, topic
            _field_type(store, PLANT_TOPICS[topic], field)
            plotted.add(topic)
    extra = {"/joint_states", "/steering_angles"} if path == LAYOUT3D else set()
    assert plotted == {"/odom", "/contact_forces", "/motor_states"} | extra  # speed, forces, motor currents (steering)
    assert config["DiagnosticSummary!plant"]["topicToRender"] == "/diagnostics"


def _indexed(config: dict[str, Any], prefix: str) -> list[tuple[int, str]]:
    """(index, label) of every plotted path that starts with ``prefix`` and an index."""
    out = []
    for panel_id, panel in config.items():
        if panel_id.startswith("Plot!"):
            for p in panel["paths"]:
                m = re.match(re.escape(prefix) + r"\[(\d+)\]", p["value"])
                if m:
                    out.append((int(m.group(1)), p["label"]))
    return out


def test_the_spatial_layout_plots_six_wheels_and_the_four_steering_angles_by_their_names():
    config = json.loads(LAYOUT3D.read_text())["configById"]
    for prefix in ("/contact_forces.wheels", "/motor_states.current"):
        items = _indexed(config, prefix)
        assert sorted(k for k, _ in items) == list(range(len(WHEEL_NAMES3D)))
        assert all(WHEEL_NAMES3D[k] in label for k, label in items), items
    commanded = _indexed(config, "/steering_angles.angles")
    assert sorted(k for k, _ in commanded) == list(range(len(STEERED_NAMES)))
    assert all(STEERED_NAMES[k] in label for k, label in commanded)
    measured = _indexed(config, "/joint_states.position")
    assert sorted(JOINTS3D[k] for k, _ in measured) == sorted(f"steer_{n}" for n in STEERED_NAMES)
    assert all(JOINTS3D[k] == f"steer_{label.split()[0]}" for k, label in measured)
    # the controller stamps steering_angles: plotted on its stamps, as joint_states are
    assert {p["timestampMethod"] for panel in config.values() for p in panel.get("paths", [])
            if p["value"].startswith("/steering_angles")} == {"headerStamp"}
