"""rocker_bogie_sim.bag without ROS: types from the .msg texts, writer (split, flush), tolerant reader."""

from __future__ import annotations

import array
import shutil
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from rocker_bogie_sim.bag.convert import Converter, to_plain
from rocker_bogie_sim.bag.reader import BagReadError, read_bag
from rocker_bogie_sim.bag.repair import reindex
from rocker_bogie_sim.bag.types import make_typestore, source_msg_dir
from rocker_bogie_sim.bag.writer import BagWriter

from ..independent import read_bag_dir, read_mcap

JS = "sensor_msgs/msg/JointState"
CF = "rocker_bogie_msgs/msg/ContactForces"


@pytest.fixture(scope="module")
def store():
    return make_typestore(source_msg_dir())


def joint_state(conv: Converter, k: int):
    return conv(JS, {"header": {"stamp": {"sec": k // 1000, "nanosec": (k % 1000) * 1_000_000}},
                     "name": ["rocker", "bogie"], "position": [0.001 * k, -0.5], "velocity": [1.0, 2.0]})


def write_bag(path: Path, store, n: int = 500, flush_every: int | None = None, **kw) -> BagWriter:
    """``n`` joint states and one contact-forces message every 10, flushed every ``flush_every``
    joint states (several chunks, as a recorder flushing every second writes them); left open."""
    conv = Converter(store)
    bag = BagWriter(path, store=store, **kw)
    bag.add_topic("/joint_states", JS)
    bag.add_topic("/contact_forces", CF)
    for k in range(n):
        bag.write("/joint_states", k * 1_000_000, joint_state(conv, k))
        if k % 10 == 0:
            bag.write("/contact_forces", k * 1_000_000, conv(CF, {"wheels": [
                {"wheel": w, "normal_force": 50.0 + k, "slip": 0.01, "in_contact": True}
                for w in ("front", "middle", "rear")]}))
        if flush_every and k % flush_every == flush_every - 1:
            bag.flush()
    return bag


def test_an_rclpy_like_message_converts_field_by_field(store):
    conv = Converter(store)
    stamp = SimpleNamespace(sec=3, nanosec=7)
    msg = SimpleNamespace(header=SimpleNamespace(stamp=stamp, frame_id="odom"), name=["a"],
                          position=array.array("d", [1.5]), velocity=array.array("d"), effort=array.array("d", [2.0]))
    out = to_plain(conv(JS, msg))
    assert out == {"header": {"stamp": {"sec": 3, "nanosec": 7}, "frame_id": "odom"}, "name": ["a"],
                   "position": [1.5], "velocity": [], "effort": [2.0]}
    diag = conv("diagnostic_msgs/msg/DiagnosticStatus", SimpleNamespace(level=b"\x01", name="plant", values=[]))
    assert diag.level == 1 and diag.message == ""


def test_a_field_added_to_a_msg_file_is_in_the_bag(tmp_path, store):
    msgs = tmp_path / "msg"
    shutil.copytree(source_msg_dir(), msgs)
    cf = msgs / "ContactForces.msg"
    assert "calibrated" not in cf.read_text()
    cf.write_text(cf.read_text() + "# True when the force sensors were calibrated.\nbool calibrated\n")
    changed = make_typestore(msgs)
    conv = Converter(changed)
    bag = BagWriter(tmp_path / "bag", store=changed)
    bag.add_topic("/contact_forces", CF)
    bag.write("/contact_forces", 1, conv(CF, {"wheels": []}))  # a source without the field: its zero value
    bag.write("/contact_forces", 2, conv(CF, {"wheels": [], "calibrated": True}))
    bag.close()
    read, _, report = read_bag(tmp_path / "bag")  # the bag's own definitions, not the project's
    assert report.complete
    assert [m.calibrated for _, m in read["/contact_forces"]] == [False, True]
    other = read_bag_dir(tmp_path / "bag")
    assert [m["calibrated"] for _, m in other["/contact_forces"]] == [False, True]


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_round_trip_and_independent_reader(tmp_path, store, storage):
    write_bag(tmp_path / "bag", store, storage=storage).close()
    ours, types, report = read_bag(tmp_path / "bag")
    assert report.complete and report.bytes_read == report.bytes_total
    assert types == {"/joint_states": JS, "/contact_forces": CF}
    other = read_bag_dir(tmp_path / "bag")
    for topic in ours:
        assert [(t, to_plain(m)) for t, m in ours[topic]] == other[topic]
    assert [m.position[0] for _, m in ours["/joint_states"]] == [0.001 * k for k in range(500)]
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == storage and meta["message_count"] == 550
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "bag"]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {"/joint_states": 500, "/contact_forces": 50}


@pytest.mark.parametrize("split", [{"split_size_bytes": 20_000}, {"split_duration_s": 0.1}], ids=["size", "duration"])
def test_split_bag_is_one_bag_of_several_files(tmp_path, store, split):
    write_bag(tmp_path / "bag", store, **split).close()
    files = sorted(p.name for p in (tmp_path / "bag").glob("*.mcap"))
    assert len(files) >= 4
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert sorted(meta["relative_file_paths"]) == files
    assert sum(f["message_count"] for f in meta["files"]) == meta["message_count"] == 550
    if "split_duration_s" in split:
        assert all(f["duration"]["nanoseconds"] < 100_000_000 for f in meta["files"])
    ours, _, report = read_bag(tmp_path / "bag")
    assert report.complete
    assert [t for t, _ in ours["/joint_states"]] == [k * 1_000_000 for k in range(500)]
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "bag"]) as reader:
        assert sum(1 for _ in reader.messages()) == 550


def test_a_truncated_bag_reads_to_its_last_whole_record_and_says_how_much(tmp_path, store):
    bag = write_bag(tmp_path / "full", store, n=2000, flush_interval_s=None)
    full_meta = bag.close()
    assert full_meta
    # A second bag flushed every 100 messages, cut at 60 %.
    conv = Converter(store)
    cut = BagWriter(tmp_path / "cut", store=store, flush_interval_s=None)
    cut.add_topic("/joint_states", JS)
    for k in range(2000):
        cut.write("/joint_states", k * 1_000_000, joint_state(conv, k))
        if k % 100 == 99:
            cut.flush()
    cut.close()
    f = tmp_path / "cut" / "cut_0.mcap"
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * 0.6)])
    msgs, _, report = read_bag(tmp_path / "cut")
    n = len(msgs["/joint_states"])
    assert 1100 <= n < 1300  # whole chunks, then the whole records of the cut (uncompressed) chunk
    assert [to_plain(m)["position"][0] for _, m in msgs["/joint_states"]] == [0.001 * k for k in range(n)]
    assert not report.complete
    assert "stopped at byte" in report.problems[0] and f"of {int(len(data) * 0.6)}" in report.problems[0]
    assert report.describe().startswith(f"read {n} messages")
    other, clean = read_mcap(f)
    assert not clean and n - 100 < len(other["/joint_states"]) <= n  # whole chunks only
    reindex(tmp_path / "cut")
    again, _, report = read_bag(tmp_path / "cut")
    assert report.complete and len(again["/joint_states"]) == n


def test_garbage_is_a_clear_error(tmp_path):
    d = tmp_path / "bag"
    d.mkdir()
    (d / "bag_0.mcap").write_bytes(b"this is not a bag at all" * 100)
    with pytest.raises(BagReadError, match="not an MCAP file"):
        read_bag(d)
    (d / "bag_0.mcap").unlink()
    (d / "bag_0.db3").write_bytes(b"SQLite? no" * 100)
    with pytest.raises(BagReadError, match="sqlite3"):
        read_bag(d)
    with pytest.raises(BagReadError, match="no such"):
        read_bag(tmp_path / "nothing")


def test_corrupt_bytes_in_the_middle_lose_only_the_records_they_hit(tmp_path, store):
    conv = Converter(store)
    bag = BagWriter(tmp_path / "bag", store=store, flush_interval_s=None)
    bag.add_topic("/joint_states", JS)
    for k in range(1000):
        bag.write("/joint_states", k, joint_state(conv, k))
        if k % 100 == 99:
            bag.flush()
    bag.close()
    f = tmp_path / "bag" / "bag_0.mcap"
    data = bytearray(f.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 64] = b"\xff" * 64
    f.write_bytes(bytes(data))
    msgs, _, report = read_bag(tmp_path / "bag")
    stamps = [t for t, _ in msgs["/joint_states"]]
    lost = sorted(set(range(1000)) - set(stamps))
    assert 1 <= len(lost) <= 2 and stamps == sorted(stamps)  # a record is about 100 bytes: 64 bytes hit two
    assert not report.complete and any("damaged" in p and "read on after them" in p for p in report.problems)


def test_writer_refuses_a_non_empty_folder_and_unknown_storage(tmp_path, store):
    from rocker_bogie_sim.bag.writer import BagWriteError

    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "f").write_text("")
    with pytest.raises(BagWriteError, match="not empty"):
        BagWriter(tmp_path / "x", store=store)
    with pytest.raises(BagWriteError, match="unknown storage"):
        BagWriter(tmp_path / "y", storage="zip", store=store)
