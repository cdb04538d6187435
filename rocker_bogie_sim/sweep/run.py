"""One run of a sweep: a pure function ``(base, point) -> metrics``.

The same base and point give bit-identical metrics in any process on any worker: the run builds
the model from the values alone (the compiled library holds no value, :mod:`..physics.rover_model`),
settles deterministically and integrates with the same C code. A run that fails (a blow-up, a pose
that does not exist) returns its error in ``error`` and the metrics it has as NaN.

The control law is named in the SPEC (``control``) and looked up in :data:`.laws.CONTROL_LAWS`.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import RockerBogieError
from ..physics.params import WHEELS, RoverParams, params_from_dict
from .laws import CLOSED_LOOP_LAWS, CONTROL_LAWS
from .spec import Base, rover_tree


def scenario(base: Base, point: Mapping[str, float]) -> tuple[RoverParams, Any, float | None, float, float]:
    """(params, terrain, x the rear wheel must pass to have crossed or None, voltage, duration) of a point."""
    from ..physics.climbmap import APPROACH_M, run_duration_s
    from ..physics.terrain import ditch, flat, parse_terrain, rough, step

    params = params_from_dict(rover_tree(base, point))
    t = base.terrain
    r = params.wheel_radius_m
    start = t.start_m if t.start_m is not None else float(params.geometry.vec("C", "A")[0]) + r + APPROACH_M
    start += base.x_rear_m if t.start_m is None else 0.0
    goal: float | None = None
    if t.kind == "step":
        terrain = step(point.get("step_height_m", t.height_m), start)
        goal = start + r
    elif t.kind == "ditch":
        width = point.get("ditch_width_m", t.width_m)
        terrain = ditch(point.get("ditch_depth_m", t.depth_m), width, start)
        goal = start + width + r
    elif t.kind == "flat":
        terrain = flat()
    elif t.kind == "rough":
        terrain = rough(point.get("rough_rms_m", t.rms_m), point.get("rough_correlation_m", t.correlation_m),
                        int(point.get("terrain_seed", t.seed)), t.length_m)
    else:
        terrain = parse_terrain(t.spec)
    voltage = point.get("voltage_v", base.voltage_v if base.voltage_v is not None
                        else params.motor.nominal_voltage_v)
    if base.duration_s is not None:
        duration = base.duration_s
    else:
        assert goal is not None
        duration = run_duration_s(params, voltage, goal - base.x_rear_m + 0.05)
    return params, terrain, goal, voltage, duration


NAN = float("nan")


def _failed(error: str) -> dict[str, Any]:
    return {"crossed": False, "stalled": False, "stalled_wheel": None, "stall_time_s": NAN, "final_x_rear_m": NAN,
            "distance_m": NAN, "mean_speed_m_s": NAN,
            "energy_per_m_j": NAN, "peak_current_a": NAN, "peak_slip_m_s": NAN, "min_normal_force_n": NAN,
            "error": error}


def run_point(base: Base, point: Mapping[str, float]) -> dict[str, Any]:
    """The metrics of one run (the keys of :data:`.spec.METRICS`)."""
    from ..physics.rover_model import build_model
    from ..physics.simulate import RUN_MAX_STEP_S, RUN_RTOL, held_wheel, run_offline, stall_time

    try:
        if base.model == "spatial":
            return _run_spatial(base, point)
        params, terrain, goal, voltage, duration = scenario(base, point)
        if base.control in CLOSED_LOOP_LAWS:
            tr, ex, u, error = _closed_loop(base, point, params, terrain, goal)
        else:
            model = build_model(params, terrain)
            drive = CONTROL_LAWS[base.control](params, point, voltage)
            res = run_offline(params, terrain, drive, duration, x_rear_m=base.x_rear_m, sample_hz=base.sample_hz,
                              model=model, rtol=RUN_RTOL, max_step_s=RUN_MAX_STEP_S, with_events=False)
            tr, ex, error = res.traj, res.extra, res.error
            t = tr["t"]
            u = np.array([drive(float(tk)) for tk in t]) if callable(drive) else np.full((len(t), 3), float(drive))
    except (RockerBogieError, ValueError) as exc:
        return _failed(str(exc))
    st = stall_time(tr)
    held = held_wheel(tr, {w: ex[f"alphaN_{w}"] for w in WHEELS}, st) if st is not None else None
    crossed = (float(tr["x_C"][-1]) > goal) if goal is not None else (st is None and not error)
    return _metrics(tr["t"], tr["x_G"], u, np.array([tr[f"i_{w}"] for w in WHEELS]).T,
                    np.array([ex[f"slip_{w}"] for w in WHEELS]).T, np.array([tr[f"N_{w}"] for w in WHEELS]).T,
                    bool(crossed), st, held, float(tr["x_C"][-1]), error)


def _metrics(t: np.ndarray, x_g: np.ndarray, u: np.ndarray, i: np.ndarray, slip: np.ndarray, normal: np.ndarray,
             crossed: bool, stall_s: float | None, held: str | None, final_x_rear_m: float, error: str
             ) -> dict[str, Any]:
    """The metrics from the samples: times, the CoM's x, and per motor (columns) voltage, current, slip
    and normal force; the stall's time (None: no stall) and the rear wheel's final x."""
    dist = float(x_g[-1] - x_g[0])
    dur = float(t[-1] - t[0])
    # Electrical energy into the motors: the integral of sum u_i i_i (trapezoid over the samples).
    power = np.sum(u * i, axis=1)
    energy = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))) if len(t) > 1 else 0.0
    return {
        "crossed": bool(crossed and not error),
        "stalled": stall_s is not None,
        "stalled_wheel": held,
        "stall_time_s": NAN if stall_s is None else float(stall_s),
        "final_x_rear_m": final_x_rear_m,
        "distance_m": dist,
        "mean_speed_m_s": dist / dur if dur > 0.0 else NAN,
        "energy_per_m_j": energy / dist if dist > 1e-3 else NAN,
        "peak_current_a": float(np.max(np.abs(i))),
        "peak_slip_m_s": float(np.max(np.abs(slip))),
        "min_normal_force_n": float(np.min(normal)),
        "error": error,
    }


def _closed_loop(base: Base, point: Mapping[str, float], params: RoverParams, terrain: Any, goal: float | None
                 ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray, str]:
    """A closed-loop law's run (as ``climbmap --control``'s cells): ends once the rear wheel has crossed."""
    from ..control.climbmap import cell_duration_s
    from ..control.laws import make_law
    from ..control.offline import run_closed_loop

    speed = point.get("speed_m_s", base.speed_m_s)
    duration = base.duration_s or 0.0
    law = CLOSED_LOOP_LAWS[base.control]
    if base.duration_s is None:
        assert goal is not None
        duration = cell_duration_s(law, goal - base.x_rear_m + 0.05, speed)
    res = run_closed_loop(params, terrain, make_law(law, params, voltage_limit_v=base.voltage_limit_v),
                          duration, speed, x_rear_m=base.x_rear_m, oracle=base.oracle,
                          stop=None if goal is None else (lambda s: s["x_C"] > goal + 0.02))
    return res.traj, res.extra, res.volts.T, res.error


_SPATIAL_MODELS: dict[str, Any] = {}
"""The spatial models this process built, by their parameters and terrain (building one takes seconds;
the runs of a sweep over inputs, such as the voltage, share it). At most :data:`_SPATIAL_KEEP`."""
_SPATIAL_KEEP = 4


def _spatial_model(params3d: Any, terrain_spec: str) -> Any:
    """The 3D rover's model of these parameters on this terrain: built once per process and key (a pure
    function of the two; every run still integrates from its own start)."""
    from ..physics.spatial.plant3d import build_model3d
    from ..physics.spatial.terrain25d import parse_terrain25d

    key = repr((params3d, terrain_spec))
    if key not in _SPATIAL_MODELS:
        if len(_SPATIAL_MODELS) >= _SPATIAL_KEEP:
            _SPATIAL_MODELS.pop(next(iter(_SPATIAL_MODELS)))
        _SPATIAL_MODELS[key] = build_model3d(params3d, parse_terrain25d(terrain_spec))
    return _SPATIAL_MODELS[key]


def _run_spatial(base: Base, point: Mapping[str, float]) -> dict[str, Any]:
    """The 3D rover (its planar half the point's rover) on the terrain's 2.5D form, driven open loop or by
    the six wheel speed loops (``control: speed``, straight ahead at the point's or the SPEC's speed)."""
    import dataclasses

    from ..physics.simulate import stall_time
    from ..physics.spatial.kinematics3d import WHEELS3D
    from ..physics.spatial.params3d import load_params3d, validate3d
    from ..physics.spatial.run3d import RUN_CHUNK_S, RUN_MAX_STEP_S, RUN_RTOL, inputs3d, run_spatial, start_state3d

    params, terrain, goal, voltage, duration = scenario(base, point)
    # The 3D rover's own fields (body, links, steering, track) are config/rover3d.yaml's; its planar half
    # (geometry, wheels, motors, ground) is the point's rover.
    p3 = dataclasses.replace(load_params3d(), planar=params)
    validate3d(p3)
    t = base.terrain
    if t.kind == "rough":
        spec = (f"rough:rms={point.get('rough_rms_m', t.rms_m)!r},"
                f"correlation={point.get('rough_correlation_m', t.correlation_m)!r},"
                f"seed={int(point.get('terrain_seed', t.seed))}")
    else:
        spec = t.spec if t.kind == "spec" else terrain.spec  # step, ditch, flat: extruded across y
    model = _spatial_model(p3, spec)
    if model.native is None:
        raise RockerBogieError("model spatial needs the C engine: no C compiler works")
    wheels = list(WHEELS3D)
    x0 = start_state3d(model, base.x_rear_m)
    if base.control == "speed":  # six wheel PI loops towards the straight drive's speed, at the control rate
        from ..control.offline import DEFAULT_RATE_HZ
        from ..control.offline3d import run_speed_control3d
        from ..physics.spatial.steering import corner_steering

        cmd = corner_steering(p3, point.get("speed_m_s", base.speed_m_s), 0.0)
        run, volts = run_speed_control3d(model, cmd.wheel_speed_rad_s, {}, duration, x0, DEFAULT_RATE_HZ,
                                         base.voltage_limit_v)
    else:
        run = run_spatial(model, inputs3d(voltage), duration, x0, sample_hz=base.sample_hz, rtol=RUN_RTOL,
                          max_step_s=RUN_MAX_STEP_S, chunk_s=RUN_CHUNK_S)
        volts = np.full((len(run.t), len(wheels)), float(voltage))
    current = np.array([run.state(f"p_I_L{w}") / params.motor.inductance_h for w in wheels]).T
    slip = np.array([np.hypot(run.probe(f"slip_l_{w}"), run.probe(f"slip_t_{w}")) for w in wheels]).T
    normal = np.array([run.probe(f"N_{w}") for w in wheels]).T
    tr = {"t": run.t, "x_G": run.state("x_G")}
    st = stall_time(tr)
    rear = [w for w in wheels if w.startswith("C")]
    x_rear = min(float(run.probe(f"cx_{w}")[-1]) for w in rear) if rear else float("-inf")
    crossed = (x_rear > goal) if goal is not None else (st is None and not run.error)
    return _metrics(run.t, tr["x_G"], volts, current, slip, normal, bool(crossed), st, None, x_rear, run.error)


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def run_batch(base: Base, batch: list[tuple[int, dict[str, float]]]) -> list[dict[str, Any]]:
    """Run the points of a batch (a task of the local pool or of a Dask worker): one row each, with
    the point, its metrics, the run's wall and CPU time, the worker and the compilations it caused."""
    from ..physics.bondgraph.native import compile_count

    rows = []
    for index, point in batch:
        c0, t0, cpu0 = compile_count(), time.perf_counter(), time.process_time()
        try:
            metrics = run_point(base, point)
        except Exception as exc:  # a failing run is recorded, the sweep goes on
            metrics = _failed(f"{type(exc).__name__}: {exc}")
        rows.append({"index": index, **point, **metrics, "wall_s": time.perf_counter() - t0,
                     "cpu_s": time.process_time() - cpu0, "worker": worker_name(), "compiles": compile_count() - c0})
    return rows
