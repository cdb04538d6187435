"""The plant node's core without DDS: checks, tick statistics, outputs, and ticks of a real sim backend."""

from __future__ import annotations

import math
from typing import Any

import pytest

from rocker_bogie_sim import params_schema as schema
from rocker_bogie_sim.hal import Backend, Feedback, State, WheelFeedback, available
from rocker_bogie_sim.hal.checks import (
    backend_options,
    change_problem,
    command_volts,
    range_problem,
    startup_problem,
    validate_command,
)
from rocker_bogie_sim.hal.outputs import (
    IN_CONTACT_N,
    SIM_VARIANCE,
    UNMEASURED_VARIANCE,
    WHEEL_BASE_M,
    WHEEL_BASE_M_S,
    WHEEL_PITCH_VARIANCE,
    WHEEL_SLIP_FRACTION,
    OutputBuilder,
    from_snapshot,
)
from rocker_bogie_sim.hal.plant_core import PlantConfigError, PlantCore, start_backend
from rocker_bogie_sim.hal.ticks import PacedClock, TickStats
from rocker_bogie_sim.physics.params import RoverParams
from rocker_bogie_sim.physics.plant import JOINTS

WHEELS = ["front", "middle", "rear"]
NAN, INF = math.nan, math.inf


def config(**changes: Any) -> dict[str, Any]:
    cfg = {name: o.default for name, o in schema.PLANT.items()}
    cfg.update(changes)
    return cfg


@pytest.mark.parametrize(("names", "volts", "why"), [
    (WHEELS, [NAN, 1.0, 1.0], "volts[0] = nan is not finite"),
    (WHEELS, [1.0, INF, 1.0], "volts[1] = inf is not finite"),
    (WHEELS, [1.0, 1.0], "names has 3 entries but volts has 2"),
    (["front", "middle"], [1.0, 1.0], "expected 3 wheels (front, middle, rear), got 2"),
    (["front", "middle", "left"], [1.0, 1.0, 1.0], "unknown wheel 'left'; allowed: front, middle, rear"),
    (["front", "front", "rear"], [1.0, 1.0, 1.0], "wheel names repeat: front, front, rear"),
    ([], [], "expected 3 wheels (front, middle, rear), got 0"),
])
def test_malformed_commands_are_refused_with_one_line(names, volts, why):
    assert validate_command(names, volts) == why


def test_a_valid_command_is_put_in_wheel_order_and_clamped():
    assert validate_command(["rear", "front", "middle"], [3.0, 1e9, -1e9]) is None
    assert command_volts(["rear", "front", "middle"], [3.0, 1e9, -1e9], 12.0) == [12.0, -12.0, 3.0]


@pytest.mark.parametrize(("name", "value", "why"), [
    ("can.bitrate", 5, "parameter 'can.bitrate' = 5 is out of range [10000, 1000000]"),
    ("can.bitrate", 2_000_000, "parameter 'can.bitrate' = 2000000 is out of range [10000, 1000000]"),
    ("can.send_rate_hz", 0.0, "parameter 'can.send_rate_hz' = 0.0 is out of range [1, 1000]"),
    ("can.feedback_timeout_s", 60.0, "parameter 'can.feedback_timeout_s' = 60.0 is out of range [0.01, 10]"),
    ("physics_rate_hz", 5.0, "parameter 'physics_rate_hz' = 5.0 is out of range [100, 10000]"),
    ("x_rear_m", NAN, "parameter 'x_rear_m' = nan is out of range [-1000, 1000]"),
    ("voltage_limit", 12, "parameter 'voltage_limit' = 12 is out of range [0, 48]"),  # an int for a double
    ("command_queue_depth", True, "parameter 'command_queue_depth' = True is out of range [1, 10000]"),
    ("voltage_limit", 24.0, None),
    ("can.angle_sensor_id", 0x7FF, None),
])
def test_range_problem_names_the_parameter_and_its_range(name, value, why):
    assert range_problem(name, value) == why


def test_changes_while_running():
    assert change_problem("physics_rate_hz", 500.0) == "'physics_rate_hz' is fixed while the plant runs"
    assert change_problem("use_sim_time", True).startswith("'use_sim_time' stays false: the plant is the clock")
    assert change_problem("command_timeout_s", 0.0) == \
        "parameter 'command_timeout_s' = 0.0 is out of range [0.01, 60]"
    assert change_problem("voltage_limit", 6.0) is None
    assert change_problem("use_sim_time", False) is None


@pytest.mark.parametrize(("changes", "why"), [
    ({}, None),
    ({"publish_rate_hz": 500.0, "physics_rate_hz": 200.0},
     "parameter 'publish_rate_hz' = 500 must not exceed physics_rate_hz = 200"),
    ({"backend": "warp"}, "parameter 'backend' = 'warp' is unknown; available: "),
    ({"can.ids": [1, 2]}, "parameter 'can.ids' has 2 entries, expected 3 (front, middle, rear)"),
    ({"can.ids": [1, 1, 2]}, "parameter 'can.ids' = [1, 1, 2] must be distinct ids >= 0"),
    ({"can.bitrate": 9999}, "parameter 'can.bitrate' = 9999 is out of range [10000, 1000000]"),
])
def test_startup_problems(changes, why):
    problem = startup_problem(config(**changes), available())
    assert problem == why if why is None or not why.endswith(": ") else problem.startswith(why)


def test_backend_options_carry_the_can_parameters_without_prefix():
    options = backend_options(config(**{"can.bitrate": 250000}), simulated=False)
    assert options == {**{k: o.default for k, o in schema.CAN.items()}, "bitrate": 250000}
    assert backend_options(config(), simulated=True) == {"terrain": "flat", "physics_rate_hz": 1000.0,
                                                          "x_rear_m": 0.0, "supply_v": 12.0}


def test_tick_stats_jitter_late_ticks_and_the_status_window():
    s = TickStats(0.01, now_s=0.0, backend_t_s=0.0)
    for now in (0.0, 0.01, 0.0225, 0.0325):  # the third tick 2.5 ms late
        s.tick(now)
    assert s.ticks == 3 and s.late == 1
    assert not s.status_due(0.5) and s.status_due(1.0)
    assert s.real_time_factor(0.5, 2.0) == 4.0
    assert s.close_window(1.0, 4.0) == 4.0
    assert math.isclose(s.p50_ms, 0.0, abs_tol=1e-9) and math.isclose(s.p99_ms, 2.5)
    assert s.overrun() == 1 and s.overruns == 1
    assert s.close_window(2.0, 5.0) == 1.0 and s.p99_ms == 0.0  # a new window: no jitter yet


def test_paced_clock_targets_and_catch_up():
    c = PacedClock(real_time_factor=4.0, steps_per_tick=10.0)
    c.sync(100.0, 2.0)
    assert c.target(100.5) == 4.0
    assert c.max_steps() == 400  # ten ticks' worth at 4x
    assert PacedClock(0.01, 1.0).max_steps() == 1


def test_snapshot_outputs(params: RoverParams):
    cfg = config()
    backend = start_backend(params, cfg)
    try:
        backend.write([9.5, 9.5, 9.5])
        backend.update(0.3, 1000)
        fb = backend.read()
    finally:
        backend.close()
    s = fb.snapshot
    assert s is not None
    out = OutputBuilder(params).build(fb)
    assert out == from_snapshot(s)
    assert out.joints.names == list(JOINTS) and out.joints.velocity == s.joint_velocity
    assert out.contacts is not None and not out.contacts.estimated
    assert out.contacts.in_contact == [f > IN_CONTACT_N for f in s.normal_force] == [True, True, True]
    o = out.odometry
    assert o is not None and (o.x_m, o.z_m, o.pitch_rad) == (s.x_G, s.y_G, s.pitch)
    # the body-frame velocity has the speed of the CoM
    assert math.isclose(math.hypot(o.v_forward_m_s, o.v_up_m_s), math.hypot(s.v_Gx, s.v_Gy), rel_tol=1e-12)
    assert o.v_forward_m_s > 0.05
    assert out.motors.voltage_v == s.voltage and out.problem is None
    # Ground truth: a small documented variance on every axis, not zeros.
    for cov in (o.pose_covariance, o.twist_covariance):
        assert len(cov) == 36
        assert [cov[7 * k] for k in range(6)] == [SIM_VARIANCE] * 6 and SIM_VARIANCE > 0.0
        assert all(c == 0.0 for k, c in enumerate(cov) if k % 7)  # off the diagonal


def _reading(t_s: float, speed: float = 1.0, current: float = 0.5) -> Feedback:
    wheels = tuple(WheelFeedback(position_rad=0.0, velocity_rad_s=speed, current_a=current, bus_voltage_v=12.0,
                                 temperature_c=30.0) for _ in WHEELS)
    return Feedback(t_s=t_s, wheels=wheels, commanded_v=(6.0, 6.0, 6.0))


def test_measured_outputs_integrate_odometry_and_estimate_contacts(params: RoverParams):
    b = OutputBuilder(params)
    first = b.measured(_reading(10.0, current=NAN))
    assert first.odometry is None and first.contacts is None  # nothing finite yet
    assert first.motors.voltage_v == [6.0, 6.0, 6.0]
    b.measured(_reading(10.0))
    out = b.measured(_reading(11.0))
    assert out.odometry is not None
    assert math.isclose(out.odometry.x_m, params.wheel_radius_m * 1.0, rel_tol=1e-9)
    assert out.odometry.v_up_m_s == 0.0
    assert out.contacts is not None and out.contacts.estimated
    assert all(math.isnan(v) for v in out.contacts.slip_m_s)
    assert math.isclose(out.motors.torque_nm[0], 0.5 * params.motor.gear_ratio * params.motor.torque_constant_nm_per_a)
    assert b.measured(_reading(10.5)).odometry == out.odometry  # an older reading does not move it back


def test_wheel_odometry_covariance_grows_with_the_path_driven(params: RoverParams):
    b = OutputBuilder(params)
    b.measured(_reading(0.0))
    start = b.measured(_reading(0.0)).odometry
    assert start is not None
    assert start.pose_covariance[0] == WHEEL_BASE_M ** 2  # nothing driven yet
    forward = b.measured(_reading(10.0)).odometry  # 10 s at 1 rad/s
    b.measured(_reading(10.0, speed=-1.0))
    back = b.measured(_reading(20.0, speed=-1.0)).odometry  # driven back: x returns, the path still grows
    assert back is not None and abs(back.x_m) < 1e-9
    assert forward is not None
    s1 = 10.0 * params.wheel_radius_m
    assert math.isclose(forward.pose_covariance[0], (WHEEL_BASE_M + WHEEL_SLIP_FRACTION * s1) ** 2, rel_tol=1e-9)
    assert math.isclose(back.pose_covariance[0], (WHEEL_BASE_M + WHEEL_SLIP_FRACTION * 2 * s1) ** 2, rel_tol=1e-9)
    for cov in (forward.pose_covariance, back.pose_covariance):
        x, y, z, roll, pitch, yaw = (cov[7 * k] for k in range(6))
        assert x == y == z and pitch == WHEEL_PITCH_VARIANCE and roll == yaw == UNMEASURED_VARIANCE
    assert math.isclose(forward.twist_covariance[0],
                        (WHEEL_BASE_M_S + WHEEL_SLIP_FRACTION * params.wheel_radius_m) ** 2, rel_tol=1e-9)


class Log(list):
    def __call__(self, level: str, message: str) -> None:
        self.append((level, message))


def test_sim_core_drives_watches_and_resets(params: RoverParams):
    cfg = config(real_time_factor=1.0)
    backend = start_backend(params, cfg)
    log = Log()
    core = PlantCore(params, cfg, backend, now_s=0.0, log=log)
    try:
        # Idle (0 V, no commands) is normal: OK with a message, not WARN.
        assert core.diagnostics(1.0)[:2] == ("OK", "idle: no wheel_voltages yet, motors at 0 V")
        assert core.startup_line().startswith(f"plant up: backend sim ({backend.plant.model.engine} equations), "
                                              f"terrain flat, physics 1000 Hz, publishing 100 Hz")
        assert core.command(WHEELS, [9.5, 9.5, 9.5], now_s=0.0)
        assert not core.command(WHEELS, [NAN, 9.5, 9.5], now_s=0.0)
        assert not core.command(WHEELS, [9.5, 9.5], now_s=0.0)
        assert (core.accepted, core.rejected) == (1, 2)
        assert [m for _, m in log if m.startswith("rejected")] == \
            ["rejected wheel_voltages (1 so far): volts[0] = nan is not finite"]  # the second one is throttled
        out = None
        for k in range(1, 41):  # 0.4 s: commands keep coming
            core.command(WHEELS, [9.5, 9.5, 9.5], now_s=k * 0.01)
            out, new_fault = core.tick(k * 0.01)
            assert not new_fault
        assert out is not None and out.odometry is not None and out.odometry.v_forward_m_s > 0.05
        assert out.motors.voltage_v == [9.5, 9.5, 9.5]
        assert math.isclose(backend.time_s, 0.4, abs_tol=0.011)
        assert not core.watchdog_active
        assert core.diagnostics(1.0)[:2] == ("OK", "running")
        for k in range(41, 93):  # 0.52 s of ticks without a command: longer than the timeout
            out, _ = core.tick(k * 0.01)
        assert core.watchdog_active and out is not None and out.motors.voltage_v == [0.0, 0.0, 0.0]
        assert ("warning", "no wheel_voltages for 0.5 s: motors at 0 V") in log
        level, message, values = core.diagnostics(1.0)
        assert (level, message) == ("OK", "idle: no wheel_voltages for 0.5 s, motors at 0 V")
        assert values["commands_rejected"] == "2" and values["watchdog_active"] == "True"
        t_s = backend.time_s
        rtf, fields = core.status(1.0)  # the window started at 0 s
        assert rtf == t_s and fields["sim_time"] == t_s and fields["real_time_factor"] == t_s
        assert fields["commands_accepted"] == 41 and fields["ticks"] == 91 and fields["watchdog_active"]
        assert fields["overruns"] == 0
        t_before = core.stamp_time()
        assert core.reset(2.0) == (True, "rover back at x_rear = 0 m (reset 1): the odometry pose jumps, the "
                                         "stamps run on")
        assert backend.time_s == 0.0 and core.stamp_time() == t_before  # the stamps do not go back
        assert core.diagnostics(1.0)[2]["resets"] == "1"
        core.command(WHEELS, [9.5, 9.5, 9.5], now_s=2.0)
        core.tick(2.01)
        core.tick(2.02)
        assert core.stamp_time() > t_before
    finally:
        backend.close()


class FaultyBackend(Backend):
    """Hardware-like: feedback on demand, a fault when told, recovery when the cause is gone."""

    name = "faulty"

    def __init__(self) -> None:
        super().__init__()
        self.now = 0.0
        self.cause: str | None = None
        self.written: list[tuple[float, float, float]] = []

    @classmethod
    def from_options(cls, params: RoverParams, options: dict[str, Any]) -> FaultyBackend:
        return cls()

    def _write(self, volts: tuple[float, ...]) -> None:
        self.written.append(volts)

    def _update(self, t_s: float, max_steps: int) -> bool:
        self.now = t_s
        if self.cause is not None:
            self._enter_fault(self.cause)
        return False

    def _read(self) -> Feedback:
        return _reading(self.now)

    def _zero_outputs(self) -> None:
        self.written.append((0.0, 0.0, 0.0))

    def _time(self) -> float:
        return self.now

    def _can_recover(self) -> bool:
        return self.cause is None


def test_a_fault_holds_the_wheels_until_reset_and_a_new_command(params: RoverParams):
    backend = FaultyBackend()
    backend.configure()
    backend.activate()
    log = Log()
    core = PlantCore(params, config(backend="faulty"), backend, now_s=0.0, log=log)
    core.command(WHEELS, [5.0, 5.0, 5.0], now_s=0.0)
    core.tick(0.01)
    assert backend.written[-1] == (5.0, 5.0, 5.0)
    backend.cause = "middle: feedback is 0.3 s old"
    assert core.tick(0.02)[1] is True  # the new fault is reported once
    assert core.tick(0.03)[1] is False
    assert backend.state is State.FAULT
    assert core.diagnostics(1.0)[:2] == ("ERROR", "fault: middle: feedback is 0.3 s old")
    assert core.reset_fault() == (False, "fault persists: middle: feedback is 0.3 s old")
    backend.cause = None
    assert core.reset_fault() == (True, "fault cleared (middle: feedback is 0.3 s old); motors at 0 V until the "
                                         "next command")
    core.tick(0.04)
    assert backend.written[-1] == (0.0, 0.0, 0.0) and core.watchdog_active
    assert core.reset(0.05) == (False, "backend 'faulty' drives real wheels: the rover cannot be put back; "
                                       "~/reset_fault clears a fault")
    values = core.diagnostics(1.0)[2]
    assert values["front_bus_voltage_v"] == "12.00" and values["backend_state"] == "active"


def test_start_backend_refuses_real_time_factor_for_hardware(params: RoverParams):
    with pytest.raises(PlantConfigError, match=r"^parameter 'real_time_factor' = 2: backend 'vesc' runs in real "
                                               r"time \(1.0 only\)$"):
        start_backend(params, config(backend="vesc", real_time_factor=2.0))


def test_realtime_priority_puts_only_the_calling_thread_on_sched_fifo_or_says_why_not():
    import os
    import threading

    from rocker_bogie_sim.hal.ticks import use_realtime_priority

    assert use_realtime_priority(0) is None
    result: dict[str, object] = {}

    def worker(priority: int) -> None:  # a thread of its own, ended at once: nothing stays on SCHED_FIFO
        result["problem"] = use_realtime_priority(priority)
        result["policy"] = os.sched_getscheduler(threading.get_native_id())

    for priority in (10, 100):
        t = threading.Thread(target=worker, args=(priority,))
        t.start()
        t.join()
        problem = result["problem"]
        if priority == 100:  # beyond SCHED_FIFO's 1 ... 99: refused, and said so in one line
            assert isinstance(problem, str) and "realtime_priority 100" in problem and "\n" not in problem
            assert result["policy"] == os.SCHED_OTHER
        elif problem is None:  # permitted here (root): that thread alone
            assert result["policy"] == os.SCHED_FIFO
        else:
            assert "not permitted" in str(problem) and result["policy"] == os.SCHED_OTHER
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the test's own thread is untouched
