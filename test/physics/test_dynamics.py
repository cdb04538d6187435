"""The rover plant against closed forms: motor steady state, lever rule, power balance, climbing."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rocker_bogie_sim.physics.climb import climb
from rocker_bogie_sim.physics.motor import wheel_speed_closed_form
from rocker_bogie_sim.physics.params import WHEELS, load_params
from rocker_bogie_sim.physics.rover_model import build_model
from rocker_bogie_sim.physics.settle import settle
from rocker_bogie_sim.physics.simulate import run_offline, run_stepper, start_state
from rocker_bogie_sim.physics.statics import solve_statics
from rocker_bogie_sim.physics.terrain import flat, slope, step

PARAMS = load_params()
V = PARAMS.motor.nominal_voltage_v


@pytest.fixture(scope="module")
def flat_run():
    return run_offline(PARAMS, flat(), V, 2.0)


def test_motor_steady_state_matches_closed_form(flat_run):
    statics = solve_statics(PARAMS, settle(PARAMS, flat(), 0.0))
    for w in WHEELS:
        load = PARAMS.ground.rolling_resistance * PARAMS.wheel_radius_m * statics.normal_n[w]
        omega_cf = wheel_speed_closed_form(PARAMS, V, load)
        assert math.isclose(flat_run.traj[f"omega_{w}"][-1], omega_cf, rel_tol=2e-3), w


def test_nominal_voltage_gives_the_thesis_speed(flat_run):
    assert math.isclose(flat_run.traj["v_G"][-1], 0.16, rel_tol=0.02)


def test_flat_steady_normal_forces_follow_the_lever_rule(flat_run):
    """The lever rule about K for the bogie and the rocker, with each normal force acting at its
    centre of pressure: c r ahead of the contact point (the rolling-resistance torque c N r reacts
    on the link that carries the motor). On flat ground at steady speed the tractions vanish."""
    tr = flat_run.traj
    d = PARAMS.ground.rolling_resistance * PARAMS.wheel_radius_m
    x = {p: tr[f"x_{p}"][-1] for p in ("A", "B", "C", "G")}
    x["K"] = flat_run.extra["x_K"][-1]
    weight = PARAMS.weight_n
    n_c = weight * (x["K"] - x["G"]) / (x["K"] - x["C"] - d)
    bogie = weight - n_c
    arm_a, arm_b = x["A"] + d - x["K"], x["K"] - x["B"] - d
    n_a, n_b = bogie * arm_b / (arm_a + arm_b), bogie * arm_a / (arm_a + arm_b)
    for w, expected in (("A", n_a), ("B", n_b), ("C", n_c)):
        assert abs(tr[f"T_{w}"][-1]) < 0.005 * weight, w  # small: their moments shift N by < 0.1 N
        assert tr[f"N_{w}"][-1] == pytest.approx(expected, rel=0.005, abs=0.2), w
    assert math.isclose(sum(tr[f"N_{w}"][-1] for w in WHEELS), weight, rel_tol=1e-3)


def test_flat_speed_is_the_motor_steady_state_rolling_without_slip(flat_run):
    tr = flat_run.traj
    omegas = [wheel_speed_closed_form(PARAMS, V, PARAMS.ground.rolling_resistance * PARAMS.wheel_radius_m
                                      * tr[f"N_{w}"][-1]) for w in WHEELS]
    assert tr["v_G"][-1] == pytest.approx(PARAMS.wheel_radius_m * float(np.mean(omegas)), rel=0.005)


def test_slope_steady_state_is_the_statics_with_contact_point_lever_arms():
    """30-degree slope at mu = 0.6, steady climb: the plant's normal forces are the quasi-static
    equilibrium of its own tractions with the forces at the contact points (eqs. 4.9-4.12) and the
    normal forces at their centres of pressure (c r ahead, rolling resistance)."""
    from rocker_bogie_sim.physics.statics import equilibrium_system

    p = dataclasses.replace(PARAMS, ground=dataclasses.replace(PARAMS.ground, friction_coefficient=0.6))
    res = run_offline(p, slope(30.0, 0.0), V, 6.0, x_rear_m=0.5)
    assert not res.error
    tr = res.traj
    assert abs(tr["v_G"][-1] - tr["v_G"][-100]) < 1e-4  # steady (last 0.5 s)
    s = settle(p, slope(30.0, 0.0), float(tr["x_C"][-1]))  # a uniform slope: the same pose anywhere
    d = p.ground.rolling_resistance * p.wheel_radius_m
    E, b = equilibrium_system(p, s, rolling_arm_m=(d, d, d))
    T = np.array([tr[f"T_{w}"][-1] for w in WHEELS])
    N = np.array([tr[f"N_{w}"][-1] for w in WHEELS])
    n_statics, *_ = np.linalg.lstsq(E[:, 3:], b - E[:, :3] @ T, rcond=None)
    for k, w in enumerate(WHEELS):
        assert abs(N[k] - n_statics[k]) <= max(0.5, 0.02 * abs(n_statics[k])), w
    # The same tractions with the forces at the wheel centres (the grounded-stator machine) would
    # need other normal forces: the front wheel's differs by more than 1 N.
    centre = E.copy()
    for k, w in enumerate(WHEELS):
        c = s.contacts[w]
        lever = s.points[w] - s.points["K"]
        row = 2 if w in ("A", "B") else 3
        t = np.array([math.cos(c.angle_rad), math.sin(c.angle_rad)])
        centre[row, k] = lever[0] * t[1] - lever[1] * t[0]
    n_centre, *_ = np.linalg.lstsq(centre[:, 3:], b - centre[:, :3] @ T, rcond=None)
    assert abs(n_centre[0] - N[0]) > 1.0


@pytest.mark.parametrize("terrain", [flat(), slope(30.0, 0.9)], ids=["flat", "slope30"])
def test_power_balance_over_a_run(terrain):
    """Energy supplied by the sources = change of stored energy + energy dissipated."""
    model = build_model(PARAMS, terrain)
    c = model.compiled
    x0 = start_state(model, 0.0)
    u = np.zeros(len(c.inputs))
    u[:3] = V
    n = len(c.states)
    i_src, i_diss = c.probes.index("P_source"), c.probes.index("P_dissipated")
    dx = np.empty(n)
    pr = np.empty(len(c.probes))

    def f(t, y):
        c.rhs(t, y[:n], u, dx, pr)
        return np.concatenate([dx, [pr[i_src], pr[i_diss]]])

    sol = solve_ivp(f, (0.0, 3.0), np.concatenate([x0, [0.0, 0.0]]), method="LSODA", rtol=1e-8, atol=1e-10)
    assert sol.success
    e0 = c.evaluate_probes(0.0, x0, u)["E_stored"]
    e1 = c.evaluate_probes(3.0, sol.y[:n, -1], u)["E_stored"]
    supplied, dissipated = sol.y[n, -1], sol.y[n + 1, -1]
    assert supplied > 10.0  # J: the motors did work
    assert abs(supplied - (e1 - e0) - dissipated) < 1e-4 * supplied


def test_stepper_agrees_with_the_offline_solver(flat_run):
    r = run_stepper(PARAMS, flat(), V, 2.0, dt_s=1e-3)
    assert not r.error
    assert math.isclose(r.traj["v_G"][-1], flat_run.traj["v_G"][-1], rel_tol=1e-3)
    assert math.isclose(r.traj["N_C"][-1], flat_run.traj["N_C"][-1], rel_tol=1e-3)


def test_below_the_climb_minimum_the_front_wheel_does_not_climb():
    h = 0.05
    need = climb(PARAMS, h, "front", n_points=20).min_friction
    assert need is not None
    terrain = step(h, 0.9)
    top = h + PARAMS.wheel_radius_m
    low = dataclasses.replace(PARAMS, ground=dataclasses.replace(PARAMS.ground, friction_coefficient=0.8 * need))
    high = dataclasses.replace(PARAMS, ground=dataclasses.replace(PARAMS.ground, friction_coefficient=1.5 * need))
    stuck = run_stepper(low, terrain, V, 4.0)
    climbed = run_stepper(high, terrain, V, 4.0)
    assert not stuck.error and not climbed.error
    assert np.max(stuck.traj["y_A"]) < top - 0.01
    assert np.max(climbed.traj["y_A"]) > top - 0.002
    assert climbed.traj["x_A"][-1] > 0.9 + 0.05


def test_blow_up_is_reported_and_results_kept():
    soft = dataclasses.replace(PARAMS, ground=dataclasses.replace(PARAMS.ground, stiffness_n_per_m=5e2,
                                                                   damping_n_s_per_m2=1e3))
    r = run_stepper(soft, flat(), V, 2.0)
    assert "numerical blow-up at t = " in r.error and "into the ground" in r.error
    assert len(r.traj["t"]) >= 1 and np.all(np.isfinite(r.traj["x_G"]))  # kept up to the blow-up
