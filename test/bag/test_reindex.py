"""``rocker-bogie reindex``: never deletes, shortens or moves the user's data; recovers what an independent reader can.

Each damaged bag is checked against an independent reader of the original bytes: mcap's stream
reader (from the start of the file until it cannot read on) for MCAP, sqlite looking every row
up by id for sqlite3. The repaired bag must hold every message that reader found, the original
bytes must be kept, and custom_data must survive.
"""

from __future__ import annotations

import os
import random
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from rocker_bogie_sim.bag.reader import read_bag
from rocker_bogie_sim.bag.repair import reindex
from rocker_bogie_sim.bag.types import make_typestore, source_msg_dir
from rocker_bogie_sim.cli import main

from ..conftest import REPO, VENV
from ..independent import scan_mcap, sqlite_rows
from .test_bag import write_bag

CLI = VENV / "bin" / "rocker-bogie"
N = 3000  # joint states; one contact-forces message every 10 of them
CUSTOM = {"terrain": "step:height=0.1,start=1.0", "scenario": "step"}


@pytest.fixture(scope="module")
def store():
    return make_typestore(source_msg_dir())


@pytest.fixture(scope="module")
def bags(tmp_path_factory, store) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("bags")
    out = {}
    for storage in ("mcap", "sqlite3"):
        path = root / storage / "bag"
        bag = write_bag(path, store, n=N, flush_every=300, storage=storage, flush_interval_s=None, custom_data=CUSTOM)
        bag.close()
        out[storage] = path
    return out


def copy_bag(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def tree(path: Path) -> dict[str, bytes]:
    """Every file under ``path`` with its bytes."""
    return {str(f.relative_to(path)): f.read_bytes() for f in sorted(path.rglob("*")) if f.is_file()}


def repaired_messages(bag: Path) -> set[tuple[str, int, bytes]]:
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    out: set[tuple[str, int, bytes]] = set()
    for name in info["relative_file_paths"]:
        f = bag / name
        out |= set(scan_mcap(f)) if f.suffix == ".mcap" else set(sqlite_rows(f, 10 * N))
    return out


def assert_keeps(independent: list[tuple[str, int, bytes]], repaired: set[tuple[str, int, bytes]]) -> None:
    """Every message the independent reader found is in the repaired bag. Where mcap's reader took a message
    whose length field is damaged, it read on to the end of its chunk: the repaired bag holds that message's
    header with the bytes up to where whole records start again, the start of what mcap read."""
    by_key = {(t, ts): d for t, ts, d in repaired}
    missing = [(t, ts) for t, ts, d in independent
               if (t, ts, d) not in repaired and not ((t, ts) in by_key and d.startswith(by_key[(t, ts)]))]
    assert not missing, f"{len(missing)} messages the independent reader found are not in the repaired bag"


def assert_whole(bag: Path, n_expected: int) -> None:
    """Every tool reads the repaired bag to its end: ours, rosbags' indexed reader, and mcap's."""
    _, _, report = read_bag(bag)
    # Whole files; a message whose bytes were damaged in the original is kept as it is (and may not decode).
    assert report.messages == n_expected and report.bytes_read == report.bytes_total
    assert all("cannot be decoded" in p for p in report.problems), report.problems
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == n_expected
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == n_expected
    assert info["custom_data"] == CUSTOM


def flip(f: Path, positions: list[int]) -> bytes:
    data = bytearray(f.read_bytes())
    for p in positions:
        data[p] ^= 0xFF
    f.write_bytes(bytes(data))
    return bytes(data)


def summary_start(f: Path) -> int:
    data = f.read_bytes()
    return int.from_bytes(data[-8 - 20:-8 - 12], "little")  # the footer's summary_start


def channel_record(f: Path) -> int:
    """Where the first /joint_states channel record starts (its topic string follows 13 bytes in)."""
    topic = b"/joint_states"
    return f.read_bytes().find(len(topic).to_bytes(4, "little") + topic) - 13


DAMAGE = {
    "header": lambda f, size: list(range(9, 17)),  # the header record's length
    # the channel record's length: the topic is known from the summary's copy
    "channel": lambda f, size: list(range(channel_record(f) + 1, channel_record(f) + 9)),
    "summary": lambda f, size: list(range(summary_start(f) + 9, summary_start(f) + 17)),
    "random": lambda f, size: random.Random(16).sample(range(size), 25),
    "random-2": lambda f, size: random.Random(1616).sample(range(size), 200),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_damaged_mcap_keeps_every_message_the_independent_reader_finds(bags, tmp_path, damage, capsys):
    bag = copy_bag(bags["mcap"], tmp_path / "bag")
    f = bag / "bag_0.mcap"
    damaged = flip(f, DAMAGE[damage](f, f.stat().st_size))
    original_meta = (bag / "metadata.yaml").read_bytes()
    independent = scan_mcap(f)
    assert main(["reindex", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "rewritten" in out and "bag_0.mcap.orig" in out
    assert (bag / "bag_0.mcap.orig").read_bytes() == damaged  # the original bytes, all of them
    assert (bag / "metadata.yaml.orig").read_bytes() == original_meta
    repaired = repaired_messages(bag)
    assert_keeps(independent, repaired)
    if damage in ("header", "summary", "channel"):  # no message is damaged: every message is there
        assert len(repaired) == N + N // 10
    assert_whole(bag, len(repaired))
    assert sorted(p.name for p in bag.iterdir()) == ["bag_0.mcap", "bag_0.mcap.orig", "metadata.yaml",
                                                      "metadata.yaml.orig"]
    assert main(["reindex", str(bag)]) == 0  # whole now: a second run changes nothing
    assert "nothing rewritten" in capsys.readouterr().out
    assert not (bag / "bag_0.mcap.orig.1").exists()


def test_sqlite3_cut_at_half_keeps_every_row_sqlite_can_read(bags, tmp_path, capsys):
    bag = copy_bag(bags["sqlite3"], tmp_path / "bag")
    f = bag / "bag_0.db3"
    cut = f.read_bytes()[: f.stat().st_size // 2]
    f.write_bytes(cut)
    independent = sqlite_rows(f, 10 * N)
    assert len(independent) > N // 4
    assert main(["reindex", str(bag)]) == 0
    assert (bag / "bag_0.db3.orig").read_bytes() == cut
    repaired = repaired_messages(bag)
    assert set(independent) <= repaired
    assert_whole(bag, len(repaired))


def test_a_killed_writer_without_metadata_is_rewritten_and_the_original_kept(tmp_path, store):
    bag = write_bag(tmp_path / "bag", store, n=N, flush_interval_s=None)
    bag.flush()
    bag._writer.storage.bio.flush()  # the state a SIGKILL leaves: a file with no summary, no metadata.yaml
    inner = tmp_path / "bag" / "bag_0" / "bag_0.mcap"
    before = inner.read_bytes()
    independent = scan_mcap(inner)
    res = reindex(tmp_path / "bag")
    assert res.rewritten and res.messages == N + N // 10
    assert (tmp_path / "bag" / "bag_0" / "bag_0.mcap.orig").read_bytes() == before
    assert_keeps(independent, repaired_messages(tmp_path / "bag"))
    msgs, _, report = read_bag(tmp_path / "bag")
    assert report.complete and sum(len(v) for v in msgs.values()) == N + N // 10


def test_a_whole_bag_is_left_as_it_is_with_its_custom_data(bags, tmp_path, capsys):
    bag = copy_bag(bags["mcap"], tmp_path / "bag")
    before = tree(bag)
    assert main(["reindex", str(bag)]) == 0
    assert "nothing rewritten" in capsys.readouterr().out
    assert tree(bag) == before
    assert yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"] == CUSTOM


def test_a_run_folder_reindexes_its_bag_in_place(bags, tmp_path, capsys):
    run = tmp_path / "out" / "flat"
    bag = copy_bag(bags["mcap"], run / "bag")
    (run / "trajectory.csv").write_text("t\n0\n")
    f = bag / "bag_0.mcap"
    flip(f, list(range(summary_start(f) + 9, summary_start(f) + 17)))
    assert main(["reindex", str(run)]) == 0
    assert sorted(p.name for p in run.iterdir()) == ["bag", "trajectory.csv"]
    assert_whole(bag, N + N // 10)
    from rocker_bogie_sim.analysis.run_data import load_run

    loaded = load_run(bag)  # what `analyze out/flat/bag` reads
    assert loaded.report is not None and loaded.report.complete and loaded.report.messages == N + N // 10


def one_line_error(p: subprocess.CompletedProcess[str]) -> str:
    assert p.returncode == 2, p.stdout + p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    return p.stderr


def test_a_file_path_is_refused_and_nothing_is_touched(bags, tmp_path):
    bag = copy_bag(bags["mcap"], tmp_path / "bag")
    before, listing = tree(tmp_path), sorted(os.listdir(tmp_path))
    p = subprocess.run([str(CLI), "reindex", str(bag / "bag_0.mcap")], capture_output=True, text=True,
                       timeout=60, cwd=REPO)
    assert "a file, not a bag folder" in one_line_error(p)
    assert tree(tmp_path) == before and sorted(os.listdir(tmp_path)) == listing


def test_devices_and_fifos_are_refused_without_blocking(tmp_path):
    fifo = tmp_path / "x.mcap"
    os.mkfifo(fifo)
    for target in ("/dev/null", "/dev/zero", str(fifo), str(tmp_path / "none")):
        p = subprocess.run([str(CLI), "reindex", target], capture_output=True, text=True, timeout=60, cwd=REPO)
        one_line_error(p)
    assert fifo.exists() and sorted(os.listdir(tmp_path)) == ["x.mcap"]


def test_a_bag_on_a_read_only_mount_is_refused_and_left_as_it_is(bags, tmp_path):
    bag = copy_bag(bags["mcap"], tmp_path / "bag")
    f = bag / "bag_0.mcap"
    flip(f, list(range(summary_start(f) + 9, summary_start(f) + 17)))  # it needs rewriting
    before = tree(bag)
    script = f'mount --bind "{bag}" "{bag}" && mount -o remount,bind,ro "{bag}" && exec "$@"'
    p = subprocess.run(["unshare", "--mount", "sh", "-c", script, "sh", str(CLI), "reindex", str(bag)],
                       capture_output=True, text=True, timeout=60, cwd=REPO)
    if "mount:" in p.stderr:
        pytest.skip(f"cannot make a read-only bind mount here: {p.stderr.strip()}")
    assert "Read-only file system" in one_line_error(p)
    assert tree(bag) == before
