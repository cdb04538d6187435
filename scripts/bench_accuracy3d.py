"""Cost and accuracy of the spatial plant's whole runs, measured in one run.

    python scripts/bench_accuracy3d.py [--kinds step,slope,turn] [--repeat 1]

For every run of a small grid per kind, each configuration of the C integrator (method, rtol, absolute
tolerances fixed or scaled with rtol, longest step, chunk: each C call, with a new Jacobian) against a
reference, RODAS4 at rtol 1e-9 (absolute tolerances 1e-9 and 1e-7 for the momenta, chunks of 0.25 s):

- step: the sweep's spatial runs (``model: spatial``, open loop, the terrain extruded across y) over 3
  frictions x 4 step heights, each until the rear wheel should have crossed;
- slope: the ``slope30`` scenario's terrain, voltage and 14 s as a sweep's spatial runs, over 4 frictions;
- turn: a turn over a rough field with a rock under the left side (the bench's ``rough turn``), the
  six voltages and four steering angles of the steering kinematics at 0.16 m/s, over 3 yaw rates x 2
  seeds, 8 s each.

Printed per configuration: the cost per run (accepted steps, rejected steps, rhs calls, Jacobians:
deterministic counts; the wall time of ``run_spatial``, best of ``--repeat``, raised by other work on the
machine), how many runs differ in crossed, stalled or error, and the largest differences of the metrics a
user reads: distance, energy per metre, peak current and min normal force (relative, of the sweep row;
the min normal force is 0 in every run of these grids: a wheel leaves the ground), the largest normal
force of any wheel (relative), stall time (s), the final pose x, y (m) and yaw (rad).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this source tree, not an installed copy
sys.path.insert(0, str(Path(__file__).resolve().parent))

import argparse
import math
import os
import time
from typing import Any

import bench_accuracy
import numpy as np

FLAGS = ("crossed", "stalled")
RELATIVE = ("distance_m", "energy_per_m_j", "peak_current_a", "min_normal_force_n", "peak_normal_force_n")
ABSOLUTE = ("stall_time_s", "final_x_m", "final_y_m", "final_yaw_rad")
REF = ("rodas4", 1e-9, 0.02, False, 0.25)


def _base(kind: str) -> tuple[Any, list[dict[str, float]]]:
    from rocker_bogie_sim.errors import ConfigError
    from rocker_bogie_sim.physics.loader import load_yaml
    from rocker_bogie_sim.physics.params import default_config_path
    from rocker_bogie_sim.physics.scenario import load_scenario
    from rocker_bogie_sim.sweep.spec import Base, TerrainSpec

    rover = load_yaml(default_config_path(), "rover config", ConfigError)
    if kind == "step":
        base = Base(rover=rover, terrain=TerrainSpec(kind="step", height_m=0.1, start_m=0.962), duration_s=None,
                    sample_hz=100.0, x_rear_m=0.0, voltage_v=9.5, control="open", model="spatial")
        return base, [{"friction": f, "step_height_m": h} for f in (0.4, 0.6, 0.9) for h in (0.06, 0.1, 0.14, 0.18)]
    sc = load_scenario("slope30")
    base = Base(rover=rover, terrain=TerrainSpec(kind="spec", spec=sc.terrain.spec), duration_s=sc.duration_s,
                sample_hz=100.0, x_rear_m=0.0, voltage_v=sc.voltage_v, control="open", model="spatial")
    return base, [{"friction": f} for f in (0.5, 0.6, 0.8, 1.0)]


class Patch:
    """run_spatial with the configuration's integrator settings; records the last run and sums the counts."""

    def __init__(self, method: str, rtol: float, max_step_s: float, scaled: bool, chunk_s: float, repeat: int) -> None:
        self.method, self.rtol, self.max_step_s, self.scaled, self.repeat = method, rtol, max_step_s, scaled, repeat
        self.chunk_s = chunk_s
        self.counts = np.zeros(4, dtype=np.int64)
        self.wall = 0.0
        self.last: Any = None

    def __enter__(self) -> Patch:
        import rocker_bogie_sim.physics.spatial.run3d as r3

        self.r3, self.orig = r3, r3.run_spatial
        self.atol = (r3.ATOL, r3.MOMENTUM_ATOL)
        if not self.scaled:  # the absolute tolerances as they are at rtol 1e-6, whatever the rtol
            r3.ATOL_RTOL = self.rtol
        else:
            r3.ATOL_RTOL = 1e-6

        def patched(*a: Any, **k: Any) -> Any:
            k.update(method=self.method, rtol=self.rtol, max_step_s=self.max_step_s, chunk_s=self.chunk_s)
            best = math.inf
            for _ in range(self.repeat):
                t0 = time.perf_counter()
                run = self.orig(*a, **k)
                best = min(best, time.perf_counter() - t0)
            self.wall += best
            self.counts[:] += (run.steps, run.rejected, run.rhs_calls, run.jacobians)
            self.last = run
            return run

        r3.run_spatial = patched
        return self

    def __exit__(self, *exc: Any) -> None:
        self.r3.run_spatial = self.orig
        self.r3.ATOL_RTOL = 1e-6


def _pose(run: Any) -> dict[str, float]:
    """The final pose (x, y, unwrapped yaw) and the largest normal force of any wheel (N)."""
    from rocker_bogie_sim.physics.spatial.kinematics3d import WHEELS3D

    yaw = np.unwrap(run.rpy()[:, 2])
    return {"final_x_m": float(run.state("x_G")[-1]), "final_y_m": float(run.state("y_G")[-1]),
            "final_yaw_rad": float(yaw[-1]),
            "peak_normal_force_n": max(float(np.max(run.probe(f"N_{w}"))) for w in WHEELS3D)}


def _turn_points() -> list[tuple[float, int]]:
    return [(w, s) for w in (0.1, -0.15, 0.25) for s in (1, 2)]


def _turn_row(models: dict[int, Any], yaw_rate: float, seed: int) -> dict[str, Any]:
    from rocker_bogie_sim.cli.bench3d import Case, _volts
    from rocker_bogie_sim.physics.simulate import stall_time
    from rocker_bogie_sim.physics.spatial import run3d as r3
    from rocker_bogie_sim.physics.spatial.kinematics3d import WHEELS3D
    from rocker_bogie_sim.sweep.run import _metrics

    model = models[seed]
    p = model.params
    volts, steer = _volts(p, Case("turn", "", 8.0, p.planar.motor.nominal_voltage_v, yaw_rate))
    x0 = r3.start_state3d(model, 0.0, steer=steer)
    run = r3.run_spatial(model, r3.inputs3d(volts, steer), 8.0, x0, sample_hz=100.0)
    wheels = list(WHEELS3D)
    current = np.array([run.state(f"p_I_L{w}") / p.planar.motor.inductance_h for w in wheels]).T
    normal = np.array([run.probe(f"N_{w}") for w in wheels]).T
    slip = np.array([np.hypot(run.probe(f"slip_l_{w}"), run.probe(f"slip_t_{w}")) for w in wheels]).T
    path = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(run.state("x_G")), np.diff(run.state("y_G"))))])
    st = stall_time({"t": run.t, "x_G": path})
    u = np.tile(volts, (len(run.t), 1))
    row = _metrics(run.t, path, u, current, slip, normal, st is None and not run.error, st, None, float("nan"),
                   run.error)
    return row


def run_kind(kind: str, cfg: tuple[str, float, float, bool, float], repeat: int, cache: dict[str, Any]
             ) -> tuple[list[dict[str, Any]], np.ndarray, float]:
    from rocker_bogie_sim.sweep.run import run_point

    rows = []
    with Patch(*cfg, repeat=repeat) as patch:
        if kind == "turn":
            if "turn" not in cache:
                from rocker_bogie_sim.cli.bench3d import ROUGH_TURN
                from rocker_bogie_sim.physics.spatial.params3d import load_params3d
                from rocker_bogie_sim.physics.spatial.plant3d import build_model3d
                from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d

                p = load_params3d()
                cache["turn"] = {s: build_model3d(p, parse_terrain25d(ROUGH_TURN.replace("seed=2", f"seed={s}")))
                                 for s in {s for _, s in _turn_points()}}
            for w, s in _turn_points():
                rows.append({**_turn_row(cache["turn"], w, s), **_pose(patch.last)})
        else:
            base, pts = _base(kind)
            for pt in pts:
                rows.append({**run_point(base, pt), **_pose(patch.last)})
    return rows, patch.counts, patch.wall


def differences(rows: list[dict[str, Any]], ref: list[dict[str, Any]]) -> tuple[int, dict[str, float]]:
    """The planar benchmark's comparison (``bench_accuracy.differences``) with the spatial rows' names."""
    return bench_accuracy.differences(rows, ref, FLAGS, RELATIVE, ABSOLUTE)


def main(argv: list[str] | None = None) -> int:
    from rocker_bogie_sim.physics.spatial.run3d import CHUNK_S, RUN_CHUNK_S, RUN_MAX_STEP_S, RUN_RTOL

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kinds", default="step,slope,turn", help="grids to run: step, slope, turn (comma-separated)")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each point timed (the best is taken)")
    ap.add_argument("--configs", default="all", help="'all', or 'run': only today's reference accuracy and the "
                                                      "whole runs' setting")
    args = ap.parse_args(argv)
    # (method, rtol, longest step, absolute tolerances scaled with rtol, chunk)
    run = ("ros34pw2", RUN_RTOL, RUN_MAX_STEP_S, True, RUN_CHUNK_S)
    configs = [("ros34pw2", 1e-6, 0.02, True, CHUNK_S), ("ros34pw2", 1e-4, 0.02, False, CHUNK_S),
               ("ros34pw2", 1e-4, 0.02, True, CHUNK_S), ("ros34pw2", 1e-4, 0.05, True, CHUNK_S), run,
               ("ros34pw2", 3e-5, 0.05, True, RUN_CHUNK_S), ("rodas4", 1e-4, 0.05, True, RUN_CHUNK_S)]
    if args.configs == "run":
        configs = [("ros34pw2", 1e-6, 0.02, True, CHUNK_S), run]
    print(f"load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; whole runs' setting: "
          f"rtol {RUN_RTOL:g}, max step {RUN_MAX_STEP_S * 1e3:g} ms", flush=True)
    cache: dict[str, Any] = {}
    for kind in args.kinds.split(","):
        ref, _, _ = run_kind(kind, REF, 1, cache)
        print(f"{kind}: {len(ref)} runs; per run (mean) against RODAS4 at rtol 1e-9 "
              f"({sum(bool(r['crossed']) for r in ref)} crossed, {sum(bool(r['stalled']) for r in ref)} stalled, "
              f"{sum(bool(r['error']) for r in ref)} failed)", flush=True)
        for cfg in configs:
            method, rtol, h_max, scaled, chunk = cfg
            rows, c, wall = run_kind(kind, cfg, args.repeat, cache)
            flags, diff = differences(rows, ref)
            n = len(rows)
            tol = "scaled" if scaled else "fixed "
            print(f"  {method:<8} rtol {rtol:.0e}, atol {tol}, max step {h_max * 1e3:g} ms, chunk {chunk:g} s"
                  + (" (whole runs)" if cfg == run else "") + ": "
                  f"{c[0] / n:6.0f} steps, {c[1] / n:5.0f} rejected, {c[2] / n:7.0f} rhs calls, {c[3] / n:5.0f} "
                  f"Jacobians, {wall / n * 1e3:7.1f} ms in run_spatial | runs differing in a flag: {flags}; largest "
                  "difference: " + ", ".join(f"{k} {v:.1e}" for k, v in diff.items()), flush=True)
    print(f"load average at the end: {os.getloadavg()[0]:.1f} (other work on the machine raises the times; the "
          "counts do not depend on it)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
