"""The central difference of a compiled model's right-hand side along one state, for the Jacobian checks."""

from __future__ import annotations

import numpy as np

from rocker_bogie_sim.physics.bondgraph.codegen import CompiledModel


def central_column(c: CompiledModel, x: np.ndarray, u: np.ndarray, j: int, rel_step: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(f(x + h e_j), f(x - h e_j), their central difference, h) with h = rel_step * max(|x_j|, 1e-2)."""
    h = rel_step * max(abs(x[j]), 1e-2)
    xp, xm = x.copy(), x.copy()
    xp[j] += h
    xm[j] -= h
    fp, fm = c.derivative(0.0, xp, u), c.derivative(0.0, xm, u)
    return fp, fm, (fp - fm) / (2 * h), h
