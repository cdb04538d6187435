"""Estimates from hardware readings against closed forms: lever rule, motor torque law, v = omega r."""

from __future__ import annotations

import math

import pytest

from rocker_bogie_sim.hal import Feedback, WheelFeedback, create_backend
from rocker_bogie_sim.hal.estimate import (
    drive_force_n,
    estimate_contacts,
    forward_speed_m_s,
    integrate_odometry,
    joint_states,
    rolling_coefficient,
)
from rocker_bogie_sim.physics.motor import wheel_torque_nm
from rocker_bogie_sim.physics.params import RoverParams

STANDING = [0.0, 0.0, 0.0]  # wheel speeds: tanh(0) = 0, no friction or rolling resistance acts


def lever_rule(p: RoverParams) -> tuple[float, float, float]:
    """Flat ground, no traction: moments about K of the rocker (C, G) and of the bogie (A, B)."""
    g = p.geometry
    w = p.weight_n
    n_c = w * (g.K[0] - g.G[0]) / (g.K[0] - g.C[0])
    n_a = (w - n_c) * (g.K[0] - g.B[0]) / (g.A[0] - g.B[0])
    return n_a, w - n_c - n_a, n_c


@pytest.mark.parametrize("angles", [(None, None), (0.0, 0.0)], ids=["no sensor (settled flat)", "sensors at 0"])
def test_flat_ground_without_traction_gives_the_lever_rule(params, angles):
    g = params.geometry
    assert g.K[0] - g.B[0] == pytest.approx(g.A[0] - g.K[0])  # K midway: N_A = N_B
    n_a, n_b, n_c = lever_rule(params)
    assert n_a == pytest.approx(n_b)
    est = estimate_contacts(params, [0.0, 0.0, 0.0], STANDING, *angles)
    assert est.normal_n == pytest.approx((n_a, n_b, n_c), abs=1e-6)
    assert est.tangential_n == (0.0, 0.0, 0.0)
    assert est.inertial_force_n == pytest.approx(0.0, abs=1e-6)
    assert est.in_contact == (True, True, True)
    assert est.contact_angle_rad == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_flat_ground_with_traction_follows_the_moments_about_the_pivot(params):
    """Traction T_i at the contact points (r below the axles) and the D'Alembert force f = -sum T at G."""
    g, r, w = params.geometry, params.wheel_radius_m, params.weight_n
    m = params.motor
    currents = [0.4, 0.25, 0.1]
    t = [m.gear_ratio * m.torque_constant_nm_per_a * i / r for i in currents]  # standing: no losses
    h = g.K[1] - g.C[1] + r  # height of K above the contact points
    f = -sum(t)
    n_c = (w * (g.G[0] - g.K[0]) + (g.G[1] - g.K[1]) * f - h * t[2]) / (g.C[0] - g.K[0])
    n_a = ((g.K[0] - g.B[0]) * (w - n_c) - h * (t[0] + t[1])) / (g.A[0] - g.B[0])
    n_b = w - n_c - n_a
    est = estimate_contacts(params, currents, STANDING, 0.0, 0.0)
    assert est.tangential_n == pytest.approx(t, rel=1e-12)
    assert est.inertial_force_n == pytest.approx(f, rel=1e-9)
    assert est.normal_n == pytest.approx((n_a, n_b, n_c), rel=1e-9)
    assert sum(est.normal_n) == pytest.approx(w, rel=1e-12)


@pytest.mark.parametrize("slope_deg", [10.0, 20.0, 30.0])
def test_uniform_slope_carries_the_weight_component_normal_to_it(params, slope_deg):
    th = math.radians(slope_deg)
    w = params.weight_n
    free = estimate_contacts(params, [0.0, 0.0, 0.0], STANDING, rocker_rad=th, bogie_rad=0.0)
    assert free.contact_angle_rad == pytest.approx((th, th, th), abs=1e-12)
    assert sum(free.normal_n) == pytest.approx(w * math.cos(th), rel=1e-12)
    assert free.inertial_force_n == pytest.approx(w * math.sin(th), rel=1e-12)  # -m a, a = -g sin th


def _holding(params: RoverParams, th: float) -> tuple[float, float]:
    """Equal motor current on every wheel whose traction holds the rover on the slope; that traction."""
    m, r = params.motor, params.wheel_radius_m
    t = params.weight_n * math.sin(th) / 3
    return t * r / (m.gear_ratio * m.torque_constant_nm_per_a), t


@pytest.mark.parametrize("slope_deg", [10.0, 20.0])
def test_holding_on_a_slope_leaves_no_acceleration_and_the_bogie_balances(params, slope_deg):
    """Equal traction T on A and B, a the half bogie length, h + r the height of K above the
    contacts (slope frame): the bogie moment about K gives N_B - N_A = 2 (h + r) T / a."""
    th = math.radians(slope_deg)
    w = params.weight_n
    g, r = params.geometry, params.wheel_radius_m
    i_hold, t = _holding(params, th)
    held = estimate_contacts(params, [i_hold] * 3, STANDING, rocker_rad=th, bogie_rad=0.0)
    assert sum(held.tangential_n) == pytest.approx(w * math.sin(th), rel=1e-12)
    assert held.inertial_force_n == pytest.approx(0.0, abs=1e-9)
    assert sum(held.normal_n) == pytest.approx(w * math.cos(th), rel=1e-12)
    a, h = g.A[0] - g.K[0], g.K[1] - g.A[1]
    assert held.normal_n[1] - held.normal_n[0] == pytest.approx(2 * (h + r) * t / a, rel=1e-9)


def test_holding_on_30_degrees_lifts_the_front_wheel(params):
    """At 30 degrees the bogie moment would need N_A = N_B - 2 (h + r) T / a < 0: the wheel is off."""
    th = math.radians(30.0)
    g, r = params.geometry, params.wheel_radius_m
    i_hold, t = _holding(params, th)
    est = estimate_contacts(params, [i_hold] * 3, STANDING, rocker_rad=th, bogie_rad=0.0)
    a, h = g.A[0] - g.K[0], g.K[1] - g.A[1]
    assert est.normal_n[1] - 2 * (h + r) * t / a < 0.0
    assert est.normal_n[0] == 0.0
    assert est.in_contact == (False, True, True)


def test_the_motor_torque_law(params):
    m, r = params.motor, params.wheel_radius_m
    n, kt, eta, tc = m.gear_ratio, m.torque_constant_nm_per_a, m.gear_efficiency, m.coulomb_friction_nm
    assert wheel_torque_nm(0.5, m) == pytest.approx(n * kt * 0.5)
    # Driving forward, fast (tanh = 1): T r = eta n k_t i - n tau_c.
    assert drive_force_n(0.5, 100.0, params) == pytest.approx((eta * n * kt * 0.5 - n * tc) / r, rel=1e-12)
    # Driving backward: the mirror image.
    assert drive_force_n(-0.5, -100.0, params) == pytest.approx(-(eta * n * kt * 0.5 - n * tc) / r, rel=1e-12)
    # Standing: no friction direction, the whole motor torque reaches the rim.
    assert drive_force_n(0.5, 0.0, params) == pytest.approx(n * kt * 0.5 / r, rel=1e-12)
    assert rolling_coefficient(100.0, params) == pytest.approx(params.ground.rolling_resistance)


def test_rolling_resistance_is_subtracted_in_proportion_to_the_normal_force(params):
    speeds = [100.0, 100.0, 100.0]
    est = estimate_contacts(params, [0.3, 0.3, 0.3], speeds, 0.0, 0.0)
    c = params.ground.rolling_resistance
    for k in range(3):
        assert est.tangential_n[k] == pytest.approx(drive_force_n(0.3, 100.0, params) - c * est.normal_n[k],
                                                    rel=1e-12)
    assert est.inertial_force_n == pytest.approx(-sum(est.tangential_n), rel=1e-9)


def test_estimates_from_the_sim_backends_readings_match_its_contact_forces(params):
    """Steady drive on flat ground: currents and speeds alone give the plant's own contact forces."""
    v = params.motor.nominal_voltage_v
    with create_backend("sim", params, {}) as b:
        b.configure()
        b.activate()
        b.write([v, v, v])
        b.update(4.0, 10 ** 6)
        fb = b.read()
    assert fb.snapshot is not None
    est = estimate_contacts(params, [w.current_a for w in fb.wheels], [w.velocity_rad_s for w in fb.wheels])
    assert est.normal_n == pytest.approx(fb.snapshot.normal_force, abs=0.05)
    assert est.tangential_n == pytest.approx(fb.snapshot.tangential_force, abs=0.01)


@pytest.mark.parametrize(("currents", "speeds", "match"), [
    ([0.1, 0.1], STANDING, r"^currents_a has 2 entries, expected 3 \(front, middle, rear\)$"),
    ([0.1, math.nan, 0.1], STANDING, r"^currents_a\[1\] \(middle\) = nan is not finite$"),
    ([0.1, 0.1, 0.1], [0.0, 0.0, math.inf], r"^wheel_speeds_rad_s\[2\] \(rear\) = inf is not finite$"),
])
def test_bad_readings_are_one_line_errors(params, currents, speeds, match):
    with pytest.raises(ValueError, match=match):
        estimate_contacts(params, currents, speeds)
    with pytest.raises(ValueError, match=r"^rocker_rad = nan is not finite$"):
        estimate_contacts(params, [0.0] * 3, STANDING, rocker_rad=math.nan)


# ----------------------------------------------------------------- odometry
def test_forward_speed_is_omega_times_r():
    assert forward_speed_m_s([1.5, 1.5, 1.5], 0.1) == pytest.approx(0.15)
    assert forward_speed_m_s([1.0, 2.0, 3.0], 0.1) == pytest.approx(0.2)
    with pytest.raises(ValueError, match="wheel_speeds_rad_s is empty"):
        forward_speed_m_s([], 0.1)


@pytest.mark.parametrize("pitch", [None, 0.3])
def test_odometry_integrates_a_constant_speed_along_the_pitch(pitch):
    omega, r, dt = 1.59, 0.1, 0.01
    odo = None
    for k in range(101):
        odo = integrate_odometry(odo, 5.0 + k * dt, [omega] * 3, r, pitch, 0.0 if pitch is not None else None)
    assert odo is not None
    d = omega * r * 1.0
    p = 0.0 if pitch is None else pitch
    assert odo.distance_m == pytest.approx(d, rel=1e-12)
    assert odo.x_m == pytest.approx(d * math.cos(p), rel=1e-12)
    assert odo.z_m == pytest.approx(d * math.sin(p), abs=1e-12)
    assert odo.speed_m_s == pytest.approx(omega * r)
    with pytest.raises(ValueError, match=r"odometry time went backwards: t_s = 1\.0 after 6\.0"):
        integrate_odometry(odo, 1.0, [omega] * 3, r)


def test_odometry_of_a_uniform_acceleration_is_exact():
    """Trapezoidal integration of a linear speed ramp gives s = a t^2 / 2 exactly."""
    r, a = 0.1, 0.2  # m, m/s^2
    odo = None
    for k in range(51):
        t = k * 0.02
        odo = integrate_odometry(odo, t, [a * t / r] * 3, r)
    assert odo is not None
    assert odo.distance_m == pytest.approx(a * 1.0 ** 2 / 2, rel=1e-12)


# ----------------------------------------------------------------- joint states
def _feedback(rocker: float | None, bogie: float | None) -> Feedback:
    wheels = tuple(WheelFeedback(position_rad=float(k), velocity_rad_s=1.0 + k, current_a=0.1 * (k + 1),
                                 bus_voltage_v=24.0, temperature_c=math.nan) for k in range(3))
    return Feedback(t_s=0.0, wheels=wheels, rocker_rad=rocker, bogie_rad=bogie)


def test_joint_states_hold_the_wheels_and_the_sensed_suspension_joints(params):
    names, pos, vel, eff = joint_states(_feedback(None, None), params.motor)
    assert names == ["wheel_front", "wheel_middle", "wheel_rear"]
    assert pos == [0.0, 1.0, 2.0] and vel == [1.0, 2.0, 3.0]
    m = params.motor
    assert eff == pytest.approx([m.gear_ratio * m.torque_constant_nm_per_a * 0.1 * (k + 1) for k in range(3)])
    names, pos, vel, eff = joint_states(_feedback(0.1, -0.2), params.motor)
    assert names == ["rocker", "bogie", "wheel_front", "wheel_middle", "wheel_rear"]
    assert pos[:2] == [0.1, -0.2]
    assert math.isnan(vel[0]) and math.isnan(eff[1])  # no rate sensor, no effort sensor


def test_absolute_wheel_speeds_take_off_the_link_rates():
    """Encoders measure a wheel against its link: a rover rolling at v on a bogie that pitches up
    at psi' reads omega_rel = v / r + psi' on the front and middle wheels (clockwise wheels,
    counter-clockwise links), rho' on the rear."""
    from rocker_bogie_sim.hal.estimate import absolute_wheel_speeds

    r, v, rho_dot, beta_dot = 0.1, 0.16, 0.05, -0.2
    rel = [v / r + rho_dot + beta_dot, v / r + rho_dot + beta_dot, v / r + rho_dot]
    assert absolute_wheel_speeds(rel, rho_dot, beta_dot) == pytest.approx([v / r] * 3)
    assert absolute_wheel_speeds(rel, None, None) == pytest.approx(rel)


def test_plant_wheel_joint_speeds_are_relative_to_their_links():
    """On the 30-degree slope's foot the bogie pitches: the plant's joint speeds of the front and
    middle wheels differ from their absolute rim speeds by the bogie's rate, the rear by the rocker's."""
    from rocker_bogie_sim.hal.estimate import absolute_wheel_speeds
    from rocker_bogie_sim.physics.params import load_params
    from rocker_bogie_sim.physics.plant import SimPlant
    from rocker_bogie_sim.physics.terrain import slope

    params = load_params()
    plant = SimPlant(params, slope(30.0, 0.8), 1000.0)
    plant.set_voltages([9.5] * 3)
    plant.advance_to(1.5, 10_000)  # the front wheel meets the slope at about 1.1 s
    s = plant.snapshot()
    x = plant.stepper.x
    idx = plant.model.states.index
    # Absolute wheel speed of the rim: the relative momentum's speed minus the link's rate.
    rho_dot, beta_dot = s.joint_velocity[0], s.joint_velocity[1]
    assert abs(beta_dot) > 1e-3  # the bogie is turning
    absolute = absolute_wheel_speeds(s.joint_velocity[2:], rho_dot, beta_dot)
    psi_dot = x[idx("p_I_bogie")] / params.links.bogie_inertia_kg_m2
    assert absolute[0] == pytest.approx(s.joint_velocity[2] - psi_dot, abs=1e-9)
    assert absolute[2] == pytest.approx(s.joint_velocity[4] - rho_dot, abs=1e-9)
