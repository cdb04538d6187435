"""A bag written before a message gained fields at its end still reads: each bag carries its own definition.

Each case truncates today's .msg at the comment that opens the added fields, writes a bag with that old
definition, and reads it back with this project's reader (today's .msg installed) and with the mcap reader."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from rocker_bogie_sim.bag.convert import Converter
from rocker_bogie_sim.bag.reader import read_bag
from rocker_bogie_sim.bag.types import make_typestore, source_msg_dir
from rocker_bogie_sim.bag.writer import BagWriter

from ..independent import read_bag_dir

CF = "rocker_bogie_msgs/msg/ContactForces"
PS = "rocker_bogie_msgs/msg/PlantStatus"


def _bag_with_old_definition(tmp_path: Path, msg_file: str, marker: str, new_fields: tuple[str, ...],
                             topic: str, msgtype: str, value: dict[str, Any]) -> Path:
    msgs = tmp_path / "msg"
    shutil.copytree(source_msg_dir(), msgs)
    path = msgs / msg_file
    text = path.read_text()
    old = text[:text.index(marker)]
    assert all(f in text and f not in old for f in new_fields)
    path.write_text(old)
    store = make_typestore(msgs)
    bag = BagWriter(tmp_path / "bag", store=store)
    bag.add_topic(topic, msgtype)
    bag.write(topic, 1, Converter(store)(msgtype, value))
    bag.close()
    return tmp_path / "bag"


def _read_both(bag: Path, topic: str, msgtype: str) -> tuple[Any, dict[str, Any]]:
    read, types, report = read_bag(bag)
    assert report.complete and types == {topic: msgtype}
    (_, ours), = read[topic]
    (_, other), = read_bag_dir(bag)[topic]
    return ours, other


def test_contact_forces_without_the_spatial_fields_read(tmp_path):
    new = ("lateral_force", "contact_point")
    wheels = [{"wheel": name, "normal_force": 10.0 * (k + 1), "tangential_force": 1.5, "in_contact": True}
              for k, name in enumerate(("front", "middle", "rear"))]
    bag = _bag_with_old_definition(tmp_path, "WheelContact.msg", "# Added at the end for the spatial model", new,
                                   "/contact_forces", CF, {"estimated": False, "wheels": wheels})
    msg, other = _read_both(bag, "/contact_forces", CF)
    assert [(w.wheel, w.normal_force) for w in msg.wheels] == [("front", 10.0), ("middle", 20.0), ("rear", 30.0)]
    assert not any(hasattr(msg.wheels[0], f) for f in new)
    assert [w["normal_force"] for w in other["wheels"]] == [10.0, 20.0, 30.0]
    assert not set(new) & set(other["wheels"][0])


def test_a_plant_status_without_the_command_delay_reads(tmp_path):
    new = ("command_delay_p50_ms", "command_delay_p99_ms")
    bag = _bag_with_old_definition(tmp_path, "PlantStatus.msg", "# Command delay", new,
                                   "/plant_status", PS, {"backend": "sim", "sim_time": 1.5, "ticks": 100})
    msg, other = _read_both(bag, "/plant_status", PS)
    assert (msg.backend, msg.sim_time, msg.ticks) == ("sim", 1.5, 100)
    assert not any(hasattr(msg, f) for f in new)
    assert other["sim_time"] == 1.5 and not set(new) & set(other)


def test_todays_contact_forces_carry_the_spatial_fields(tmp_path):
    store = make_typestore(source_msg_dir())
    bag = BagWriter(tmp_path / "bag", store=store)
    bag.add_topic("/contact_forces", CF)
    wheels = [{"wheel": "front_left", "normal_force": 40.0, "lateral_force": -2.5, "contact_point": [1.0, 0.25, 0.0]}]
    bag.write("/contact_forces", 1, Converter(store)(CF, {"wheels": wheels}))
    bag.close()
    (_, other), = read_bag_dir(tmp_path / "bag")["/contact_forces"]
    w = other["wheels"][0]
    assert (w["wheel"], w["lateral_force"], list(w["contact_point"])) == ("front_left", -2.5, [1.0, 0.25, 0.0])
