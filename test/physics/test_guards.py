"""The checks that stop impossible runs: each criterion on real model samples, and on real runs."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from rocker_bogie_sim.physics.guards import (
    BOGIE_STOP_MARGIN_RAD,
    DEPTH_TOLERANCE_M,
    END_EVENT,
    Guard,
    max_wheel_speed_rad_s,
    rated_wheel_speed_rad_s,
)
from rocker_bogie_sim.physics.params import WHEELS, load_params
from rocker_bogie_sim.physics.rover_model import RoverModel, build_model
from rocker_bogie_sim.physics.scenario import load_scenario, scenario_names
from rocker_bogie_sim.physics.simulate import run_offline, start_state
from rocker_bogie_sim.physics.terrain import Terrain, flat, parse_terrain, step

PARAMS = load_params()
J_EQ = PARAMS.wheel_inertia_kg_m2 + PARAMS.motor.gear_ratio ** 2 * PARAMS.motor.rotor_inertia_kg_m2


def samples(terrain: Terrain, n: int = 40) -> tuple[Guard, RoverModel, np.ndarray, np.ndarray, np.ndarray]:
    """n copies of the settled start state and its probes (the rover at rest at x = 0)."""
    model = build_model(PARAMS, terrain)
    x0 = start_state(model, 0.0)
    c = model.compiled
    u = np.zeros(len(c.inputs))
    pr0 = np.empty(len(c.probes))
    model.rhs(0.0, x0, u, np.empty(len(c.states)), pr0)
    return (Guard(model), model, np.linspace(0.0, 0.195, n), np.tile(x0, (n, 1)), np.tile(pr0, (n, 1)))


def test_the_rated_wheel_speed_is_the_no_load_speed_at_the_supply():
    m = PARAMS.motor
    assert rated_wheel_speed_rad_s(PARAMS) == pytest.approx(24.0 / (0.02341 * 246.0))
    assert rated_wheel_speed_rad_s(PARAMS) == pytest.approx(PARAMS.can.supply_voltage_v
                                                            / (m.back_emf_v_s_per_rad * m.gear_ratio))
    assert max_wheel_speed_rad_s(PARAMS) == pytest.approx(1.5 * rated_wheel_speed_rad_s(PARAMS))


def test_a_rover_at_rest_passes():
    guard, _, ts, xs, pr = samples(flat())
    assert guard.check(ts, xs, pr) is None


def test_each_criterion_stops_at_its_first_sample():
    guard, model, ts, xs, pr = samples(flat())
    st, pb = model.states.index, model.compiled.probes.index
    cases = []
    a = xs.copy()
    a[11:, st("rho")] = math.pi / 2 + 0.01
    a[11:, st("psi")] = math.pi / 2 + 0.01  # beta unchanged
    cases.append((a, pr, 11, "the rover flipped: its pitch rho = 1.58 rad is past 90 degrees"))
    b = xs.copy()
    hi = PARAMS.limits.bogie_rad[1]
    b[5:, st("psi")] = b[5:, st("rho")] + hi + BOGIE_STOP_MARGIN_RAD + 0.02
    cases.append((b, pr, 5, f"the bogie flipped: beta = {hi + 0.12:.2f} rad is 0.12 rad beyond its stop at {hi:g}"))
    b2 = xs.copy()
    b2[5:, st("psi")] = b2[5:, st("rho")] + hi + BOGIE_STOP_MARGIN_RAD - 0.02  # on the stop: no flip
    cases.append((b2, pr, None, ""))
    w = xs.copy()
    w[20:, st("p_I_wB")] = -1.01 * max_wheel_speed_rad_s(PARAMS) * J_EQ
    cases.append((w, pr, 20, "the middle wheel turns at 6.31 rad/s, beyond its motor's rated maximum of 6.25 rad/s"))
    g = xs.copy()
    g[30:, st("y_G")] = -0.02  # 2 cm into flat ground
    cases.append((g, pr, 30, "the body's CoM G is 20.0 mm inside the ground"))
    k = pr.copy()
    k[3:, pb("y_K")] = -0.5 * DEPTH_TOLERANCE_M  # within the tolerance
    k[9:, pb("y_D")] = -0.005
    cases.append((xs, k, 9, "the body joint D is 5.0 mm inside the ground"))
    for xs_c, pr_c, index, text in cases:
        stop = guard.check(ts, xs_c, pr_c)
        if index is None:
            assert stop is None
            continue
        assert stop is not None and stop.index == index, text
        assert f"at t = {ts[index]:.3f} s" in stop.message and text in stop.message, stop.message
        assert stop.events == []


def test_the_terrain_end_is_an_event():
    guard, model, ts, xs, pr = samples(flat())
    lo, hi = flat().extent()
    end = pr.copy()
    end[17:, model.compiled.probes.index("x_A")] = hi - PARAMS.wheel_radius_m + 1e-3
    stop = guard.check(ts, xs, end)
    assert stop is not None and stop.index == 17
    assert stop.message.startswith(f"the front wheel reached the end of the terrain at t = {ts[17]:.3f} s")
    assert stop.events == [{"time": ts[17], "wheel": "front", "what": END_EVENT}]
    start = pr.copy()
    start[2:, model.compiled.probes.index("x_C")] = lo + 0.5 * PARAMS.wheel_radius_m
    stop = guard.check(ts, xs, start)
    assert stop is not None and stop.index == 2 and "the rear wheel reached the end" in stop.message
    assert f"the terrain ends at x = {lo:g} m" in stop.message


def test_a_point_just_inside_a_vertical_face_is_measured_by_its_distance():
    """Right of a 0.3 m step face and 5 cm below its top, a point is 5 cm below the surface
    vertically but only its horizontal distance inside the solid."""
    terrain = step(0.3, 2.0)
    guard, model, ts, xs, pr = samples(terrain)
    pb = model.compiled.probes.index
    shallow = pr.copy()
    shallow[4:, pb("x_K")], shallow[4:, pb("y_K")] = 2.0 + 0.5 * DEPTH_TOLERANCE_M, 0.25
    assert guard.check(ts, xs, shallow) is None
    deep = shallow.copy()
    deep[6:, pb("x_K")] = 2.004
    stop = guard.check(ts, xs, deep)
    assert stop is not None and stop.index == 6 and "the bogie pivot K is 4.0 mm inside the ground" in stop.message


def clearance(terrain: Terrain, x: np.ndarray, y: np.ndarray) -> float:
    return min(terrain.signed_distance(np.array([a, b])) for a, b in zip(x[::10], y[::10], strict=True))


@pytest.mark.parametrize("name", scenario_names())
def test_the_thesis_scenarios_stay_clear_of_every_bound(name):
    """No false alarm, by a wide margin: the body well above the ground, the bogie within a few
    mrad of its stops, the wheels below half the bound."""
    sc = load_scenario(name)
    r = run_offline(PARAMS, sc.terrain, sc.voltage_v, sc.duration_s, x_rear_m=sc.x_rear_m)
    assert not r.error and r.traj["t"][-1] == pytest.approx(sc.duration_s)
    tr, ex = r.traj, r.extra
    assert clearance(sc.terrain, tr["x_G"], tr["y_G"]) > 0.2
    assert clearance(sc.terrain, ex["x_D"], ex["y_D"]) > 0.2
    assert clearance(sc.terrain, ex["x_K"], ex["y_K"]) > 0.1
    lo, hi = PARAMS.limits.bogie_rad
    assert lo - 0.02 < tr["beta"].min() and tr["beta"].max() < hi + 0.02
    assert np.abs(tr["rho"]).max() < 0.6
    assert max(np.abs(tr[f"omega_{w}"]).max() for w in WHEELS) < 0.5 * max_wheel_speed_rad_s(PARAMS)


@pytest.mark.parametrize("method", ["rodas4", "lsoda"])
def test_a_flip_stops_the_run_at_the_first_sample_past_90_degrees(method):
    r = run_offline(PARAMS, parse_terrain("step:height=-2,start=1"), PARAMS.motor.nominal_voltage_v, 6.0,
                    method=method)
    m = re.match(r"physically impossible at t = ([0-9.]+) s: the rover flipped", r.error)
    assert m, r.error
    rho, t = r.traj["rho"], r.traj["t"]
    assert float(m.group(1)) == pytest.approx(t[-1], abs=1e-3)
    assert abs(rho[-1]) > math.pi / 2 and np.all(np.abs(rho[:-1]) <= math.pi / 2)
    assert len(r.extra["x_K"]) == len(t) and np.all(np.diff(t) > 0)
    assert 2.0 < t[-1] < 6.0
