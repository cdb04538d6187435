"""The Foxglove layout (config/foxglove/rover.json): its panels exist, and every topic and message path it
shows is one the plant publishes, with fields its message types have (checked against the typestore)."""

from __future__ import annotations

import json
import re
from typing import Any

from rocker_bogie_sim.bag.types import PLANT_TOPICS, default_typestore

from .conftest import REPO

LAYOUT = REPO / "config" / "foxglove" / "rover.json"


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


def test_the_layout_shows_the_rover_from_the_plants_topics():
    layout = json.loads(LAYOUT.read_text())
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
    assert plotted == {"/odom", "/contact_forces", "/motor_states"}  # speed, forces, motor currents
    assert config["DiagnosticSummary!plant"]["topicToRender"] == "/diagnostics"
