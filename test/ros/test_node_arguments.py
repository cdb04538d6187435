"""Every node and the CAN emulator with --help and with one bad value of each option or parameter:
status 2, one line on stderr naming it, no traceback. The issue's examples and --help run the
installed executables; the sweep of every option runs each main() in this process (real rclpy)."""

from __future__ import annotations

import signal
import subprocess
import sys
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from ..conftest import VENV

LIB = VENV / "lib" / "rocker_bogie_sim"
NEEDS_SETUP = pytest.mark.skipif(not (LIB / "plant").exists(), reason="run `make setup` first")
EMULATOR = [sys.executable, "-m", "rocker_bogie_sim.cli", "can-emulator", "--protocol", "vesc", "--interface",
            "virtual"]


def run_all(cases: list[tuple[list[str], str]]) -> list[str]:
    """Run every (command, expected text) at once; the problems found, one line each."""
    def one(case: tuple[list[str], str]) -> str | None:
        cmd, expect = case
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
        lines = p.stderr.splitlines()
        if p.returncode != 2 or len(lines) != 1 or expect not in p.stderr or "Traceback" in p.stderr:
            return f"{cmd[1:]}: status {p.returncode}, stderr {p.stderr[-600:]!r}"
        return None

    with ThreadPoolExecutor(max_workers=4) as pool:
        return [r for r in pool.map(one, cases) if r is not None]


def ros(node: str, *params: str) -> list[str]:
    cmd = [str(LIB / node), "--ros-args"]
    for p in params:
        cmd += ["-p", p]
    return cmd


COMMON = [  # every node: malformed ROS arguments, a params file that is not there, an unknown argument
    (["--ros-args", "-p", "backend:="], "Couldn't parse parameter override rule: '-p backend:='"),
    (["--ros-args", "--params-file", "/nonexistent.yaml"], "Couldn't parse params file: '--params-file "
                                                            "/nonexistent.yaml'"),
    (["--ros-args", "-p"], "Couldn't parse trailing -p flag"),
    (["--bogus"], "unrecognized arguments: --bogus"),
    (["--ros-args", "-p", "use_sim_time:=maybe"], "parameter 'use_sim_time'"),
]

PLANT = [
    ("rover_config:=/nonexistent.yaml", "/nonexistent.yaml"),
    ("terrain:=bump", "unknown terrain kind 'bump'"),
    ("x_rear_m:=nan", "parameter 'x_rear_m' = nan is out of range"),
    ("physics_rate_hz:=5.0", "parameter 'physics_rate_hz' = 5.0 is out of range"),
    ("publish_rate_hz:=0.0", "parameter 'publish_rate_hz' = 0.0 is out of range"),
    ("command_timeout_s:=-1.0", "parameter 'command_timeout_s' = -1.0 is out of range"),
    ("voltage_limit:=inf", "parameter 'voltage_limit' = inf is out of range"),
    ("voltage_limit:=49", "parameter 'voltage_limit' = 49.0 is out of range [0, 48]"),  # an integer too
    ("voltage_limit:=abc", "parameter 'voltage_limit' = 'abc' is out of range [0, 48]"),
    ("backend:=warp", "parameter 'backend' = 'warp' is unknown"),
    ("real_time_factor:=0.0", "parameter 'real_time_factor' = 0.0 is out of range"),
    ("command_queue_depth:=0", "parameter 'command_queue_depth' = 0 is out of range"),
    ("can.interface:=5", "parameter 'can.interface'"),
    ("can.channel:=[1]", "parameter 'can.channel'"),
    ("can.bitrate:=5", "parameter 'can.bitrate' = 5 is out of range"),
    ("can.ids:=[]", "parameter 'can.ids' = []: an empty list has no type; give a value like [1, 2, 3]"),
    ("can.feedback_timeout_s:=0.0", "parameter 'can.feedback_timeout_s' = 0.0 is out of range"),
    ("can.angle_sensor_id:=-2", "parameter 'can.angle_sensor_id' = -2 is out of range"),
    ("can.send_rate_hz:=0.0", "parameter 'can.send_rate_hz' = 0.0 is out of range"),
    ("use_sim_time:=true", "parameter 'use_sim_time' = true: the plant is the clock"),
]
CONTROLLER = [
    ("rover_config:=/nonexistent.yaml", "/nonexistent.yaml"),
    ("rate_hz:=0.0", "parameter 'rate_hz' = 0.0 must be a finite number in (0, 10000]"),
    ("rate_hz:=20000", "parameter 'rate_hz' = 20000.0 must be a finite number in (0, 10000]"),  # an integer too
    ("kp:=nan", "parameter 'kp' = nan must be a finite number >= 0"),
    ("ki:=-1.0", "parameter 'ki' = -1.0 must be a finite number >= 0"),
    ("voltage_limit:=abc", "parameter 'voltage_limit'"),
    ("cmd_timeout_s:=inf", "parameter 'cmd_timeout_s' = inf must be a finite number >= 0"),
    ("joint_states_timeout_s:=0.0", "parameter 'joint_states_timeout_s' = 0.0 must be a finite number > 0"),
    ("stamped:=maybe", "parameter 'stamped'"),
    ("mode:=fast", "parameter 'mode' = 'fast' is unknown: use one of open, speed, coordinated, traction, climb"),
    ("imu_timeout_s:=-1.0", "parameter 'imu_timeout_s' = -1.0 must be a finite number > 0"),
]
TELEOP = [
    ("speed:=nan", "parameter 'speed' = nan must be a number in [0, 10]"),
    ("speed:=abc", "parameter 'speed'"),
    ("key_timeout_s:=0.0", "parameter 'key_timeout_s' = 0.0 must be a number in [0.01, 60]"),
]
RECORDER = [
    (["--storage", "bogus"], "argument -s/--storage: invalid choice: 'bogus'"),
    (["--topics", "bad topic!"], "--topics 'bad topic!': Invalid topic name"),
    (["--split-size", "0"], "--split-size must be positive"),
    (["--split-duration", "inf"], "--split-duration must be positive"),
    (["--queue-size", "0"], "--queue-size must be at least 1"),
    (["--flush-interval", "nan"], "--flush-interval must be 0.01 ... 3600 s"),
    (["--meta", "novalue"], "--meta 'novalue': use KEY=VALUE"),
    (["--executor", "threads"], "argument --executor: invalid choice: 'threads'"),
    (["--depth", "-5"], "--depth -5: must be 1 ... 1000000"),
    (["--depth", "x"], "argument --depth: invalid int value: 'x'"),
]
EMULATOR_CASES = [
    (["--protocol", "can"], "argument --protocol: invalid choice: 'can'"),
    (["--bitrate", "x"], "argument --bitrate: not an integer: 'x'"),
    (["--bitrate", "-5"], "argument --bitrate: '-5' is out of range [10000, 1e+06]"),
    (["--ids", "1,2"], "ids [1, 2]: give 3 (or 6) different ids"),
    (["--angle-sensor-id", "0x800"], "argument --angle-sensor-id: '0x800' is out of range [-1, 2047]"),
    (["--feedback-rate-hz", "0"], "argument --feedback-rate-hz: '0' is out of range [1, 1000]"),
    (["--heartbeat-rate-hz", "nan"], "argument --heartbeat-rate-hz: 'nan' is out of range"),
    (["--terrain", "bump"], "unknown terrain kind 'bump'"),
    (["--x-rear", "nan"], "argument --x-rear: 'nan' is out of range"),
    (["--config", "/nonexistent.yaml"], "/nonexistent.yaml"),
    (["--duration", "nan"], "argument --duration: 'nan' is out of range [0.001, 1e+09]"),  # ran forever
    (["--duration", "-1"], "argument --duration: '-1' is out of range"),
    (["--fault", "nan:silent"], "--fault 'nan:silent': use T:KIND[:WHEEL[:VALUE]]"),
    (["--seed", "x"], "argument --seed: invalid int value: 'x'"),
]


ISSUE_EXAMPLES = [  # the installed executables, as a user runs them
    (ros("plant", "can.ids:=[]"), "parameter 'can.ids' = []"),  # was ParameterUninitializedException
    (ros("plant", "backend:="), "Couldn't parse parameter override rule: '-p backend:='"),  # was RCLError, 1
    ([str(LIB / "plant"), "--ros-args", "--params-file", "/nonexistent.yaml"], "Couldn't parse params file"),
    ([str(LIB / "recorder"), "--depth", "-5"], "--depth -5: must be 1 ... 1000000"),  # was RCLError
    ([str(LIB / "recorder"), "--topics", "bad topic!"], "--topics 'bad topic!': Invalid topic name"),
    ([*EMULATOR, "--duration", "nan"], "argument --duration: 'nan' is out of range"),  # never stopped
]


@NEEDS_SETUP
@pytest.mark.dds
def test_the_issue_examples_are_one_line_exit_2():
    assert run_all(ISSUE_EXAMPLES) == []


@NEEDS_SETUP
@pytest.mark.dds
@pytest.mark.parametrize("node", ["plant", "controller", "teleop", "recorder"])
def test_help_prints_the_usage(node):
    p = subprocess.run([str(LIB / node), "--help"], capture_output=True, text=True, timeout=60,
                       stdin=subprocess.DEVNULL)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("usage: ") and p.stderr == "", p.stdout + p.stderr


@pytest.fixture
def in_process(monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]) -> Callable[..., list[str]]:
    """Run a node's or the emulator's main() here, once per (argv, expected text): the problems found.

    A node that starts instead of refusing fails the test at once (its spin is replaced), an
    emulator run stops after 50 ms (--duration 0.05 before the case's own options); the signal
    handlers are restored after each run."""
    import rclpy

    def started(*_: Any, **__: Any) -> None:
        raise AssertionError("the node started")

    monkeypatch.setattr(rclpy, "spin", started)
    monkeypatch.setattr("rocker_bogie_sim.ros.recorder_node.make_executor", started)

    def run(main: Callable[[list[str]], int], cases: list[tuple[list[str], str]]) -> list[str]:
        problems = []
        for argv, expect in cases:
            handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
            try:
                code = main(argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 1
            finally:
                for sig, handler in handlers.items():
                    signal.signal(sig, handler)
            err = capfd.readouterr().err
            if code != 2 or len(err.splitlines()) != 1 or expect not in err or "Traceback" in err:
                problems.append(f"{argv}: status {code}, stderr {err[-600:]!r}")
        return problems

    return run


def with_params(prog: str, cases: list[tuple[str, str]]) -> list[tuple[list[str], str]]:
    return [([prog, "--ros-args", "-p", p], expect) for p, expect in cases] + \
        [([prog, *args], expect) for args, expect in COMMON]


@pytest.mark.dds
def test_every_bad_plant_parameter_is_one_line(in_process):
    from rocker_bogie_sim.ros.plant_node import main

    assert in_process(main, with_params("plant", PLANT)) == []


@pytest.mark.dds
def test_every_bad_controller_parameter_is_one_line(in_process):
    from rocker_bogie_sim.ros.controller_node import main

    assert in_process(main, with_params("controller", CONTROLLER)) == []


@pytest.mark.dds
def test_every_bad_teleop_parameter_is_one_line(in_process):
    from rocker_bogie_sim.ros.teleop_node import main

    assert in_process(main, with_params("teleop", TELEOP)) == []


@pytest.mark.dds
def test_every_bad_recorder_option_is_one_line_and_records_nothing(in_process, tmp_path: Path):
    from rocker_bogie_sim.ros.recorder_node import main

    out = tmp_path / "bag"
    cases = [(["recorder", "-o", str(out), *args], expect) for args, expect in RECORDER + COMMON[:4]]
    assert in_process(main, cases) == []
    assert not out.exists()


def test_every_bad_emulator_option_is_one_line(in_process):
    from rocker_bogie_sim.cli import main

    cases = [(["can-emulator", "--protocol", "vesc", "--interface", "virtual", "--duration", "0.05", *args], expect)
             for args, expect in EMULATOR_CASES]
    assert in_process(main, cases) == []
