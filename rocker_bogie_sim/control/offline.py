"""The laws in closed loop with the simulated plant, offline (no rclpy here).

:func:`run_closed_loop` runs a law at its control rate against the same fixed-step plant the
``plant`` node runs (:class:`physics.plant.SimPlant`, at :data:`DEFAULT_PHYSICS_RATE_HZ`): each control period the
plant's readings become :class:`~.measurements.Measurements` (the IMU's acceleration is the CoM's
velocity change over the period, so integrating it gives the velocity back exactly), the law
gives three voltages, and they are held over the period (zero-order hold). A contact-angle
estimator runs beside the law whatever it is, so that its error against the plant's true angles
is reported for every run. :func:`control_summary` gives the summary.json keys of a run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..physics.events import Event
from ..physics.guards import Guard
from ..physics.params import WHEEL_NAMES, WHEELS, RoverParams
from ..physics.plant import SimPlant
from ..physics.simulate import detect_events, result_tables, state_problem
from ..physics.terrain import Terrain
from .estimate import ContactAngleEstimator
from .laws import Law
from .measurements import from_snapshot

DEFAULT_RATE_HZ = 100.0
DEFAULT_PHYSICS_RATE_HZ = 4000.0
"""The plant's fixed step offline: 4 kHz (the node's default is 1 kHz; there, a run-up at 0.4 m/s into a
0.14 m step made the semi-implicit stepper blow up at mu = 0.6)."""


@dataclass
class ClosedLoopResult:
    traj: dict[str, np.ndarray]
    extra: dict[str, np.ndarray]
    volts: np.ndarray
    """(3, n) the voltage held over each period, front, middle, rear."""
    estimate_rad: np.ndarray
    """(3, n) the estimator's contact angles."""
    truth_rad: np.ndarray
    """(3, n) the plant's contact angles."""
    modes: list[str]
    law: str
    oracle: bool
    error: str = ""
    events: list[Event] = field(default_factory=list)


def run_closed_loop(params: RoverParams, terrain: Terrain, law: Law, duration_s: float, target_m_s: float,
                    x_rear_m: float = 0.0, rate_hz: float = DEFAULT_RATE_HZ,
                    physics_rate_hz: float = DEFAULT_PHYSICS_RATE_HZ, oracle: bool = False,
                    progress: Callable[[float], None] | None = None,
                    stop: Callable[[dict[str, float]], bool] | None = None) -> ClosedLoopResult:
    """Run ``law`` for ``duration_s`` at ``target_m_s``; samples at the control rate.

    ``stop(sample)``: called each period with the rear wheel's x (``x_C``) and the time (``t``);
    True ends the run early (a climb map's cell that has crossed).
    """
    if not (math.isfinite(duration_s) and 0.0 < duration_s <= 600.0):
        raise ValueError(f"duration {duration_s} s is out of range: use 0 < duration <= 600")
    if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= physics_rate_hz):
        raise ValueError(f"control rate {rate_hz} Hz is out of range: use 1 <= rate <= {physics_rate_hz:g}")
    plant = SimPlant(params, terrain, physics_rate_hz, x_rear_m)
    model = plant.model
    law.reset()
    estimator = ContactAngleEstimator(params)
    period = 1.0 / rate_hz
    n = round(duration_s * rate_hz)
    guard = Guard.of(model)
    n_states, n_pr = len(model.states), len(model.compiled.probes)
    xs = np.empty((n + 1, n_states))
    prs = np.empty((n + 1, n_pr))
    ts = np.empty(n + 1)
    volts = np.zeros((3, n + 1))
    est = np.zeros((3, n + 1))
    truth = np.zeros((3, n + 1))
    modes: list[str] = []
    v_prev: tuple[float, float] | None = None
    error, stop_events, checked = "", [], 0
    check_every = max(1, round(2.0 * rate_hz))
    i_xc = model.compiled.probes.index("x_C")
    k = 0
    while True:
        s = plant.snapshot()
        v = (s.v_Gx, s.v_Gy)
        accel = (0.0, 0.0) if v_prev is None else ((v[0] - v_prev[0]) / period, (v[1] - v_prev[1]) / period)
        v_prev = v
        m = from_snapshot(s, target_m_s, accel, params.gravity_m_s2, oracle=oracle)
        ts[k] = s.t
        xs[k] = plant.stepper.x
        prs[k] = plant.stepper.probes(plant.u)
        est[:, k] = estimator.update(m)
        truth[:, k] = s.contact_angle
        last = k == n or (stop is not None and stop({"t": float(s.t), "x_C": float(prs[k, i_xc])}))
        if k - checked >= check_every or last:
            found = guard.check(ts[checked + 1:k + 1], xs[checked + 1:k + 1], prs[checked + 1:k + 1])
            if found is not None:
                k, error, stop_events = checked + 1 + found.index, found.message, found.events
                break
            checked = k
        if last:
            break
        u = law.update(m, period)
        volts[:, k] = u
        modes.append(law.mode)
        plant.set_voltages(list(u))
        plant.advance_to((k + 1) * period, max_steps=10 ** 7)
        error = state_problem(model, plant.t, plant.stepper.x, plant.u)
        if error:
            break
        k += 1
        if progress is not None and k % 25 == 0:
            progress(k * period)
    end = k + 1
    volts[:, k] = volts[:, k - 1] if k else 0.0
    modes = (modes + [law.mode] * end)[:end]
    traj, extra = result_tables(model, ts[:end], xs[:end].T, prs[:end])
    return ClosedLoopResult(traj=traj, extra=extra, volts=volts[:, :end], estimate_rad=est[:, :end],
                            truth_rad=truth[:, :end], modes=modes, law=law.name, oracle=oracle, error=error,
                            events=detect_events(traj, extra) + stop_events)


def obstacle_goal_x(terrain: Terrain, wheel_radius_m: float) -> float | None:
    """The x the rear wheel's centre must pass to have crossed: a wheel radius past the terrain's last
    inner vertex (a step's face, a ditch's far wall, a slope's foot); None on flat ground."""
    inner = terrain.vertices[1:-1, 0]
    return float(inner.max()) + wheel_radius_m if len(inner) else None


def estimator_error_deg(res: ClosedLoopResult, min_normal_n: float = 1.0) -> dict[str, dict[str, float]]:
    """RMS and largest error (deg) of the estimated contact angles per wheel, while the wheel carries."""
    out: dict[str, dict[str, float]] = {}
    for j, w in enumerate(WHEELS):
        touching = res.traj[f"N_{w}"] > min_normal_n
        err = np.degrees(np.abs(np.angle(np.exp(1j * (res.estimate_rad[j] - res.truth_rad[j])))))[touching]
        out[WHEEL_NAMES[w]] = {"rms_deg": float(np.sqrt(np.mean(err ** 2))) if len(err) else math.nan,
                               "max_deg": float(err.max()) if len(err) else math.nan}
    return out


def control_summary(res: ClosedLoopResult, params: RoverParams, goal_x_m: float | None = None) -> dict[str, object]:
    """The summary.json keys of a closed-loop run.

    ``energy_j``: the electrical energy into the three motors, the integral of sum V_i i_i (what
    braking returns counts against it); ``energy_per_m_j``: over the CoM's horizontal distance;
    ``mean_slip_m_s``: the mean |slip speed| (rim speed less the ground's) per wheel while it
    carries; ``peak_current_a``: the largest |i| per wheel; ``crossed``: the rear wheel's centre
    ended past ``goal_x_m`` (None without a goal); ``wheel_events``: per wheel, the times it meets,
    climbs (front wheel of the climb: contact angle off its start), tops and stalls.
    """
    tr = res.traj
    t = tr["t"]
    cur = np.vstack([tr[f"i_{w}"] for w in WHEELS])
    power = np.sum(res.volts * cur, axis=0)
    energy = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))) if len(t) > 1 else 0.0
    dist = float(tr["x_G"][-1] - tr["x_G"][0])
    slip, peak = {}, {}
    for j, w in enumerate(WHEELS):
        carry = tr[f"N_{w}"] > 1.0
        sl = np.abs(res.extra[f"slip_{w}"])[carry]
        slip[WHEEL_NAMES[w]] = float(np.mean(sl)) if len(sl) else 0.0
        peak[WHEEL_NAMES[w]] = float(np.max(np.abs(cur[j])))
    per_wheel: dict[str, list[dict[str, object]]] = {WHEEL_NAMES[w]: [] for w in WHEELS}
    for ev in res.events:
        what = {"meets the obstacle": "meets", "tops the edge": "tops"}.get(str(ev["what"]), str(ev["what"]))
        if ev["wheel"] in per_wheel:
            per_wheel[str(ev["wheel"])].append({"time": ev["time"], "what": what})
    return {
        "control": res.law, "oracle": res.oracle,
        "crossed": (bool(tr["x_C"][-1] > goal_x_m) if goal_x_m is not None else None),
        "energy_j": energy, "energy_per_m_j": energy / dist if dist > 1e-3 else None,
        "mean_slip_m_s": slip, "peak_current_a": peak, "wheel_events": per_wheel,
        "estimator_error_deg": estimator_error_deg(res),
        "modes": sorted(set(res.modes)),
    }
