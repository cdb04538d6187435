"""Input and output paths of every command, checked before any work starts: one line, exit status 2.

Real subprocesses on real paths: existing files, /dev/null and /dev/zero, a FIFO (the command must
not block on it: each run has a timeout), a pseudo file system (/proc, where nothing can be made,
root included) and a read-only tmpfs mounted in a private mount namespace (`unshare --mount`).
"""

from __future__ import annotations

import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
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


def all_refused(cases: list[tuple[list[str], Path | None, tuple[str, ...]]]) -> None:
    """Each command must be refused in one line naming ``words``: those in a read-only mount or on a FIFO
    in a real process (side by side), the others in this one (the same ``main``, without the start-up)."""
    real = [c for c in cases if c[1] is not None or any("fifo" in a or a.startswith("/dev/") for a in c[0])]
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda c: run(c[0], ro=c[1]), real))
    for (_, _, words), p in zip(real, results, strict=True):
        one_line_error(p, *words)
    for args, _, words in (c for c in cases if c not in real):
        one_line_error(in_process(args[1:]), *words)


def in_process(args: list[str]) -> subprocess.CompletedProcess[str]:
    import contextlib
    import io

    from rocker_bogie_sim.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(args)
        except SystemExit as exc:
            code = int(exc.code or 0)
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


# ---------------------------------------------------------------------- F4: analyze on what is not a bag
def test_analyze_refuses_devices_and_fifos_without_blocking(tmp_path, bag):
    fifo = tmp_path / "fifo" / "x.mcap"
    fifo.parent.mkdir()
    os.mkfifo(fifo)
    cases: list[tuple[list[str], Path | None, tuple[str, ...]]] = []
    for target in ("/dev/null", "/dev/zero", str(fifo)):
        cases.append(([str(CLI), "analyze", target], None, (target, "not a folder")))
        cases.append(([str(CLI), "analyze", str(bag), "--compare", target, "--out", str(tmp_path / "an")], None,
                      ("--compare", target)))
    all_refused(cases)
    assert sorted(os.listdir(tmp_path)) == ["fifo"] and os.listdir(fifo.parent) == ["x.mcap"]  # nothing written


# ---------------------------------------------------------------------- F2: output paths
def test_output_paths_of_simulate_statics_graph_and_analyze(tmp_path, ro_dir, bag):
    (tmp_path / "file").write_text("mine\n")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "bag").write_text("not a folder\n")
    (tmp_path / "dir.png").mkdir()
    sim = [str(CLI), "simulate", "flat", "--duration", "0.2"]
    statics = [str(CLI), "statics", "--terrain", "flat", "--x-rear", "0", "--plot"]
    graph = [str(CLI), "graph", "--out"]
    analyze = [str(CLI), "analyze", str(bag), "--out"]
    ro = "Read-only file system"
    all_refused([
        ([*sim, "--out", str(tmp_path / "file")], None, ("--out", "a file, not a folder")),
        ([*sim, "--out", "/dev/null"], None, ("--out", "a character device")),
        ([*sim, "--out", "/proc/rocker-bogie-out"], None, ("--out", "cannot write")),
        ([*sim, "--out", str(ro_dir / "out")], ro_dir, ("--out", ro)),
        ([*sim, "--out", str(tmp_path / "run"), "--bag"], None, ("--bag", "a file, not a folder")),
        ([*statics, str(ro_dir / "pose.png")], ro_dir, ("--plot", ro)),
        ([*statics, "/proc/pose.png"], None, ("--plot", "cannot write")),
        ([*statics, str(tmp_path / "dir.png")], None, ("--plot", "a folder, not a file")),
        ([*statics, str(tmp_path / "none" / "pose.png")], None, ("--plot", "does not exist")),
        ([*graph, str(ro_dir / "g.dot")], ro_dir, ("--out", ro)),
        ([*graph, str(tmp_path / "dir.png")], None, ("--out", "a folder, not a file")),
        ([*graph, "/proc/g.svg"], None, ("--out", "cannot write")),
        ([*analyze, str(tmp_path / "file")], None, ("--out", "a file")),
        ([*analyze, "/dev/null"], None, ("--out", "a character device")),
        ([*analyze, str(ro_dir / "an")], ro_dir, ("--out", ro)),
    ])
    assert (tmp_path / "file").read_text() == "mine\n"
    assert sorted(os.listdir(tmp_path)) == ["dir.png", "file", "run"] and os.listdir(tmp_path / "run") == ["bag"]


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
