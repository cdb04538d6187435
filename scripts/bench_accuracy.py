"""Cost and accuracy of the planar model's offline integrators, measured in one run.

    python scripts/bench_accuracy.py [--kinds step,ditch,rough] [--repeat 3]

For every run of a small sweep grid (step: 4 frictions x 4 heights; ditch: 3 x 3 depths; rough: 12
seeded profiles at mu 0.5), each configuration of the C integrator (method, rtol, longest step) against
a reference, RODAS4 at rtol 1e-9 (absolute tolerances scaled with rtol, as every run's):

- the cost per run: accepted steps, rejected steps, rhs calls, Jacobians (deterministic counts), and the
  wall time of ``run_offline`` (the start state, the integration and its tables; best of ``--repeat``;
  other work on the machine raises it);
- the accuracy of the sweep row's metrics: how many rows differ in crossed, stalled, the stalled wheel
  or error, and the largest relative difference of distance, energy per metre, peak current, peak slip
  and min normal force, and of the stall time (s).

The configurations: RODAS4 and ROS34PW2 (the W-method, a Jacobian for up to 30 steps) at the reference
accuracy (rtol 1e-6, 20 ms steps), and both at the whole runs' (``RUN_RTOL``, ``RUN_MAX_STEP_S``).
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np

FLAGS = ("crossed", "stalled", "stalled_wheel")
RELATIVE = ("distance_m", "energy_per_m_j", "peak_current_a", "peak_slip_m_s", "min_normal_force_n")


def grid(kind: str) -> tuple[Any, list[dict[str, float]]]:
    from rocker_bogie_sim.errors import ConfigError
    from rocker_bogie_sim.physics.loader import load_yaml
    from rocker_bogie_sim.physics.params import default_config_path
    from rocker_bogie_sim.sweep.spec import Base, TerrainSpec

    rover = load_yaml(default_config_path(), "rover config", ConfigError)
    terrain = {"step": TerrainSpec(kind="step", height_m=0.1, start_m=0.85),
               "ditch": TerrainSpec(kind="ditch", depth_m=0.08, width_m=0.4, start_m=0.9),
               "rough": TerrainSpec(kind="rough", rms_m=0.06, correlation_m=0.2, seed=0, length_m=8.0)}[kind]
    base = Base(rover=rover, terrain=terrain, duration_s=10.0, sample_hz=50.0, x_rear_m=0.0, voltage_v=None,
                control="open", model="planar")
    if kind == "step":
        pts = [{"friction": f, "step_height_m": h} for f in (0.3, 0.5, 0.7, 1.0) for h in (0.04, 0.08, 0.12, 0.16)]
    elif kind == "ditch":
        pts = [{"friction": f, "ditch_depth_m": d} for f in (0.4, 0.6, 0.8) for d in (0.04, 0.08, 0.12)]
    else:
        pts = [{"friction": 0.5, "terrain_seed": float(s)} for s in range(12)]
    return base, pts


def run_grid(base: Any, pts: list[dict[str, float]], method: str, rtol: float, max_step_s: float,
             repeat: int) -> tuple[list[dict[str, Any]], np.ndarray, float]:
    """The metrics of every point, the summed counts (steps, rejected, rhs calls, Jacobians) and the summed
    best integrator wall time, with run_point's integrator settings replaced by these."""
    import rocker_bogie_sim.physics.simulate as sim
    from rocker_bogie_sim.sweep.run import run_point

    orig = sim.run_offline
    counts = np.zeros(4, dtype=np.int64)
    best = [math.inf]

    def patched(*a: Any, **k: Any) -> Any:
        k.update(method=method, rtol=rtol, max_step_s=max_step_s)
        for _ in range(repeat):
            t = time.perf_counter()
            r = orig(*a, **k)
            best[0] = min(best[0], time.perf_counter() - t)
        counts[:] += (r.steps, r.rejected, r.rhs_calls, r.jacobians)
        return r

    rows, wall = [], 0.0
    sim.run_offline = patched
    try:
        for p in pts:
            best[0] = math.inf
            rows.append(run_point(base, p))
            wall += best[0]
    finally:
        sim.run_offline = orig
    return rows, counts, wall


def differences(rows: list[dict[str, Any]], ref: list[dict[str, Any]], flag_names: tuple[str, ...] = FLAGS,
                relative: tuple[str, ...] = RELATIVE,
                absolute: tuple[str, ...] = ("stall_time_s",)) -> tuple[int, dict[str, float]]:
    """How many rows differ from the reference's in a flag or in having an error, and the largest difference
    of each metric: relative for ``relative``, absolute for ``absolute`` (NaN in both: no difference; in one:
    inf). ``bench_accuracy3d.py`` uses it too, with the spatial rows' names."""
    flags = sum(any(a[k] != b[k] for k in flag_names) or bool(a["error"]) != bool(b["error"])
                for a, b in zip(rows, ref, strict=True))
    out: dict[str, float] = {}
    for k in (*relative, *absolute):
        d = [0.0]
        for a, b in zip(rows, ref, strict=True):
            x, y = float(a[k]), float(b[k])
            if math.isnan(x) and math.isnan(y):
                continue
            if math.isnan(x) != math.isnan(y):
                d.append(math.inf)
            else:
                d.append(abs(x - y) if k in absolute else abs(x - y) / max(abs(y), 1e-9))
        out[k] = max(d)
    return flags, out


def main(argv: list[str] | None = None) -> int:
    from rocker_bogie_sim.physics.simulate import MAX_STEP_S, RUN_MAX_STEP_S, RUN_RTOL

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kinds", default="step,ditch", help="grids to run: step, ditch, rough (comma-separated)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each point timed (the best is taken)")
    args = ap.parse_args(argv)
    configs = [("rodas4", 1e-6, MAX_STEP_S), ("ros34pw2", 1e-6, MAX_STEP_S),
               ("ros34pw2", RUN_RTOL, RUN_MAX_STEP_S), ("rodas4", RUN_RTOL, RUN_MAX_STEP_S)]
    import os

    print(f"load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for kind in args.kinds.split(","):
        base, pts = grid(kind)
        ref, _, _ = run_grid(base, pts, "rodas4", 1e-9, MAX_STEP_S, 1)
        print(f"{kind}: {len(pts)} runs of 10 s; per run (mean) against RODAS4 at rtol 1e-9 "
              f"({sum(bool(r['crossed']) for r in ref)} crossed, {sum(bool(r['stalled']) for r in ref)} stalled)")
        for method, rtol, h_max in configs:
            rows, c, wall = run_grid(base, pts, method, rtol, h_max, args.repeat)
            flags, diff = differences(rows, ref)
            n = len(pts)
            print(f"  {method:<8} rtol {rtol:.0e}, max step {h_max * 1e3:g} ms: {c[0] / n:6.0f} steps, "
                  f"{c[1] / n:5.0f} rejected, {c[2] / n:7.0f} rhs calls, {c[3] / n:6.0f} Jacobians, "
                  f"{wall / n * 1e3:6.2f} ms in run_offline | rows differing in a flag: {flags}; largest difference: "
                  + ", ".join(f"{k} {v:.1e}" for k, v in diff.items()))
    print(f"load average at the end: {os.getloadavg()[0]:.1f} (other work on the machine raises the times; the "
          "counts do not depend on it)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
