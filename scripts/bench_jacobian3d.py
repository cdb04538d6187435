"""Integrator settings of the spatial plant, measured: python scripts/bench_jacobian3d.py [--cases step,slope30]

For the bench's ``slope30`` and ``step`` cases (``rocker-bogie bench --model spatial``), each setting
(method, Jacobian age for the W-method, rtol, finite-difference or analytic Jacobian) runs the case once;
printed: steps (rejected), Jacobians, rhs calls (an analytic Jacobian counts as one), the real-time factor
from the process's CPU time (less sensitive to other jobs than the wall clock; still a lower bound on a
loaded machine), and the largest differences from a reference run (RODAS4, rtol 1e-9, finite-difference
Jacobian) at the 200 Hz samples: x_G and the left wheels' normal forces. Then the cost of one
right-hand side (``rbs_rhs_g``, a new geometry) and of one analytic Jacobian (``rbs_jac_a``) at the start,
and ``rbs_jac_a`` against its Python twin (:func:`..codegen.jacobian_function`) over the reference run's
states: the largest difference, relative to the largest entry of each column (the C and Python terrain
queries' last bits count 1e8 times in their forward differences).
The analytic Jacobian's C (``build_model3d(analytic_jacobian=True)``) is 4 MB on terrain with faces: the
first run compiles it for minutes (it is cached afterwards).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this source tree, not an installed copy

import argparse
import ctypes
import time

import numpy as np

from rocker_bogie_sim.cli.bench3d import _volts, cases
from rocker_bogie_sim.physics.bondgraph.codegen import jacobian_function
from rocker_bogie_sim.physics.bondgraph.native import _geometry_rhs
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.plant3d import SpatialModel, build_model3d, terrain_hn_function
from rocker_bogie_sim.physics.spatial.run3d import MAX_JAC_AGE, inputs3d, run_spatial, start_state3d
from rocker_bogie_sim.physics.spatial.section25d import has_edges, section_contact_function
from rocker_bogie_sim.physics.spatial.terrain25d import Terrain25D, parse_terrain25d

SETTINGS = (  # (method, Jacobian age, rtol, analytic)
    ("ros34pw2", MAX_JAC_AGE, 1e-6, False),
    ("ros34pw2", MAX_JAC_AGE, 1e-4, False),
    ("rodas4", 1, 1e-4, False),
    ("ros34pw2", MAX_JAC_AGE, 1e-6, True),
    ("ros34pw2", 5, 1e-6, True),
    ("ros34pw2", 1, 1e-6, True),
    ("ros34pw2", 1, 1e-4, True),
    ("rodas4", 1, 1e-5, True),
    ("rodas4", 1, 1e-4, True),
    ("rodas4", 1, 1e-3, True),
)


def _c_against_python(model: SpatialModel, terrain: Terrain25D, xs: np.ndarray, u: np.ndarray) -> float:
    """max over the states xs of |J_C - J_Python| / (the column's largest |J_Python| + 1e-300)."""
    nat, c = model.native, model.compiled
    assert nat is not None
    ext = {"terrain_sec": section_contact_function(terrain)} if has_edges(terrain) else \
        {"terrain_hn": terrain_hn_function(terrain)}
    jac_py = jacobian_function(c, list(c.states), ext)
    p = ctypes.c_void_p
    jac = nat.symbol("rbs_jac_a", (ctypes.c_double, p, p, p, p, p, p, ctypes.c_int))
    rhs_g = nat.symbol("rbs_rhs_g", (ctypes.c_double, p, p, p, p, ctypes.c_int, p, p, ctypes.c_int))
    geo = np.zeros(max(1, _geometry_rhs(c.equations, c.states, c.inputs, c.parameters)[1]))
    n = len(c.states)
    common = (nat.parameters.ctypes.data, nat.terrain.ctypes.data, nat.n_segments)
    worst = 0.0
    for x in xs:
        x = np.ascontiguousarray(x)
        jc, jp = np.zeros((n, n)), np.zeros((n, n))
        rhs_g(0.0, x.ctypes.data, u.ctypes.data, np.zeros(n).ctypes.data, geo.ctypes.data, 0, *common)
        jac(0.0, x.ctypes.data, u.ctypes.data, geo.ctypes.data, jc.ctypes.data, *common)
        jac_py(0.0, x, u, jp)
        worst = max(worst, float(np.max(np.abs(jc - jp) / (np.max(np.abs(jp), axis=0) + 1e-300))))
    return worst


def _per_call_us(model: SpatialModel, x: np.ndarray, u: np.ndarray) -> tuple[float, float]:
    """CPU microseconds of one rbs_rhs_g (new geometry) and of one rbs_jac_a at x (best of 5 x 300 calls)."""
    nat, c = model.native, model.compiled
    assert nat is not None
    p = ctypes.c_void_p
    jac = nat.symbol("rbs_jac_a", (ctypes.c_double, p, p, p, p, p, p, ctypes.c_int))
    rhs_g = nat.symbol("rbs_rhs_g", (ctypes.c_double, p, p, p, p, ctypes.c_int, p, p, ctypes.c_int))
    geo = np.zeros(max(1, _geometry_rhs(c.equations, c.states, c.inputs, c.parameters)[1]))
    dx, J = np.zeros(len(x)), np.zeros((len(x), len(x)))
    common = (nat.parameters.ctypes.data, nat.terrain.ctypes.data, nat.n_segments)
    out = []
    for fn, args in ((rhs_g, (0.0, x.ctypes.data, u.ctypes.data, dx.ctypes.data, geo.ctypes.data, 0, *common)),
                     (jac, (0.0, x.ctypes.data, u.ctypes.data, geo.ctypes.data, J.ctypes.data, *common))):
        best = float("inf")
        for _ in range(5):
            t0 = time.process_time()
            for _ in range(300):
                fn(*args)
            best = min(best, (time.process_time() - t0) / 300)
        out.append(1e6 * best)
    return out[0], out[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cases", default="slope30,step")
    ap.add_argument("--check-only", action="store_true", help="only the C against Python comparison")
    args = ap.parse_args()
    wanted = args.cases.split(",")
    p = load_params3d()
    print("spatial plant, integrator settings (one run each; real-time factor from CPU time; differences from "
          "RODAS4 at rtol 1e-9 at the 200 Hz samples):")
    for case in cases(p):
        if case.name not in wanted:
            continue
        terrain = parse_terrain25d(case.terrain)
        volts, steer = _volts(p, case)
        u = inputs3d(volts, steer)
        models = {aj: build_model3d(p, terrain, analytic_jacobian=aj) for aj in (False, True)}
        x0 = start_state3d(models[False], 0.0, steer=steer)
        ref = run_spatial(models[False], u, case.duration_s, x0, rtol=1e-9, method="rodas4")
        ix = ref.states.index("x_G")
        cols = [ref.probe_names.index(f"N_{w}") for w in ("AL", "BL", "CL")]
        for method, age, rtol, aj in () if args.check_only else SETTINGS:
            t0 = time.process_time()
            run = run_spatial(models[aj], u, case.duration_s, x0, rtol=rtol, method=method, max_jac_age=age)
            cpu = time.process_time() - t0
            m = min(len(run.t), len(ref.t))
            dx = float(np.max(np.abs(run.x[:m, ix] - ref.x[:m, ix])))
            dn = float(np.max(np.abs(run.probes[:m][:, cols] - ref.probes[:m][:, cols])))
            name = f"{method.upper()}{f' age {age}' if method == 'ros34pw2' else ''}, rtol {rtol:g}, " \
                   f"{'analytic' if aj else 'finite-difference'} Jacobian"
            print(f"  {case.name:<8} {name:<52} {run.steps:5d} steps ({run.rejected:4d} rejected), "
                  f"{run.jacobians + run.momentum_jacobians:5d} Jacobians, {run.rhs_calls:6d} rhs calls, "
                  f"{run.t[-1] / cpu:6.1f}x real time; x_G within {dx:.1e} m, N within {dn:.3f} N"
                  + (f"  [{run.error}]" if run.error else ""))
        rhs_us, jac_us = (0.0, 0.0) if args.check_only else _per_call_us(models[True], np.ascontiguousarray(x0), u)
        if not args.check_only:
            print(f"  {case.name:<8} at the start: rbs_rhs_g {rhs_us:.1f} us, rbs_jac_a {jac_us:.1f} us "
                  f"({jac_us / rhs_us:.1f} right-hand sides)")
        worst = _c_against_python(models[True], terrain, ref.x[::20], u)
        print(f"  {case.name:<8} rbs_jac_a against the Python twin at {len(ref.x[::20])} states of the run: "
              f"within {worst:.1e} of each column's largest entry")


if __name__ == "__main__":
    main()
