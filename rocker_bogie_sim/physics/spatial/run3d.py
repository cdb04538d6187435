"""Offline runs of the spatial plant: the start state (settled, sunk to the static load) and the
C Rosenbrock-W integrator (``rbs_row``, ROS34PW2: one finite-difference Jacobian serves up to
:data:`MAX_JAC_AGE` steps), sampled at a fixed rate; ``method="rodas4"`` runs the planar model's
RODAS4 (``rbs_ros``, a new Jacobian at every step) instead."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import RockerBogieError
from ..bondgraph.native import METHODS, geometry_dependencies, jacobian_structure
from .kinematics3d import WHEELS3D, matrix_rpy
from .params3d import CORNERS, SIDE_SIGN, SIDES
from .plant3d import SpatialModel
from .settle3d import settle3d

ATOL = 1e-9
"""Absolute tolerance of the displacements (m, rad), the quaternion and the inductor fluxes (Wb) at rtol
:data:`ATOL_RTOL`; scaled with rtol, as the planar runs' (:func:`..simulate.state_atol`)."""
MOMENTUM_ATOL = 1e-7
"""Absolute tolerance of the mechanical momenta (N s, N m s) at rtol :data:`ATOL_RTOL`, scaled with rtol."""
ATOL_RTOL = 1e-6
"""The rtol at which :data:`ATOL` and :data:`MOMENTUM_ATOL` hold (:func:`state_atol3d` scales them)."""
RUN_RTOL = 1e-4
"""The whole runs' relative tolerance (``simulate --model spatial``, the spatial sweeps, ``bench --model
spatial``): measured against RODAS4 at rtol 1e-9 by ``scripts/bench_accuracy3d.py`` (docs/spatial.md).
The physics tests keep :func:`run_spatial`'s default, 1e-6."""
RUN_MAX_STEP_S = 0.05
"""The whole runs' longest step (s); :func:`run_spatial`'s default is 0.02."""
RUN_CHUNK_S = 1.0
"""The whole runs' chunk (s; :func:`run_spatial`'s default is :data:`CHUNK_S`): every chunk starts with a
new Jacobian (``rbs_run``), and at rtol 1e-4 the 40 chunks of a 10 s run at 0.25 s cost about a tenth
of its calls (``step`` 11,567 calls at 0.25 s, 10,765 at 1 s; ``slope30`` 7,030 and 6,102; longer chunks
gain no more)."""
CHUNK_S = 0.25
MAX_PENETRATION_M = 0.05
CALL_BUDGET_PER_S = 2_000_000
MAX_JAC_AGE = 30
"""Accepted steps one Jacobian may serve in the W-method (a rejection with an older one takes a new one, or
new momentum columns only while its position columns are younger than 10 steps, ``c/rbs_row.c``).
The Jacobian (34 column groups of the 46 states) costs about 30 right-hand sides, a step 4: with a new
Jacobian at every step a step costs about 40, with this reuse 6-10 (measured, docs/benchmarks.md)."""
SPATIAL_METHODS = ("ros34pw2", "rodas4")


def matrix_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    tr = float(np.trace(R))
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        v = [0.0, 0.0, 0.0]
        v[i] = 0.25 * s
        v[j] = (R[j, i] + R[i, j]) / s
        v[k] = (R[k, i] + R[i, k]) / s
        q = [(R[k, j] - R[j, k]) / s, *v]
    out = np.array(q, dtype=float)
    return out / np.linalg.norm(out)


def start_state3d(model: SpatialModel, x_rear_m: float, y_rear_m: float = 0.0, yaw_rad: float = 0.0,
                  steer: dict[str, float] | None = None) -> np.ndarray:
    """At rest, settled (:func:`settle3d`), lowered by the mean static load over the ground stiffness."""
    p = model.params
    s = settle3d(p, model.terrain, x_rear_m, y_rear_m, yaw_rad, steer)
    x = np.zeros(len(model.states))
    sink = p.weight_n / 6.0 / p.planar.ground.stiffness_n_per_m
    for k, ax in enumerate(("x", "y", "z")):
        x[model.index(f"{ax}_G")] = s.position_G[k] - (sink if ax == "z" else 0.0)
    for k, v in enumerate(matrix_quaternion(s.R_body)):
        x[model.index(f"q{k}")] = v
    x[model.index("delta")] = s.joints.delta
    for side in SIDES:
        # beta = psi + theta_y - sign delta, with theta_y = 0 at the start.
        x[model.index(f"psi_{side}")] = s.joints.beta(side) + SIDE_SIGN[side] * s.joints.delta
    for c in CORNERS:
        x[model.index(f"sigma_{c}")] = s.joints.steer_of(c)
    return x


def state_atol3d(states: list[str], rtol: float) -> np.ndarray:
    """Per-state absolute tolerance: :data:`MOMENTUM_ATOL` for the mechanical momenta, :data:`ATOL` for the
    rest, both scaled by rtol / :data:`ATOL_RTOL`."""
    scale = rtol / ATOL_RTOL
    return np.array([scale * (MOMENTUM_ATOL if s.startswith("p_I_") and not s.startswith("p_I_L") else ATOL)
                     for s in states])


@dataclass
class SpatialRun:
    t: np.ndarray
    x: np.ndarray  # (samples, states)
    probes: np.ndarray  # (samples, probes)
    states: list[str]
    probe_names: list[str]
    error: str = ""
    rhs_calls: int = 0
    steps: int = 0
    rejected: int = 0
    jacobians: int = 0
    factorisations: int = 0
    momentum_jacobians: int = 0  # the W-method's refreshes of the momentum columns only

    def state(self, name: str) -> np.ndarray:
        return self.x[:, self.states.index(name)]

    def probe(self, name: str) -> np.ndarray:
        return self.probes[:, self.probe_names.index(name)]

    def rpy(self) -> np.ndarray:
        """(roll, pitch, yaw) per sample (rad), from the quaternion."""
        from .kinematics3d import quaternion_matrix
        q = np.column_stack([self.state(f"q{k}") for k in range(4)])
        return np.array([matrix_rpy(quaternion_matrix(row)) for row in q])


def inputs3d(voltage_v: float | np.ndarray, steer_rad: dict[str, float] | None = None) -> np.ndarray:
    """The input vector: six armature voltages (one for all, or six), four steering commands."""
    u = np.zeros(10)
    u[:6] = np.broadcast_to(np.asarray(voltage_v, dtype=float), (6,))
    for k, c in enumerate(CORNERS):
        u[6 + k] = (steer_rad or {}).get(c, 0.0)
    return u


def run_spatial(model: SpatialModel, u: np.ndarray, duration_s: float, x0: np.ndarray, sample_hz: float = 200.0,
                rtol: float = 1e-6, max_step_s: float = 0.02, method: str = "ros34pw2",
                max_jac_age: int = MAX_JAC_AGE, chunk_s: float = CHUNK_S) -> SpatialRun:
    """Integrate with constant inputs ``u`` (:func:`inputs3d`) from ``x0`` with the C integrator
    (``method``: one of :data:`SPATIAL_METHODS`; ``max_jac_age`` is the W-method's), in chunks of
    ``chunk_s`` (each C call one chunk, with its call budget and a new Jacobian). The defaults are the
    physics tests' reference accuracy; the whole runs pass :data:`RUN_RTOL`, :data:`RUN_MAX_STEP_S`
    and :data:`RUN_CHUNK_S`."""
    native = model.native
    if native is None:
        raise RockerBogieError("the spatial plant's offline runs need the C engine (no C compiler works)")
    if method not in SPATIAL_METHODS:
        raise RockerBogieError(f"unknown spatial integrator '{method}'; allowed: {', '.join(SPATIAL_METHODS)}")
    if not (math.isfinite(duration_s) and 0.0 < duration_s <= 600.0):
        raise RockerBogieError(f"duration {duration_s} s is out of range: use 0 < duration <= 600")
    c = model.compiled
    n, n_pr = len(c.states), len(c.probes)
    n_samp = max(1, round(duration_s * sample_hz))
    ts = np.linspace(0.0, duration_s, n_samp + 1)
    xs = np.empty((n_samp + 1, n))
    pr = np.empty((n_samp + 1, n_pr))
    u_tab = np.ascontiguousarray(np.asarray(u, dtype=float).reshape(1, -1))
    u_t = np.zeros(1)
    xs[0] = x0
    model.rhs(0.0, np.ascontiguousarray(x0, dtype=float), np.ascontiguousarray(u_tab[0]), np.empty(n), pr[0])
    if native.rbs_indices is None:
        cols, pat = jacobian_structure(c.equations, c.states)
        geo = geometry_dependencies(c.equations, c.states, c.inputs, c.parameters)
        pen = np.array([c.probes.index(f"pen_{w}") for w in WHEELS3D], dtype=np.int32)
        native.rbs_indices = (cols, np.ascontiguousarray(pat), geo, pen)
    cols, pat, geo, pen = native.rbs_indices
    atol = state_atol3d(c.states, rtol)
    io = np.zeros(3)
    stats = np.zeros(8, dtype=np.int64)  # rbs_row: [7] momentum-only Jacobians
    x = np.array(x0, dtype=float)
    per_chunk = max(1, round(chunk_s * sample_hz))
    k, error = 0, ""
    while k < n_samp and not error:
        k1 = min(n_samp, k + per_chunk)
        t_end = float(ts[k1])
        budget = int(CALL_BUDGET_PER_S * max(t_end - ts[k], 1.0 / sample_hz))
        if method == "ros34pw2":
            n_ok = native.row(io, x, t_end, u_tab, u_t, ts[k + 1:k1 + 1], xs[k + 1:k1 + 1], pr[k + 1:k1 + 1], rtol,
                              atol, max_step_s, cols, pat, geo, pen, MAX_PENETRATION_M, budget, stats, max_jac_age)
        else:
            n_ok = native.ros(METHODS[method], io, x, t_end, u_tab, u_t, ts[k + 1:k1 + 1], xs[k + 1:k1 + 1],
                              pr[k + 1:k1 + 1], rtol, atol, max_step_s, cols, pat, geo, pen, MAX_PENETRATION_M,
                              budget, stats)
        status = int(stats[5])
        if status != 0:
            error = f"integrator stopped at t = {io[0]:.4f} s (status {status})"
        k += n_ok
    m = k + 1
    return SpatialRun(t=ts[:m], x=xs[:m], probes=pr[:m], states=list(c.states), probe_names=list(c.probes),
                      error=error, rhs_calls=int(stats[2]), steps=int(stats[0]), rejected=int(stats[1]),
                      jacobians=int(stats[3]), factorisations=int(stats[4]), momentum_jacobians=int(stats[7]))
