"""The cost of one whole offline run, measured in this process: the figure ``rocker-bogie bench`` and
``scripts/bench_sweep.py`` print.

A whole run is what a sweep's run does (:func:`.run.run_point`): the model built from the parameters, the start
pose settled, the integration, the metrics; no output files. The scenario: 10 s towards a 0.1 m step at
mu 0.7, sampled at 50 Hz, the default rover at its nominal voltage, the whole runs' integrator settings.
"""

from __future__ import annotations

import time


def whole_run(repeat: int) -> tuple[float, float, float, float, dict[str, float], dict[str, int], str]:
    """Best wall and CPU seconds of one whole 10 s run, of its start state (settling and sink), the
    simulated time, the parts of the run (best CPU s each: start state, the C integrator, the rest), the
    integrator's counts (steps, rejected, rhs calls, Jacobians: they do not depend on the machine) and
    its method and tolerances."""
    from ..errors import ConfigError
    from ..physics.loader import load_yaml
    from ..physics.params import default_config_path, params_from_dict
    from ..physics.rover_model import build_model
    from ..physics.simulate import RUN_MAX_STEP_S, RUN_RTOL, run_offline, start_state
    from .run import run_point, scenario
    from .spec import Base, TerrainSpec, rover_tree

    base = Base(rover=load_yaml(default_config_path(), "rover config", ConfigError),
                terrain=TerrainSpec(kind="step", height_m=0.1, start_m=0.85), duration_s=10.0, sample_hz=50.0,
                x_rear_m=0.0, voltage_v=None, control="open", model="planar")
    point = {"friction": 0.7}
    run_point(base, point)  # the model is loaded (and compiled, if the cache lacks it) once
    walls, cpus, settles, integrates, c_parts = [], [], [], [], []
    params, terrain, _, voltage, duration = scenario(base, point)
    model = build_model(params_from_dict(rover_tree(base, point)), terrain)
    from ..physics.bondgraph.native import NativeModel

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


def whole_run_lines(repeat: int) -> list[str]:
    """The whole run's figure as printed: the real-time factor (wall and CPU), its parts and the integrator's
    counts."""
    wall, cpu, settle_cpu, sim, parts, counts, how = whole_run(repeat)
    return [f"whole run, 10 s step scenario (build, settle, integrate, metrics; no outputs), best of {repeat}: "
            f"{wall * 1e3:.1f} ms wall, {cpu * 1e3:.1f} ms CPU: {sim / wall:.0f}x real time (wall), "
            f"{sim / cpu:.0f}x (CPU); start state (settling, sink) {settle_cpu * 1e3:.1f} ms CPU "
            f"({settle_cpu / cpu:.0%})",
            "  its parts (best CPU of each): " + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in parts.items()),
            f"  the integrator ({how}): " + ", ".join(f"{v} {k}" for k, v in counts.items())]
