"""The control laws against closed forms: lever rule on flat ground, tan(slope) on a uniform slope."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rocker_bogie_sim.control.laws import LAWS, TractionLaw, make_law
from rocker_bogie_sim.control.measurements import Measurements
from rocker_bogie_sim.control.traction import measured_contacts, optimal_traction
from rocker_bogie_sim.physics import motor
from rocker_bogie_sim.physics.params import WHEELS, load_params
from rocker_bogie_sim.physics.settle import settle
from rocker_bogie_sim.physics.statics import solve_statics
from rocker_bogie_sim.physics.terrain import step

P = load_params()
SPEED_M_S = 0.16


def steady(pitch_rad: float = 0.0, speed_m_s: float = SPEED_M_S) -> Measurements:
    """A rover rolling rigidly at ``speed_m_s`` with its links still (its commanded speed)."""
    w = speed_m_s / P.wheel_radius_m
    g = P.gravity_m_s2
    return Measurements(t_s=0.0, target_m_s=speed_m_s, rocker_rad=pitch_rad, bogie_rad=0.0, rocker_rate_rad_s=0.0,
                        bogie_rate_rad_s=0.0, wheel_rel_rad_s=(w, w, w), current_a=(0.5, 0.5, 0.5),
                        pitch_rad=pitch_rad, pitch_rate_rad_s=0.0,
                        specific_force_m_s2=(g * math.sin(pitch_rad), g * math.cos(pitch_rad)))


def lever_rule(arm_m: float) -> tuple[float, float, float]:
    """Normal loads on flat ground with each normal force ``arm_m`` ahead of its contact point:
    moments about the pivot K of the bogie (A, B) and of the rocker with the body (C, weight at G)."""
    g = P.geometry
    x = {name: float(g.vec("C", name)[0]) for name in ("A", "B", "K", "G")}
    w = P.weight_n
    n_c = w * (x["K"] - x["G"]) / (x["K"] - arm_m)
    ratio = (x["K"] - x["B"] - arm_m) / (x["A"] + arm_m - x["K"])  # N_A / N_B
    n_b = (w - n_c) / (1.0 + ratio)
    return ratio * n_b, n_b, n_c


def test_flat_traction_gives_lever_rule_torques() -> None:
    law = TractionLaw(P)
    law.update(steady(), 0.01)
    arm = P.ground.rolling_resistance * P.wheel_radius_m
    expected = lever_rule(arm)
    assert law.traction is not None and law.traction.closed_form
    for k in range(3):
        assert law.traction.normal_n[k] == pytest.approx(expected[k], rel=1e-9)
        assert law.traction.tangential_n[k] == pytest.approx(0.0, abs=1e-9)
        # Rolling at speed: the wheel's torque is the rolling resistance c r N_i, its current and
        # voltage the drive law's (V = R i + k_e n omega at the steady current).
        assert law.torque_nm[k] == pytest.approx(arm * expected[k], rel=1e-9)
        i = law.current_cmd_a[k]
        m = P.motor
        tau = m.gear_ratio * m.torque_constant_nm_per_a * i * m.gear_efficiency - m.gear_ratio * m.coulomb_friction_nm
        assert tau == pytest.approx(arm * expected[k], rel=1e-6)


def test_flat_coordinated_speeds_are_equal() -> None:
    law = make_law("coordinated", P)
    law.update(steady(), 0.01)
    coord = law.coordination  # type: ignore[attr-defined]
    for w in coord.absolute_rad_s + coord.relative_rad_s:
        assert w == pytest.approx(SPEED_M_S / P.wheel_radius_m, rel=1e-12)
    assert coord.rocker_rate_rad_s == pytest.approx(0.0, abs=1e-12)
    assert coord.bogie_abs_rate_rad_s == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("slope_deg", [10.0, 20.0, 30.0])
def test_uniform_slope_traction_gives_equal_ratio_tan_gamma(slope_deg: float) -> None:
    gamma = math.radians(slope_deg)
    law = TractionLaw(P)
    law.update(steady(gamma), 0.01)
    tr = law.traction
    assert tr is not None
    for t, n in zip(tr.tangential_n, tr.normal_n, strict=True):
        assert n > 0.0
        assert abs(t) / n == pytest.approx(math.tan(gamma), rel=1e-9)
    assert tr.ratio == pytest.approx(math.tan(gamma), rel=1e-9)


def test_closed_form_matches_the_linear_programs_on_a_step_pose() -> None:
    """Over a step the equal-ratio cubic finds the least friction the LPs of statics find."""
    terrain = step(0.1, 0.75)
    for x_rear in (0.05, 0.2, 0.35):
        s = settle(P, terrain, x_rear)
        if not all(s.in_contact.values()):
            continue
        lp = solve_statics(P, s)
        angles = [s.contacts[w].angle_rad for w in WHEELS]
        tr = optimal_traction(P, measured_contacts(P, s.pose.rho, s.pose.beta, angles))
        assert lp.min_friction is not None
        assert tr.ratio == pytest.approx(lp.min_friction, rel=1e-6, abs=1e-9)


def test_current_for_torque_inverts_the_drive_law() -> None:
    m = P.motor
    n, kt = m.gear_ratio, m.torque_constant_nm_per_a
    for tau in (-2.0, -0.1, 0.0, 0.3, 3.0):
        for s in (-1.0, -0.3, 0.0, 0.5, 1.0):
            i = motor.current_for_wheel_torque_a(tau, s, m)
            back = n * kt * i - s * (n * m.coulomb_friction_nm + (1.0 - m.gear_efficiency) * n * kt * abs(i))
            assert back == pytest.approx(tau, abs=1e-12)


def test_open_is_the_thesis_voltage_at_its_speed() -> None:
    assert make_law("open", P).update(steady(), 0.01) == pytest.approx((9.5, 9.5, 9.5), rel=1e-12)


def test_speed_law_is_the_pi_loop_with_feedforward() -> None:
    law = make_law("speed", P)
    kff = P.motor.back_emf_v_s_per_rad * P.motor.gear_ratio
    w = SPEED_M_S / P.wheel_radius_m
    assert law.update(steady(), 0.01) == pytest.approx((kff * w,) * 3, rel=1e-12)  # no error: the feedforward


@pytest.mark.parametrize("name", list(LAWS))
def test_every_law_stays_within_its_voltage_limit(name: str) -> None:
    law = make_law(name, P, voltage_limit_v=5.0)
    for k in range(50):
        v = law.update(dataclasses.replace(steady(), t_s=0.01 * k, target_m_s=2.0), 0.01)
        assert all(abs(u) <= 5.0 and math.isfinite(u) for u in v)


def test_bad_law_and_parameter_are_one_line() -> None:
    with pytest.raises(ValueError, match="unknown control law 'fast': use one of open, speed"):
        make_law("fast", P)
    with pytest.raises(ValueError, match="'kp' = -1"):
        make_law("speed", P, kp=-1.0)
    with pytest.raises(ValueError, match="unexpected keyword"):
        make_law("open", P, gain=1.0)


def test_non_finite_measurements_are_named() -> None:
    bad = dataclasses.replace(steady(), wheel_rel_rad_s=(1.0, math.nan, 1.0))
    assert bad.problem() == "wheel_rel_rad_s[middle] = nan is not finite"
    assert steady().problem() is None
    assert np.isfinite(steady().absolute_wheel_rad_s()).all()
