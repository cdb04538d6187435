"""``rocker-bogie can-emulator``: the emulator in real time, controlled on stdin (see ``hal/can_cli.py``)."""

from __future__ import annotations

import json
import queue
import signal
import sys
import threading
import time
from typing import Any

from ...params_schema import CAN
from ..can_bus import default_channel, open_bus
from .core import FAULT_KINDS, CanEmulator, EmulatorError


def _stdin_lines(out: queue.Queue[str | None]) -> None:
    for line in sys.stdin:
        out.put(line.strip())
    out.put(None)


def _control(emu: CanEmulator, line: str) -> tuple[str, bool]:
    """Apply one stdin command; returns (the answer line, whether to stop)."""
    words = line.split()
    if not words:
        return "", False
    cmd = words[0]
    try:
        if cmd == "quit":
            return "ok quit", True
        if cmd == "status":
            return json.dumps(emu.status()), False
        if cmd == "clear":
            emu.clear()
            return f"ok clear t={emu.t_s:.6f}", False
        if cmd in ("pause", "resume"):
            emu.paused = cmd == "pause"
            return f"ok {cmd} t={emu.t_s:.6f}", False
        if cmd == "fault" and len(words) >= 2:
            wheel = words[2] if len(words) > 2 else "all"
            value = float(words[3]) if len(words) > 3 else None
            emu.inject(words[1], wheel, value)
            return f"ok fault {words[1]} {wheel} t={emu.t_s:.6f}", False
    except (EmulatorError, ValueError) as exc:
        return f"error: {exc}", False
    return f"error: unknown command {line!r}; use fault, clear, status, pause, resume, quit", False


def run_cli(args: Any) -> int:
    """``rocker-bogie can-emulator``: run in real time until quit, SIGINT/SIGTERM or --duration."""
    from ...errors import RockerBogieError
    from ...physics.params import load_params

    params3d = None
    try:
        if args.model == "spatial":
            from ...physics.spatial.params3d import load_params3d
            from .spatial import default_ids
            params3d = load_params3d(args.config)
            params = params3d.planar
            ids = default_ids(params3d) if args.ids == list(CAN["ids"].default) else args.ids  # not given: the config's
        else:
            params = load_params(args.config)
            ids = args.ids
        channel = args.channel or default_channel(args.interface)
        faults = sorted(args.fault)
        for _, kind, _, _ in faults:
            if kind != "clear" and kind not in FAULT_KINDS:
                raise EmulatorError(f"--fault kind '{kind}' is unknown; use {', '.join(FAULT_KINDS)} or clear")
        bus = open_bus(args.interface, channel, args.bitrate)
    except (RockerBogieError, EmulatorError) as exc:
        print(f"rocker-bogie can-emulator: error: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()

    def _on_signal(signum: int, frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, _on_signal)
    signal.signal(signal.SIGINT, _on_signal)
    try:
        kwargs: dict[str, Any] = {
            "terrain": args.terrain, "x_rear_m": args.x_rear, "feedback_rate_hz": args.feedback_rate_hz,
            "heartbeat_rate_hz": args.heartbeat_rate_hz, "angle_sensor_id": args.angle_sensor_id, "seed": args.seed}
        if params3d is not None:
            from .spatial import SpatialCanEmulator
            emu: CanEmulator = SpatialCanEmulator(args.protocol, bus, params3d, ids, **kwargs)
        else:
            emu = CanEmulator(args.protocol, bus, params, ids, **kwargs)
    except (RockerBogieError, EmulatorError) as exc:
        bus.shutdown()
        print(f"rocker-bogie can-emulator: error: {exc}", file=sys.stderr)
        return 2
    lines: queue.Queue[str | None] = queue.Queue()
    threading.Thread(target=_stdin_lines, args=(lines,), daemon=True).start()
    model = " model=spatial" if params3d is not None else ""
    print(f"ready can-emulator protocol={args.protocol}{model} interface={args.interface} channel={channel} "
          f"ids={','.join(str(i) for i in ids)}", flush=True)
    code = 0
    t0 = time.monotonic()
    tick = 0.001
    try:
        while not stop.is_set():
            now = time.monotonic() - t0
            while faults and faults[0][0] <= now:
                _, kind, wheel, value = faults.pop(0)
                emu.inject(kind, wheel, value)
                print(f"ok fault {kind} {wheel} t={emu.t_s:.6f}", flush=True)
            emu.step(now)
            while True:
                try:
                    line = lines.get_nowait()
                except queue.Empty:
                    break
                if line is None:  # stdin closed: keep running (a pipe may be closed on purpose)
                    break
                answer, quit_now = _control(emu, line)
                if answer:
                    print(answer, flush=True)
                if quit_now:
                    stop.set()
            if args.duration is not None and now >= args.duration:
                break
            time.sleep(max(0.0, tick - (time.monotonic() - t0 - now)))
    except EmulatorError as exc:
        print(f"rocker-bogie can-emulator: error: {exc}", file=sys.stderr)
        code = 1
    finally:
        bus.shutdown()
        print("stopped " + json.dumps({"t": round(emu.t_s, 3), **emu.counters}), flush=True)
    return code
