"""The spatial rover's speed law in closed loop with its plant, offline (no rclpy here).

Six wheel speed loops (:class:`.wheel.WheelPI`, the planar ``speed`` law's: back-EMF feedforward,
PI with anti-windup, clamped at the voltage limit), each towards its wheel's speed from the
corner-steering inverse kinematics, on the encoder reading (the wheel's spin relative to its link).
Each control period the law's six voltages are held (zero-order hold) while the plant is
integrated over the period with the offline integrator (:func:`..physics.spatial.run3d.run_spatial`);
the steering commands stay constant.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import RockerBogieError
from ..physics.motor import reflected_inertia_kg_m2
from ..physics.spatial.kinematics3d import WHEELS3D
from ..physics.spatial.plant3d import SpatialModel
from ..physics.spatial.run3d import SpatialRun, inputs3d, run_spatial
from .wheel import WheelPI

DEFAULT_KP_V_S_PER_RAD = 2.0
DEFAULT_KI_V_PER_RAD = 20.0


def run_speed_control3d(model: SpatialModel, wheel_targets_rad_s: dict[str, float], steer_rad: dict[str, float],
                        duration_s: float, x0: np.ndarray, rate_hz: float, voltage_limit_v: float,
                        kp: float = DEFAULT_KP_V_S_PER_RAD, ki: float = DEFAULT_KI_V_PER_RAD) -> tuple[SpatialRun,
                                                                                                      np.ndarray]:
    """Run the six speed loops for ``duration_s``; samples at the control rate. Returns the run and the
    voltages held over each period ((samples, 6), the last row repeats the one before)."""
    if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 1000.0):
        raise RockerBogieError(f"control rate {rate_hz} Hz is out of range: use 1 <= rate <= 1000")
    if not (math.isfinite(duration_s) and 0.0 < duration_s <= 600.0):
        raise RockerBogieError(f"duration {duration_s} s is out of range: use 0 < duration <= 600")
    p = model.params.planar
    kff = p.motor.back_emf_v_s_per_rad * p.motor.gear_ratio
    loops = {w: WheelPI(kp, ki, kff, voltage_limit_v) for w in WHEELS3D}
    j_eq = reflected_inertia_kg_m2(p)
    spin = [model.index(f"p_I_w{w}") for w in WHEELS3D]
    dt = 1.0 / rate_hz
    n = max(1, round(duration_s * rate_hz))
    xs, prs, volts = [np.array(x0, dtype=float)], [], []
    ts = [0.0]
    x = np.array(x0, dtype=float)
    error, steps, calls = "", 0, 0
    first: SpatialRun | None = None
    for _ in range(n):
        u_w = np.array([loops[w].update(wheel_targets_rad_s[w], float(x[i]) / j_eq, dt)
                        for w, i in zip(WHEELS3D, spin, strict=True)])
        run = run_spatial(model, inputs3d(u_w, steer_rad), dt, x, sample_hz=rate_hz)
        if first is None:
            first = run
            prs.append(run.probes[0])
        steps += run.steps
        calls += run.rhs_calls
        volts.append(u_w)
        if run.error or len(run.t) < 2:
            error = run.error or "the integrator made no progress"
            break
        x = run.x[-1].copy()
        xs.append(x)
        prs.append(run.probes[-1])
        ts.append(ts[-1] + dt)
    assert first is not None
    volts.append(volts[-1])
    m = len(xs)
    out = SpatialRun(t=np.array(ts), x=np.array(xs), probes=np.array(prs[:m]), states=first.states,
                     probe_names=first.probe_names, error=error, rhs_calls=calls, steps=steps)
    return out, np.array(volts[:m])
