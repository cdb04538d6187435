"""``rocker-bogie bench --model spatial``: real-time factors of the spatial plant, measured in one run.

The offline C integrator (Rosenbrock-W, :func:`..physics.spatial.run3d.run_spatial`) on flat ground,
the scenarios ``slope30`` and ``step`` (their terrain, duration and voltage, the terrain extruded
across y) and a turn over a rough field with a rock; then the fixed-step stepper at 1 kHz in C (the
real-time plant's loop) on flat ground and on the slope. The offline runs at the setting ``simulate
--model spatial`` uses (:data:`..physics.spatial.run3d.RUN_RTOL`, ``RUN_MAX_STEP_S``; ``--rtol`` and
``--max-step`` override), printed in the first line. Models built and start states settled before the
clock starts. ``scripts/bench_spatial.py`` calls :func:`run_bench3d`.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import RockerBogieError
from ..physics.scenario import load_scenario
from ..physics.simulate import Stepper
from ..physics.spatial.params3d import Rover3DParams, load_params3d
from ..physics.spatial.plant3d import build_model3d
from ..physics.spatial.run3d import (
    MAX_JAC_AGE,
    RUN_CHUNK_S,
    RUN_MAX_STEP_S,
    RUN_RTOL,
    inputs3d,
    run_spatial,
    start_state3d,
    state_atol3d,
)
from ..physics.spatial.steering import corner_steering
from ..physics.spatial.terrain25d import parse_terrain25d

ROUGH_TURN = "rough:rms=0.01,correlation=0.4,seed=2+rock:x=1.0,y=0.25,height=0.05,radius=0.25"
"""The rough-terrain case: a seeded field with a rock under the left side, turning at 0.1 rad/s."""
SPEED_M_S = 0.16


@dataclass(frozen=True)
class Case:
    name: str
    terrain: str
    duration_s: float
    voltage_v: float
    yaw_rate_rad_s: float = 0.0


def cases(params: Rover3DParams) -> list[Case]:
    """flat (6 s), the scenarios slope30 and step, and the rough turn (8 s)."""
    v = params.planar.motor.nominal_voltage_v
    out = [Case("flat", "flat", 6.0, v)]
    for name in ("slope30", "step"):
        sc = load_scenario(name)
        out.append(Case(name, sc.terrain.spec, sc.duration_s, sc.voltage_v))
    out.append(Case("rough turn", ROUGH_TURN, 8.0, v, 0.1))
    return out


def _volts(params: Rover3DParams, case: Case) -> tuple[np.ndarray, dict[str, float]]:
    """Six voltages (scaled with each wheel's speed in the turn) and the steering angles."""
    cmd = corner_steering(params, SPEED_M_S, case.yaw_rate_rad_s)
    r = params.planar.wheel_radius_m
    volts = np.array([case.voltage_v * cmd.wheel_speed_rad_s[w] * r / SPEED_M_S
                      for w in ("AL", "AR", "BL", "BR", "CL", "CR")])
    return volts, cmd.steer_rad


def run_bench3d(repeat: int = 1, stepper_seconds: float = 5.0, max_step_s: float = RUN_MAX_STEP_S,
                method: str = "ros34pw2", out: Callable[[str], None] = print, rtol: float = RUN_RTOL
                ) -> dict[str, float]:
    """Print (through ``out``) and return the real-time factors: per case, and ``stepper <terrain>``.
    The defaults are the whole runs' setting (``simulate --model spatial``)."""
    p = load_params3d()
    ratios: dict[str, float] = {}
    atol = state_atol3d(["x", "p_I_x"], rtol)
    out(f"spatial plant, offline C {method.upper()} (rtol {rtol:g}, atol {atol[0]:g}, momenta {atol[1]:g}, max step "
        f"{1e3 * max_step_s:g} ms, chunks of {RUN_CHUNK_S:g} s"
        + (f", a Jacobian for up to {MAX_JAC_AGE} steps" if method == "ros34pw2" else "")
        + f"), best of {repeat}; real-time factor = simulated s / wall s; models built and start states "
        "settled beforehand:")
    for case in cases(p):
        model = build_model3d(p, parse_terrain25d(case.terrain))
        if model.native is None:
            raise RockerBogieError("bench --model spatial needs the C engine: no C compiler works")
        volts, steer = _volts(p, case)
        x0 = start_state3d(model, 0.0, steer=steer)
        best = math.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            run = run_spatial(model, inputs3d(volts, steer), case.duration_s, x0, max_step_s=max_step_s,
                              method=method, rtol=rtol, chunk_s=RUN_CHUNK_S)
            best = min(best, time.perf_counter() - t0)
        sim = float(run.t[-1])
        ratios[case.name] = sim / best
        tries = max(run.steps + run.rejected, 1)
        out(f"  {case.name:<10} {sim:6.2f} s in {best:7.3f} s: {sim / best:8.1f}x real time  ({run.steps} steps, "
            f"{run.rejected} rejected, {run.jacobians} Jacobians + {run.momentum_jacobians} of the momenta, "
            f"{run.rhs_calls} rhs calls = "
            f"{run.rhs_calls / tries:.1f} per step tried, {1e6 * best / max(run.rhs_calls, 1):.2f} us per rhs call)"
            + (f"  [{case.terrain}: {run.error}]" if run.error else ""))
    for name, spec in (("flat", "flat"), ("slope30", load_scenario("slope30").terrain.spec)):
        model = build_model3d(p, parse_terrain25d(spec))
        stepper = Stepper(model, start_state3d(model, 0.0), 1e-3)  # type: ignore[arg-type]
        u = inputs3d(p.planar.motor.nominal_voltage_v)
        n = max(10, round(stepper_seconds / 1e-3))
        t0 = time.perf_counter()
        for _ in range(n // 10):  # ten steps per call, as the node does at 100 Hz publishing and 1 kHz physics
            stepper.advance(10, u)
        wall = time.perf_counter() - t0
        n = n // 10 * 10
        ratios[f"stepper {name}"] = n * 1e-3 / wall
        ok = bool(np.all(np.isfinite(stepper.x)))
        out(f"  fixed-step stepper at 1 kHz ({name}, C): {n} steps in {wall:.3f} s: {n * 1e-3 / wall:7.1f}x real "
            f"time, {1e6 * wall / n:.2f} us per step; x_G {stepper.x[model.index('x_G')]:.3f} m after {n * 1e-3:g} s"
            + ("" if ok else "  [BLEW UP]"))
    return ratios


def cmd_bench_spatial(args: argparse.Namespace) -> int:
    run_bench3d(repeat=args.repeat, stepper_seconds=args.stepper_seconds, max_step_s=args.max_step,
                method=args.method3d, rtol=args.rtol)
    return 0
