"""The spatial model's sparse LU of the integrators' stage system (``native.sparse_lu_c``: straight-line code
over the structure of g I - J and its fill, no row exchanges, dense LU with partial pivoting when a pivot
fails its threshold): the C ``rbs_stage_solve`` against numpy's dense solve of (g I - J) k = r, on the
rover's own Jacobian and on random values over its structure. The source is compiled here with -Werror."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
import pytest

from rocker_bogie_sim.physics.bondgraph.native import (
    CFLAGS,
    NativeModel,
    c_source,
    compile_c,
    compiler,
    jacobian_structure,
    stage_structure,
)
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.plant3d import SpatialModel, build_model3d
from rocker_bogie_sim.physics.spatial.run3d import inputs3d, start_state3d
from rocker_bogie_sim.physics.spatial.section25d import section_contact_c
from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d

GAMMA = 0.43586652150845900  # ROS34PW2's diagonal: g = 1 / (h gamma)


@pytest.fixture(scope="module")
def spatial(tmp_path_factory: pytest.TempPathFactory) -> tuple[SpatialModel, NativeModel, np.ndarray]:
    """The model (its right-hand side in C, the library the runs use), the source compiled here with -Werror,
    and the rover's Jacobian."""
    cc = compiler()
    assert cc is not None
    model = build_model3d(load_params3d(), parse_terrain25d("step:height=0.1,start=0.962"))
    c = model.compiled
    folder = tmp_path_factory.mktemp("sparse_lu")
    src = folder / "spatial.c"
    src.write_text(c_source(c.equations, c.states, c.inputs, c.parameters, section_contact_c(), sparse_lu=True))
    proc = compile_c(cc, src, folder / "spatial.so", (*CFLAGS, "-Werror"))
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    lib = NativeModel(Path(folder / "spatial.so"), model.terrain.pack(), list(c.parameters.values()))
    return model, lib, _rover_jacobian(model)


def _solver(lib: NativeModel):  # type: ignore[no-untyped-def]
    fn = lib.symbol("rbs_stage_solve", (ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p, ctypes.c_int),
                    ctypes.c_int)
    assert fn is not None

    def solve(J: np.ndarray, g: float, r: np.ndarray, dense: bool) -> tuple[int, np.ndarray]:
        Jc, out = np.ascontiguousarray(J, dtype=float), np.array(r, dtype=float)
        return int(fn(Jc.ctypes.data, g, out.ctypes.data, int(dense))), out
    return solve


def _rover_jacobian(model: SpatialModel) -> np.ndarray:
    """Forward differences of the right-hand side at the settled start on the step's ground, rolling."""
    c = model.compiled
    x = start_state3d(model, 0.0)
    x[c.states.index("p_I_mx")] = 0.1 * model.params.body.mass_kg
    u = inputs3d(12.0)
    n = len(x)

    def f(y: np.ndarray) -> np.ndarray:
        dx = np.empty(n)
        model.rhs(0.0, y, u, dx, np.empty(len(c.probes)))
        return dx
    f0, J = f(x), np.zeros((n, n))
    for j in range(n):
        step = 1e-7 * max(abs(x[j]), 1e-3)
        y = x.copy()
        y[j] += step
        J[:, j] = (f(y) - f0) / step
    return J


def test_the_sparse_lu_solves_the_rovers_stage_system(spatial: tuple[SpatialModel, NativeModel, np.ndarray]):
    _, lib, J = spatial
    solve = _solver(lib)
    J = J.copy()
    n = len(J)
    rng = np.random.default_rng(7)
    for h_s in (1e-4, 1e-3, 5e-3, 2e-2, 5e-2):  # the whole runs' steps, up to their longest
        g = 1.0 / (h_s * GAMMA)
        r = rng.normal(size=n)
        exact = np.linalg.solve(g * np.eye(n) - J, r)
        kind_s, k_s = solve(J, g, r, False)
        kind_d, k_d = solve(J, g, r, True)
        assert (kind_s, kind_d) == (1, 0), f"h = {h_s} s: the sparse LU did not serve"
        scale = np.max(np.abs(exact))
        assert np.max(np.abs(k_s - exact)) < 1e-10 * scale
        assert np.max(np.abs(k_d - exact)) < 1e-10 * scale


def test_the_sparse_lu_holds_every_entry_of_its_structure(spatial: tuple[SpatialModel, NativeModel, np.ndarray]):
    """Random values on every structural entry (a missed fill entry or a wrong index would show), the
    diagonal large enough for the threshold."""
    model, lib, _ = spatial
    solve = _solver(lib)
    c = model.compiled
    _, pat = jacobian_structure(c.equations, c.states)
    pat = np.asarray(pat, dtype=bool)
    w, order = stage_structure(pat)
    assert sorted(order) == list(range(len(w)))
    n = len(pat)
    rng = np.random.default_rng(11)
    for trial in range(5):
        J = np.where(pat, rng.normal(size=(n, n)), 0.0)
        g = 30.0 + 10.0 * trial
        r = rng.normal(size=n)
        exact = np.linalg.solve(g * np.eye(n) - J, r)
        kind, k = solve(J, g, r, False)
        assert kind == 1
        assert np.max(np.abs(k - exact)) < 1e-11 * np.max(np.abs(exact))


def test_a_pivot_below_the_threshold_goes_to_the_dense_lu(spatial: tuple[SpatialModel, NativeModel, np.ndarray]):
    model, lib, J = spatial
    solve = _solver(lib)
    J = J.copy()
    c = model.compiled
    n = len(J)
    g = 1.0 / (5e-3 * GAMMA)
    # The left front wheel's current against its wheel speed: the inductor's diagonal cancelled, so that
    # its column's other entry dwarfs it.
    i = c.states.index("p_I_LAL")
    J[i, i] = g - 1e-6
    r = np.random.default_rng(3).normal(size=n)
    exact = np.linalg.solve(g * np.eye(n) - J, r)
    kind, k = solve(J, g, r, False)
    assert kind == 0
    assert np.max(np.abs(k - exact)) < 1e-8 * np.max(np.abs(exact))
