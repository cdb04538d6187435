"""Benchmark of the spatial plant: python scripts/bench_spatial.py [--repeat N]

Prints, measured in this run: the real-time factor (simulated s / wall s) of the offline C
Rosenbrock integrator on flat ground, the 30-degree slope, and a turn over a rough field with a
rock; and of the fixed-step semi-implicit stepper at 1 kHz in C on flat ground (the real-time
plant's loop). Models built and start states settled beforehand.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this source tree, not an installed copy

import argparse
import time

import numpy as np

from rocker_bogie_sim.physics.simulate import Stepper
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.plant3d import build_model3d
from rocker_bogie_sim.physics.spatial.run3d import inputs3d, run_spatial, start_state3d
from rocker_bogie_sim.physics.spatial.steering import corner_steering
from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d

CASES = [("flat", "flat", 0.0, 6.0), ("slope30", "slope:angle=30,start=0.8", 0.0, 6.0),
         ("rough turn", "rough:rms=0.01,correlation=0.4,seed=2+rock:x=1.0,y=0.25,height=0.05,radius=0.25", 0.1, 8.0)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--stepper-seconds", type=float, default=5.0)
    args = ap.parse_args()
    p = load_params3d()
    v = p.planar.motor.nominal_voltage_v
    print(f"spatial plant, offline C RODAS4 (rtol 1e-6), best of {args.repeat}; "
          "real-time factor = simulated s / wall s")
    for name, spec, yaw_rate, duration in CASES:
        model = build_model3d(p, parse_terrain25d(spec))
        cmd = corner_steering(p, 0.16, yaw_rate)
        volts = np.array([v * cmd.wheel_speed_rad_s[w] * p.planar.wheel_radius_m / 0.16 for w in
                          ("AL", "AR", "BL", "BR", "CL", "CR")])
        x0 = start_state3d(model, 0.0)
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            run = run_spatial(model, inputs3d(volts, cmd.steer_rad), duration, x0)
            best = min(best, time.perf_counter() - t0)
        print(f"  {name:<11} {duration:5.1f} s in {best:6.3f} s: {duration / best:7.1f}x real time "
              f"({run.steps} steps, {run.rhs_calls} rhs calls){'  [' + run.error + ']' if run.error else ''}")
    model = build_model3d(p, parse_terrain25d("flat"))
    stepper = Stepper(model, start_state3d(model, 0.0), 1e-3)  # type: ignore[arg-type]
    u = inputs3d(v)
    n = round(args.stepper_seconds / 1e-3)
    t0 = time.perf_counter()
    for _ in range(n // 10):
        stepper.advance(10, u)
    wall = time.perf_counter() - t0
    ok = bool(np.all(np.isfinite(stepper.x)))
    print(f"  fixed-step stepper at 1 kHz (flat, C): {n} steps in {wall:.3f} s: {n * 1e-3 / wall:.1f}x real time, "
          f"{1e6 * wall / n:.2f} us per step; x_G {stepper.x[model.index('x_G')]:.3f} m after "
          f"{n * 1e-3:g} s{'' if ok else ' [BLEW UP]'}")


if __name__ == "__main__":
    main()
