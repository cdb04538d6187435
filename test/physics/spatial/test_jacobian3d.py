"""The spatial model's analytic Jacobian (forward-mode derivatives of its assignments, the terrain queries by
forward differences of the query alone): against central differences of the right-hand side on random
states, on terrain with faces (the section contact, ``terrain_sec``) and on smooth terrain (``terrain_hn``).
The C engine's ``rbs_jac_a`` is the same generator's (its C against Python: test/physics/test_jacobian.py on
the planar model); for the spatial model its C is megabytes, minutes of compiling, so its comparison with
the Python twin runs in ``scripts/bench_jacobian3d.py``, not here."""

from __future__ import annotations

import numpy as np
import pytest

from rocker_bogie_sim.physics.bondgraph.codegen import CompiledModel, jacobian_function
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.plant3d import SpatialModel, build_model3d, terrain_hn_function
from rocker_bogie_sim.physics.spatial.run3d import inputs3d, start_state3d
from rocker_bogie_sim.physics.spatial.section25d import section_contact_function
from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d

from ..central import central_column

PARAMS = load_params3d()
ROCK = "flat+rock:x=0.35,y=0.25,height=0.03,radius=0.25"


def _states(model: SpatialModel, x0: np.ndarray, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random (state, input) pairs about ``x0``: the pose moved by about a millimetre, the momenta by 0.05,
    random voltages and steering commands."""
    rng = np.random.default_rng(seed)
    n_m = len(model.compiled.momentum_states)
    out = []
    for _ in range(n):
        x = x0 + rng.normal(0.0, 1e-3, len(x0))
        x[:n_m] += rng.normal(0.0, 0.05, n_m)
        u = inputs3d(rng.uniform(-12, 12, 6), dict(zip(("AL", "AR", "CL", "CR"), rng.uniform(-0.5, 0.5, 4),
                                                       strict=True)))
        out.append((x, u))
    return out


def _assert_central_differences(c: CompiledModel, J: np.ndarray, x: np.ndarray, u: np.ndarray) -> None:
    """Every column of J against a central difference of the Python right-hand side."""
    worst = 0.0
    for j in range(len(x)):
        fp, fm, fd, h = central_column(c, x, u, j, 1e-6)
        # the central difference's truncation and rounding, and the forward differences inside the terrain
        # queries (a relative step of 1.5e-8)
        bound = 2e-4 * np.abs(fd) + 1e4 * np.finfo(float).eps * (np.abs(fp) + np.abs(fm)) / (2 * h) \
            + 1e-6 * np.max(np.abs(fd)) + 1e-9
        worst = max(worst, float(np.max(np.abs(J[:, j] - fd) / bound)))
    assert worst <= 1.0, worst


@pytest.mark.parametrize("spec", ["step:height=0.1,start=0.35", ROCK])
def test_every_column_matches_central_differences(spec: str) -> None:
    terrain = parse_terrain25d(spec)
    model = build_model3d(PARAMS, terrain, native=False)
    c = model.compiled
    faces = any(a.call is not None and a.call[0] == "terrain_sec" for a in c.equations)
    assert faces == spec.startswith("step")
    ext = {"terrain_sec": section_contact_function(terrain)} if faces else {"terrain_hn": terrain_hn_function(terrain)}
    jac = jacobian_function(c, list(c.states), ext)
    n = len(c.states)
    x_rear = 0.15 if faces else 0.0  # the front wheels near the step's face: both contact slots in play
    for x, u in _states(model, start_state3d(model, x_rear), 2, seed=11):
        J = np.zeros((n, n))
        jac(0.0, x, u, J)
        _assert_central_differences(c, J, x, u)
        # the ground's stiffness is in it: raising the body unloads the wheels (the weight pulls it back down)
        assert J[c.states.index("p_I_mz"), c.states.index("z_G")] < -1e3
