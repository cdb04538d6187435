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
from .laws import CONTROL_LAWS
from .spec import Base, rover_tree


def scenario(base: Base, point: Mapping[str, float]) -> tuple[RoverParams, Any, float | None, float, float]:
    """(params, terrain, x the rear wheel must pass to have crossed or None, voltage, duration) of a point."""
    from ..physics.climbmap import APPROACH_M, run_duration_s
    from ..physics.terrain import ditch, flat, parse_terrain, step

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
    return {"crossed": False, "stalled": False, "stalled_wheel": None, "distance_m": NAN, "mean_speed_m_s": NAN,
            "energy_per_m_j": NAN, "peak_current_a": NAN, "peak_slip_m_s": NAN, "min_normal_force_n": NAN,
            "error": error}


def run_point(base: Base, point: Mapping[str, float]) -> dict[str, Any]:
    """The metrics of one run (the keys of :data:`.spec.METRICS`)."""
    from ..physics.rover_model import build_model
    from ..physics.simulate import held_wheel, run_offline, stall_time

    try:
        params, terrain, goal, voltage, duration = scenario(base, point)
        model = build_model(params, terrain)
        drive = CONTROL_LAWS[base.control](params, point, voltage)
        res = run_offline(params, terrain, drive, duration, x_rear_m=base.x_rear_m, sample_hz=base.sample_hz,
                          model=model)
    except RockerBogieError as exc:
        return _failed(str(exc))
    tr, ex = res.traj, res.extra
    t = tr["t"]
    dist = float(tr["x_G"][-1] - tr["x_G"][0])
    dur = float(t[-1] - t[0])
    # Electrical energy into the motors: the integral of sum u_i i_i (trapezoid over the samples).
    if callable(drive):
        u = np.array([drive(float(tk)) for tk in t])
    else:
        u = np.full((len(t), 3), float(drive))
    power = sum(u[:, k] * tr[f"i_{w}"] for k, w in enumerate(WHEELS))
    energy = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))) if len(t) > 1 else 0.0
    st = stall_time(tr)
    held = held_wheel(tr, {w: ex[f"alphaN_{w}"] for w in WHEELS}, st) if st is not None else None
    crossed = (float(tr["x_C"][-1]) > goal) if goal is not None else (st is None and not res.error)
    return {
        "crossed": bool(crossed and not res.error),
        "stalled": st is not None,
        "stalled_wheel": held,
        "distance_m": dist,
        "mean_speed_m_s": dist / dur if dur > 0.0 else NAN,
        "energy_per_m_j": energy / dist if dist > 1e-3 else NAN,
        "peak_current_a": float(max(np.max(np.abs(tr[f"i_{w}"])) for w in WHEELS)),
        "peak_slip_m_s": float(max(np.max(np.abs(ex[f"slip_{w}"])) for w in WHEELS)),
        "min_normal_force_n": float(min(np.min(tr[f"N_{w}"]) for w in WHEELS)),
        "error": res.error,
    }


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
