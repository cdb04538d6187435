"""``rocker-bogie simulate``, ``graph`` and ``bench``: the dynamic plant from the command line."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..control.laws import DEFAULT_VOLTAGE_LIMIT_V, LAWS, NOMINAL_SPEED_M_S, make_law
from ..control.offline import DEFAULT_RATE_HZ, control_summary, obstacle_goal_x, run_closed_loop
from ..errors import RockerBogieError
from ..paths import check_output_dir, check_output_file
from ..physics.bondgraph.dot import to_dot
from ..physics.params import WHEELS, RoverParams, load_params
from ..physics.rover_model import build_graph, build_model
from ..physics.scenario import Scenario, load_scenario, scenario_names
from ..physics.simulate import (
    COLUMNS,
    DEFAULT_METHOD,
    METHODS,
    RUN_MAX_STEP_S,
    RUN_RTOL,
    Stepper,
    motion_summary,
    run_offline,
    start_state,
)
from ..physics.spatial.run3d import RUN_MAX_STEP_S as RUN_MAX_STEP_S3D
from ..physics.spatial.run3d import RUN_RTOL as RUN_RTOL3D
from ..physics.spatial.run3d import SPATIAL_METHODS
from ..physics.terrain import parse_terrain


def add_commands(sub: Any, finite: Any, config: argparse.ArgumentParser) -> None:
    sim = sub.add_parser("simulate", parents=[config], help="run the bond-graph plant on a scenario or terrain",
                         description="Run the bond-graph plant offline (adaptive stiff solver) and write "
                                     "trajectory.csv, summary.json and plots to DIR.")
    sim.add_argument("scenario", nargs="?", help=f"scenario name ({', '.join(scenario_names())}) or YAML path")
    sim.add_argument("--terrain", metavar="SPEC", help="terrain spec instead of a scenario")
    sim.add_argument("--duration", type=finite, metavar="S", help="simulated time (s)")
    sim.add_argument("--voltage", type=finite, metavar="V", help="constant voltage on every motor (V)")
    sim.add_argument("--friction", type=finite, metavar="MU", help="ground friction coefficient (overrides config)")
    sim.add_argument("--out", metavar="DIR", default="out", help="output folder (default: out)")
    sim.add_argument("--gif", action="store_true", help="also write animation.gif")
    sim.add_argument("--method", choices=METHODS, default=None,
                     help=f"offline integrator (default: {DEFAULT_METHOD} in C, lsoda without a C compiler; "
                          "lsoda is scipy's solve_ivp, the reference)")
    sim.add_argument("--rtol", type=finite, default=None, metavar="R",
                     help=f"the integrator's relative tolerance, its absolute ones scaled with it "
                          f"(default {RUN_RTOL:g}, spatial {RUN_RTOL3D:g}; 1e-6 for the reference accuracy, "
                          "docs/benchmarks.md, docs/spatial.md)")
    sim.add_argument("--bag", action="store_true",
                     help="also write DIR/bag: the plant's topics from this run, as the recorder writes them")
    sim.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="storage of --bag (mcap)")
    sim.add_argument("--control", metavar="LAW",
                     help="run a control law in closed loop with the fixed-step plant (as the plant node) instead of a "
                          "constant voltage: open, speed, coordinated, traction or climb (docs/control.md)")
    sim.add_argument("--speed", type=finite, default=NOMINAL_SPEED_M_S, metavar="M_S",
                     help=f"--control: the commanded speed (m/s; default {NOMINAL_SPEED_M_S:g})")
    sim.add_argument("--voltage-limit", type=finite, default=DEFAULT_VOLTAGE_LIMIT_V, metavar="V",
                     help=f"--control: the law's output clamp (V; default {DEFAULT_VOLTAGE_LIMIT_V:g}, "
                          "the motors' winding)")
    sim.add_argument("--control-rate", type=finite, default=DEFAULT_RATE_HZ, metavar="HZ",
                     help=f"--control: the law's rate, zero-order hold between (Hz; default {DEFAULT_RATE_HZ:g})")
    sim.add_argument("--oracle", action="store_true",
                     help="--control: give the law the plant's true contact angles instead of the estimator's "
                          "(for comparison only)")
    sim.add_argument("--model", choices=("planar", "spatial"), default="planar",
                     help="planar (default) or spatial: the 3D rover on a 2.5D --terrain (docs/spatial.md)")
    sim.add_argument("--config3d", metavar="FILE",
                     help="spatial rover YAML (default: the packaged config/rover3d.yaml)")
    sim.add_argument("--steer", type=finite, metavar="DEG", help="spatial: a constant corner-steering angle (deg)")
    sim.add_argument("--yaw-rate", type=finite, metavar="RAD_S",
                     help="spatial: turn at this yaw rate through the steering kinematics (rad/s)")
    sim.set_defaults(func=cmd_simulate)

    gr = sub.add_parser("graph", parents=[config], help="draw the rover's bond graph (Graphviz DOT)",
                        description="Write the rover's bond graph as DOT, and render it with Graphviz' dot "
                                    "when the file name ends in .svg or .png.")
    gr.add_argument("--out", required=True, metavar="FILE", help="FILE.svg, FILE.png or FILE.dot")
    gr.add_argument("--model", choices=("planar", "spatial"), default="planar", help="planar (default) or spatial")
    gr.set_defaults(func=cmd_graph)

    be = sub.add_parser("bench", parents=[config], help="real-time factors of the offline solver and the 1 kHz stepper",
                        description="Real-time factor (simulated s per wall s, measured in this run) of the "
                                    "offline simulation of each scenario and of the fixed-step stepper at 1 kHz.")
    be.add_argument("--stepper-seconds", type=finite, default=5.0, metavar="S", help="stepper run length (s)")
    be.add_argument("--max-step", type=finite, default=None, metavar="S",
                    help=f"longest integrator step (s; default {RUN_MAX_STEP_S}, spatial {RUN_MAX_STEP_S3D}, as the "
                         "simulate command)")
    be.add_argument("--rtol", type=finite, default=None, metavar="R",
                    help=f"relative tolerance (default {RUN_RTOL:g}, spatial {RUN_RTOL3D:g}, as the simulate command)")
    be.add_argument("--repeat", type=int, default=3, metavar="N",
                    help="runs of the C integrator per scenario; the best is reported (default 3)")
    be.add_argument("--model", choices=("planar", "spatial"), default="planar",
                    help="planar (default) or spatial: flat, slope30, step and a rough turn with the 3D rover, "
                         "and its 1 kHz stepper")
    be.add_argument("--integrator", dest="method3d", choices=SPATIAL_METHODS, default=SPATIAL_METHODS[0],
                    help=f"spatial: the offline integrator (default {SPATIAL_METHODS[0]}, a Jacobian for several "
                         "steps; rodas4: a new one at every step, for comparison)")
    be.set_defaults(func=cmd_bench)


def _params(args: argparse.Namespace) -> RoverParams:
    params = load_params(args.config)
    if getattr(args, "friction", None) is not None:  # ranges: cli.ranges.RANGES
        mu = args.friction
        params = dataclasses.replace(params, ground=dataclasses.replace(params.ground, friction_coefficient=mu))
    return params


def _scenario(args: argparse.Namespace, params: RoverParams) -> Scenario:
    if args.scenario and args.terrain:
        raise RockerBogieError("give a scenario or --terrain, not both")
    if args.scenario:
        sc = load_scenario(args.scenario)
    elif args.terrain:
        sc = Scenario(name="custom", description=args.terrain, terrain=parse_terrain(args.terrain), duration_s=6.0,
                      voltage_v=params.motor.nominal_voltage_v, x_rear_m=0.0)
    else:
        raise RockerBogieError(f"name a scenario ({', '.join(scenario_names())}) or give --terrain SPEC")
    if args.duration is not None:
        sc = dataclasses.replace(sc, duration_s=args.duration)
    if args.voltage is not None:
        sc = dataclasses.replace(sc, voltage_v=args.voltage)
    return sc


def write_outputs(out: Path, traj: dict[str, np.ndarray], summary: dict[str, Any]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with (out / "trajectory.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        data = np.column_stack([traj[c] for c in COLUMNS])
        for row in data:
            writer.writerow([f"{v:.9g}" for v in row])
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")


def _whole_run_defaults(args: argparse.Namespace) -> None:
    """``--rtol`` (and ``--max-step``, where the command has it) left unset take the model's whole-run
    settings: the planar and the spatial runs have their own."""
    spatial = args.model == "spatial"
    if args.rtol is None:
        args.rtol = RUN_RTOL3D if spatial else RUN_RTOL
    if getattr(args, "max_step", 0.0) is None:
        args.max_step = RUN_MAX_STEP_S3D if spatial else RUN_MAX_STEP_S


def cmd_simulate(args: argparse.Namespace) -> int:
    _whole_run_defaults(args)
    if args.model == "spatial":
        from .spatial import cmd_simulate_spatial

        return cmd_simulate_spatial(args)
    if args.steer is not None or args.yaw_rate is not None or args.config3d:
        raise RockerBogieError("--steer, --yaw-rate and --config3d need --model spatial")
    from tqdm import tqdm

    out = Path(args.out)
    check_output_dir(out, "--out")
    if args.bag:
        check_output_dir(out / "bag", "--bag")
    params = _params(args)
    sc = _scenario(args, params)
    model = build_model(params, sc.terrain)
    bar = tqdm(total=round(sc.duration_s, 3), desc=f"simulate {sc.name}", unit="sim s", file=sys.stderr,
               disable=None, bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}<{remaining}]")
    last = [0.0]

    def progress(t: float) -> None:
        bar.update(t - last[0])
        last[0] = t

    law = None
    if args.control is not None:
        if args.control not in LAWS:
            raise RockerBogieError(f"--control '{args.control}' is unknown: use one of {', '.join(LAWS)}")
        if args.voltage is not None:
            raise RockerBogieError("--voltage is the constant-voltage run: with --control give --speed "
                                   "(and --voltage-limit)")
        law = make_law(args.control, params, voltage_limit_v=args.voltage_limit)
    elif args.oracle:
        raise RockerBogieError("--oracle needs --control LAW")
    wall = time.perf_counter()
    res: Any
    try:
        if law is not None:
            res = run_closed_loop(params, sc.terrain, law, sc.duration_s, args.speed, x_rear_m=sc.x_rear_m,
                                  rate_hz=args.control_rate, oracle=args.oracle, progress=progress)
        else:
            res = run_offline(params, sc.terrain, sc.voltage_v, sc.duration_s, x_rear_m=sc.x_rear_m,
                              progress=progress, model=model, method=args.method, rtol=args.rtol,
                              max_step_s=RUN_MAX_STEP_S)
    finally:
        bar.close()
    wall = time.perf_counter() - wall
    traj = res.traj
    motion = motion_summary(traj, {w: res.extra[f"alphaN_{w}"] for w in WHEELS})
    st, held = motion["stall_time"], motion["stalled_wheel"]
    summary = {
        "scenario": sc.name, "terrain": sc.terrain.spec, "voltage_v": sc.voltage_v,
        "friction_coefficient": params.ground.friction_coefficient,
        **motion,
        "events": res.events,
        "error": res.error or None,
        "real_time_factor": float(traj["t"][-1] / wall) if wall > 0 else None,
        "method": res.method if law is None else "stepper",
    }
    if law is not None:
        summary["voltage_v"] = None
        control: dict[str, Any] = dict(control_summary(res, params, obstacle_goal_x(sc.terrain, params.wheel_radius_m)))
        summary.update({"speed_m_s": args.speed, "voltage_limit_v": args.voltage_limit,
                        "control_rate_hz": args.control_rate,
                        **control})
    write_outputs(out, traj, summary)
    if args.bag:
        _write_bag(out / "bag", res, params, sc, summary, args.storage, getattr(res, "volts", None))
    from ..analysis.sim_plots import save_all

    gif_bar = tqdm(total=1, desc="animation", unit="frame", file=sys.stderr, disable=None) if args.gif else None

    def frame(i: int, n: int) -> None:
        if gif_bar is not None:
            gif_bar.total = n
            gif_bar.update(1)

    try:
        save_all(traj, params, sc.terrain, out, events=res.events, gif=args.gif, progress=frame)
    finally:
        if gif_bar is not None:
            gif_bar.close()
    distance = float(traj["x_G"][-1] - traj["x_G"][0])
    print(f"{sc.name}: {float(traj['t'][-1]):.2f} s simulated in {wall:.1f} s; distance {distance:.3f} m, "
          f"mean speed {100 * distance / max(float(traj['t'][-1]), 1e-12):.1f} cm/s"
          + (f", stalled at {st:.2f} s" + (f" (held by the {held} wheel)" if held else "") if st is not None
             else ""))
    for ev in res.events[:20]:
        print(f"  {ev['time']:6.2f} s  {ev['wheel']:<6} {ev['what']}")
    if law is not None:
        epm = summary["energy_per_m_j"]
        print(f"control {args.control}{' (oracle contact angles)' if args.oracle else ''}: "
              + ({True: "crossed, ", False: "not crossed, "}.get(summary["crossed"], ""))
              + (f"{epm:.1f} J/m, " if epm is not None else "")
              + "peak current " + ", ".join(f"{v:.2f}" for v in summary["peak_current_a"].values()) + " A, "
              + "mean slip " + ", ".join(f"{1e3 * v:.1f}" for v in summary["mean_slip_m_s"].values()) + " mm/s")
    print(f"wrote {out}/trajectory.csv, summary.json, trajectories.png, velocity.png, forces.png"
          + (", animation.gif" if args.gif else "") + (f", bag/ ({args.storage})" if args.bag else ""))
    if res.error:
        print(f"rocker-bogie simulate: error: {res.error} (results up to then are in {out})", file=sys.stderr)
        return 2
    return 0


def _write_bag(path: Path, res: Any, params: RoverParams, sc: Scenario, summary: dict[str, Any],
               storage: str, volts: np.ndarray | None = None) -> None:
    from ..bag.offline import write_offline_bag

    if path.exists():
        shutil.rmtree(path)
    t = res.traj["t"]
    if volts is None:
        volts = np.vstack([np.full(len(t), float(sc.voltage_v))] * 3)
    info = {"source": "rocker-bogie simulate", "scenario": sc.name, "terrain": sc.terrain.spec,
            "voltage_v": summary["voltage_v"], "friction_coefficient": params.ground.friction_coefficient}
    if summary.get("control"):
        info["control"] = summary["control"]
    if res.error:
        info["error"] = res.error
    write_offline_bag(path, res.traj, res.extra, params, volts, {k: str(v) for k, v in info.items()}, storage,
                      real_time_factor=summary.get("real_time_factor"))


def graph_dot(params: RoverParams) -> str:
    """The rover's bond graph in Graphviz DOT, causal strokes included, one cluster per sub-graph."""
    g = build_graph(params)
    g.assign_causality()
    return to_dot(g, "rover")


def cmd_graph(args: argparse.Namespace) -> int:
    out = Path(args.out)
    check_output_file(out, "--out", (".svg", ".png", ".dot"))
    dot = shutil.which("dot")
    if out.suffix.lower() != ".dot" and dot is None and args.model != "spatial":
        check_output_file(out.with_suffix(".dot"), "--out")
    if args.model == "spatial":
        from .spatial import graph_dot_spatial, params3d, render_graph_spatial

        if out.suffix.lower() != ".dot" and dot is None:  # no Graphviz: drawn with matplotlib
            render_graph_spatial(params3d(args), out)
            print(f"wrote {out} (drawn with matplotlib: Graphviz' dot is not installed)")
            return 0
        dot_text = graph_dot_spatial(params3d(args))
    else:
        dot_text = graph_dot(load_params(args.config))
    if out.suffix.lower() == ".dot":
        out.write_text(dot_text)
        print(f"wrote {out}")
        return 0
    if dot is None:
        dot_path = out.with_suffix(".dot")
        dot_path.write_text(dot_text)
        print(f"Graphviz 'dot' is not installed: wrote {dot_path} instead of {out} "
              f"(render it with: dot -T{out.suffix[1:]} {dot_path} -o {out})")
        return 0
    subprocess.run([dot, f"-T{out.suffix[1:].lower()}", "-o", str(out)], input=dot_text, text=True, check=True,
                   timeout=120)
    print(f"wrote {out}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    _whole_run_defaults(args)
    if args.model == "spatial":
        from .bench3d import cmd_bench_spatial

        return cmd_bench_spatial(args)
    params = load_params(args.config)
    flat_model = build_model(params, parse_terrain("flat"))
    methods = [DEFAULT_METHOD, "lsoda"] if flat_model.native is not None else ["lsoda"]
    repeat = args.repeat
    print(f"offline simulation, rtol {args.rtol:g}, atol {args.rtol * 1e-3:g} (momenta {args.rtol * 1e-1:g} in C), "
          f"max step {1e3 * args.max_step:g} ms, "
          f"{flat_model.engine} right-hand side; "
          f"real-time factor = simulated s / wall s (and / CPU s of the thread), best of {repeat} (lsoda: 1) runs, "
          "model built and start state settled beforehand:")
    for name in scenario_names():
        sc = load_scenario(name)
        model = build_model(params, sc.terrain)
        t0 = time.perf_counter()
        x0 = start_state(model, sc.x_rear_m)
        settle_s = time.perf_counter() - t0
        for method in methods:
            wall = cpu = math.inf
            for _ in range(repeat if method != "lsoda" else 1):
                t0, c0 = time.perf_counter(), time.thread_time()
                res = run_offline(params, sc.terrain, sc.voltage_v, sc.duration_s, model=model, method=method,
                                  x0=x0, max_step_s=args.max_step, rtol=args.rtol)
                wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.thread_time() - c0)
            sim = float(res.traj["t"][-1])
            label = method if method == "lsoda" else f"{method} (C)"
            steps = (f", {res.steps} steps, {res.rejected} rejected, {res.jacobians} Jacobians, "
                     f"{1e6 * cpu / max(res.steps + res.rejected, 1):.1f} us CPU per step") if method != "lsoda" else ""
            print(f"  {name:<8} {label:<11} {sim:6.2f} s in {wall:7.3f} s: {sim / wall:8.1f}x real time "
                  f"({sim / max(cpu, 1e-9):8.1f}x per CPU s)  ({res.rhs_calls} rhs calls{steps})"
                  + (f"  [{res.error}]" if res.error else ""))
        print(f"  {name:<8} start state (settle and statics, once per run): {1e3 * settle_s:.1f} ms")
    if flat_model.native is not None:
        from ..sweep.bench import whole_run_lines

        print("\n".join(whole_run_lines(max(repeat, 10))))
    model = flat_model
    stepper = Stepper(model, start_state(model, 0.0), 1e-3)
    u = np.zeros(len(model.compiled.inputs))
    u[:3] = params.motor.nominal_voltage_v
    n = round(args.stepper_seconds / 1e-3)
    t0 = time.perf_counter()
    for _ in range(n // 10):  # ten steps per call, as the node does at 100 Hz publishing and 1 kHz physics
        stepper.advance(10, u)
    wall = time.perf_counter() - t0
    print(f"fixed-step stepper at 1 kHz (flat, {model.engine} engine): {n} steps in {wall:.2f} s: "
          f"{n * 1e-3 / wall:.1f}x real time, {1e6 * wall / n:.2f} us per step")
    py = build_model(params, parse_terrain("flat"), native=False)
    slow = Stepper(py, start_state(py, 0.0), 1e-3)
    m_py = max(200, n // 10)
    t0 = time.perf_counter()
    for _ in range(m_py):
        slow.step(u)
    wall_py = time.perf_counter() - t0
    print(f"fixed-step stepper at 1 kHz (flat, python engine): {m_py} steps in {wall_py:.2f} s: "
          f"{m_py * 1e-3 / wall_py:.1f}x real time; C / Python speed ratio {(wall_py / m_py) / (wall / n):.1f}x")
    if not math.isfinite(float(stepper.x.sum())):
        raise RockerBogieError("the stepper blew up during the benchmark")
    return 0
