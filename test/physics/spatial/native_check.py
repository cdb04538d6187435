"""The spatial model's C right-hand side against its Python one, for the tests: bit for bit."""

from __future__ import annotations

import numpy as np

from rocker_bogie_sim.physics.spatial.params3d import Rover3DParams
from rocker_bogie_sim.physics.spatial.plant3d import build_model3d
from rocker_bogie_sim.physics.spatial.run3d import inputs3d, start_state3d
from rocker_bogie_sim.physics.spatial.terrain25d import Terrain25D


def assert_c_equals_python(params: Rover3DParams, terrain: Terrain25D, seed: int, samples: int,
                           x0: np.ndarray | None = None, x_step_m: float = 0.0) -> None:
    """At ``samples`` random states about ``x0`` (None: the model's start at x_rear 0; every state +- 1e-3,
    the momenta +- 0.05; sample k moved ``k x_step_m`` along x) with random voltages (+-12 V) and steering
    (+-1 rad), the C and the Python right-hand sides give the same derivatives and probes, bit for bit
    (one assignment sequence, the same libm)."""
    model = build_model3d(params, terrain)
    py = build_model3d(params, terrain, native=False).compiled
    assert model.native is not None, "the C engine was not built"
    if x0 is None:
        x0 = start_state3d(model, 0.0)
    rng = np.random.default_rng(seed)
    n, n_pr = len(x0), len(py.probes)
    i_x = model.index("x_G")
    for k in range(samples):
        x = x0 + rng.normal(0.0, 1e-3, n)
        x[i_x] += x_step_m * k
        x[: len(py.momentum_states)] += rng.normal(0.0, 0.05, len(py.momentum_states))
        u = inputs3d(rng.uniform(-12, 12, 6), dict(zip(("AL", "AR", "CL", "CR"), rng.uniform(-1, 1, 4), strict=True)))
        dx_c, dx_p = np.empty(n), np.empty(n)
        pr_c, pr_p = np.empty(n_pr), np.empty(n_pr)
        model.rhs(0.0, x, u, dx_c, pr_c)
        py.rhs(0.0, x, u, dx_p, pr_p)
        assert np.array_equal(dx_c, dx_p), k
        assert np.array_equal(pr_c, pr_p), k
