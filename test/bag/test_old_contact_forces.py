"""A bag written before WheelContact had the spatial model's fields (lateral force, contact point)
still reads: each bag carries its own definition, and the fields were added at the end."""

from __future__ import annotations

import shutil

from rocker_bogie_sim.bag.convert import Converter
from rocker_bogie_sim.bag.reader import read_bag
from rocker_bogie_sim.bag.types import make_typestore, source_msg_dir
from rocker_bogie_sim.bag.writer import BagWriter

from ..independent import read_bag_dir

CF = "rocker_bogie_msgs/msg/ContactForces"
NEW_FIELDS = ("lateral_force", "contact_point")


def test_contact_forces_without_the_spatial_fields_read(tmp_path):
    msgs = tmp_path / "msg"
    shutil.copytree(source_msg_dir(), msgs)
    path = msgs / "WheelContact.msg"
    text = path.read_text()
    old = text[:text.index("# Added at the end for the spatial model")]
    assert all(f in text and f not in old for f in NEW_FIELDS)
    path.write_text(old)
    store = make_typestore(msgs)
    conv = Converter(store)
    bag = BagWriter(tmp_path / "bag", store=store)
    bag.add_topic("/contact_forces", CF)
    wheels = [{"wheel": name, "normal_force": 10.0 * (k + 1), "tangential_force": 1.5, "in_contact": True}
              for k, name in enumerate(("front", "middle", "rear"))]
    bag.write("/contact_forces", 1, conv(CF, {"estimated": False, "wheels": wheels}))
    bag.close()
    read, types, report = read_bag(tmp_path / "bag")  # this project's reader, with today's .msg installed
    assert report.complete and types == {"/contact_forces": CF}
    (_, msg), = read["/contact_forces"]
    assert [(w.wheel, w.normal_force) for w in msg.wheels] == [("front", 10.0), ("middle", 20.0), ("rear", 30.0)]
    assert not any(hasattr(msg.wheels[0], f) for f in NEW_FIELDS)
    (_, other), = read_bag_dir(tmp_path / "bag")["/contact_forces"]  # the mcap reader
    assert [w["normal_force"] for w in other["wheels"]] == [10.0, 20.0, 30.0]
    assert not set(NEW_FIELDS) & set(other["wheels"][0])


def test_todays_contact_forces_carry_the_spatial_fields(tmp_path):
    store = make_typestore(source_msg_dir())
    conv = Converter(store)
    bag = BagWriter(tmp_path / "bag", store=store)
    bag.add_topic("/contact_forces", CF)
    wheels = [{"wheel": "front_left", "normal_force": 40.0, "lateral_force": -2.5, "contact_point": [1.0, 0.25, 0.0]}]
    bag.write("/contact_forces", 1, conv(CF, {"wheels": wheels}))
    bag.close()
    (_, other), = read_bag_dir(tmp_path / "bag")["/contact_forces"]
    w = other["wheels"][0]
    assert (w["wheel"], w["lateral_force"], list(w["contact_point"])) == ("front_left", -2.5, [1.0, 0.25, 0.0])
