"""The plant node with its loop's wake-ups measured: ``bench_plant.py --probe`` starts it instead of the node.

    RBS_PROBE_OUT=FILE python scripts/plant_probe.py --ros-args ...

The node is the plant node itself; only its sleep until the next tick is the C probe of
``tick_floor.py`` (clock_nanosleep with the GIL released, noting the kernel's wake-up). Each tick's
deadline, wake-up, run instant (the GIL taken back) and end are written as JSON to ``RBS_PROBE_OUT`` when the
node stops. ``RBS_EXECUTOR_FIFO=0`` leaves the executor's thread on the normal scheduler with
``realtime_priority``.
"""

from __future__ import annotations

import functools
import gc
import json
import os
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from tick_floor import wake_probe

from rocker_bogie_sim import params_schema as schema
from rocker_bogie_sim.ros import plant_node
from rocker_bogie_sim.ros.parameters import usage
from rocker_bogie_sim.ros.spin import run_node


def _thread_cpu_s(loop_tid: int | None) -> dict[str, float]:
    """CPU seconds of each thread of this process so far, by name (``name/tid``; the executor's is ``main``, the
    loop's ``loop``)."""
    out = {}
    names = {str(os.getpid()): "main", str(loop_tid): "loop"}
    tick = os.sysconf("SC_CLK_TCK")
    for task in Path("/proc/self/task").iterdir():
        try:
            comm = names.get(task.name) or (task / "comm").read_text().strip()
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[f"{comm}/{task.name}"] = (int(fields[11]) + int(fields[12])) / tick
    return out


class ProbedPlant(plant_node.PlantNode):
    def __init__(self) -> None:
        probe = wake_probe()
        if probe is None:
            raise SystemExit("plant_probe: no C compiler for the wake-up probe")
        self._wake = probe
        self._probe: dict[str, list[float]] = {"deadline": [], "woke": [], "runs": [], "end": [],
                                               "wake_runqueue_ms": []}
        self._phases: dict[str, list[float]] = {}  # ms per tick in the loop thread: PHASES and the whole tick
        self._current: dict[str, float] = {}
        self._wrapped = False
        gc.callbacks.append(self._on_gc)
        super().__init__()

    PHASES = ("cpu", "runqueue", "blocked", "core_tick", "update", "read", "outputs", "publish")

    def _timed(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        loop = threading.current_thread()

        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            if threading.current_thread() is not loop:
                return fn(*args, **kwargs)
            t0 = time.monotonic()
            try:
                return fn(*args, **kwargs)
            finally:
                self._current[name] = self._current.get(name, 0.0) + (time.monotonic() - t0) * 1e3
        return wrapper

    def _tick(self) -> None:
        if not self._wrapped:  # in the loop thread, before its first tick
            self._wrapped = True
            b = self.backend
            b.update = self._timed("update", b.update)  # type: ignore[method-assign]
            b.read = self._timed("read", b.read)  # type: ignore[method-assign]
            self.core._outputs.build = self._timed("outputs", self.core._outputs.build)  # type: ignore[method-assign]
            self._publish = self._timed("publish", self._publish)  # type: ignore[method-assign]
            self.core.tick = self._timed("core_tick", self.core.tick)  # type: ignore[method-assign]
            self.scene.scene.transforms = self._timed("tf_build", self.scene.scene.transforms)  # type: ignore
            for pub in self.publishers:
                pub.publish = self._timed("pub " + pub.topic_name, pub.publish)  # type: ignore[method-assign]
        self._current = {}
        t0 = time.monotonic()
        rq0, cpu0 = self._wake.runqueue_ms(), time.thread_time()
        super()._tick()
        # The tick's wall time = running + waiting on a run queue (preempted: the OS) + blocked (the GIL, the lock).
        self._current["cpu"] = (time.thread_time() - cpu0) * 1e3
        self._current["runqueue"] = self._wake.runqueue_ms() - rq0
        self._current["blocked"] = (time.monotonic() - t0) * 1e3 - self._current["cpu"] - self._current["runqueue"]
        n = len(self._phases.get("tick", []))
        for name in (*self.PHASES, *self._current):
            self._phases.setdefault(name, [0.0] * n)  # a part first seen now: 0 in the ticks before
        for name, values in self._phases.items():
            if name != "tick":
                values.append(self._current.get(name, 0.0))
        self._phases.setdefault("tick", []).append((time.monotonic() - t0) * 1e3)

    def _wait_until(self, deadline_s: float) -> bool:
        p = self._probe
        if p["runs"]:
            p["end"].append(time.monotonic())  # the previous tick's end
        # A deadline already past (the tick before overran) is recorded too, woken at once.
        woke, queued_ms = self._wake.sleep_until(deadline_s) if deadline_s > time.monotonic() \
            else (time.monotonic(), 0.0)
        p["runs"].append(time.monotonic())
        p["woke"].append(woke)
        p["deadline"].append(deadline_s)
        p["wake_runqueue_ms"].append(queued_ms)  # queued after the timer's wake-up
        return self._halt.is_set()

    def _prioritise_executor(self, priority: int) -> None:
        if os.environ.get("RBS_EXECUTOR_FIFO", "1") != "0":
            super()._prioritise_executor(priority)

    def _on_gc(self, phase: str, info: dict[str, Any]) -> None:
        if threading.current_thread() is not getattr(self, "_thread", None):
            return
        if phase == "start":
            self._gc_start = time.monotonic()
        elif (t0 := getattr(self, "_gc_start", None)) is not None:
            self._current["gc"] = self._current.get("gc", 0.0) + (time.monotonic() - t0) * 1e3

    def stop(self) -> None:
        loop = getattr(self, "_thread", None)
        threads = _thread_cpu_s(loop.native_id if loop is not None else None)
        super().stop()
        out = os.environ.get("RBS_PROBE_OUT")
        probe: dict[str, Any] = getattr(self, "_probe", {})
        if out and probe:
            n = min(len(v) for v in probe.values())
            Path(out).write_text(json.dumps({k: v[:n] for k, v in probe.items()}
                                            | {"switch_interval_ms": sys.getswitchinterval() * 1e3,
                                               "phases": getattr(self, "_phases", {}),
                                               "threads": threads}))


def main() -> int:
    return run_node(ProbedPlant, "plant", None, usage(plant_node.__doc__, schema.PLANT))


if __name__ == "__main__":
    sys.exit(main())
