"""The drive's laws (physics/motor.py) against each other and the datasheet relations."""

from __future__ import annotations

import pytest

from rocker_bogie_sim.physics import motor
from rocker_bogie_sim.physics.params import load_params

PARAMS = load_params()
M = PARAMS.motor


def test_current_and_voltage_are_inverse():
    for v, w in ((9.5, 100.0), (-3.0, -50.0), (0.0, 20.0)):
        assert motor.voltage_v(motor.current_a(v, w, M), w, M) == pytest.approx(v, abs=1e-12)


def test_stall_and_no_load():
    assert motor.current_a(12.0, 0.0, M) == pytest.approx(12.0 / M.resistance_ohm)
    assert motor.shaft_torque_nm(12.0, 12.0 / M.back_emf_v_s_per_rad, M) == pytest.approx(0.0, abs=1e-12)
    assert motor.damping_nm_s_per_rad(M) == pytest.approx(
        -(motor.shaft_torque_nm(9.5, 10.0, M) - motor.shaft_torque_nm(9.5, 0.0, M)) / 10.0)


def test_closed_form_speed_balances_the_wheel_torque():
    """At the closed-form speed, n k_t i equals the load, the Coulomb friction and the gear loss."""
    load = 0.3
    omega = motor.wheel_speed_closed_form(PARAMS, 9.5, load)
    i = motor.current_a(9.5, M.gear_ratio * omega, M)
    n = M.gear_ratio
    drive = motor.wheel_torque_nm(i, M)
    assert drive == pytest.approx(load + n * M.coulomb_friction_nm + (1 - M.gear_efficiency) * drive, rel=1e-12)


def test_reflected_inertia():
    assert motor.reflected_inertia_kg_m2(PARAMS) == pytest.approx(
        PARAMS.wheel_inertia_kg_m2 + M.gear_ratio ** 2 * M.rotor_inertia_kg_m2)
