"""The machine's floor for a 100 Hz loop: a bare absolute-deadline sleep loop in Python, no ROS.

    python scripts/tick_floor.py [--seconds 10] [--busy-thread] [--switch-interval-ms MS] [--fifo PRIO]

A thread sleeps until deadline k = start + k * 10 ms, in a small C function (clock_nanosleep with
TIMER_ABSTIME) called through ctypes, which releases the GIL; the C function notes when the kernel
woke the thread, and Python notes when the thread runs again (it has the GIL back). Printed, in ms:

* wake: woke - deadline (the kernel's and the hypervisor's part),
* GIL wait: runs - woke (the wait for the interpreter lock after the wake-up),
* late: runs - deadline (what a Python loop sees),
* the tick-interval jitter as the plant counts it (|interval - 10 ms|) and its share over 2 ms.

``--busy-thread``: a second Python thread busy-loops meanwhile (pure Python: it gives the GIL up only
when the switch interval asks it to), which shows the GIL hand-off; ``--switch-interval-ms`` sets
``sys.setswitchinterval`` (CPython's default is 5 ms). Without a C compiler the loop sleeps with
``time.sleep`` and only ``late`` is measured. Used by ``bench_plant.py --floor``; ``--json`` prints one
JSON object instead of text.
"""

from __future__ import annotations

import argparse
import ctypes
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

PERIOD_S = 0.01
LATE_MS = 2.0

PROBE_C = r"""
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>
/* The calling thread's time spent waiting on a run queue so far (ms), from /proc/thread-self/schedstat. */
double rbs_runqueue_ms(void) {
    char buf[128];
    int fd = open("/proc/thread-self/schedstat", O_RDONLY);
    if (fd < 0) return -1.0;
    ssize_t n = read(fd, buf, sizeof buf - 1);
    close(fd);
    if (n <= 0) return -1.0;
    buf[n] = 0;
    char *end;
    strtoull(buf, &end, 10);  /* on the CPU */
    return (double)strtoull(end, NULL, 10) * 1e-6;  /* waiting on a run queue */
}
/* Sleep until the CLOCK_MONOTONIC instant deadline_s (the clock of Python's time.monotonic() on Linux);
   returns the instant the kernel woke the thread, before the caller takes the GIL back, and in *queued_ms
   the time the thread waited on a run queue meanwhile (after the timer woke it). */
double rbs_sleep_until(double deadline_s, double *queued_ms) {
    struct timespec ts, now;
    double q0 = rbs_runqueue_ms();
    ts.tv_sec = (time_t)deadline_s;
    ts.tv_nsec = (long)((deadline_s - (double)ts.tv_sec) * 1e9);
    if (ts.tv_nsec >= 1000000000L) { ts.tv_sec += 1; ts.tv_nsec -= 1000000000L; }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {}
    clock_gettime(CLOCK_MONOTONIC, &now);
    *queued_ms = rbs_runqueue_ms() - q0;
    return (double)now.tv_sec + (double)now.tv_nsec * 1e-9;
}
"""


class WakeProbe:
    """The compiled PROBE_C: :meth:`sleep_until` releases the GIL while asleep (ctypes.CDLL),
    :meth:`runqueue_ms` keeps it (ctypes.PyDLL: reading /proc from Python would let the GIL go, and the
    wait to take it back would hide in what is measured)."""

    def __init__(self, lib: Path) -> None:
        self._sleep = ctypes.CDLL(str(lib)).rbs_sleep_until
        self._sleep.argtypes, self._sleep.restype = [ctypes.c_double, ctypes.POINTER(ctypes.c_double)], ctypes.c_double
        self._queued = ctypes.c_double(0.0)
        self._queued_ref = ctypes.byref(self._queued)
        self.runqueue_ms = ctypes.PyDLL(str(lib)).rbs_runqueue_ms
        self.runqueue_ms.argtypes, self.runqueue_ms.restype = [], ctypes.c_double

    def sleep_until(self, deadline_s: float) -> tuple[float, float]:
        """(the kernel's wake-up instant, the run-queue wait meanwhile in ms)."""
        woke = self._sleep(deadline_s, self._queued_ref)
        return woke, self._queued.value


def wake_probe() -> WakeProbe | None:
    """PROBE_C compiled, or None without a C compiler on Linux."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None or not sys.platform.startswith("linux"):
        return None
    folder = Path(tempfile.mkdtemp(prefix="rbs_probe_"))
    src, lib = folder / "probe.c", folder / "probe.so"
    src.write_text(PROBE_C)
    done = subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", str(lib), str(src)], capture_output=True, text=True)
    if done.returncode != 0:
        return None
    return WakeProbe(lib)


def _percentile(values: list[float], q: float) -> float:
    if not values:
        return math.nan
    s = sorted(values)
    return s[min(len(s) - 1, max(0, math.ceil(q / 100.0 * len(s)) - 1))]


def summarize(deadlines: list[float], woke: list[float] | None, runs: list[float]) -> dict[str, object]:
    """Lateness statistics (ms) of ticks with the given deadlines, kernel wake-ups (or None) and run instants."""
    out: dict[str, object] = {"ticks": len(runs)}

    def stats(name: str, values_ms: list[float]) -> None:
        out[name] = {"p50": _percentile(values_ms, 50), "p99": _percentile(values_ms, 99),
                     "max": max(values_ms) if values_ms else math.nan}

    stats("late", [(r - d) * 1e3 for d, r in zip(deadlines, runs, strict=True)])
    if woke is not None:
        stats("wake", [(w - d) * 1e3 for d, w in zip(deadlines, woke, strict=True)])
        stats("gil", [(r - w) * 1e3 for w, r in zip(woke, runs, strict=True)])
    jitter = [abs((b - a) - PERIOD_S) * 1e3 for a, b in itertools.pairwise(runs)]
    stats("jitter", jitter)
    out["late_share"] = sum(j > LATE_MS for j in jitter) / max(len(jitter), 1)
    return out


def describe(result: dict[str, object]) -> str:
    """One line per measure: p50/p99/max in ms."""
    lines = []
    for key, label in (("wake", "wake (kernel: woke - deadline)"), ("gil", "GIL wait (runs - woke)"),
                       ("late", "late (runs - deadline)"), ("jitter", "interval jitter |interval - 10 ms|")):
        s = result.get(key)
        if isinstance(s, dict):
            lines.append(f"{label}: p50 {s['p50']:.3f}, p99 {s['p99']:.3f}, max {s['max']:.3f} ms")
    lines.append(f"ticks with interval jitter over {LATE_MS:.0f} ms: {100.0 * float(result['late_share']):.2f} % "  # type: ignore[arg-type]
                 f"of {result['ticks']}")
    return "\n".join(lines)


def run(seconds: float, busy_thread: bool = False, switch_interval_ms: float | None = None,
        fifo: int = 0) -> dict[str, object]:
    """The floor loop for ``seconds`` in a thread of its own (as the plant's loop is); returns summarize()."""
    if switch_interval_ms is not None:
        sys.setswitchinterval(switch_interval_ms / 1e3)
    probe = wake_probe()
    stop = threading.Event()
    deadlines: list[float] = []
    woke: list[float] = []
    runs: list[float] = []

    def loop() -> None:
        if fifo > 0:
            os.sched_setscheduler(threading.get_native_id(), os.SCHED_FIFO, os.sched_param(fifo))
        deadline = time.monotonic() + PERIOD_S
        end = deadline + seconds
        while deadline < end:
            if probe is not None:
                woke.append(probe.sleep_until(deadline)[0])
            else:
                time.sleep(max(0.0, deadline - time.monotonic()))
            runs.append(time.monotonic())
            deadlines.append(deadline)
            deadline += PERIOD_S
        stop.set()

    def busy() -> None:
        n = 0
        while not stop.is_set():
            for _ in range(1000):
                n += 1

    threads = [threading.Thread(target=loop, name="floor_loop")]
    if busy_thread:
        threads.append(threading.Thread(target=busy, name="floor_busy", daemon=True))
    for t in threads:
        t.start()
    threads[0].join()
    stop.set()
    result = summarize(deadlines, woke if probe is not None else None, runs)
    result.update(busy_thread=busy_thread, switch_interval_ms=sys.getswitchinterval() * 1e3, fifo=fifo)
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--busy-thread", action="store_true", help="a second Python thread busy-loops meanwhile")
    ap.add_argument("--switch-interval-ms", type=float, default=None, help="sys.setswitchinterval (default: 5 ms)")
    ap.add_argument("--fifo", type=int, default=0, metavar="PRIO", help="SCHED_FIFO priority of the loop thread")
    ap.add_argument("--json", action="store_true", help="one JSON object")
    args = ap.parse_args(argv)
    if args.seconds <= 0:
        ap.error(f"--seconds must be > 0, got {args.seconds}")
    result = run(args.seconds, args.busy_thread, args.switch_interval_ms, args.fifo)
    if args.json:
        print(json.dumps(result))
    else:
        print(f"bare 100 Hz loop, {args.seconds:.0f} s, busy thread {'on' if args.busy_thread else 'off'}, "
              f"switch interval {result['switch_interval_ms']:.2f} ms, SCHED_FIFO {args.fifo or 'off'}:")
        print(describe(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
