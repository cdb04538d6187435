"""Benchmark: six emulated controllers streaming feedback at 100 Hz over udp_multicast to the backends.

``python scripts/bench_can.py [--protocol vesc|odrive] [--duration S]``

The emulator runs as its own process (``can-emulator`` with six ids: both sides of the rover) and
streams every cyclic frame at ``--rate-hz``; this process runs two backends (ids 1-3 and 4-6), each
updated every millisecond and commanded at 100 Hz, as a plant node would. The emulator's feedback
is paused before and after the measured window, so that every frame sent in the window can be
counted at the receivers. Printed: frames sent, received and lost, the measured rate, and the CPU
share of one core of the emulator process (with its 1 kHz plant) and of the backends' process.

udp_multicast must not leave the machine: outside a loopback-only network namespace the benchmark
re-runs itself in one (``unshare --net``, as root), as ``make test`` does.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

NETNS = Path(__file__).resolve().parent / "netns.sh"
GROUP = "239.74.163.20"
TIMEOUT_S = 0.2  # the backends' feedback timeout (the default)
PAUSE_S = 0.1  # feedback paused around the window: frames in flight arrive, no timeout fires


def only_loopback() -> bool:
    """True inside a network namespace whose only interface is lo."""
    lines = Path("/proc/net/dev").read_text().splitlines()[2:]
    return sorted(line.split(":")[0].strip() for line in lines) == ["lo"]


def _reexec_in_namespace(argv: Sequence[str]) -> int:
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        print("bench_can: udp_multicast must run in a loopback-only network namespace; run as root "
              "(it re-runs itself under `unshare --net`) or inside one", file=sys.stderr)
        return 2
    cmd = [str(NETNS), sys.executable, str(Path(__file__).resolve()), *argv]
    return subprocess.call(cmd)


class _Emulator:
    def __init__(self, protocol: str, ids: list[int], rate_hz: float) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "rocker_bogie_sim.hal.emulator", "--protocol", protocol, "--interface",
             "udp_multicast", "--channel", GROUP, "--ids", ",".join(map(str, ids)), "--feedback-rate-hz",
             str(rate_hz), "--heartbeat-rate-hz", str(rate_hz)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        self.ready = self.proc.stdout.readline().strip()

    def ask(self, line: str) -> str:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline().strip()

    def sent(self) -> int:
        status = json.loads(self.ask("status"))
        return sum(n for kind, n in status["sent"].items() if ":" in kind)

    def stop(self) -> None:
        try:
            self.proc.communicate("quit\n", timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def _loop(backends: list[Any], seconds: float, volts: list[float] | None) -> None:
    t_end = time.monotonic() + seconds
    next_write = time.monotonic()
    while time.monotonic() < t_end:
        for b in backends:
            b.update(0.0, 1)
        if volts is not None and time.monotonic() >= next_write:
            next_write += 0.01
            for b in backends:
                if b.state.value == "active":
                    b.write(volts)
        time.sleep(0.001)


def _fault_latency(emu: _Emulator, backends: list[Any], kind: str) -> float:
    """Inject ``kind`` on the middle wheels; seconds (emulator clock) until every controller got its zero."""
    answer = emu.ask(f"fault {kind} middle")
    t_fault = float(answer.rsplit("t=", 1)[1])
    t_end = time.monotonic() + 5.0
    while time.monotonic() < t_end and not all(b.state.value == "fault" for b in backends):
        _loop(backends, 0.001, [6.0, 6.0, 6.0])
    _loop(backends, 0.05, [6.0, 6.0, 6.0])
    zero = json.loads(emu.ask("status"))["zero_since_s"]
    emu.ask("clear")
    _loop(backends, 0.3, None)
    for b in backends:
        b.reset_fault()
    _loop(backends, 0.3, [6.0, 6.0, 6.0])
    return math.inf if None in zero else max(zero) - t_fault


def run(protocol: str, duration_s: float, rate_hz: float) -> dict[str, Any]:
    import psutil  # type: ignore[import-untyped]

    from rocker_bogie_sim.hal.can_backend import CanBackend
    from rocker_bogie_sim.hal.registry import create_backend
    from rocker_bogie_sim.physics.params import load_params

    params = load_params()
    ids = [1, 2, 3, 4, 5, 6]
    emu = _Emulator(protocol, ids, rate_hz)
    if not emu.ready.startswith("ready"):
        raise RuntimeError(f"emulator did not start: {emu.ready!r}")
    backends = [cast(CanBackend, create_backend(protocol, params, {
        "interface": "udp_multicast", "channel": GROUP, "bitrate": 500000, "ids": side,
        "feedback_timeout_s": TIMEOUT_S, "angle_sensor_id": -1, "send_rate_hz": 100.0})) for side in (ids[:3], ids[3:])]
    try:
        for b in backends:
            b.configure()
        _loop(backends, 0.5, None)
        for b in backends:
            b.activate()
        _loop(backends, 0.5, [6.0, 6.0, 6.0])
        emu.ask("pause")
        _loop(backends, PAUSE_S, [6.0, 6.0, 6.0])
        sent0 = emu.sent()
        recv0 = sum(b.counters["feedback_frames"] for b in backends)
        emu_proc, me = psutil.Process(emu.proc.pid), psutil.Process()
        cpu_e0, cpu_m0 = sum(emu_proc.cpu_times()[:2]), sum(me.cpu_times()[:2])
        t0 = time.monotonic()
        emu.ask("resume")
        _loop(backends, duration_s, [6.0, 6.0, 6.0])
        emu.ask("pause")
        wall = time.monotonic() - t0
        cpu_e, cpu_m = sum(emu_proc.cpu_times()[:2]) - cpu_e0, sum(me.cpu_times()[:2]) - cpu_m0
        _loop(backends, PAUSE_S, [6.0, 6.0, 6.0])
        sent = emu.sent() - sent0
        received = sum(b.counters["feedback_frames"] for b in backends) - recv0
        faults = [str(b.last_fault) for b in backends if b.last_fault]
        bad = sum(b.counters["bad_frames"] for b in backends)
        emu.ask("resume")
        _loop(backends, 0.3, [6.0, 6.0, 6.0])
        latency = {kind: _fault_latency(emu, backends, kind) for kind in ("undervoltage", "silent")}
    finally:
        for b in backends:
            b.close()
        emu.stop()
    per_controller = 3 if protocol == "vesc" else 4
    return {"protocol": protocol, "controllers": len(ids), "frames_per_controller": per_controller,
            "rate_hz": rate_hz, "duration_s": wall, "sent": sent, "received": received, "lost": sent - received,
            "bad_frames": bad, "measured_rate_frames_s": received / wall, "emulator_cpu_share": cpu_e / wall,
            "backends_cpu_share": cpu_m / wall, "faults": faults,
            "feedback_timeout_s": TIMEOUT_S, "fault_to_zero_s": latency}


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog="scripts/bench_can.py",
                                     description="Six emulated CAN controllers streaming to the backends.")
    parser.add_argument("--protocol", choices=("vesc", "odrive"), default="vesc")
    parser.add_argument("--duration", type=float, default=10.0, help="measured window (s), default 10")
    parser.add_argument("--rate-hz", type=float, default=100.0, help="feedback rate per frame kind (100)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(args_list)
    if not only_loopback():
        return _reexec_in_namespace(args_list)
    logging.getLogger("rocker_bogie_sim.hal").setLevel(logging.CRITICAL)  # the faults below are injected
    r = run(args.protocol, args.duration, args.rate_hz)
    if args.json:
        print(json.dumps(r))
        return 0
    n, k = r["controllers"], r["frames_per_controller"]
    print(f"bench_can: {r['protocol']}, {n} controllers x {k} cyclic frames at {r['rate_hz']:g} Hz over "
          f"udp_multicast, {r['duration_s']:.1f} s")
    print(f"  feedback frames sent {r['sent']}, received {r['received']}, lost {r['lost']}, "
          f"undecodable {r['bad_frames']}")
    print(f"  measured rate {r['measured_rate_frames_s']:.1f} frames/s "
          f"({r['measured_rate_frames_s'] / (n * k):.1f} Hz per controller and frame)")
    print(f"  CPU share of one core: emulator {100 * r['emulator_cpu_share']:.1f} % (with its 1 kHz plant), "
          f"backends {100 * r['backends_cpu_share']:.1f} % (two backends, update at 1 kHz, commands at 100 Hz)")
    lat = r["fault_to_zero_s"]
    print(f"  fault -> zero command at all 6 controllers (emulator clock): bus undervoltage "
          f"{1000 * lat['undervoltage']:.1f} ms, silent controller {1000 * lat['silent']:.1f} ms "
          f"(feedback timeout {1000 * r['feedback_timeout_s']:.0f} ms, feedback period {1000 / r['rate_hz']:.0f} ms)")
    if r["faults"]:
        print(f"  backend faults during the run: {'; '.join(r['faults'])}")
    return 0 if r["lost"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
