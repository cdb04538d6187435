"""Quasi-static force analysis (thesis ch. 4, corrected per the errata).

Unknowns: the tangential and normal contact forces T_i, N_i of wheels A, B, C (N). The force
on wheel i acts at its contact point p_i: F_i = T_i t_i + N_i n_i, with t = (cos a, sin a) and
n = (-sin a, cos a). The external force (F_x, F_y) and moment M act at the body CoM G, and the
weight m g acts at G too (errata 4, 5). Four equations:

1. sum F_x = 0: sum_i (T_i cos a_i - N_i sin a_i) + F_x = 0 (thesis 4.9);
2. sum F_y = 0: sum_i (T_i sin a_i + N_i cos a_i) + F_y - m g = 0 (4.10, missing in the text);
3. bogie moment about K: sum_{A,B} (p_i - K) x F_i = 0 (4.11);
4. rocker and body moment about K: (p_C - K) x F_C + (G - K) x (F_x, F_y - m g) + M = 0
   (4.12 with its sign error fixed and the force moved from D to G).

Six unknowns, four equations: the distribution chosen minimises the largest friction ratio
|T_i| / N_i subject to N_i >= 0 (optimal traction, Lamon & Siegwart; Iagnemma & Dubowsky).
That minimum, mu*, is the friction coefficient every wheel needs. It is a generalised
fractional program, solved exactly by Dinkelbach's method over linear programs (HiGHS); a
bisection on mu over LP feasibility problems is kept as an independent check. A wheel out of contact carries nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from .params import WHEELS, RoverParams
from .settle import Settled

MU_MAX = 10.0
"""Largest friction coefficient searched; above it the result is 'no equilibrium'."""
MU_TOL = 1e-9
_BOX = 100.0
"""Bound on |T_i| and N_i in units of the load scale: keeps every LP bounded."""
_S_TOL = 1e-11
_HIGHS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


@dataclass(frozen=True)
class StaticsResult:
    """Contact forces (N) per wheel and the minimum friction coefficient (None: no equilibrium)."""

    tangential_n: dict[str, float | None]
    normal_n: dict[str, float | None]
    min_friction: float | None


def equilibrium_system(params: RoverParams, settled: Settled, fx_n: float = 0.0, fy_n: float = 0.0,
                       moment_nm: float = 0.0, rolling_arm_m: Sequence[float] = (0.0, 0.0, 0.0)
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Equilibrium equations ``E @ [T_A, T_B, T_C, N_A, N_B, N_C] = b``: shapes (4, 6), (4,).

    ``rolling_arm_m`` (per wheel A, B, C): how far ahead of the contact point, along the
    tangent, the normal force acts. Rolling resistance is that offset: a wheel rolling forward
    with rolling resistance c carries its normal force c r ahead of the contact point (the
    torque c N r that resists the wheel reacts on the link that carries its motor). The
    thesis' statics has none (0).
    """
    K, G = settled.points["K"], settled.points["G"]
    E = np.zeros((4, 6))
    for j, w in enumerate(WHEELS):
        c = settled.contacts[w]
        a = c.angle_rad
        t = np.array([math.cos(a), math.sin(a)])
        n = np.array([-math.sin(a), math.cos(a)])
        lever = c.point - K
        row = 2 if w in ("A", "B") else 3
        for col, direction in ((j, t), (3 + j, n)):
            E[0, col] = direction[0]
            E[1, col] = direction[1]
            E[row, col] = _cross(lever, direction)
        E[row, 3 + j] += float(rolling_arm_m[j])  # (d t) x (N n) = d N
    load = np.array([fx_n, fy_n - params.weight_n])
    b = np.array([-load[0], -load[1], 0.0, -(_cross(G - K, load) + moment_nm)])
    return E, b


def solve_statics(params: RoverParams, settled: Settled, fx_n: float = 0.0, fy_n: float = 0.0,
                  moment_nm: float = 0.0, method: str = "dinkelbach") -> StaticsResult:
    """Optimal-traction contact forces for a settled pose and external loads at G."""
    for name, value in (("fx", fx_n), ("fy", fy_n), ("moment", moment_nm)):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value}")
    E, b = equilibrium_system(params, settled, fx_n, fy_n, moment_nm)
    touching = settled.in_contact
    scale = max(params.weight_n, float(np.abs(b).max()), 1.0)
    solver = _min_friction_bisection if method == "bisection" else _min_friction_dinkelbach
    found = solver(E, b / scale, touching)
    if found is None:
        none: dict[str, float | None] = {w: None for w in WHEELS}
        return StaticsResult(tangential_n=dict(none), normal_n=dict(none), min_friction=None)
    mu, x = found
    x = x * scale
    return StaticsResult(
        tangential_n={w: float(x[j]) for j, w in enumerate(WHEELS)},
        normal_n={w: float(x[3 + j]) for j, w in enumerate(WHEELS)},
        min_friction=mu,
    )


def _bounds(touching: dict[str, bool]) -> list[tuple[float | None, float | None]]:
    bounds: list[tuple[float | None, float | None]] = []
    for w in WHEELS:  # T_i, free (bounded for the LP's sake: 100 x the load)
        bounds.append((-_BOX, _BOX) if touching[w] else (0.0, 0.0))
    for w in WHEELS:  # N_i >= 0
        bounds.append((0.0, _BOX) if touching[w] else (0.0, 0.0))
    return bounds


def _friction_rows(mu: float, with_slack: bool) -> np.ndarray:
    """Rows of T_i - mu N_i <= s and -T_i - mu N_i <= s (s the last column if with_slack)."""
    A = np.zeros((6, 7 if with_slack else 6))
    for j in range(3):
        A[2 * j, j], A[2 * j, 3 + j] = 1.0, -mu
        A[2 * j + 1, j], A[2 * j + 1, 3 + j] = -1.0, -mu
    if with_slack:
        A[:, 6] = -1.0
    return A


def _min_friction_bisection(E: np.ndarray, b: np.ndarray, touching: dict[str, bool]
                            ) -> tuple[float, np.ndarray] | None:
    """mu* by bisection over LP feasibility problems (simple, slow: about 35 LPs)."""
    bounds = _bounds(touching)

    def feasible(mu: float) -> np.ndarray | None:
        res = linprog(np.zeros(6), A_ub=_friction_rows(mu, False), b_ub=np.zeros(6), A_eq=E, b_eq=b,
                      bounds=bounds, method="highs", options=_HIGHS)
        return np.asarray(res.x) if res.status == 0 else None

    best = feasible(MU_MAX)
    if best is None:
        return None
    lo, hi = 0.0, MU_MAX
    zero = feasible(0.0)
    if zero is not None:
        return 0.0, zero
    while hi - lo > MU_TOL:
        mid = 0.5 * (lo + hi)
        x = feasible(mid)
        if x is None:
            lo = mid
        else:
            best, hi = x, mid
    return hi, best


def _max_ratio(x: np.ndarray, touching: dict[str, bool]) -> float:
    worst = 0.0
    for j, w in enumerate(WHEELS):
        t, n = abs(float(x[j])), float(x[3 + j])
        if not touching[w] or t <= 1e-13:
            continue
        worst = max(worst, t / n if n > 0.0 else math.inf)
    return worst


def _min_friction_dinkelbach(E: np.ndarray, b: np.ndarray, touching: dict[str, bool]
                             ) -> tuple[float, np.ndarray] | None:
    """mu* by the generalised Dinkelbach method (Crouzeix, Ferland & Schaible 1985).

    F(lam) = min over feasible forces of max_i (|T_i| - lam N_i) / N_i^k is an LP, with N^k
    the normal forces of the previous iterate (the scaling that makes the method converge
    superlinearly, typically in 3-6 LPs); F(mu*) = 0. lam_{k+1} is the largest ratio
    |T_i| / N_i of the LP's solution, so every lam_k is the ratio of a real force distribution
    and lam_k decreases to mu*.
    """
    bounds = [*_bounds(touching), (None, None)]
    c = np.zeros(7)
    c[6] = 1.0
    A_eq = np.hstack([E, np.zeros((4, 1))])
    lam = MU_MAX
    weights = np.ones(3)
    best: np.ndarray | None = None
    for _ in range(60):
        A_ub = _friction_rows(lam, True)
        for j in range(3):
            A_ub[2 * j:2 * j + 2, :6] /= weights[j]
        res = linprog(c, A_ub=A_ub, b_ub=np.zeros(6), A_eq=A_eq, b_eq=b,
                      bounds=bounds, method="highs", options=_HIGHS)
        if res.status != 0:
            return None
        x, s = np.asarray(res.x[:6]), float(res.x[6])
        if best is None and s > _S_TOL:
            return None  # even mu = MU_MAX cannot hold the rover
        ratio = _max_ratio(x, touching)
        if best is None or ratio <= lam:
            best = x
        if s >= -_S_TOL or ratio >= lam * (1.0 - 1e-12):
            return min(lam, ratio), best
        lam = ratio
        weights = np.maximum(x[3:], 1e-3)
    return (lam, best) if best is not None else None
