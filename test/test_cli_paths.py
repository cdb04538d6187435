"""Input and output paths of every command, checked before any work starts: one line, exit status 2.

Real subprocesses on real paths: existing files, /dev/null and /dev/zero, a FIFO (the command must
not block on it: each run has a timeout), a pseudo file system (/proc, where nothing can be made,
root included) and a read-only tmpfs mounted in a private mount namespace (`unshare --mount`).
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from .conftest import REPO, VENV

CLI = VENV / "bin" / "rocker-bogie"
RECORDER = VENV / "lib" / "rocker_bogie_sim" / "recorder"
pytestmark = pytest.mark.skipif(not CLI.exists(), reason="run `make setup` first")


def run(args: list[str], ro: Path | None = None) -> subprocess.CompletedProcess[str]:
    """Run a command (``ro``: with a read-only tmpfs mounted there, in a mount namespace of its own)."""
    if ro is not None:
        args = ["unshare", "--mount", "sh", "-c", f'mount -t tmpfs -o ro tmpfs "{ro}" && exec "$@"', "sh", *args]
    return subprocess.run(args, capture_output=True, text=True, timeout=120, cwd=REPO,
                          env={**os.environ, "MPLBACKEND": "Agg"})


def one_line_error(p: subprocess.CompletedProcess[str], *words: str) -> None:
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert p.stdout == "", p.stdout  # nothing ran
    for w in words:
        assert w in lines[0], lines[0]


@pytest.fixture(scope="module")
def ro_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("ro") / "mnt"
    d.mkdir()
    p = run(["sh", "-c", f'touch "{d}/x"'], ro=d)
    if "Read-only file system" not in p.stderr:
        pytest.skip(f"cannot mount a read-only tmpfs here: {p.stderr.strip()}")
    return d


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    from rocker_bogie_sim.bag.types import make_typestore, source_msg_dir

    from .bag.test_bag import write_bag

    path = tmp_path_factory.mktemp("bag") / "bag"
    write_bag(path, make_typestore(source_msg_dir()), n=50).close()
    return path


# ---------------------------------------------------------------------- F4: analyze on what is not a bag
def test_analyze_refuses_devices_and_fifos_without_blocking(tmp_path, bag):
    fifo = tmp_path / "x.mcap"
    os.mkfifo(fifo)
    for target in ("/dev/null", "/dev/zero", str(fifo)):
        one_line_error(run([str(CLI), "analyze", target]), target, "not a folder")
        one_line_error(run([str(CLI), "analyze", str(bag), "--compare", target, "--out", str(tmp_path / "an")]),
                       "--compare", target)
    assert sorted(os.listdir(tmp_path)) == ["x.mcap"]  # nothing written


# ---------------------------------------------------------------------- F2: output paths
def test_simulate_output_paths(tmp_path, ro_dir):
    existing = tmp_path / "file"
    existing.write_text("mine\n")
    sim = [str(CLI), "simulate", "flat", "--duration", "0.2"]
    one_line_error(run([*sim, "--out", str(existing)]), "--out", "a file, not a folder")
    one_line_error(run([*sim, "--out", "/dev/null"]), "--out", "a character device")
    one_line_error(run([*sim, "--out", "/proc/rocker-bogie-out"]), "--out", "cannot write")
    one_line_error(run([*sim, "--out", str(ro_dir / "out")], ro=ro_dir), "--out", "Read-only file system")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "bag").write_text("not a folder\n")
    one_line_error(run([*sim, "--out", str(tmp_path / "run"), "--bag"]), "--bag", "a file, not a folder")
    assert existing.read_text() == "mine\n" and sorted(os.listdir(tmp_path / "run")) == ["bag"]


def test_statics_plot_graph_out_and_analyze_out(tmp_path, ro_dir, bag):
    statics = [str(CLI), "statics", "--terrain", "flat", "--x-rear", "0", "--plot"]
    one_line_error(run([*statics, str(ro_dir / "pose.png")], ro=ro_dir), "--plot", "Read-only file system")
    one_line_error(run([*statics, "/proc/pose.png"]), "--plot", "cannot write")
    (tmp_path / "dir.png").mkdir()
    one_line_error(run([*statics, str(tmp_path / "dir.png")]), "--plot", "a folder, not a file")
    one_line_error(run([*statics, str(tmp_path / "none" / "pose.png")]), "--plot", "does not exist")
    graph = [str(CLI), "graph", "--out"]
    one_line_error(run([*graph, str(ro_dir / "g.dot")], ro=ro_dir), "--out", "Read-only file system")
    one_line_error(run([*graph, str(tmp_path / "dir.png")]), "--out", "a folder, not a file")
    one_line_error(run([*graph, "/proc/g.svg"]), "--out", "cannot write")
    (tmp_path / "file").write_text("mine\n")
    one_line_error(run([str(CLI), "analyze", str(bag), "--out", str(tmp_path / "file")]), "--out", "a file")
    one_line_error(run([str(CLI), "analyze", str(bag), "--out", "/dev/null"]), "--out", "a character device")
    one_line_error(run([str(CLI), "analyze", str(bag), "--out", str(ro_dir / "an")], ro=ro_dir), "--out",
                   "Read-only file system")
    assert (tmp_path / "file").read_text() == "mine\n"


@pytest.mark.dds  # the recorder refuses before DDS starts; were it to start, it must be in the namespace
@pytest.mark.skipif(not RECORDER.exists(), reason="run `make setup` first")
def test_recorder_output_is_checked_before_it_subscribes(tmp_path, ro_dir):
    (tmp_path / "file").write_text("mine\n")
    for target, ro, word in ((tmp_path / "file", None, "a file, not a folder"),
                             (Path("/proc/rocker-bogie-bag"), None, "cannot write"),
                             (ro_dir / "bag", ro_dir, "Read-only file system")):
        p = run([str(RECORDER), "-o", str(target)], ro=ro)
        assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
        assert p.stderr.strip().splitlines() == [p.stderr.strip()] and word in p.stderr, p.stderr
        assert "recording" not in p.stdout
    assert (tmp_path / "file").read_text() == "mine\n"
