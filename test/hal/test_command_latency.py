"""A command reaches the physics within one physics step of its arrival (sim backend, no DDS): the physics
is advanced to the first step boundary at or after the arrival and the command acts from there."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from rocker_bogie_sim import params_schema as schema
from rocker_bogie_sim.hal.plant_core import PlantCore, start_backend
from rocker_bogie_sim.physics.params import RoverParams
from rocker_bogie_sim.physics.plant import SimPlant
from rocker_bogie_sim.physics.terrain import parse_terrain

WHEELS = ["front", "middle", "rear"]


def core_for(params: RoverParams, **changes: Any) -> PlantCore:
    cfg = {name: o.default for name, o in schema.PLANT.items()}
    cfg.update(changes)
    return PlantCore(params, cfg, start_backend(params, cfg), now_s=0.0, log=lambda level, text: None)


def test_a_command_acts_from_the_first_physics_step_after_its_arrival(params: RoverParams):
    core = core_for(params)
    try:
        core.tick(0.0)  # the paced clock starts at the first tick
        core.tick(0.01)  # 10 ms of physics at 0 V
        core.command(WHEELS, [9.5, 9.5, 9.5], now_s=0.0137)
        assert math.isclose(core.backend.time_s, 0.014, abs_tol=1e-9)  # the boundary at or after 13.7 ms
        core.tick(0.05)
        # The same plant stepped by hand: 0 V up to 14 ms, 9.5 V from there. (Applying the command at the next
        # tick, as before, would have driven the whole 10-20 ms batch at 9.5 V: 4 ms before the command came.)
        ref = SimPlant(params, parse_terrain("flat"), 1000.0)
        ref.advance_to(0.014, 1000)
        ref.set_voltages([9.5, 9.5, 9.5])
        ref.advance_to(0.05, 1000)
        x = core.backend.plant.stepper.x
        assert np.allclose(x, ref.stepper.x, rtol=1e-12, atol=1e-15)
        early = SimPlant(params, parse_terrain("flat"), 1000.0)
        early.advance_to(0.01, 1000)
        early.set_voltages([9.5, 9.5, 9.5])
        early.advance_to(0.05, 1000)
        assert not np.allclose(x, early.stepper.x, rtol=1e-6)  # the test tells the two apart
    finally:
        core.backend.close()


@pytest.mark.parametrize("physics_rate_hz", [1000.0, 2000.0, 250.0])
def test_every_delay_is_under_one_physics_period_and_the_status_reports_it(params: RoverParams, physics_rate_hz):
    core = core_for(params, physics_rate_hz=physics_rate_hz)
    rng = np.random.default_rng(7)
    period_ms = 1000.0 / physics_rate_hz
    try:
        core.tick(0.0)
        _, fields = core.status(1.0)
        assert fields["command_delay_p99_ms"] == 0.0  # no command yet
        arrivals = np.sort(rng.uniform(0.0, 0.5, 200))
        tick = 0.0
        delays = []
        for a in arrivals:
            while tick + 0.01 <= a:
                tick += 0.01
                core.tick(tick)
            before = core.stats.commands_timed
            core.command(WHEELS, [float(rng.uniform(-9, 9))] * 3, now_s=float(a))
            assert core.stats.commands_timed == before + 1
            delays.append(core.stats._command_ms[-1])
            step = core.backend.time_s * physics_rate_hz
            assert math.isclose(step, round(step), abs_tol=1e-6)  # on a step boundary ...
            assert 0.0 <= core.backend.time_s - a < 1.0 / physics_rate_hz + 1e-12  # ... the first at or after a
            assert core.backend.plant.u[0] == core.volts[0]  # and the command is in the physics
        assert max(delays) < period_ms
        _, fields = core.status(1.5)
        assert fields["command_delay_p99_ms"] < period_ms and fields["command_delay_p50_ms"] <= \
            fields["command_delay_p99_ms"]
        _, _, values = core.diagnostics(1.0)
        assert float(values["command_delay_p99_ms"]) == pytest.approx(fields["command_delay_p99_ms"], abs=1e-3)
    finally:
        core.backend.close()
