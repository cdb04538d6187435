"""Running the rover model: an adaptive stiff solver offline, a fixed-step stepper in real time.

Both integrate the same generated ``f(t, x, u)`` (:mod:`.rover_model`). The offline runner
uses, with the C engine, an adaptive Rosenbrock method in C (``rbs_ros`` in
:mod:`.bondgraph.native`: RODAS4 by default, a Jacobian per step (analytic for the rover), error
control on rtol/atol, samples from a cubic Hermite interpolant, the blow-up checks at each
sample), many steps per call; ``method="lsoda"`` (and the Python engine) uses
``scipy.integrate.solve_ivp`` (LSODA, stiff/non-stiff switching) instead. The real-time
:class:`Stepper` takes fixed steps with a semi-implicit (symplectic) Euler method: momenta
first, linearly implicit on their stiff diagonal rates (the motor's R/L, the traction
stiffness seen by each wheel), then the displacements with the new velocities.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import RockerBogieError
from .bondgraph.native import METHODS as NATIVE_METHODS
from .bondgraph.native import geometry_dependencies, jacobian_structure
from .events import Event
from .guards import CHECK_INTERVAL_S, Guard
from .motor import reflected_inertia_kg_m2
from .params import WHEELS, RoverParams
from .rover_model import RoverModel, build_model, initial_state
from .settle import Settled, settle
from .statics import MU_MAX, solve_statics
from .terrain import Terrain

COLUMNS = ("t", "x_A", "y_A", "x_B", "y_B", "x_C", "y_C", "x_G", "y_G", "v_G", "rho", "beta", "phi",
           "omega_A", "omega_B", "omega_C", "i_A", "i_B", "i_C", "N_A", "N_B", "N_C", "T_A", "T_B", "T_C")
_METHOD = "LSODA"
METHODS = (*NATIVE_METHODS, "lsoda")
"""Offline methods: the C Rosenbrock methods and scipy's LSODA (the reference)."""
DEFAULT_METHOD = "rodas4"
ATOL = 1e-9
"""Absolute tolerance of the displacements (m, rad) and the inductor fluxes (Wb), at rtol 1e-6."""
MOMENTUM_ATOL = 1e-7
"""Absolute tolerance of the mechanical momenta (N s, N m s) in the C integrator at rtol 1e-6: 1e-7 N m s
on the 0.02 kg m^2 bogie is 5e-6 rad/s. At 1e-9 the error control chases the bogie's rattle against a
wall in the ditch (0.1-1 ms steps); the results agree with LSODA at 1e-9 either way (tests)."""
ATOL_RTOL = 1e-6
"""The rtol at which :data:`ATOL` and :data:`MOMENTUM_ATOL` hold; the C integrator scales them with rtol."""
RUN_RTOL = 1e-4
"""The relative tolerance of the whole runs (``simulate``, sweeps, climb maps), its absolute ones scaled
with it (1e-7 m, 1e-5 N s): against RODAS4 at rtol 1e-9 the sweep metrics of 25 step and ditch runs
agree within 2e-6 (distance), 2e-5 (energy per metre) and 5e-4 (peak current), with the same
crossings, stalls and stalled wheels (docs/benchmarks.md, scripts/bench_accuracy.py)."""
RUN_MAX_STEP_S = 0.05
"""The whole runs' longest step (s): 8 mm of travel at 0.16 m/s."""


def state_atol(model: RoverModel, rtol: float = ATOL_RTOL) -> np.ndarray:
    """Per-state absolute tolerance: MOMENTUM_ATOL for the mechanical momenta, ATOL for the rest, both
    scaled by rtol / ATOL_RTOL."""
    scale = rtol / ATOL_RTOL
    return np.array([scale * (MOMENTUM_ATOL if s.startswith("p_I_") and not s.startswith("p_I_L") else ATOL)
                     for s in model.states])
MAX_STEP_S = 0.02
MAX_JAC_AGE = 30
"""Accepted steps one Jacobian may serve in the W-method ``ros34pw2`` (``c/rbs_row.c``)."""
CHUNK_S = 0.25
"""The offline runners integrate in chunks of this length (progress is reported after each)."""
CHUNK_CALL_BUDGET = 40_000
"""RHS calls LSODA may spend on one 0.25 s chunk before the stepper takes over."""
NATIVE_CHUNK_CALL_BUDGET = 400_000
"""The same budget for the C integrator (its calls are about 10x cheaper)."""

FALLBACK_DT_S = 2.5e-4
MAX_PENETRATION_M = 0.05
"""A wheel sunk deeper than this into the ground means the integration has blown up."""


@dataclass
class RunResult:
    traj: dict[str, np.ndarray]
    extra: dict[str, np.ndarray]  # probes: power, energy, slip, penetration, alpha
    error: str = ""  # non-empty when the run stopped early (blow-up)
    rhs_calls: int = 0
    events: list[Event] = field(default_factory=list)
    fallback_chunks: int = 0  # chunks the offline runner had to integrate with the fixed-step stepper
    method: str = ""  # the offline integrator that ran ("rodas4", "lsoda", ...)
    steps: int = 0  # accepted steps (C integrator)
    rejected: int = 0  # rejected steps (C integrator)
    jacobians: int = 0  # Jacobian evaluations (C integrator)


def start_state(model: RoverModel, x_rear_m: float) -> np.ndarray:
    """At rest, settled at ``x_rear_m``, each wheel sunk to its static load (no initial drop)."""
    p = model.params
    s = settle(p, model.terrain, x_rear_m, native=model.native)
    sink = total_normal_load_n(p, s) / 3.0 / p.ground.stiffness_n_per_m
    return initial_state(model, s.points, s.pose.rho, s.pose.psi, sink_m=sink)


SAME_ANGLE_RAD = 1e-9
"""Contact angles closer than this count as one (:func:`total_normal_load_n`)."""


def total_normal_load_n(params: RoverParams, settled: Settled) -> float:
    """The sum of the wheels' normal forces at rest in a settled pose (N).

    When all three wheels touch with the same contact angle a (level ground, a uniform slope: the
    start of most runs) the force balance along the common normal gives it in closed form,
    sum N = m g cos a, whatever the distribution; otherwise the optimal-traction statics (two linear
    programs) decide (a wheel off the ground, an obstacle, no equilibrium: 0). "The same": within
    :data:`SAME_ANGLE_RAD` (a settled bogie wheel on level ground sits at about 1e-11 rad), which
    moves the sum by about that fraction of the tangential forces (1e-11 N), 1e-16 m of sink.
    """
    angles = [settled.contacts[w].angle_rad for w in WHEELS]
    a = sum(angles) / 3.0
    if all(settled.in_contact.values()) and max(angles) - min(angles) <= SAME_ANGLE_RAD \
            and abs(math.tan(a)) <= MU_MAX:
        return params.weight_n * math.cos(a)
    forces = solve_statics(params, settled)
    return sum(forces.normal_n[w] or 0.0 for w in WHEELS)


class Stepper:
    """Fixed-step semi-implicit integrator for the real-time plant (no allocation per step)."""

    def __init__(self, model: RoverModel, x0: np.ndarray, dt_s: float) -> None:
        if not (math.isfinite(dt_s) and 0.0 < dt_s <= 0.01):
            raise ValueError(f"stepper dt {dt_s} s is out of range: use 0 < dt <= 0.01")
        c = model.compiled
        self.model = model
        self.dt = dt_s
        self.t = 0.0
        self.x = np.array(x0, dtype=float)
        self._dx = np.empty(len(c.states))
        self._probes = np.empty(len(c.probes))
        self._u = np.zeros(len(c.inputs))
        n_p = len(c.momentum_states)
        self._n_p = n_p
        self._lam_idx = np.array([c.stiff_rate_index.get(i, -1) for i in range(n_p)])
        # Displacement states whose junction flow is p / inertia of the I on that junction.
        inertia = {f"p_{e.name}": c.value(e.inertia) for e in c.graph.elements.values() if e.kind == "I"}
        self._disp: list[tuple[int, int, float]] = []
        for k, state in enumerate(c.states[n_p:], start=n_p):
            junction = c.state_origin[state]
            i_el = next((b.dst for b in c.graph.bonds_of(junction)
                         if c.graph.elements[b.other(junction)].kind == "I"), None)
            if i_el is not None:
                self._disp.append((k, c.states.index(f"p_{i_el}"), inertia[f"p_{i_el}"]))
        self._disp_idx = {k for k, _, _ in self._disp}
        self._rhs = model.rhs
        # Index arrays for the native loop (the same update, in C).
        self._lam = np.ascontiguousarray(self._lam_idx, dtype=np.int32)
        self._dk = np.array([k for k, _, _ in self._disp], dtype=np.int32)
        self._dp = np.array([ip for _, ip, _ in self._disp], dtype=np.int32)
        self._dm = np.array([m for _, _, m in self._disp], dtype=float)
        self._rk = np.array([k for k in range(n_p, len(c.states)) if k not in self._disp_idx], dtype=np.int32)
        self._t_arr = np.zeros(1)

    def advance(self, n: int, u: np.ndarray) -> None:
        """``n`` steps with inputs u held: in C when the model has the C engine."""
        native = self.model.native
        if native is None:
            for _ in range(n):
                self.step(u)
            return
        u = np.ascontiguousarray(u, dtype=float)
        self._t_arr[0] = self.t
        native.steps(n, self.dt, self._t_arr, self.x, u, self._dx, self._probes, self._lam, self._n_p,
                     self._dk, self._dp, self._dm, self._rk)
        self.t = float(self._t_arr[0])

    def step(self, u: np.ndarray) -> None:
        """Advance one step with inputs u (held over the step)."""
        x, dx, pr, dt = self.x, self._dx, self._probes, self.dt
        self._rhs(self.t, x, u, dx, pr)
        for i in range(self._n_p):
            j = self._lam_idx[i]
            lam = pr[j] if j >= 0 else 0.0
            x[i] += dt * dx[i] / (1.0 + dt * lam)
        for k, ip, inertia in self._disp:
            x[k] += dt * x[ip] / inertia
        for k in range(self._n_p, len(x)):
            if k not in self._disp_idx:
                x[k] += dt * dx[k]
        self.t += dt

    def probes(self, u: np.ndarray) -> np.ndarray:
        self._rhs(self.t, self.x, u, self._dx, self._probes)
        return self._probes


def _record(model: RoverModel, ts: np.ndarray, xs: np.ndarray, us: np.ndarray) -> tuple[dict, dict]:
    c = model.compiled
    n = len(ts)
    probes = np.empty((n, len(c.probes)))
    dx = np.empty(len(c.states))
    for k in range(n):
        model.rhs(float(ts[k]), np.ascontiguousarray(xs[:, k]), np.ascontiguousarray(us[:, k]), dx, probes[k])
    return result_tables(model, ts, xs, probes)


def result_tables(model: RoverModel, ts: np.ndarray, xs: np.ndarray, probes: np.ndarray) -> tuple[dict, dict]:
    """Trajectory columns and probe series from states (n_states x n) and probes (n x n_probes)."""
    c = model.compiled
    p = model.params
    col = {name: probes[:, i] for i, name in enumerate(c.probes)}
    m = p.motor
    j_eq = reflected_inertia_kg_m2(p)
    st = {name: xs[i] for i, name in enumerate(c.states)}
    v_gx = st["p_I_mx"] / p.mass_kg
    v_gy = st["p_I_my"] / p.mass_kg
    traj = {"t": ts.copy()}
    for w in WHEELS:
        traj[f"x_{w}"], traj[f"y_{w}"] = col[f"x_{w}"], col[f"y_{w}"]
    traj["x_G"], traj["y_G"] = st["x_G"].copy(), st["y_G"].copy()
    traj["v_G"] = np.hypot(v_gx, v_gy) * np.sign(v_gx)
    traj["rho"] = st["rho"].copy()
    traj["beta"] = st["psi"] - st["rho"]
    traj["phi"] = st["rho"].copy()
    for w in WHEELS:
        traj[f"omega_{w}"] = st[f"p_I_w{w}"] / j_eq  # relative to the wheel's link (what an encoder measures)
        traj[f"i_{w}"] = st[f"p_I_L{w}"] / m.inductance_h
    for w in WHEELS:
        traj[f"N_{w}"] = col[f"N_{w}"]
    for w in WHEELS:
        traj[f"T_{w}"] = col[f"T_{w}"]
    extra = {k: v for k, v in col.items() if not k.startswith(("x_", "y_"))}
    extra.update({"x_K": col["x_K"], "y_K": col["y_K"], "x_D": col["x_D"], "y_D": col["y_D"]})
    return {k: traj[k] for k in COLUMNS}, extra


def state_problem(model: RoverModel, t: float, x: np.ndarray, u: np.ndarray) -> str:
    """Why the state at ``t`` cannot go on (a non-finite state, an impossible pose), or "" when it can."""
    if not np.all(np.isfinite(x)):
        bad = [s for s, v in zip(model.states, x, strict=True) if not math.isfinite(v)]
        return f"numerical blow-up at t = {t:.4f} s: state {', '.join(bad)} is not finite"
    values = np.empty(len(model.compiled.probes))
    model.rhs(t, np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float),
              np.empty(len(model.states)), values)
    pr = dict(zip(model.compiled.probes, values.tolist(), strict=True))
    for w in WHEELS:
        if pr[f"pen_{w}"] > MAX_PENETRATION_M:
            return (f"numerical blow-up at t = {t:.4f} s: wheel {w} is {pr[f'pen_{w}'] * 1000:.1f} mm into the "
                    f"ground (bound {MAX_PENETRATION_M * 1000:.0f} mm); state x_G = {x[model.index('x_G')]:.4f} m, "
                    f"y_G = {x[model.index('y_G')]:.4f} m, rho = {x[model.index('rho')]:.4f} rad")
    return ""


def run_offline(params: RoverParams, terrain: Terrain, voltage: Callable[[float], np.ndarray] | float,
                duration_s: float, x_rear_m: float = 0.0, sample_hz: float = 200.0, rtol: float = 1e-6,
                progress: Callable[[float], None] | None = None, model: RoverModel | None = None,
                method: str | None = None, x0: np.ndarray | None = None,
                max_step_s: float = MAX_STEP_S, with_events: bool = True) -> RunResult:
    """Simulate with an adaptive stiff integrator and sample the result at ``sample_hz``.

    ``voltage`` is a constant (V, every motor) or a function of t giving (u_A, u_B, u_C);
    the C integrator interpolates a function linearly between the sample times.
    ``method``: one of :data:`METHODS`; default the C RODAS4 when the model has the C
    engine, else LSODA. ``x0``: the start state (default: :func:`start_state` at
    ``x_rear_m``). ``max_step_s``: the longest step either method takes (a guard against
    stepping over a short contact; most of a steady run's steps are this long). A blow-up
    stops the run; the samples up to it are kept and the message is in ``error``. So does a
    physically impossible state or the terrain's end (:mod:`.guards`, checked on the samples
    after each chunk, or every 2 s with the C integrator); the samples are kept up to and
    including the first one that fails. ``with_events`` False leaves out the contact events (C
    integrator; a run whose events nobody reads, as a sweep's), the guards' stop events kept.
    """
    if not (math.isfinite(duration_s) and 0.0 < duration_s <= 600.0):
        raise RockerBogieError(f"duration {duration_s} s is out of range: use 0 < duration <= 600")
    if not (math.isfinite(sample_hz) and 0.0 < sample_hz and duration_s * sample_hz <= 1e6):
        raise RockerBogieError(f"sample rate {sample_hz} Hz is out of range: use 0 < rate, at most 1e6 samples")
    if not (math.isfinite(rtol) and 1e-12 <= rtol <= 0.1):
        raise RockerBogieError(f"relative tolerance {rtol} is out of range: use 1e-12 <= rtol <= 0.1")
    model = model or build_model(params, terrain)
    if method is None:
        method = DEFAULT_METHOD if model.native is not None else "lsoda"
    method = method.lower()
    if method not in METHODS:
        raise RockerBogieError(f"unknown method '{method}': use one of {', '.join(METHODS)}")
    if method != "lsoda" and model.native is None:
        raise RockerBogieError(f"method '{method}' needs the C engine (no C compiler): use method 'lsoda'")
    x0 = start_state(model, x_rear_m) if x0 is None else np.array(x0, dtype=float)
    if callable(voltage):
        volts: Callable[[float], np.ndarray] = voltage
        const: np.ndarray | None = None
    else:
        if not math.isfinite(voltage):
            raise RockerBogieError(f"voltage {voltage} V must be finite")
        const = np.array([voltage] * 3, dtype=float)
        volts = lambda t: const  # noqa: E731
    if not (math.isfinite(max_step_s) and 0.0 < max_step_s <= 1.0):
        raise RockerBogieError(f"max step {max_step_s} s is out of range: use 0 < max step <= 1")
    if method == "lsoda":
        return _run_lsoda(model, volts, x0, duration_s, sample_hz, rtol, progress, max_step_s)
    return _run_native(model, volts, const, x0, duration_s, sample_hz, rtol, progress, method, max_step_s,
                       with_events)


def _run_native(model: RoverModel, volts: Callable[[float], np.ndarray], const: np.ndarray | None, x0: np.ndarray,
                duration_s: float, sample_hz: float, rtol: float, progress: Callable[[float], None] | None,
                method: str, max_step_s: float, with_events: bool = True) -> RunResult:
    """The run with the C Rosenbrock integrator, one call per chunk of :data:`CHUNK_S`."""
    native = model.native
    assert native is not None
    c = model.compiled
    n, n_pr, n_u = len(c.states), len(c.probes), len(c.inputs)
    n_samp = max(1, round(duration_s * sample_hz))
    ts = np.linspace(0.0, duration_s, n_samp + 1)
    xs = np.empty((n_samp + 1, n))
    pr = np.empty((n_samp + 1, n_pr))
    if const is not None:
        u_tab = np.zeros((1, n_u))
        u_tab[0, :3] = const
        u_t = np.zeros(1)
    else:
        u_tab = np.zeros((n_samp + 1, n_u))
        for k, tk in enumerate(ts):
            u_tab[k, :3] = volts(float(tk))
        u_t = ts
    u0 = np.ascontiguousarray(u_tab[0])
    xs[0] = x0
    model.rhs(0.0, np.ascontiguousarray(x0), u0, np.empty(n), pr[0])
    cols, pat, geo, pen = _native_indices(model)
    code = NATIVE_METHODS[method]
    io = np.zeros(4)
    stats = np.zeros(8, dtype=np.int64)  # [7]: the W-method's momentum-only Jacobians
    atol = state_atol(model, rtol)
    x = np.array(x0, dtype=float)
    per_chunk = max(1, round(CHUNK_S * sample_hz))
    # The chunks' ends (sample indices) and call budgets. One C call runs the chunks up to the next
    # guard check (or one chunk when progress is reported): the same steps as a call per chunk.
    bounds = [*range(per_chunk, n_samp, per_chunk), n_samp]
    budgets_all = np.array([int(NATIVE_CHUNK_CALL_BUDGET * max(float(ts[b] - ts[a]), 1.0 / sample_hz) / CHUNK_S)
                            for a, b in zip([0, *bounds[:-1]], bounds, strict=True)], dtype=np.int64)
    k, error, fallback, extra_calls = 0, "", 0, 0
    guard, stop_events, checked = Guard.of(model), [], 0
    check_every = max(1, round(CHECK_INTERVAL_S * sample_hz))
    while k < n_samp and not error:
        first = min(k // per_chunk, len(bounds) - 1)  # k is a chunk's start
        last = first
        if progress is None:  # up to the chunk after which the guard checks
            while last < len(bounds) - 1 and bounds[last] - checked < check_every:
                last += 1
        k1 = bounds[last]
        io[3] = 0.0
        n_ok = native.ros_chunks(code, io, x, ts[np.array(bounds[first:last + 1])], u_tab, u_t, ts[k + 1:k1 + 1],
                                 xs[k + 1:k1 + 1], pr[k + 1:k1 + 1], rtol, atol, max_step_s, cols, pat, geo, pen,
                                 MAX_PENETRATION_M, budgets_all[first:last + 1], stats,
                                 MAX_JAC_AGE)
        status = int(stats[5])
        if status == 4:
            # The samples before the chunk over its budget are good; that chunk starts at its first sample's
            # predecessor, the state the integrator had landed on there.
            k += int(io[3])
            k1 = min(n_samp, k + per_chunk)
            t_end = float(ts[k1])
            x_start = xs[k].copy()
            # Chattering contacts can make the adaptive steps crawl: this chunk is integrated
            # with the fixed-step semi-implicit stepper at a fine step, as the LSODA path does.
            sol = _stepper_chunk(model, volts, x_start, ts[k:k1 + 1], FALLBACK_DT_S)
            fallback += 1
            extra_calls += round((t_end - ts[k]) / FALLBACK_DT_S)
            u, n_ok = np.zeros(n_u), 0
            for j in range(1, sol.y.shape[1]):
                u[:3] = volts(float(ts[k + j]))
                error = state_problem(model, float(ts[k + j]), sol.y[:, j], u)
                if error:
                    break
                xs[k + j] = sol.y[:, j]
                model.rhs(float(ts[k + j]), np.ascontiguousarray(xs[k + j]), u, np.empty(n), pr[k + j])
                n_ok = j
            x = sol.y[:, -1].copy()
            io[0], io[1] = t_end, 0.0
        elif status in (1, 2):
            u = np.zeros(n_u)
            j = k + 1 + n_ok
            u[:3] = volts(float(ts[j]))
            error = state_problem(model, float(ts[j]), xs[j], u) or f"numerical blow-up at t = {ts[j]:.4f} s"
        elif status != 0:
            error = f"integrator failed at t = {io[2]:.4f} s: step size too small"
        k += n_ok
        if error or k >= n_samp or k - checked >= check_every:
            stop = guard.check(ts[checked + 1:k + 1], xs[checked + 1:k + 1], pr[checked + 1:k + 1])
            if stop is not None:
                k, error, stop_events = checked + 1 + stop.index, stop.message, stop.events
            checked = k
        if progress is not None:
            progress(float(ts[k]))
    m = k + 1
    traj, extra = result_tables(model, ts[:m], xs[:m].T, pr[:m])
    return RunResult(traj=traj, extra=extra, error=error, rhs_calls=int(stats[2]) + extra_calls,
                     events=(detect_events(traj, extra) if with_events else []) + stop_events,
                     fallback_chunks=fallback, method=method,
                     steps=int(stats[0]), rejected=int(stats[1]), jacobians=int(stats[3]))


def _native_indices(model: RoverModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The Jacobian's column groups and structure, the geometry's state dependencies and the
    penetration probes' indices (once per model)."""
    native = model.native
    assert native is not None
    cached = native.rbs_indices or _INDICES.get(str(native.library))
    if cached is not None:
        native.rbs_indices = cached
        return cached  # type: ignore[return-value]
    c = model.compiled
    cols, pat = jacobian_structure(c.equations, c.states)
    pen = np.array([c.probes.index(f"pen_{w}") for w in WHEELS], dtype=np.int32)
    geo = geometry_dependencies(c.equations, c.states, c.inputs, c.parameters)
    out = (cols, np.ascontiguousarray(pat), geo, pen)
    native.rbs_indices = out
    _INDICES[str(native.library)] = out
    return out


_INDICES: dict[str, tuple[np.ndarray, ...]] = {}
"""The indices per compiled library (one structure each): computed once per process."""


def _run_lsoda(model: RoverModel, volts: Callable[[float], np.ndarray], x0: np.ndarray, duration_s: float,
               sample_hz: float, rtol: float, progress: Callable[[float], None] | None,
               max_step_s: float) -> RunResult:
    """The run with solve_ivp (LSODA) in chunks, the reference (and the path without a C compiler)."""
    from scipy.integrate import solve_ivp  # imported here: the C runs do not pay for scipy.integrate

    u = np.zeros(len(model.compiled.inputs))
    dx = np.empty(len(model.states))
    n_pr = len(model.compiled.probes)
    calls = [0]

    budget = [0]

    def f(t: float, x: np.ndarray) -> np.ndarray:
        u[:3] = volts(t)
        model.rhs(t, x, u, dx, None)
        calls[0] += 1
        if calls[0] > budget[0]:
            raise _TooStiff
        return dx.copy()

    chunk = CHUNK_S
    fallback_chunks = [0]
    ts_all, xs_all = [0.0], [x0]
    pr_all = [np.empty((1, n_pr))]
    u[:3] = volts(0.0)
    model.rhs(0.0, np.ascontiguousarray(x0, dtype=float), u, dx, pr_all[0][0])
    t, x = 0.0, x0
    error = ""
    guard, stop_events = Guard.of(model), []
    while t < duration_s - 1e-12 and not error:
        t_end = min(duration_s, t + chunk)
        n_out = max(2, round((t_end - t) * sample_hz) + 1)
        t_eval = np.linspace(t, t_end, n_out)
        budget[0] = calls[0] + int(CHUNK_CALL_BUDGET * (t_end - t) / chunk)
        try:
            sol = solve_ivp(f, (t, t_end), x, method=_METHOD, t_eval=t_eval, rtol=rtol, atol=ATOL,
                            max_step=max_step_s)
        except _TooStiff:
            # Chattering contacts (a wheel against a face) make the adaptive solver crawl: this
            # chunk is integrated with the fixed-step semi-implicit stepper at a fine step.
            sol = _stepper_chunk(model, volts, x, t_eval, FALLBACK_DT_S)
            fallback_chunks[0] += 1
            calls[0] += round((t_end - t) / FALLBACK_DT_S)
        if not sol.success or sol.y.shape[1] == 0:
            error = f"integrator failed at t = {t:.4f} s: {sol.message}"
            break
        n_ok = 0
        for k in range(1, sol.y.shape[1]):
            u[:3] = volts(float(sol.t[k]))
            error = state_problem(model, float(sol.t[k]), sol.y[:, k], u)
            if error:
                break
            n_ok = k
        pr = np.empty((n_ok, n_pr))
        for k in range(n_ok):
            u[:3] = volts(float(sol.t[k + 1]))
            model.rhs(float(sol.t[k + 1]), np.ascontiguousarray(sol.y[:, k + 1]), u, dx, pr[k])
        stop = guard.check(sol.t[1:n_ok + 1], sol.y[:, 1:n_ok + 1].T, pr)
        if stop is not None:
            n_ok, error, stop_events = stop.index + 1, stop.message, stop.events
        ts_all.extend(sol.t[1:n_ok + 1].tolist())
        xs_all.extend(sol.y[:, k] for k in range(1, n_ok + 1))
        pr_all.append(pr[:n_ok])
        t, x = float(sol.t[-1]), sol.y[:, -1]
        if progress is not None:
            progress(t)
    ts = np.array(ts_all)
    traj, extra = result_tables(model, ts, np.array(xs_all).T, np.concatenate(pr_all))
    return RunResult(traj=traj, extra=extra, error=error, rhs_calls=calls[0],
                     events=detect_events(traj, extra) + stop_events, fallback_chunks=fallback_chunks[0],
                     method="lsoda")


class _TooStiff(Exception):
    pass


@dataclass
class _ChunkSolution:
    t: np.ndarray
    y: np.ndarray
    success: bool = True
    message: str = ""


def _stepper_chunk(model: RoverModel, volts: Callable[[float], np.ndarray], x: np.ndarray, t_eval: np.ndarray,
                   dt: float) -> _ChunkSolution:
    stepper = Stepper(model, x, dt)
    stepper.t = float(t_eval[0])
    u = np.zeros(len(model.compiled.inputs))
    out = np.empty((len(x), len(t_eval)))
    out[:, 0] = x
    for k in range(1, len(t_eval)):
        u[:3] = volts(stepper.t)
        stepper.advance(max(1, round((t_eval[k] - stepper.t) / dt)), u)
        out[:, k] = stepper.x
    return _ChunkSolution(t=t_eval.copy(), y=out)


def run_stepper(params: RoverParams, terrain: Terrain, voltage_v: float, duration_s: float, dt_s: float = 1e-3,
                x_rear_m: float = 0.0, sample_every: int = 5, model: RoverModel | None = None) -> RunResult:
    """The same run with the fixed-step :class:`Stepper` (what the real-time node uses)."""
    model = model or build_model(params, terrain)
    stepper = Stepper(model, start_state(model, x_rear_m), dt_s)
    u = np.zeros(len(model.compiled.inputs))
    u[:3] = voltage_v
    n = round(duration_s / dt_s)
    ts, xs = [0.0], [stepper.x.copy()]
    error = ""
    k = 0
    while k < n:
        batch = min(sample_every, n - k)
        stepper.advance(batch, u)
        k += batch
        error = state_problem(model, stepper.t, stepper.x, u)
        if error:
            break
        ts.append(stepper.t)
        xs.append(stepper.x.copy())
    tarr = np.array(ts)
    us = np.repeat(u[:, None], len(tarr), axis=1)
    traj, extra = _record(model, tarr, np.array(xs).T, us)
    return RunResult(traj=traj, extra=extra, error=error, rhs_calls=n, events=detect_events(traj, extra))


def _debounced(flags: np.ndarray, hold: int) -> np.ndarray:
    """The boolean series with changes that last fewer than ``hold`` samples removed.

    Sample k (k >= 1) takes over its value when the next ``hold`` samples (as many as there
    are) all share it; otherwise the value held before stays. Vectorised: the value at k is
    the one of the last sample <= k that qualified (sample 0 when none did).
    """
    flags = np.asarray(flags, dtype=bool)
    n = len(flags)
    if n == 0:
        return flags.copy()
    idx = np.arange(n)
    changes = np.nonzero(flags[1:] != flags[:-1])[0] + 1  # first index of each new run
    pos = np.searchsorted(changes, idx, side="right")
    run_end = np.append(changes, n)[pos]  # first index after the run that holds k
    ok = run_end >= np.minimum(idx + hold, n)
    ok[0] = True
    last = np.maximum.accumulate(np.where(ok, idx, 0))
    return flags[last]


def _debounced_reference(flags: np.ndarray, hold: int) -> np.ndarray:
    """The loop :func:`_debounced` vectorises (kept for its test)."""
    out = flags.copy()
    state = bool(flags[0])
    k = 1
    while k < len(flags):
        if bool(flags[k]) != state and np.all(flags[k:k + hold] == flags[k]):
            state = bool(flags[k])
        out[k] = state
        k += 1
    return out


def detect_events(traj: dict[str, np.ndarray], extra: dict[str, np.ndarray], angle_deg: float = 5.0,
                  hold_s: float = 0.05) -> list[Event]:
    """Events per wheel: meets an obstacle / tops it (contact angle leaves / regains its starting
    value by ``angle_deg``), leaves the ground / touches down (normal force to / from zero).
    A change counts when it lasts at least ``hold_s`` (contacts chatter at a face)."""
    from .params import WHEEL_NAMES

    t = traj["t"]
    if len(t) < 2:
        return []
    hold = max(1, round(hold_s / max(float(np.median(np.diff(t))), 1e-9)))
    events: list[Event] = []
    thr = math.radians(angle_deg)
    for w in WHEELS:
        alpha = extra[f"alpha_{w}"]
        off = _debounced(np.abs(alpha - alpha[0]) > thr, hold)
        contact = _debounced(traj[f"N_{w}"] > 1e-3, hold)
        found: list[tuple[int, int, str]] = []  # (sample, 0 angle / 1 contact, what)
        for k in (np.nonzero(off[1:] != off[:-1])[0] + 1).tolist():
            found.append((k, 0, "meets the obstacle" if off[k] else "tops the edge"))
        for k in (np.nonzero(contact[1:] != contact[:-1])[0] + 1).tolist():
            found.append((k, 1, "touches down" if contact[k] else "leaves the ground"))
        for k, _, what in sorted(found):
            events.append({"time": float(t[k]), "wheel": WHEEL_NAMES[w], "what": what})
    events.sort(key=lambda e: e["time"])
    return events


STALL_WINDOW_S = 1.0
"""A rover whose CoM advances less than :data:`STALL_PROGRESS_M` over this long is stalled."""
STALL_PROGRESS_M = 0.002
HELD_ANGLE_DEG = 5.0
"""A stalled rover is held by the wheel whose contact angle exceeds the median of the three by
more than this (a wheel against a face or an edge); on a uniform slope no wheel is named."""


def stall_time(traj: dict[str, np.ndarray], window_s: float = STALL_WINDOW_S,
               progress_m: float = STALL_PROGRESS_M) -> float | None:
    """When the rover stalled for good: the start of the last stretch of the run in which every
    window of ``window_s`` sees x_G advance less than ``progress_m``, the final window included.

    Progress, not speed: a rover stuck against a step chatters (v_G oscillates by several cm/s
    while x_G stays within a fraction of a millimetre), so a speed threshold misses it. A pause
    that the rover drives on from (a wheel climbing a face moves the CoM little) is no stall.
    None: the rover was still making progress at the end (or the run is shorter than a window).
    """
    t, x = np.asarray(traj["t"], dtype=float), np.asarray(traj["x_G"], dtype=float)
    if len(t) < 2 or t[-1] - t[0] < window_s:
        return None
    # Samples are (nearly) uniform: a window of w samples spans window_s.
    w = max(2, round(window_s / float(np.median(np.diff(t)))) + 1)
    if w > len(x):
        return None
    win = np.lib.stride_tricks.sliding_window_view(x, w)
    span = win.max(axis=1) - win.min(axis=1)
    stuck = span < progress_m
    if not stuck[-1]:
        return None
    moving = np.nonzero(~stuck)[0]
    return float(t[moving[-1] + 1 if len(moving) else 0])


def held_wheel(traj: dict[str, np.ndarray], alpha_rad: dict[str, np.ndarray], t_stall: float,
               window_s: float = STALL_WINDOW_S) -> str | None:
    """The wheel (front, middle, rear) that holds a stalled rover, from the contact angles.

    ``alpha_rad``: per wheel key (A, B, C) the contact angle of the resultant contact force
    (rad), sampled at ``traj['t']``. Averaged over the stall window, the holding wheel is the
    one whose angle exceeds the median of the three by more than :data:`HELD_ANGLE_DEG` (it
    pushes against a face or an edge while the others stand on level ground); None when no
    wheel stands out (a uniform slope).
    """
    from .params import WHEEL_NAMES

    t = np.asarray(traj["t"], dtype=float)
    sel = (t >= t_stall) & (t <= t_stall + window_s)
    if not np.any(sel):
        return None
    mean = {w: float(np.mean(alpha_rad[w][sel])) for w in WHEELS}
    med = float(np.median(list(mean.values())))
    w = max(WHEELS, key=lambda k: mean[k])
    return WHEEL_NAMES[w] if mean[w] - med > math.radians(HELD_ANGLE_DEG) else None


def motion_summary(traj: dict[str, np.ndarray], alpha_rad: dict[str, np.ndarray] | None = None) -> dict[str, object]:
    """The motion keys of summary.json: ``duration_s``, ``distance_m``, ``mean_speed_m_s``,
    ``final_x_G``, ``stalled``, ``stall_time``, ``stalled_wheel`` (named from ``alpha_rad``, the
    contact angle per wheel key, when given)."""
    dur = float(traj["t"][-1])
    dist = float(traj["x_G"][-1] - traj["x_G"][0])
    st = stall_time(traj)
    held = held_wheel(traj, alpha_rad, st) if st is not None and alpha_rad is not None else None
    return {"duration_s": dur, "distance_m": dist, "mean_speed_m_s": dist / max(dur, 1e-12),
            "final_x_G": float(traj["x_G"][-1]), "stalled": st is not None, "stall_time": st, "stalled_wheel": held}
