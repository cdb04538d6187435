"""Quasi-static forces against closed forms: lever rule, weight, tan(slope), |Fx|/(m g)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rocker_bogie_sim.physics.params import WHEELS, load_params
from rocker_bogie_sim.physics.settle import settle
from rocker_bogie_sim.physics.statics import equilibrium_system, solve_statics
from rocker_bogie_sim.physics.terrain import ditch, flat, slope, step

PARAMS = load_params()
W = PARAMS.weight_n
G = PARAMS.geometry


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _residuals(settled, res, fx=0.0, fy=0.0, m=0.0):
    """Force and moment balances recomputed here from vectors, independently of statics.py."""
    total = np.array([fx, fy - W])
    bogie = 0.0
    rocker = _cross(settled.points["G"] - settled.points["K"], total) + m
    for w in WHEELS:
        c = settled.contacts[w]
        a = c.angle_rad
        f = res.tangential_n[w] * np.array([math.cos(a), math.sin(a)]) + res.normal_n[w] * np.array(
            [-math.sin(a), math.cos(a)])
        total = total + f
        arm = c.point - settled.points["K"]
        if w in ("A", "B"):
            bogie += _cross(arm, f)
        else:
            rocker += _cross(arm, f)
    return np.array([total[0], total[1], bogie, rocker])


def test_flat_ground_lever_rule():
    s = settle(PARAMS, flat(), 0.0)
    res = solve_statics(PARAMS, s)
    # Rocker about K: the rear wheel C and the weight at G. Bogie: K's load split by A and B.
    n_c = W * (G.K[0] - G.G[0]) / (G.K[0] - G.C[0])
    n_k = W - n_c
    n_a = n_k * (G.K[0] - G.B[0]) / (G.A[0] - G.B[0])
    n_b = n_k - n_a
    assert math.isclose(res.normal_n["C"], n_c, rel_tol=1e-7)
    assert math.isclose(res.normal_n["A"], n_a, rel_tol=1e-7)
    assert math.isclose(res.normal_n["B"], n_b, rel_tol=1e-7)
    assert math.isclose(sum(res.normal_n.values()), W, rel_tol=1e-9)
    assert res.min_friction == 0.0
    assert all(abs(t) < 1e-7 for t in res.tangential_n.values())


@given(st.floats(-10.0, 10.0))
@settings(max_examples=15, deadline=None)
def test_flat_results_do_not_depend_on_x(x):
    a = solve_statics(PARAMS, settle(PARAMS, flat(), 0.0))
    b = solve_statics(PARAMS, settle(PARAMS, flat(), x))
    for w in WHEELS:
        assert math.isclose(a.normal_n[w], b.normal_n[w], rel_tol=1e-7)


@given(st.floats(-30.0, 30.0).filter(lambda a: abs(a) > 0.5))
@settings(max_examples=20, deadline=None)
def test_uniform_slope_needs_tan_gamma(angle_deg):
    s = settle(PARAMS, slope(angle_deg, 0.0), 1.0)
    res = solve_statics(PARAMS, s)
    assert res.min_friction is not None
    assert math.isclose(res.min_friction, math.tan(math.radians(abs(angle_deg))), rel_tol=1e-6)
    # Every wheel at the same ratio: the contact forces are all vertical.
    for w in WHEELS:
        if res.normal_n[w] > 1e-6:
            assert math.isclose(abs(res.tangential_n[w]) / res.normal_n[w], res.min_friction, rel_tol=1e-5)
    assert np.allclose(_residuals(s, res), 0.0, atol=1e-6)


@given(st.floats(-0.15, 0.15))
@settings(max_examples=15, deadline=None)
def test_horizontal_pull_on_flat_needs_fx_over_weight(frac):
    """Sum |T_i| >= |Fx| and sum N_i = m g bound mu from below; equal ratios reach it."""
    fx = frac * W
    res = solve_statics(PARAMS, settle(PARAMS, flat(), 0.0), fx_n=fx)
    assert res.min_friction is not None
    assert math.isclose(res.min_friction, abs(frac), rel_tol=1e-6, abs_tol=1e-9)


def test_vertical_lift_reduces_the_load():
    res = solve_statics(PARAMS, settle(PARAMS, flat(), 0.0), fy_n=0.25 * W)
    assert math.isclose(sum(res.normal_n.values()), 0.75 * W, rel_tol=1e-9)
    assert res.min_friction == 0.0


def test_too_steep_or_too_much_load_has_no_equilibrium():
    s = settle(PARAMS, flat(), 0.0)
    res = solve_statics(PARAMS, s, fy_n=1.5 * W)  # pulled up harder than its weight
    assert res.min_friction is None
    assert all(v is None for v in res.normal_n.values())


TERRAINS = [flat(), slope(30.0, 1.0), step(0.05, 1.0), step(0.1, 1.0), ditch(0.1, 0.4, 1.0)]


@pytest.mark.parametrize("terrain", TERRAINS, ids=lambda t: t.spec)
@given(x=st.floats(-0.2, 1.5), fx=st.floats(-20.0, 20.0), m=st.floats(-5.0, 5.0))
@settings(max_examples=15, deadline=None)
def test_balances_vanish_at_the_solution(terrain, x, fx, m):
    s = settle(PARAMS, terrain, x)
    res = solve_statics(PARAMS, s, fx_n=fx, moment_nm=m)
    if res.min_friction is None:
        return
    assert np.allclose(_residuals(s, res, fx=fx, m=m), 0.0, atol=1e-6)
    for w in WHEELS:
        assert res.normal_n[w] >= -1e-9
        assert abs(res.tangential_n[w]) <= res.min_friction * res.normal_n[w] + 1e-6
    E, b = equilibrium_system(PARAMS, s, fx_n=fx, moment_nm=m)
    x_vec = np.array([res.tangential_n[w] for w in WHEELS] + [res.normal_n[w] for w in WHEELS])
    assert np.allclose(E @ x_vec, b, atol=1e-6)


@pytest.mark.parametrize("terrain", TERRAINS, ids=lambda t: t.spec)
@given(x=st.floats(-0.2, 1.5), fx=st.floats(-20.0, 20.0))
@settings(max_examples=8, deadline=None)
def test_dinkelbach_agrees_with_bisection(terrain, x, fx):
    s = settle(PARAMS, terrain, x)
    a = solve_statics(PARAMS, s, fx_n=fx)
    b = solve_statics(PARAMS, s, fx_n=fx, method="bisection")
    assert (a.min_friction is None) == (b.min_friction is None)
    if a.min_friction is not None:
        assert b.min_friction is not None
        assert math.isclose(a.min_friction, b.min_friction, abs_tol=1e-7)


def test_hanging_wheel_carries_nothing():
    s = settle(PARAMS, step(-1.5, 0.3), 0.0)  # front wheel over a cliff
    assert not s.in_contact["A"]
    res = solve_statics(PARAMS, s)
    assert res.normal_n["A"] == 0.0 and res.tangential_n["A"] == 0.0
    assert res.min_friction is not None
    assert np.allclose(_residuals(s, res), 0.0, atol=1e-6)


def test_non_finite_load_is_rejected():
    with pytest.raises(ValueError, match="fx must be finite"):
        solve_statics(PARAMS, settle(PARAMS, flat(), 0.0), fx_n=float("nan"))


@pytest.mark.parametrize("terrain", [flat(), slope(12.0, -5.0), slope(-20.0, -5.0), step(0.1, 0.3)],
                         ids=["flat", "uphill", "downhill", "against-a-step"])
def test_total_normal_load_matches_the_statics(terrain):
    """The start state's sink uses sum N: m g cos(slope) in closed form where all wheels share one angle,
    the linear programs elsewhere; both equal the statics' sum of normal forces."""
    from rocker_bogie_sim.physics.simulate import total_normal_load_n

    p = load_params()
    s = settle(p, terrain, 0.0)
    forces = solve_statics(p, s)
    expected = sum(forces.normal_n[w] or 0.0 for w in WHEELS)
    assert total_normal_load_n(p, s) == pytest.approx(expected, rel=1e-9)
    angles = [s.contacts[w].angle_rad for w in WHEELS]
    if max(angles) - min(angles) < 1e-9:  # the closed form: m g cos a
        assert expected == pytest.approx(p.weight_n * math.cos(angles[0]), rel=1e-9)
