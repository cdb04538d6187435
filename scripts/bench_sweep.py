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
from pathlib import Path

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
        from rocker_bogie_sim.sweep.bench import whole_run_lines

        print(f"load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        print("\n".join(whole_run_lines(args.repeat)))
        first = native.compile_count()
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
