"""The spatial plant's power balance over a run, for the tests: supplied = dissipated + stored change."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from rocker_bogie_sim.physics.spatial.plant3d import SpatialModel
from rocker_bogie_sim.physics.spatial.run3d import inputs3d, start_state3d


def power_residual(model: SpatialModel, duration_s: float, voltage_v: float, steer: dict[str, float] | None = None,
                   x_rear_m: float = 0.0, watch: tuple[str, ...] = ()) -> tuple[float, float, dict[str, float]]:
    """(|supplied - dissipated - stored change|, supplied, the largest value of each probe in ``watch``)
    over a run from rest at ``x_rear_m`` (wheels straight), with the supplied and the dissipated power integrated as two
    extra states (LSODA, rtol 1e-8; the weight's work is part of the supply)."""
    c = model.compiled
    n = len(c.states)
    u = inputs3d(voltage_v, steer)
    i_s, i_d, i_e = (c.probes.index(k) for k in ("P_source", "P_dissipated", "E_stored"))
    dx, pr = np.empty(n), np.empty(len(c.probes))

    def f(t: float, y: np.ndarray) -> np.ndarray:
        model.rhs(t, np.ascontiguousarray(y[:n]), u, dx, pr)
        return np.concatenate([dx, [pr[i_s], pr[i_d]]])

    x0 = start_state3d(model, x_rear_m)  # the servos turn the wheels from straight
    sol = solve_ivp(f, (0.0, duration_s), np.concatenate([x0, [0.0, 0.0]]), method="LSODA", rtol=1e-8, atol=1e-10)
    assert sol.success
    peaks = {name: -np.inf for name in watch}
    for k in range(sol.y.shape[1]):  # the probes at every step the solver took
        model.rhs(float(sol.t[k]), np.ascontiguousarray(sol.y[:n, k]), u, dx, pr)
        for name in watch:
            peaks[name] = max(peaks[name], float(pr[c.probes.index(name)]))
    model.rhs(0.0, np.ascontiguousarray(x0), u, dx, pr)
    e0 = pr[i_e]
    model.rhs(duration_s, np.ascontiguousarray(sol.y[:n, -1]), u, dx, pr)
    e1 = pr[i_e]
    supplied, dissipated = sol.y[n, -1], sol.y[n + 1, -1]
    return abs(supplied - dissipated - (e1 - e0)), supplied, peaks
