"""The analytic Jacobian (forward-mode derivatives of the generated assignments, the terrain contact by
forward differences of the contact alone): against central differences of the right-hand side, and the C
engine's (rbs_jac_a) against the Python twin."""

from __future__ import annotations

import ast
import ctypes
import math

import numpy as np
import pytest

from rocker_bogie_sim.physics.bondgraph.codegen import _derivative, jacobian_function
from rocker_bogie_sim.physics.bondgraph.native import _geometry_rhs, compiler
from rocker_bogie_sim.physics.params import load_params
from rocker_bogie_sim.physics.rover_model import build_model, terrain_contact_function
from rocker_bogie_sim.physics.simulate import start_state
from rocker_bogie_sim.physics.terrain import step

from .central import central_column

PARAMS = load_params()
FUNCS = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tanh": math.tanh, "exp": math.exp,
         "atan2": math.atan2, "fabs": abs, "fmax": max, "fmin": min, "when": lambda c, a: a if c > 0.0 else 0.0}


@pytest.mark.parametrize("expr", ["a * b - a / b", "sqrt(a * a + b)", "sin(a) * cos(b)", "exp(-a) + tanh(a * b)",
                                  "atan2(a, b)", "fabs(a - b) * a", "fmax(a, b) + fmin(a * b, b)",
                                  "when(a - 0.5, a * a)", "-(a + 2) / (b - 3.0)"])
def test_each_rule_matches_a_central_difference(expr):
    tree = ast.parse(expr, mode="eval").body
    d = _derivative(tree, "a", lambda n: "1.0" if n == "a" else None)
    assert d is not None
    from rocker_bogie_sim.physics.bondgraph.codegen import _py_expr

    for a, b in ((0.7, 1.3), (1.9, 0.4), (-0.6, 2.2)):
        h = 1e-6
        fd = (eval(expr, FUNCS, {"a": a + h, "b": b}) - eval(expr, FUNCS, {"a": a - h, "b": b})) / (2 * h)
        assert math.isclose(eval(_py_expr(d), FUNCS, {"a": a, "b": b}), fd, rel_tol=1e-6, abs_tol=1e-8), (expr, a, b)


def _states(model, n: int, seed: int = 3) -> list[np.ndarray]:
    """Random states near the start (momenta of driving magnitude, the pose moved by millimetres)."""
    rng = np.random.default_rng(seed)
    x0 = start_state(model, 0.0)
    scale = np.array([1.0 if s in ("p_I_mx", "p_I_my") else (0.1 if s.startswith("p_I_L") else 0.02)
                      for s in model.states[:10]])
    out = []
    for _ in range(n):
        x = x0.copy()
        x[:10] += rng.normal(0.0, 1.0, 10) * scale
        x[10:14] += rng.normal(0.0, 1e-3, 4)
        out.append(x)
    return out


def test_every_column_matches_central_differences():
    terrain = step(0.1, 0.85)
    model = build_model(PARAMS, terrain, native=False)
    c = model.compiled
    wrt = list(c.states)
    jac = jacobian_function(c, wrt, {"terrain_contact": terrain_contact_function(terrain)})
    n = len(c.states)
    u = np.zeros(len(c.inputs))
    u[:3] = 12.0
    for x in _states(model, 8):
        J = np.zeros((n, n))
        jac(0.0, x, u, J)
        for s in wrt:
            j = c.states.index(s)
            fp, fm, fd, h = central_column(c, x, u, j, 1e-5)
            # relative, with the central difference's rounding (that of f_i over 2 h, the sums of the
            # equations losing up to 1e3 of the last bit) allowed
            bound = 1e-4 * np.abs(fd) + 1e3 * np.finfo(float).eps * (np.abs(fp) + np.abs(fm)) / (2 * h) + 1e-12
            assert np.all(np.abs(J[:, j] - fd) <= bound), (s, np.max(np.abs(J[:, j] - fd) / bound))


@pytest.mark.skipif(compiler() is None, reason="no C compiler")
def test_the_c_jacobian_is_the_python_one():
    """The same derivatives in C and Python: equal to rounding, but for the contact's forward differences,
    in which the two contacts' last bits (equal to 1e-15, test_terrain_contact_c) count 1e8 times."""
    terrain = step(0.1, 0.85)
    model = build_model(PARAMS, terrain)
    native = model.native
    assert native is not None
    c = model.compiled
    wrt = list(c.states)
    jac = jacobian_function(c, wrt, {"terrain_contact": terrain_contact_function(terrain)})
    p = ctypes.c_void_p
    jac_c = native.symbol("rbs_jac_a", (ctypes.c_double, p, p, p, p, p, p, ctypes.c_int))
    rhs_g = native.symbol("rbs_rhs_g", (ctypes.c_double, p, p, p, p, ctypes.c_int, p, p, ctypes.c_int))
    assert jac_c is not None and rhs_g is not None
    n = len(c.states)
    geo = np.zeros(max(1, _geometry_rhs(c.equations, c.states, c.inputs, c.parameters)[1]))
    u = np.zeros(len(c.inputs))
    u[:3] = 12.0
    for x in _states(model, 8, seed=5):
        rhs_g(0.0, x.ctypes.data, u.ctypes.data, np.zeros(n).ctypes.data, geo.ctypes.data, 0,
              native.parameters.ctypes.data, native.terrain.ctypes.data, native.n_segments)
        jp, jn = np.zeros((n, n)), np.full((n, n), np.nan)
        jac(0.0, x, u, jp)
        jac_c(0.0, x.ctypes.data, u.ctypes.data, geo.ctypes.data, jn.ctypes.data, native.parameters.ctypes.data,
              native.terrain.ctypes.data, native.n_segments)
        momenta = [k for k, s in enumerate(c.states) if s.startswith("p_")]
        np.testing.assert_allclose(jn[:, momenta], jp[:, momenta], rtol=1e-13, atol=1e-300)
        np.testing.assert_allclose(jn, jp, rtol=1e-6, atol=1e-7 * np.max(np.abs(jp)))
