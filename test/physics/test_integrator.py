"""The C Rosenbrock integrator (rbs_ros) against closed forms, conservation laws and LSODA."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import simpson
from scipy.linalg import expm

from rocker_bogie_sim.physics.bondgraph.codegen import ModelSpec, generate
from rocker_bogie_sim.physics.bondgraph.native import (
    METHODS,
    build_native,
    c_source,
    compiler,
    geometry_dependencies,
    jacobian_structure,
)
from rocker_bogie_sim.physics.params import WHEELS, load_params
from rocker_bogie_sim.physics.rover_model import build_model
from rocker_bogie_sim.physics.scenario import load_scenario, scenario_names
from rocker_bogie_sim.physics.simulate import (
    DEFAULT_METHOD,
    MAX_STEP_S,
    RUN_MAX_STEP_S,
    RUN_RTOL,
    _debounced,
    _debounced_reference,
    run_offline,
    start_state,
)
from rocker_bogie_sim.physics.terrain import flat, slope

from .test_bondgraph import K_T, L_A, R_A, TAU, B, J, motor_graph

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")
PARAMS = load_params()
V = PARAMS.motor.nominal_voltage_v

# test_bondgraph's DC motor driving an inertia against viscous friction and a load: linear, and
# stiff (electrical time constant L/R = 0.5 ms, mechanical one J R / k^2 = 80 ms).


def _motor():
    m = generate(motor_graph(), ModelSpec(inputs=["V"]))
    lib = build_native(c_source(m.equations, m.states, m.inputs, m.parameters, ""), np.zeros(7))
    assert lib is not None
    return m, lib


def _integrate(m, lib, method: str, x0: np.ndarray, ts: np.ndarray, u: float, rtol: float, atol: float):
    n = len(m.states)
    cols, pat = jacobian_structure(m.equations, m.states)
    geo = geometry_dependencies(m.equations, m.states, m.inputs, m.parameters)
    xs = np.empty((len(ts) - 1, n))
    pr = np.empty((len(ts) - 1, len(m.probes)))
    io = np.array([ts[0], 0.0, 0.0])
    stats = np.zeros(7, dtype=np.int64)
    x = x0.copy()
    n_ok = lib.ros(METHODS[method], io, x, float(ts[-1]), np.array([[u]]), np.zeros(1), ts[1:], xs, pr, rtol,
                   np.full(n, atol), 0.02, cols, np.ascontiguousarray(pat), geo, np.zeros(0, dtype=np.int32), 1.0,
                   10**7, stats)
    assert stats[5] == 0 and n_ok == len(ts) - 1
    return xs, stats


def _motor_closed_form(m, x0: np.ndarray, ts: np.ndarray, u: float) -> np.ndarray:
    """x(t) = x_ss(t) + expm(A t) (x0 - x_ss(0)) for the linear motor (theta grows with omega_ss)."""
    i_l, i_j, i_th = m.states.index("p_L"), m.states.index("p_J"), m.states.index("theta")
    a = np.zeros((3, 3))
    a[0, 0], a[0, 1] = -R_A / L_A, -K_T / J  # L di/dt = V - R i - k omega
    a[1, 0], a[1, 1] = K_T / L_A, -B / J  # J domega/dt = k i - b omega - tau
    a[2, 1] = 1.0 / J
    c = np.array([u, -TAU, 0.0])
    omega = (K_T * u / R_A - TAU) / (B + K_T * K_T / R_A)
    i_ss = (u - K_T * omega) / R_A
    p_ss = np.array([L_A * i_ss, J * omega, 0.0])
    y0 = np.array([x0[i_l], x0[i_j], x0[i_th]])
    out = np.empty((len(ts), len(m.states)))
    for k, t in enumerate(ts):
        # Homogeneous part about the steady state; theta's particular part is omega t.
        dev = expm(a * t) @ (y0 - p_ss)
        y = p_ss + dev + np.array([0.0, 0.0, omega * t])
        out[k, [i_l, i_j, i_th]] = y
    assert np.allclose(a @ p_ss + c, [0.0, 0.0, omega])
    return out


@pytest.mark.parametrize("method", sorted(METHODS))
def test_linear_stiff_motor_follows_its_closed_form(method):
    m, lib = _motor()
    ts = np.linspace(0.0, 0.5, 101)
    x0 = np.zeros(len(m.states))
    exact = _motor_closed_form(m, x0, ts, 12.0)
    errors = []
    for rtol in (1e-5, 1e-7):
        xs, stats = _integrate(m, lib, method, x0, ts, 12.0, rtol, rtol * 1e-3)
        scale = np.abs(exact[1:]).max(axis=0) + 1e-12
        errors.append(float(np.max(np.abs(xs - exact[1:]) / scale)))
        assert stats[0] > 10  # it did adapt its steps
    # Error control: the global error follows the tolerance, and tightening it helps.
    assert errors[0] < 1e-3
    assert errors[1] < errors[0] / 5


@pytest.mark.parametrize(("method", "rtol", "max_step_s"), [("rodas4", 1e-6, MAX_STEP_S),
                                                          ("rodas4", RUN_RTOL, RUN_MAX_STEP_S),
                                                          ("ros34pw2", 1e-6, MAX_STEP_S)])
def test_rover_motor_steady_state_matches_the_closed_form(method, rtol, max_step_s):
    """With the reference settings, the whole runs' (simulate, sweeps) and the W-method."""
    from rocker_bogie_sim.physics.motor import wheel_speed_closed_form
    from rocker_bogie_sim.physics.settle import settle
    from rocker_bogie_sim.physics.statics import solve_statics

    r = run_offline(PARAMS, flat(), V, 2.0, method=method, rtol=rtol, max_step_s=max_step_s)
    assert r.method == method and not r.error and r.steps > 0
    statics = solve_statics(PARAMS, settle(PARAMS, flat(), 0.0))
    for w in WHEELS:
        load = PARAMS.ground.rolling_resistance * PARAMS.wheel_radius_m * statics.normal_n[w]
        assert math.isclose(r.traj[f"omega_{w}"][-1], wheel_speed_closed_form(PARAMS, V, load), rel_tol=2e-3), w


@pytest.mark.parametrize("terrain", [flat(), slope(30.0, 0.9)], ids=["flat", "slope30"])
def test_power_balance_with_the_default_method(terrain):
    """Energy supplied = change of stored energy + energy dissipated, on the C integrator's samples."""
    r = run_offline(PARAMS, terrain, V, 3.0, sample_hz=20000.0)
    assert r.method == DEFAULT_METHOD and not r.error
    t, ex = r.traj["t"], r.extra
    supplied = simpson(ex["P_source"], x=t)
    dissipated = simpson(ex["P_dissipated"], x=t)
    stored = ex["E_stored"][-1] - ex["E_stored"][0]
    assert supplied > 10.0
    assert abs(supplied - stored - dissipated) < 1e-4 * supplied


@pytest.fixture(scope="module")
def scenario_runs():
    out = {}
    for name in scenario_names():
        sc = load_scenario(name)
        model = build_model(PARAMS, sc.terrain)
        x0 = start_state(model, sc.x_rear_m)
        out[name] = (*(run_offline(PARAMS, sc.terrain, sc.voltage_v, sc.duration_s, model=model, method=m, x0=x0)
                       for m in ("rodas4", "lsoda")),
                     run_offline(PARAMS, sc.terrain, sc.voltage_v, sc.duration_s, model=model, x0=x0, rtol=RUN_RTOL,
                                 max_step_s=RUN_MAX_STEP_S))
    return out


@pytest.mark.parametrize("whole_run", [False, True], ids=["rtol1e-6", "whole-run-settings"])
@pytest.mark.parametrize("name", scenario_names())
def test_rodas4_agrees_with_lsoda_on_each_scenario(scenario_runs, name, whole_run):
    """At the reference tolerance and at the whole runs' (simulate, sweeps: rtol 1e-4, 50 ms steps)."""
    fast, ref, run = scenario_runs[name]
    if whole_run:
        fast = run
        assert fast.rhs_calls < scenario_runs[name][0].rhs_calls / 2  # what the looser tolerance buys
    assert not fast.error and not ref.error
    assert fast.fallback_chunks == 0
    assert np.allclose(fast.traj["t"], ref.traj["t"], rtol=0.0, atol=1e-9)
    assert np.max(np.abs(fast.traj["x_G"] - ref.traj["x_G"])) < 1e-4  # m
    assert np.max(np.abs(fast.traj["y_G"] - ref.traj["y_G"])) < 1e-4
    assert np.max(np.abs(fast.traj["rho"] - ref.traj["rho"])) < 1e-4  # rad
    assert [(e["wheel"], e["what"]) for e in fast.events] == [(e["wheel"], e["what"]) for e in ref.events]
    for a, b in zip(fast.events, ref.events, strict=True):
        assert abs(float(a["time"]) - float(b["time"])) < 0.03  # type: ignore[arg-type]


def test_a_time_varying_voltage_is_followed():
    ramp = lambda t: np.full(3, V * min(1.0, t / 0.5))  # noqa: E731
    fast = run_offline(PARAMS, flat(), ramp, 1.5, method="rodas4")
    ref = run_offline(PARAMS, flat(), ramp, 1.5, method="lsoda")
    assert np.max(np.abs(fast.traj["v_G"] - ref.traj["v_G"])) < 1e-3
    assert math.isclose(fast.traj["v_G"][-1], 0.16, rel_tol=0.02)


def test_progress_is_reported_up_to_the_end():
    seen: list[float] = []
    run_offline(PARAMS, flat(), V, 1.0, progress=seen.append)
    assert seen == sorted(seen) and len(seen) >= 4 and seen[-1] == pytest.approx(1.0)


def test_offline_blow_up_is_reported_and_results_kept():
    soft = dataclasses.replace(PARAMS, ground=dataclasses.replace(PARAMS.ground, stiffness_n_per_m=5e2,
                                                                   damping_n_s_per_m2=1e3))
    r = run_offline(soft, flat(), V, 2.0, method="rodas4")
    assert "numerical blow-up at t = " in r.error and "into the ground" in r.error
    assert len(r.traj["t"]) >= 1 and np.all(np.isfinite(r.traj["x_G"]))
    assert np.all(np.diff(r.traj["t"]) > 0)


def test_unknown_method_is_refused():
    from rocker_bogie_sim.errors import RockerBogieError

    with pytest.raises(RockerBogieError, match="unknown method"):
        run_offline(PARAMS, flat(), V, 0.1, method="euler")


def test_vectorised_debounce_matches_the_loop():
    rng = np.random.default_rng(3)
    for _ in range(2000):
        n = int(rng.integers(1, 80))
        runs = np.repeat(rng.random(n) < 0.5, rng.integers(1, 8, n))[:n]
        flags = runs ^ (rng.random(len(runs)) < 0.1)
        hold = int(rng.integers(1, 12))
        assert np.array_equal(_debounced(flags, hold), _debounced_reference(flags, hold))


def test_jacobian_structure_covers_the_finite_difference_jacobian():
    model = build_model(PARAMS, load_scenario("ditch").terrain)
    c = model.compiled
    groups, pat = jacobian_structure(c.equations, c.states)
    x0 = start_state(model, 0.0)
    u = np.array([V, V, V, 0.0, 0.0, 0.0])
    n = len(x0)
    rng = np.random.default_rng(5)
    covered = set()
    k = 0
    while k < len(groups):
        covered.update(groups[k + 1:k + 1 + groups[k]].tolist())
        k += groups[k] + 1
    for _ in range(20):
        x = x0 + rng.normal(0.0, 1.0, n) * np.array([0.3 if s.startswith("p_") else 0.01 for s in c.states])
        f0 = c.derivative(0.0, x, u)
        for j in range(n):
            xp = x.copy()
            xp[j] += 1e-6
            col = (c.derivative(0.0, xp, u) - f0) / 1e-6
            assert np.all(pat[np.abs(col) > 1e-9, j] == 1), c.states[j]
            if np.any(np.abs(col) > 1e-9):
                assert j in covered


def test_scipy_bdf_on_the_c_backend_reaches_the_steady_speed():
    """BDF's Jacobian passes strided columns to the right-hand side; with them read correctly it runs."""
    from scipy.integrate import solve_ivp

    model = build_model(PARAMS, flat())
    x0 = start_state(model, 0.0)
    u = np.array([V, V, V, 0.0, 0.0, 0.0])
    dx = np.empty(len(x0))

    def f(t: float, x: np.ndarray) -> np.ndarray:
        model.rhs(t, x, u, dx, None)
        return dx.copy()

    sol = solve_ivp(f, (0.0, 0.5), x0, method="BDF", rtol=1e-6, atol=1e-9, max_step=0.02)
    assert sol.success
    assert math.isclose(sol.y[model.index("p_I_mx"), -1] / PARAMS.mass_kg, 0.1592, rel_tol=2e-3)


def test_rosenbrock_w_method_follows_the_closed_form_with_one_jacobian_for_many_steps():
    """ROS34PW2 (``rbs_row``): the motor's closed form within the tolerance, a Jacobian per 30 steps at most."""
    m, lib = _motor()
    n = len(m.states)
    cols, pat = jacobian_structure(m.equations, m.states)
    geo = geometry_dependencies(m.equations, m.states, m.inputs, m.parameters)
    ts = np.linspace(0.0, 0.5, 101)
    x0 = np.zeros(n)
    exact = _motor_closed_form(m, x0, ts, 12.0)
    scale = np.abs(exact[1:]).max(axis=0) + 1e-12
    errors = []
    for rtol in (1e-5, 1e-7):
        xs = np.empty((len(ts) - 1, n))
        pr = np.empty((len(ts) - 1, len(m.probes)))
        io, stats, x = np.array([0.0, 0.0, 0.0]), np.zeros(8, dtype=np.int64), x0.copy()
        n_ok = lib.row(io, x, float(ts[-1]), np.array([[12.0]]), np.zeros(1), ts[1:], xs, pr, rtol,
                       np.full(n, rtol * 1e-3), 0.02, cols, np.ascontiguousarray(pat), geo,
                       np.zeros(0, dtype=np.int32), 1.0, 10**7, stats, 30)
        assert stats[5] == 0 and n_ok == len(ts) - 1
        assert stats[0] > 10 and stats[3] <= stats[0] / 30 + stats[1] + 1  # steps adapted, Jacobians reused
        errors.append(float(np.max(np.abs(xs - exact[1:]) / scale)))
    assert errors[0] < 1e-3
    assert errors[1] < errors[0] / 5


def test_a_tolerance_out_of_range_is_refused_in_one_line():
    from rocker_bogie_sim.errors import RockerBogieError

    for rtol in (0.0, -1e-4, 0.5, math.nan):
        with pytest.raises(RockerBogieError, match=f"relative tolerance {rtol} is out of range"):
            run_offline(PARAMS, flat(), V, 0.1, rtol=rtol)


def test_the_w_method_agrees_with_rodas4_on_the_step():
    """ROS34PW2 (a Jacobian kept for up to 30 steps) on the planar step climb: the trajectory and the
    events as RODAS4's, with a fifth of its Jacobians (each of them one evaluation of the analytic Jacobian,
    so the rhs calls no longer favour the W-method)."""
    sc = load_scenario("step")
    model = build_model(PARAMS, sc.terrain)
    x0 = start_state(model, sc.x_rear_m)
    a, w = (run_offline(PARAMS, sc.terrain, sc.voltage_v, sc.duration_s, model=model, method=m, x0=x0)
            for m in ("rodas4", "ros34pw2"))
    assert not a.error and not w.error and w.method == "ros34pw2"
    assert np.max(np.abs(a.traj["x_G"] - w.traj["x_G"])) < 1e-5
    assert [(e["wheel"], e["what"]) for e in a.events] == [(e["wheel"], e["what"]) for e in w.events]
    assert w.jacobians < a.jacobians / 5
