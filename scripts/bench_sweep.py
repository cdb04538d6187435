"""Benchmark of whole offline runs and of sweeps, measured in one run.

    python scripts/bench_sweep.py [--runs 200] [--repeat 5]

Prints:

1. the cost of one whole ``simulate`` run of a 10 s step scenario (model built from its parameters,
   start pose settled, integrated, metrics; no output files), as a real-time factor (simulated s per
   wall s and per CPU s), with the settling's share;
2. the throughput (runs/s) of a friction x step-height sweep of that scenario on 1 and on 2 local
   workers, and the parallel efficiency (rate on 2 / (2 x rate on 1));
3. the compilations of that sweep with an empty model cache: the warm-up's, and the runs' (0 expected);
4. the cost of a 100,000-run study on a 10-machine cluster, from the measured per-run cost.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path


def whole_run(repeat: int) -> tuple[float, float, float, float, dict[str, float], dict[str, int], str]:
    """Best wall and CPU seconds of one whole 10 s run, of its start state (settling and sink), the
    simulated time, the parts of the run (best CPU s each: start state, the C integrator, the rest), the
    integrator's counts (steps, rejected, rhs calls, Jacobians: they do not depend on the machine) and
    its method and tolerances."""
    from rocker_bogie_sim.errors import ConfigError
    from rocker_bogie_sim.physics.loader import load_yaml
    from rocker_bogie_sim.physics.params import default_config_path, params_from_dict
    from rocker_bogie_sim.physics.rover_model import build_model
    from rocker_bogie_sim.physics.simulate import RUN_MAX_STEP_S, RUN_RTOL, run_offline, start_state
    from rocker_bogie_sim.sweep.run import run_point, scenario
    from rocker_bogie_sim.sweep.spec import Base, TerrainSpec, rover_tree

    base = Base(rover=load_yaml(default_config_path(), "rover config", ConfigError),
                terrain=TerrainSpec(kind="step", height_m=0.1, start_m=0.85), duration_s=10.0, sample_hz=50.0,
                x_rear_m=0.0, voltage_v=None, control="open", model="planar")
    point = {"friction": 0.7}
    run_point(base, point)  # the model is loaded (and compiled, if the cache lacks it) once
    walls, cpus, settles, integrates, c_parts = [], [], [], [], []
    params, terrain, _, voltage, duration = scenario(base, point)
    model = build_model(params_from_dict(rover_tree(base, point)), terrain)
    from rocker_bogie_sim.physics.bondgraph.native import NativeModel

    native_ros = NativeModel.ros_chunks
    in_c = [0.0]

    def timed_ros(self: object, *a: object) -> int:
        c0 = time.process_time()
        try:
            return native_ros(self, *a)  # type: ignore[arg-type]
        finally:
            in_c[0] += time.process_time() - c0

    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        metrics = run_point(base, point)
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
        c = time.process_time()
        x0 = start_state(model, 0.0)
        settles.append(time.process_time() - c)
        c, in_c[0] = time.process_time(), 0.0
        NativeModel.ros_chunks = timed_ros  # type: ignore[method-assign,assignment]
        try:
            res = run_offline(params, terrain, voltage, duration, sample_hz=base.sample_hz, model=model, x0=x0,
                              rtol=RUN_RTOL, max_step_s=RUN_MAX_STEP_S, with_events=False)
        finally:
            NativeModel.ros_chunks = native_ros  # type: ignore[method-assign]
        integrates.append(time.process_time() - c)
        c_parts.append(in_c[0])
    assert not metrics["error"], metrics["error"]
    parts = {"start state": min(settles), "C integrator": min(c_parts),
             "integration's Python": min(integrates) - min(c_parts)}
    parts["the rest (model, metrics)"] = min(cpus) - sum(parts.values())
    counts = {"steps": res.steps, "rejected": res.rejected, "rhs calls": res.rhs_calls, "Jacobians": res.jacobians}
    return min(walls), min(cpus), min(settles), 10.0, parts, counts, f"{res.method}, rtol {RUN_RTOL:g}, max step " \
        f"{RUN_MAX_STEP_S * 1e3:g} ms"


SPEC = """
terrain: {kind: step, start_m: 0.85}
duration_s: 10
sample_hz: 50
axes:
  friction: {range: [0.3, 1.0], count: NF}
  step_height_m: {range: [0.02, 0.16], count: 10}
design: {kind: grid}
"""


def sweep(runs: int, workers: int, folder: Path) -> tuple[float, int, int, float, float, float]:
    """(runs/s, compilations in the runs, warm-up compilations, mean wall and CPU s per run, start-up s)
    of a fresh sweep. With 2 workers or more the pool is started and warmed up first (``startup``, the
    processes' start, imports and model load) and the rate is of the runs on it; one worker runs in
    this process, whose model the warm-up loads."""
    from rocker_bogie_sim.physics.bondgraph import native
    from rocker_bogie_sim.sweep.engine import LocalPool, Store, run_sweep
    from rocker_bogie_sim.sweep.spec import load_spec

    path = folder / f"spec_{workers}.yaml"
    path.write_text(SPEC.replace("NF", str(max(1, runs // 10))))
    spec = load_spec(path)
    before = native.compile_count()
    if workers > 1:
        with LocalPool(workers, spec.base) as pool:
            startup = pool.startup_s
            out = run_sweep(spec, folder / f"out_{workers}", pool=pool)
    else:
        startup = 0.0
        out = run_sweep(spec, folder / f"out_{workers}", workers=1)
    rows = Store(folder / f"out_{workers}", spec).merged().to_pylist()
    warm = native.compile_count() - before
    return (out.done / out.wall_s, sum(int(r["compiles"]) for r in rows), warm,
            statistics.mean(float(r["wall_s"]) for r in rows), statistics.mean(float(r["cpu_s"]) for r in rows),
            startup)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=200, help="runs of each sweep (a friction x height grid)")
    ap.add_argument("--repeat", type=int, default=5, help="whole runs timed (the best is reported)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["ROCKER_BOGIE_CACHE"] = str(Path(tmp) / "cache")  # empty: the first build compiles
        from rocker_bogie_sim.physics.bondgraph import native

        wall, cpu, settle_cpu, sim, parts, counts, how = whole_run(args.repeat)
        first = native.compile_count()
        print(f"load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        print(f"whole run, 10 s step scenario (build, settle, integrate, metrics; no outputs): "
              f"{wall * 1e3:.1f} ms wall, {cpu * 1e3:.1f} ms CPU: {sim / wall:.0f}x real time (wall), "
              f"{sim / cpu:.0f}x (CPU); start state (settling, sink) {settle_cpu * 1e3:.1f} ms CPU "
              f"({settle_cpu / cpu:.0%})")
        print("  its parts (best CPU of each): " + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in parts.items()))
        print(f"  the integrator ({how}): " + ", ".join(f"{v} {k}" for k, v in counts.items()))
        folder = Path(tmp)
        r1, c1, w1, per1, cpu1, _ = sweep(args.runs, 1, folder)
        r2, c2, w2, per2, cpu2, up2 = sweep(args.runs, 2, folder)
        print(f"sweep of {args.runs} runs, 1 worker:  {r1:.2f} runs/s (per run: {per1 * 1e3:.1f} ms wall, "
              f"{cpu1 * 1e3:.1f} ms CPU)")
        print(f"sweep of {args.runs} runs, 2 workers: {r2:.2f} runs/s (per run: {per2 * 1e3:.1f} ms wall, "
              f"{cpu2 * 1e3:.1f} ms CPU); parallel efficiency {r2 / (2 * r1):.0%}")
        with_up = args.runs / (args.runs / r2 + up2)
        print(f"  the 2-worker pool's start-up (processes, imports, model load; once per sweep): {up2:.2f} s; "
              f"counted in, {with_up:.2f} runs/s, efficiency {with_up / (2 * r1):.0%} for {args.runs} runs")
        print(f"load average during the benchmark: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores "
              "(other work on the machine lowers the rates and the efficiency)")
        print(f"compilations (empty cache at the start): {first} for the first run, {w1 + w2} by the sweeps' "
              f"warm-up, {c1} in the {args.runs} runs on 1 worker, {c2} in the {args.runs} runs on 2 workers")
        cores, machines, task_overhead_s = 8, 10, 0.001
        per_run = cpu1  # one run on an idle core
        work_s = 100_000 * per_run / (machines * cores * min(1.0, r2 / (2 * r1)))
        tasks = 100_000 / max(1, round(1.0 / per_run))  # ~1 s tasks
        print(f"on paper: 100,000 such runs on {machines} machines x {cores} cores at {per_run * 1e3:.0f} ms CPU "
              f"per run and this efficiency: {work_s / 60:.1f} min; the scheduler's serial work, {tasks:.0f} tasks x "
              f"~{task_overhead_s * 1e3:.0f} ms, is {tasks * task_overhead_s:.0f} s of it")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
