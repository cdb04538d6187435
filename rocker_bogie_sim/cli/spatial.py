"""``rocker-bogie simulate --model spatial`` and ``graph --model spatial``: the spatial plant offline.

Open-loop drive: every wheel's voltage is the nominal voltage scaled by its inverse-kinematics
speed over the planar rover's nominal speed (the voltage at which it drives at the thesis'
0.16 m/s), for the reference speed v = 0.16 m/s x voltage / nominal voltage of the middle
axle's midpoint; ``--steer DEG`` turns with a constant corner-steering angle (a virtual front
wheel on the centre line), ``--yaw-rate`` with a yaw rate (with ``--voltage 0``: on the spot).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RockerBogieError
from ..paths import check_output_dir
from ..physics.params import config_file
from ..physics.scenario import load_scenario
from ..physics.spatial.kinematics3d import WHEELS3D, link_pitch, planar_rotation, quaternion_matrix
from ..physics.spatial.params3d import CORNERS, SIDE_SIGN, SIDES, Rover3DParams, load_params3d
from ..physics.spatial.plant3d import build_graph3d, build_model3d
from ..physics.spatial.run3d import (
    RUN_CHUNK_S,
    RUN_MAX_STEP_S,
    RUN_RTOL,
    SpatialRun,
    inputs3d,
    run_spatial,
    start_state3d,
)
from ..physics.spatial.steering import corner_steering, radius_for_steer, wheel_name
from ..physics.spatial.terrain25d import Terrain25D, parse_terrain25d

NOMINAL_SPEED_M_S = 0.16
"""The planar rover's speed at its nominal voltage (the thesis' 16 cm/s, docs/model.md)."""
DEFAULT_DURATION_S = 6.0


def params3d(args: argparse.Namespace) -> Rover3DParams:
    if getattr(args, "config", None):
        raise RockerBogieError("--config names a planar rover; the spatial model reads --config3d (rover3d.yaml)")
    return load_params3d(getattr(args, "config3d", None) or config_file("rover3d.yaml"))


def columns() -> list[str]:
    """The trajectory.csv columns of a spatial run."""
    cols = ["t", "x_G", "y_G", "z_G", "roll", "pitch", "yaw", "delta"]
    cols += [f"{k}_{s}" for s in SIDES for k in ("rocker", "bogie")]
    cols += [f"steer_{c}" for c in CORNERS]
    for w in WHEELS3D:
        cols += [f"omega_{w}", f"i_{w}", f"N_{w}", f"Fl_{w}", f"Ft_{w}", f"cpx_{w}", f"cpy_{w}", f"cpz_{w}"]
    return cols


def trajectory(run: SpatialRun, params: Rover3DParams) -> dict[str, np.ndarray]:
    """The run's columns (:func:`columns`): body pose, joint angles, per wheel spin, current, forces, contact."""
    rpy = run.rpy()
    traj: dict[str, np.ndarray] = {"t": run.t, "x_G": run.state("x_G"), "y_G": run.state("y_G"),
                                   "z_G": run.state("z_G"), "roll": rpy[:, 0], "pitch": rpy[:, 1], "yaw": rpy[:, 2],
                                   "delta": run.state("delta")}
    # The rockers' and bogies' pitch angles (planar convention, nose up) about the body's lateral axis,
    # measured in the heading frame (yaw removed).
    q = np.column_stack([run.state(f"q{k}") for k in range(4)])
    for s in SIDES:
        sg = SIDE_SIGN[s]
        rock, bog = np.empty(len(run.t)), np.empty(len(run.t))
        beta = run.state(f"psi_{s}") + run.state("theta_y") - sg * run.state("delta")
        for k, row in enumerate(q):
            R = quaternion_matrix(row)
            yaw_only = np.array([[math.cos(rpy[k, 2]), -math.sin(rpy[k, 2]), 0.0],
                                 [math.sin(rpy[k, 2]), math.cos(rpy[k, 2]), 0.0], [0.0, 0.0, 1.0]])
            R_r = R @ planar_rotation(sg * float(run.state("delta")[k]))
            rock[k] = link_pitch(R_r, yaw_only)
            bog[k] = link_pitch(R_r @ planar_rotation(float(beta[k])), yaw_only)
        traj[f"rocker_{s}"], traj[f"bogie_{s}"] = rock, bog
    for c in CORNERS:
        traj[f"steer_{c}"] = run.state(f"sigma_{c}")
    from ..physics.motor import reflected_inertia_kg_m2

    j_eq = reflected_inertia_kg_m2(params.planar)
    for w in WHEELS3D:
        traj[f"omega_{w}"] = run.state(f"p_I_w{w}") / j_eq
        traj[f"i_{w}"] = run.state(f"p_I_L{w}") / params.planar.motor.inductance_h
        for name in ("N", "Fl", "Ft", "cpx", "cpy", "cpz"):
            traj[f"{name}_{w}"] = run.probe(f"{name}_{w}")
    return traj


def _steering(args: argparse.Namespace, params: Rover3DParams, voltage_v: float) -> tuple[np.ndarray, dict[str, float],
                                                                                           dict[str, Any]]:
    v_nom = params.planar.motor.nominal_voltage_v
    v_ref = NOMINAL_SPEED_M_S * voltage_v / v_nom
    if args.steer is not None and args.yaw_rate is not None:
        raise RockerBogieError("give --steer or --yaw-rate, not both")
    yaw_rate = 0.0
    if args.steer:
        yaw_rate = v_ref / radius_for_steer(params, math.radians(args.steer))
    elif args.yaw_rate is not None:
        yaw_rate = args.yaw_rate
    cmd = corner_steering(params, v_ref, yaw_rate)
    w_ref = NOMINAL_SPEED_M_S / params.planar.wheel_radius_m
    volts = np.array([v_nom * cmd.wheel_speed_rad_s[w] / w_ref for w in WHEELS3D])
    info = {"reference_speed_m_s": v_ref, "yaw_rate_command_rad_s": yaw_rate,
            "steer_rad": cmd.steer_rad, "wheel_voltage_v": {wheel_name(w): float(v) for w, v in zip(WHEELS3D, volts,
                                                                                                    strict=True)}}
    return volts, cmd.steer_rad, info


SPATIAL_LAWS = ("open", "speed")
"""The control laws of ``--model spatial``: open (constant voltages) and speed (six wheel speed loops)."""


def _scenario3d(args: argparse.Namespace, params: Rover3DParams) -> tuple[str, Terrain25D, float, float, float]:
    """(name, terrain, duration, voltage, x_rear) from a planar scenario or --terrain, with the options."""
    if args.scenario and args.terrain:
        raise RockerBogieError("give a scenario or --terrain, not both")
    if args.scenario:
        sc = load_scenario(args.scenario)
        name, terrain = sc.name, parse_terrain25d(sc.terrain.spec)
        duration, voltage, x_rear = sc.duration_s, sc.voltage_v, sc.x_rear_m
    else:
        name, terrain = "custom", parse_terrain25d(args.terrain or "flat")
        duration, voltage, x_rear = DEFAULT_DURATION_S, params.planar.motor.nominal_voltage_v, 0.0
    if args.duration is not None:
        duration = args.duration
    if args.voltage is not None:
        voltage = args.voltage
    return name, terrain, duration, voltage, x_rear


def cmd_simulate_spatial(args: argparse.Namespace) -> int:
    out = Path(args.out)
    check_output_dir(out, "--out")
    if args.bag:
        check_output_dir(out / "bag", "--bag")
    control = getattr(args, "control", None) or "open"
    if control not in SPATIAL_LAWS:
        raise RockerBogieError(f"--control '{control}' is not available with --model spatial: use "
                               f"{' or '.join(SPATIAL_LAWS)}")
    if getattr(args, "oracle", False):
        raise RockerBogieError("--oracle is planar only (the spatial speed law reads no contact angles)")
    if control == "speed" and args.voltage is not None:
        raise RockerBogieError("--voltage is the constant-voltage run: with --control speed give --speed "
                               "(and --voltage-limit)")
    params = params3d(args)
    if args.friction is not None:
        import dataclasses

        planar = dataclasses.replace(params.planar, ground=dataclasses.replace(params.planar.ground,
                                                                               friction_coefficient=args.friction))
        params = dataclasses.replace(params, planar=planar)
    name, terrain, duration, voltage, x_rear = _scenario3d(args, params)
    v_nom = params.planar.motor.nominal_voltage_v
    if control == "speed":
        # The commanded speed of the middle axle's midpoint: the open drive's reference speed at
        # the voltage that gives it (the steering kinematics take it from there).
        voltage = v_nom * args.speed / NOMINAL_SPEED_M_S
    volts, steer, info = _steering(args, params, voltage)
    model = build_model3d(params, terrain)
    if model.native is None:
        raise RockerBogieError("--model spatial needs the C engine: no C compiler works")
    x0 = start_state3d(model, x_rear, steer=steer)
    wall = time.perf_counter()
    if control == "speed":
        from ..control.offline3d import run_speed_control3d

        cmd = corner_steering(params, info["reference_speed_m_s"], info["yaw_rate_command_rad_s"])
        run, held = run_speed_control3d(model, cmd.wheel_speed_rad_s, steer, duration, x0, args.control_rate,
                                        args.voltage_limit)
        inputs = np.column_stack([held, np.tile(inputs3d(0.0, steer)[6:], (len(held), 1))])
        info = {**info, "control": "speed", "speed_command_m_s": args.speed,
                "wheel_speed_target_rad_s": {wheel_name(w): float(cmd.wheel_speed_rad_s[w]) for w in WHEELS3D},
                "mean_wheel_voltage_v": {wheel_name(w): float(np.mean(held[:, k])) for k, w in enumerate(WHEELS3D)}}
        del info["wheel_voltage_v"]
    else:
        inputs = inputs3d(volts, steer)
        # The whole run's tolerance (RUN_RTOL, or --rtol), measured by scripts/bench_accuracy3d.py.
        rtol = getattr(args, "rtol", None) or RUN_RTOL
        run = run_spatial(model, inputs, duration, x0, rtol=rtol, max_step_s=RUN_MAX_STEP_S, chunk_s=RUN_CHUNK_S)
        info = {**info, "control": "open", "rtol": rtol, "max_step_s": RUN_MAX_STEP_S}
    wall = time.perf_counter() - wall
    traj = trajectory(run, params)
    out.mkdir(parents=True, exist_ok=True)
    cols = columns()
    with (out / "trajectory.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(cols)
        for row in np.column_stack([traj[c] for c in cols]):
            writer.writerow([f"{v:.9g}" for v in row])
    t_end = float(run.t[-1])
    yaw = np.unwrap(traj["yaw"])
    dist = float(np.sum(np.hypot(np.diff(traj["x_G"]), np.diff(traj["y_G"]))))
    summary = {"model": "spatial", "scenario": name, "terrain": terrain.spec,
               "voltage_v": voltage if control == "open" else None, "duration_s": t_end,
               "friction_coefficient": params.planar.ground.friction_coefficient, **info,
               "distance_m": dist, "mean_speed_m_s": dist / max(t_end, 1e-12),
               "mean_yaw_rate_rad_s": float((yaw[-1] - yaw[0]) / max(t_end, 1e-12)),
               "final": {k: float(traj[k][-1]) for k in ("x_G", "y_G", "z_G", "roll", "pitch", "yaw", "delta")},
               "max_abs_roll_rad": float(np.max(np.abs(traj["roll"]))),
               "error": run.error or None, "real_time_factor": t_end / wall if wall > 0 else None,
               "engine": model.engine, "steps": run.steps, "rhs_calls": run.rhs_calls}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    _plots(traj, out)
    if args.gif:
        from ..analysis.spatial_anim import save_gif

        save_gif(run, params, terrain, out / "animation.gif")
    if args.bag:
        _write_bag3d(out / "bag", run, params, inputs, summary, args.storage)
    print(f"spatial: {t_end:.2f} s simulated in {wall:.2f} s; distance {dist:.3f} m, mean yaw rate "
          f"{summary['mean_yaw_rate_rad_s']:.4f} rad/s")
    print(f"wrote {out}/trajectory.csv, summary.json, track.png, heights.png, forces.png"
          + (", animation.gif" if args.gif else "") + (f", bag/ ({args.storage})" if args.bag else ""))
    if run.error:
        print(f"rocker-bogie simulate: error: {run.error} (results up to then are in {out})", file=sys.stderr)
        return 2
    return 0


def _write_bag3d(path: Path, run: SpatialRun, params: Rover3DParams, inputs: np.ndarray, summary: dict[str, Any],
                 storage: str) -> None:
    import shutil

    from ..bag.offline3d import write_offline_bag3d

    if path.exists():
        shutil.rmtree(path)
    info = {"source": "rocker-bogie simulate --model spatial", "model": "spatial", "scenario": summary["scenario"],
            "terrain": summary["terrain"], "control": summary["control"],
            "friction_coefficient": summary["friction_coefficient"]}
    if summary.get("voltage_v") is not None:
        info["voltage_v"] = summary["voltage_v"]
    if summary.get("error"):
        info["error"] = summary["error"]
    write_offline_bag3d(path, run, params, inputs, {k: str(v) for k, v in info.items()}, storage,
                        real_time_factor=summary.get("real_time_factor"))


def _plots(traj: dict[str, np.ndarray], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = traj["t"]
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(traj["x_G"], traj["y_G"], "k-", lw=2, label="body CoM")
    for w in WHEELS3D:
        ax.plot(traj[f"cpx_{w}"], traj[f"cpy_{w}"], lw=0.8, label=f"{wheel_name(w)} contact")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("ground track")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "track.png", dpi=110)
    plt.close(fig)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    a1.plot(t, traj["z_G"], "k-", label="body CoM")
    for w in WHEELS3D:
        a1.plot(t, traj[f"cpz_{w}"], lw=0.8, label=f"{wheel_name(w)} contact")
    a1.set_ylabel("z (m)")
    a1.legend(fontsize=7, ncol=2)
    for k in ("roll", "pitch", "delta"):
        a2.plot(t, np.degrees(traj[k]), label=k)
    a2.set_ylabel("angle (deg)")
    a2.set_xlabel("t (s)")
    a2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "heights.png", dpi=110)
    plt.close(fig)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for w in WHEELS3D:
        a1.plot(t, traj[f"N_{w}"], lw=0.8, label=wheel_name(w))
        a2.plot(t, traj[f"Fl_{w}"], lw=0.8, label=f"{wheel_name(w)} longitudinal")
        a2.plot(t, traj[f"Ft_{w}"], lw=0.8, ls="--", label=f"{wheel_name(w)} lateral")
    a1.set_ylabel("normal force (N)")
    a1.legend(fontsize=7, ncol=2)
    a2.set_ylabel("traction (N)")
    a2.set_xlabel("t (s)")
    a2.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "forces.png", dpi=110)
    plt.close(fig)


def graph_dot_spatial(params: Rover3DParams) -> str:
    """The spatial rover's bond graph in Graphviz DOT, causal strokes included."""
    from ..physics.bondgraph.dot import to_dot

    g = build_graph3d(params)
    g.assign_causality()
    return to_dot(g, "spatial_rover")


def render_graph_spatial(params: Rover3DParams, out: Path) -> None:
    """The spatial rover's bond graph drawn with matplotlib (no Graphviz): the sub-graphs and one wheel in full."""
    from ..analysis.bond_graph_picture import render_bond_graph

    g = build_graph3d(params)
    g.assign_causality()
    render_bond_graph(g, out, "The spatial rover's bond graph")
