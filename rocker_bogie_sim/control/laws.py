"""The control laws: measurements in, wheel voltages out, one ``update`` per control period.

Every law is a small class with ``update(measurements, dt_s) -> (V_front, V_middle, V_rear)`` and
``reset()``; :data:`LAWS` finds one by name and :func:`make_law` builds it with its documented
parameters (keyword arguments, SI units). Every output is clamped to +-``voltage_limit_v``. The
commanded speed arrives in ``Measurements.target_m_s``.

* ``open``: the same voltage on every motor, ``volts_per_m_s`` times the target (9.5 V at the
  thesis' 0.16 m/s: the open-loop runs of the thesis).
* ``speed``: a PI loop per wheel on its encoder speed (relative to its link) towards target / r,
  with the back-EMF feedforward k_e n omega* (the controller node's loop before the laws).
* ``coordinated``: the same PI loops, towards the wheel speeds the kinematics allow for the
  estimated contact angles (:func:`.traction.coordinated_speeds`): over an obstacle the wheels
  turn at different speeds and none brakes another.
* ``traction``: torque control. A PI loop on the rover's speed (wheel odometry) asks for a force
  along C -> A; the optimal-traction problem of the measured pose (:func:`.traction.optimal_traction`)
  shares it, and the quasi-static load, among the wheels at equal friction ratio; each wheel's
  torque r (T_i + c N_i) becomes a current through the drive law
  (:func:`physics.motor.current_for_wheel_torque_a`), limited to +-``current_limit_a``, and a
  voltage V = R i + k_e n omega_rel; a term ``slip_gain_v_per_rad_s`` (omega*_i - omega_i) towards
  the coordinated speed holds back a wheel that spins.
* ``climb``: ``traction`` with the momentum strategy. It watches progress (the IMU's
  acceleration integrated, pulled slowly towards the wheel odometry): when the rover makes less
  than ``stall_fraction`` of the target speed for ``stall_window_s`` it backs off (``backoff_s``
  times the attempt's number at ``backoff_m_s``, speed loops: each attempt takes a longer run-up;
  in the thesis' ditch the first back-off leaves the middle wheel 0.19 m from the far wall, the
  second takes it out of the ditch), then takes a run-up at ``runup_m_s`` (speed loops
  with the whole ``voltage_limit_v``) for ``runup_s``, and drives on; at most ``max_attempts``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..physics.motor import current_for_wheel_torque_a, voltage_v
from ..physics.params import RoverParams
from .estimate import ContactAngleEstimator
from .measurements import ImuVelocity, Measurements
from .traction import Coordination, Traction, coordinated_speeds, measured_contacts, optimal_traction
from .wheel import WheelPI

Volts = tuple[float, float, float]
NOMINAL_SPEED_M_S = 0.16
"""The thesis' speed at the nominal 9.5 V on flat ground (``open``'s scale)."""
DEFAULT_VOLTAGE_LIMIT_V = 24.0
"""The motors' winding and bus voltage (the nominal drive is 9.5 V)."""


def _clamp(v: float, limit: float) -> float:
    return max(-limit, min(limit, v))


def _check(name: str, value: float, lo: float = 0.0, open_lo: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < lo or (open_lo and value == lo):
        raise ValueError(f"control parameter '{name}' = {value!r} must be a finite number "
                         f"{'>' if open_lo else '>='} {lo:g}")
    return float(value)


class Law:
    """Base: a voltage limit and the rover's parameters."""

    name = ""
    uses_estimator = False

    def __init__(self, params: RoverParams, voltage_limit_v: float = DEFAULT_VOLTAGE_LIMIT_V) -> None:
        self.params = params
        self.voltage_limit_v = _check("voltage_limit_v", voltage_limit_v)
        self.mode = "drive"
        """What the law is doing (``climb``: drive, backoff, runup)."""

    def reset(self) -> None:
        self.mode = "drive"

    def update(self, m: Measurements, dt_s: float) -> Volts:
        raise NotImplementedError

    def _out(self, volts: Any) -> Volts:
        lim = self.voltage_limit_v
        v = [(_clamp(float(u), lim) if math.isfinite(float(u)) else 0.0) for u in volts]
        return (v[0], v[1], v[2])


class OpenLaw(Law):
    """Equal voltage: ``volts_per_m_s`` (default 9.5 V / 0.16 m/s) times the target speed."""

    name = "open"

    def __init__(self, params: RoverParams, voltage_limit_v: float = DEFAULT_VOLTAGE_LIMIT_V,
                 volts_per_m_s: float | None = None) -> None:
        super().__init__(params, voltage_limit_v)
        default = params.motor.nominal_voltage_v / NOMINAL_SPEED_M_S
        self.volts_per_m_s = _check("volts_per_m_s", default if volts_per_m_s is None else volts_per_m_s)

    def update(self, m: Measurements, dt_s: float) -> Volts:
        v = self.volts_per_m_s * m.target_m_s
        return self._out((v, v, v))


class SpeedLaw(Law):
    """Per-wheel PI on the encoder speed towards target / r: ``kp`` (V per rad/s), ``ki`` (V per rad)."""

    name = "speed"

    def __init__(self, params: RoverParams, voltage_limit_v: float = DEFAULT_VOLTAGE_LIMIT_V, kp: float = 2.0,
                 ki: float = 20.0) -> None:
        super().__init__(params, voltage_limit_v)
        m = params.motor
        self.kff = m.back_emf_v_s_per_rad * m.gear_ratio
        self.loops = [WheelPI(_check("kp", kp), _check("ki", ki), self.kff, self.voltage_limit_v) for _ in range(3)]

    def set_gains(self, kp: float, ki: float, voltage_limit_v: float) -> None:
        """New gains and limit, taking effect at the next update (the integrators stay)."""
        self.voltage_limit_v = voltage_limit_v
        for loop in self.loops:
            loop.kp, loop.ki, loop.limit = kp, ki, voltage_limit_v

    def reset(self) -> None:
        super().reset()
        for loop in self.loops:
            loop.integral = 0.0

    def targets_rad_s(self, m: Measurements) -> Volts:
        w = m.target_m_s / self.params.wheel_radius_m
        return (w, w, w)

    def update(self, m: Measurements, dt_s: float) -> Volts:
        targets = self.targets_rad_s(m)
        for loop in self.loops:
            loop.limit = self.voltage_limit_v
        return self._out([loop.update(t, w, dt_s)
                          for loop, t, w in zip(self.loops, targets, m.wheel_rel_rad_s, strict=True)])


class _Estimating:
    """Contact angles: the estimator's, or the plant's true ones when the readings carry them."""

    def __init__(self, params: RoverParams) -> None:
        self.estimator = ContactAngleEstimator(params)
        self.angles_rad = np.zeros(3)

    def angles(self, m: Measurements) -> np.ndarray:
        est = self.estimator.update(m)
        self.angles_rad = np.array(m.oracle_contact_angle_rad) if m.oracle_contact_angle_rad is not None else est
        return self.angles_rad


class CoordinatedLaw(SpeedLaw):
    """``speed``'s PI loops towards the kinematically coordinated wheel speeds (same ``kp``, ``ki``)."""

    name = "coordinated"
    uses_estimator = True

    def __init__(self, params: RoverParams, voltage_limit_v: float = DEFAULT_VOLTAGE_LIMIT_V, kp: float = 2.0,
                 ki: float = 20.0) -> None:
        super().__init__(params, voltage_limit_v, kp, ki)
        self.est = _Estimating(params)
        self.coordination: Coordination | None = None

    def reset(self) -> None:
        super().reset()
        self.est.estimator.reset()

    def targets_rad_s(self, m: Measurements) -> Volts:
        settled = measured_contacts(self.params, m.pitch_rad, m.bogie_rad, self.est.angles(m))
        self.coordination = coordinated_speeds(self.params, settled, m.target_m_s)
        return self.coordination.relative_rad_s


class TractionLaw(Law):
    """Optimal-traction torques with a speed loop on the force and a slip term per wheel.

    Parameters: ``kp_n_per_m_s`` and ``ki_n_per_m`` (the speed loop's force, N per m/s and N per m),
    ``current_limit_a`` (A), ``slip_gain_v_per_rad_s`` (V per rad/s towards the coordinated speed).
    """

    name = "traction"
    uses_estimator = True

    def __init__(self, params: RoverParams, voltage_limit_v: float = DEFAULT_VOLTAGE_LIMIT_V,
                 kp_n_per_m_s: float = 150.0, ki_n_per_m: float = 300.0, current_limit_a: float = 4.0,
                 slip_gain_v_per_rad_s: float = 1.0) -> None:
        super().__init__(params, voltage_limit_v)
        self.kp = _check("kp_n_per_m_s", kp_n_per_m_s)
        self.ki = _check("ki_n_per_m", ki_n_per_m)
        self.current_limit_a = _check("current_limit_a", current_limit_a, open_lo=True)
        self.slip_gain = _check("slip_gain_v_per_rad_s", slip_gain_v_per_rad_s)
        self.est = _Estimating(params)
        self.integral_m = 0.0
        self.force_n = 0.0
        self.traction: Traction | None = None
        self.coordination: Coordination | None = None
        self.torque_nm: Volts = (0.0, 0.0, 0.0)
        self.current_cmd_a: Volts = (0.0, 0.0, 0.0)

    def reset(self) -> None:
        super().reset()
        self.integral_m = 0.0
        self.est.estimator.reset()

    def speed_m_s(self, m: Measurements) -> float:
        """The rover's speed the loop regulates: wheel odometry, r times the mean absolute wheel speed."""
        return self.params.wheel_radius_m * float(np.mean(m.absolute_wheel_rad_s()))

    def update(self, m: Measurements, dt_s: float) -> Volts:
        return self.traction_volts(m, dt_s, m.target_m_s)

    def traction_volts(self, m: Measurements, dt_s: float, target_m_s: float) -> Volts:
        p, mot = self.params, self.params.motor
        r = p.wheel_radius_m
        settled = measured_contacts(p, m.pitch_rad, m.bogie_rad, self.est.angles(m))
        self.coordination = coordinated_speeds(p, settled, target_m_s)
        error = target_m_s - self.speed_m_s(m)
        force = self.kp * error + self.ki * (self.integral_m + error * dt_s)
        limit_n = 3.0 * self.current_limit_a * mot.gear_ratio * mot.torque_constant_nm_per_a / r
        if abs(force) < limit_n or force * error < 0.0:
            self.integral_m += error * dt_s  # anti-windup: no integration further into the force limit
        force = _clamp(force, limit_n)
        self.force_n = force
        ca = settled.points["A"] - settled.points["C"]
        u = ca / float(np.hypot(*ca))
        omega_abs = m.absolute_wheel_rad_s()
        eps = p.ground.wheel_speed_rad_s
        c_roll = [p.ground.rolling_resistance * math.tanh(w / eps) for w in omega_abs]
        tr = optimal_traction(p, settled, -force * float(u[0]), -force * float(u[1]),
                              rolling_arm_m=[c * r for c in c_roll])
        self.traction = tr
        torques, currents, volts = [], [], []
        for k in range(3):
            tau = r * (tr.tangential_n[k] + c_roll[k] * tr.normal_n[k])
            i = _clamp(current_for_wheel_torque_a(tau, math.tanh(m.wheel_rel_rad_s[k] / eps), mot),
                       self.current_limit_a)
            w_rel = m.wheel_rel_rad_s[k]
            v = voltage_v(i, mot.gear_ratio * w_rel, mot) \
                + self.slip_gain * (self.coordination.relative_rad_s[k] - w_rel)
            torques.append(tau)
            currents.append(i)
            volts.append(v)
        self.torque_nm = (torques[0], torques[1], torques[2])
        self.current_cmd_a = (currents[0], currents[1], currents[2])
        return self._out(volts)


class ClimbLaw(TractionLaw):
    """``traction`` plus stall detection, back-off and a run-up (parameters in the module text)."""

    name = "climb"

    def __init__(self, params: RoverParams, voltage_limit_v: float = DEFAULT_VOLTAGE_LIMIT_V,
                 stall_fraction: float = 0.25, stall_window_s: float = 1.0, backoff_m_s: float = 0.15,
                 backoff_s: float = 1.5, runup_m_s: float = 0.4, runup_s: float = 4.0, max_attempts: int = 4,
                 progress_gain_per_s: float = 0.02, **traction: float) -> None:
        super().__init__(params, voltage_limit_v, **traction)
        self.stall_fraction = _check("stall_fraction", stall_fraction)
        self.stall_window_s = _check("stall_window_s", stall_window_s, open_lo=True)
        self.backoff_m_s = _check("backoff_m_s", backoff_m_s)
        self.backoff_s = _check("backoff_s", backoff_s)
        self.runup_m_s = _check("runup_m_s", runup_m_s)
        self.runup_s = _check("runup_s", runup_s)
        self.max_attempts = int(_check("max_attempts", max_attempts))
        self.progress_gain = _check("progress_gain_per_s", progress_gain_per_s)
        m = params.motor
        self.runup = [WheelPI(2.0, 20.0, m.back_emf_v_s_per_rad * m.gear_ratio, self.voltage_limit_v)
                      for _ in range(3)]
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.v_world = np.zeros(2)
        self.slow_s = 0.0
        self.mode_s = 0.0
        self.attempts = 0
        self.progress_m_s = 0.0
        self.imu = ImuVelocity()
        for loop in self.runup:
            loop.integral = 0.0

    def _progress(self, m: Measurements, dt_s: float) -> float:
        """Horizontal speed (m/s): the IMU's world acceleration integrated, pulled towards the odometry."""
        c, s = math.cos(m.pitch_rad), math.sin(m.pitch_rad)
        odo = self.speed_m_s(m) * np.array([c, s])
        if m.imu_velocity_m_s is None:  # offline: one reading per period
            fx, fy = m.specific_force_m_s2
            a = np.array([c * fx - s * fy, s * fx + c * fy - self.params.gravity_m_s2])
            self.v_world = self.v_world + dt_s * (a + self.progress_gain * (odo - self.v_world))
        else:  # each reading over its own interval (the controller node)
            dv = self.imu.change(m, dt_s, self.params.gravity_m_s2)
            self.v_world = self.v_world + dv + dt_s * self.progress_gain * (odo - self.v_world)
        return float(self.v_world[0])

    def _speed_loops(self, m: Measurements, dt_s: float, target_m_s: float) -> Volts:
        w = target_m_s / self.params.wheel_radius_m
        out = []
        for loop, meas in zip(self.runup, m.wheel_rel_rad_s, strict=True):
            loop.limit = self.voltage_limit_v
            out.append(loop.update(w, meas, dt_s))
        return self._out(out)

    def _enter(self, mode: str) -> None:
        self.mode, self.mode_s = mode, 0.0
        for loop in self.runup:
            loop.integral = 0.0

    def update(self, m: Measurements, dt_s: float) -> Volts:
        self.progress_m_s = progress = self._progress(m, dt_s)
        self.mode_s += dt_s
        target = m.target_m_s
        if self.mode == "drive":
            if target > 0.0 and progress < self.stall_fraction * target and self.attempts < self.max_attempts:
                self.slow_s += dt_s
            else:
                self.slow_s = 0.0
            if self.slow_s >= self.stall_window_s:
                self.attempts += 1
                self.slow_s = 0.0
                self._enter("backoff")
            else:
                return self.traction_volts(m, dt_s, target)
        if self.mode == "backoff":
            if self.mode_s < self.backoff_s * self.attempts and target > 0.0:
                return self._speed_loops(m, dt_s, -self.backoff_m_s)
            self._enter("runup")
        if self.mode == "runup":
            if self.mode_s < self.runup_s and target > 0.0:
                return self._speed_loops(m, dt_s, self.runup_m_s)
            self._enter("drive")
            self.integral_m = 0.0
        return self.traction_volts(m, dt_s, target)


LAWS: dict[str, Callable[..., Law]] = {
    "open": OpenLaw, "speed": SpeedLaw, "coordinated": CoordinatedLaw, "traction": TractionLaw, "climb": ClimbLaw,
}
"""The laws by name."""


def make_law(name: str, params: RoverParams, **options: Any) -> Law:
    """The law ``name`` with its options; an unknown name or option is one ValueError line."""
    if name not in LAWS:
        raise ValueError(f"unknown control law '{name}': use one of {', '.join(LAWS)}")
    try:
        return LAWS[name](params, **options)
    except TypeError as exc:
        raise ValueError(f"control law '{name}': {exc}") from None
