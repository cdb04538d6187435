"""A bag written before PlantStatus had its command-delay fields still reads: each bag carries its own
definition, and the fields were added at the end."""

from __future__ import annotations

import shutil

from rocker_bogie_sim.bag.convert import Converter
from rocker_bogie_sim.bag.reader import read_bag
from rocker_bogie_sim.bag.types import make_typestore, source_msg_dir
from rocker_bogie_sim.bag.writer import BagWriter

from ..independent import read_bag_dir

PS = "rocker_bogie_msgs/msg/PlantStatus"
NEW_FIELDS = ("command_delay_p50_ms", "command_delay_p99_ms")


def test_a_plant_status_without_the_command_delay_reads(tmp_path):
    msgs = tmp_path / "msg"
    shutil.copytree(source_msg_dir(), msgs)
    path = msgs / "PlantStatus.msg"
    text = path.read_text()
    old = text[:text.index("# Command delay")]
    assert all(f in text and f not in old for f in NEW_FIELDS)
    path.write_text(old)
    store = make_typestore(msgs)
    conv = Converter(store)
    bag = BagWriter(tmp_path / "bag", store=store)
    bag.add_topic("/plant_status", PS)
    bag.write("/plant_status", 1, conv(PS, {"backend": "sim", "sim_time": 1.5, "ticks": 100}))
    bag.close()
    read, types, report = read_bag(tmp_path / "bag")  # this project's reader, with today's .msg installed
    assert report.complete and types == {"/plant_status": PS}
    (_, msg), = read["/plant_status"]
    assert (msg.backend, msg.sim_time, msg.ticks) == ("sim", 1.5, 100)
    assert not any(hasattr(msg, f) for f in NEW_FIELDS)
    (_, other), = read_bag_dir(tmp_path / "bag")["/plant_status"]
    assert other["sim_time"] == 1.5 and not set(NEW_FIELDS) & set(other)
