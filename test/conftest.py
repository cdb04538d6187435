"""Shared fixtures. DDS tests refuse to run outside a loopback-only network namespace."""

from __future__ import annotations

import os
import signal
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest

from rocker_bogie_sim.physics.params import RoverParams, load_params

REPO = Path(__file__).resolve().parents[1]
VENV = REPO / ".venv"


@pytest.fixture(scope="session")
def params() -> RoverParams:
    return load_params()


def only_loopback() -> bool:
    """True inside a network namespace whose only interface is lo (/proc/net/dev is per namespace)."""
    lines = Path("/proc/net/dev").read_text().splitlines()[2:]
    return sorted(line.split(":")[0].strip() for line in lines) == ["lo"]


def _descendants(pid: int) -> set[int]:
    """The live (not zombie) descendants of ``pid``, from /proc."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        state, ppid = stat[stat.rindex(")") + 2:].split()[:2]
        if state != "Z":
            children.setdefault(int(ppid), []).append(int(entry.name))
    found: set[int] = set()
    todo = [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _stop(pids: set[int]) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and pids & _descendants(os.getpid()):
            time.sleep(0.05)


@pytest.fixture(autouse=True)
def _dds_guard(request: pytest.FixtureRequest) -> Iterator[None]:
    """DDS tests run only in the namespace, and leave no node behind: a process a DDS test started
    and left running (a test that failed before its clean-up) is stopped at its end, so it cannot
    publish into the next test's topics."""
    if request.node.get_closest_marker("dds") is None:
        yield
        return
    if not only_loopback():
        pytest.fail("refusing to start DDS outside a loopback-only network namespace: run `make test`")
    before = _descendants(os.getpid())  # module fixtures' nodes are started before and kept
    yield
    left = _descendants(os.getpid()) - before
    if left:
        _stop(left)
        warnings.warn(f"{request.node.nodeid} left {len(left)} process(es) running; stopped", stacklevel=1)
