"""Input paths of the commands, checked before any work starts: one line, exit status 2.

Real subprocesses on real paths: /dev/null and /dev/zero, a FIFO (the command must not block
on it: each run has a timeout).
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
