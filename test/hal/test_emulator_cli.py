"""``rocker-bogie can-emulator`` as a subprocess: the ready line, stdin control, bad input in one line."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from rocker_bogie_sim.cli import main as cli_main

from ..conftest import REPO, only_loopback

EMULATOR = [sys.executable, "-m", "rocker_bogie_sim.hal.emulator"]


def test_ready_line_control_and_stop_on_a_virtual_bus():
    p = subprocess.Popen([*EMULATOR, "--protocol", "odrive", "--interface", "virtual", "--ids", "4,5,6",
                          "--angle-sensor-id", "0x7F0"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                         cwd=REPO)
    assert p.stdout is not None and p.stdin is not None
    assert p.stdout.readline().strip() == \
        "ready can-emulator protocol=odrive interface=virtual channel=rocker_bogie_can ids=4,5,6"
    for line, expect in (("fault error rear", "ok fault error rear t="), ("fault nonsense", "error: fault 'nonsense'"),
                         ("fault delay front 99", "error: fault delay: 99.0 s"), ("clear", "ok clear t="),
                         ("jump", "error: unknown command")):
        p.stdin.write(line + "\n")
        p.stdin.flush()
        assert p.stdout.readline().startswith(expect), line
    p.stdin.write("status\n")
    p.stdin.flush()
    status = json.loads(p.stdout.readline())
    assert status["ids"] == [4, 5, 6] and status["axis_state"] == [1, 1, 1]  # IDLE until asked for closed loop
    out, _ = p.communicate("quit\n", timeout=20)
    assert p.returncode == 0 and out.splitlines()[-1].startswith("stopped {")


def test_duration_and_scheduled_fault():
    p = subprocess.run([*EMULATOR, "--protocol", "vesc", "--interface", "virtual", "--duration", "0.3",
                        "--fault", "0.1:silent:middle"], capture_output=True, text=True, cwd=REPO, timeout=30)
    lines = p.stdout.splitlines()
    assert p.returncode == 0, p.stderr
    assert lines[0].startswith("ready can-emulator protocol=vesc") and lines[1].startswith("ok fault silent middle")
    stopped = json.loads(lines[-1].removeprefix("stopped "))
    assert stopped["frames_tx"] > 0


@pytest.mark.parametrize(("args", "message"), [
    (["--protocol", "vesc", "--interface", "virtual", "--ids", "1,2"], "ids [1, 2]: give 3 (or 6) different ids"),
    (["--protocol", "odrive", "--interface", "virtual", "--ids", "1,2,99"], "different ids 0 ... 63"),
    (["--protocol", "vesc", "--interface", "virtual", "--fault", "1:melt"], "--fault kind 'melt' is unknown"),
    (["--protocol", "vesc", "--interface", "nosuchbus"], "cannot open CAN bus interface 'nosuchbus'"),
    (["--protocol", "odrive", "--model", "spatial", "--interface", "virtual", "--ids", "1,2,3,4"],
     "ids [1, 2, 3, 4]: give 10 different ids 0 ... 63 (six drive controllers"),
    (["--protocol", "vesc", "--interface", "virtual", "--feedback-rate-hz", "0"],
     "argument --feedback-rate-hz: '0' is out of range [1, 1000]"),
])
def test_bad_input_is_one_line_exit_2(args, message):
    p = subprocess.run([*EMULATOR, *args], capture_output=True, text=True, cwd=REPO, timeout=30)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and message in p.stderr, p.stderr


def test_registered_in_the_rocker_bogie_command(capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main(["can-emulator", "--help"])
    assert exc.value.code == 0
    assert "--protocol" in capsys.readouterr().out


@pytest.mark.dds
@pytest.mark.skipif(not only_loopback(), reason="udp_multicast needs the loopback-only namespace")
def test_bench_loses_no_frame():
    import importlib.util

    path = REPO / "scripts" / "bench_can.py"
    spec = importlib.util.spec_from_file_location("bench_can", path)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    r = bench.run("vesc", 1.0, 100.0)
    assert r["sent"] >= 6 * 3 * 90 and r["lost"] == 0 and r["bad_frames"] == 0
