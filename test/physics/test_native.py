"""The C engine computes exactly what the generated Python computes (same equations)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from rocker_bogie_sim.physics.bondgraph import BondGraph
from rocker_bogie_sim.physics.bondgraph.codegen import ModelSpec, generate
from rocker_bogie_sim.physics.bondgraph.native import build_native, c_source, compiler
from rocker_bogie_sim.physics.params import load_params
from rocker_bogie_sim.physics.rover_model import build_model
from rocker_bogie_sim.physics.simulate import Stepper, start_state
from rocker_bogie_sim.physics.terrain import ditch, flat, slope, step

from ..conftest import REPO

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")
PARAMS = load_params()


@pytest.mark.parametrize("terrain", [flat(), slope(30.0, 0.9), step(0.1, 0.96), ditch(0.1, 0.4, 1.0)],
                         ids=lambda t: t.spec)
def test_c_and_python_right_hand_sides_agree(terrain):
    model = build_model(PARAMS, terrain)
    assert model.engine == "c"
    x0 = start_state(model, 0.0)
    rng = np.random.default_rng(7)
    spread = {"x_G": 0.4, "y_G": 0.05, "rho": 0.3, "psi": 0.3}
    scale = np.array([0.5 if s.startswith("p_") else spread.get(s, 1.0) for s in model.states])
    n_pr = len(model.compiled.probes)
    for _ in range(200):
        x = x0 + rng.normal(0.0, 1.0, len(x0)) * scale
        u = rng.normal(0.0, 5.0, 6)
        d_py, d_c = np.empty(len(x)), np.empty(len(x))
        p_py, p_c = np.empty(n_pr), np.empty(n_pr)
        model.compiled.rhs(0.0, x, u, d_py, p_py)
        model.native.rhs(0.0, x, u, d_c, p_c)  # type: ignore[union-attr]
        assert np.allclose(d_c, d_py, rtol=1e-12, atol=1e-9)
        assert np.allclose(p_c, p_py, rtol=1e-12, atol=1e-9)


def test_c_stepper_loop_matches_the_python_stepper():
    fast = build_model(PARAMS, step(0.05, 0.9))
    slow = build_model(PARAMS, step(0.05, 0.9), native=False)
    a, b = Stepper(fast, start_state(fast, 0.0), 1e-3), Stepper(slow, start_state(slow, 0.0), 1e-3)
    u = np.array([9.5, 9.5, 9.5, 0.0, 0.0, 0.0])
    a.advance(2000, u)
    for _ in range(2000):
        b.step(u)
    assert np.allclose(a.x, b.x, rtol=1e-9, atol=1e-9)
    assert a.t == pytest.approx(b.t)


def test_strided_arrays_are_read_and_written_correctly():
    """scipy's finite-difference Jacobians pass columns of a matrix: the C call must not read them as packed."""
    model = build_model(PARAMS, flat())
    x0 = start_state(model, 0.0)
    u = np.array([9.5, 9.5, 9.5, 0.0, 0.0, 0.0])
    cols = np.tile(x0[:, None], (1, 3))
    outs = np.zeros((len(x0), 2))
    ref = np.empty(len(x0))
    model.native.rhs(0.0, np.ascontiguousarray(x0), u, ref, None)  # type: ignore[union-attr]
    model.native.rhs(0.0, cols[:, 1], u, outs[:, 0], None)  # type: ignore[union-attr]
    assert np.array_equal(outs[:, 0], ref)
    assert np.all(outs[:, 1] == 0.0)


def test_generated_c_source_is_the_same_in_every_process():
    """The compiled library is cached by a hash of its source: equations emitted in an order that
    depends on Python's string hashing would compile anew in every process."""
    code = ("import hashlib; from rocker_bogie_sim.physics.params import load_params; "
            "from rocker_bogie_sim.physics.rover_model import build_model; "
            "from rocker_bogie_sim.physics.terrain import parse_terrain; "
            "from rocker_bogie_sim.physics.bondgraph.native import c_source; "
            "c = build_model(load_params(), parse_terrain('step:height=0.1,start=1.0'), native=False).compiled; "
            "print(hashlib.sha256(c_source(c.equations, c.states, c.inputs, c.parameters, '').encode()).hexdigest())")
    digests = set()
    for seed in ("1", "2", "3"):
        env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(REPO)}
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, env=env,
                           timeout=120)
        assert p.returncode == 0, p.stderr
        digests.add(p.stdout.strip())
    assert len(digests) == 1, digests


def _variant(mu: float, pivot_x_m: float, voltage_free_mass_kg: float):
    """The default rover with another friction, pivot position and mass."""
    import dataclasses

    p = PARAMS
    geom = dataclasses.replace(p.geometry, K=(pivot_x_m, p.geometry.K[1]))
    return dataclasses.replace(p, geometry=geom, mass_kg=voltage_free_mass_kg,
                               ground=dataclasses.replace(p.ground, friction_coefficient=mu))


def test_one_compiled_library_serves_every_parameter_value():
    """The parameters reach the C code as an array: other friction, geometry and mass values (and
    another terrain) load the same library, compile nothing, and still compute what the generated
    Python computes with those values, bit for bit."""
    from rocker_bogie_sim.physics.bondgraph import native
    from rocker_bogie_sim.physics.rover_model import model_parameters, structure

    build_model(PARAMS, flat())  # the library exists from here on
    before = native.compile_count()
    variants = [_variant(0.3137, 0.47, 21.25), _variant(0.91, 0.55, 14.0)]
    libs = set()
    for k, p in enumerate(variants):
        model = build_model(p, step(0.06 + 0.03 * k, 0.9))
        assert model.engine == "c"
        libs.add(model.native.library)  # type: ignore[union-attr]
        x0 = start_state(model, 0.0)
        u = np.array([9.5, 9.0, 8.5, 1.0, -2.0, 0.3])
        d_py, d_c = np.empty(len(x0)), np.empty(len(x0))
        p_py, p_c = np.empty(len(model.compiled.probes)), np.empty(len(model.compiled.probes))
        for x in (x0, x0 + 0.01):
            model.compiled.rhs(0.0, x, u, d_py, p_py)
            model.native.rhs(0.0, x, u, d_c, p_c)  # type: ignore[union-attr]
            assert np.array_equal(d_c, d_py) and np.array_equal(p_c, p_py)
        assert model.compiled.parameters == model_parameters(p)
    assert native.compile_count() == before and len(libs) == 1
    # The source holds names, not values: the friction 0.3137 and the mass 21.25 kg appear nowhere.
    _, source = structure(PARAMS)
    assert "0.3137" not in source and "21.25" not in source and "P[" in source
    # Different parameters give different dynamics (the array is read): the weight term.
    a, b = (build_model(p, flat()) for p in variants)
    x = start_state(a, 0.0)
    da, db = np.empty(len(x)), np.empty(len(x))
    a.rhs(0.0, x, np.zeros(6), da, None)
    b.rhs(0.0, x, np.zeros(6), db, None)
    assert not np.array_equal(da, db)


def test_when_is_evaluated_only_where_its_condition_holds_in_c_and_in_python():
    # A one-sided damper whose law divides by the velocity: when(f, c f^2 / f) is c f for f > 0 and
    # 0 otherwise, also at f = 0 where the division would fail (Python) or give NaN (C).
    g = BondGraph()
    g.add("1v", "1")
    g.add("m", "I", inertia=2.0)
    g.add("d", "R", law="when(f, 0.3 * f * f / f)")
    g.bond("1v", "m")
    g.bond("1v", "d")
    model = generate(g, ModelSpec())
    lib = build_native(c_source(model.equations, model.states, model.inputs, model.parameters, ""), np.zeros(7))
    assert lib is not None
    u = np.zeros(0)
    for p in (1.0, 0.0, -1.0):  # momentum 2 v: v = 0.5, 0, -0.5
        x = np.array([p])
        dx_c, dx_p = np.empty(1), np.empty(1)
        lib.rhs(0.0, x, u, dx_c, None)
        model.rhs(0.0, x, u, dx_p, None)
        assert dx_c[0] == dx_p[0] == (-0.3 * 0.5 if p > 0 else 0.0)
