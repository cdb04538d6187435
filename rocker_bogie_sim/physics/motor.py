"""The drive's laws, written once: a brushed DC motor with a gearhead, per wheel (SI units).

Armature: V = R i + L di/dt + k_e w_motor; torque at the motor shaft k_t i; gearhead n:1 with
efficiency eta, so at the wheel n k_t i less the Coulomb friction n tau_c and the gear loss
(1 - eta) n k_t |i|, both against the motion. The motor is bolted to the link that carries the
wheel: w_motor = n omega_rel, omega_rel the wheel's speed relative to that link.
"""

from __future__ import annotations

from .params import MotorParams, RoverParams


def reflected_inertia_kg_m2(params: RoverParams) -> float:
    """Inertia of a wheel's motion relative to its link: J_wheel + n^2 J_rotor (kg m^2)."""
    m = params.motor
    return params.wheel_inertia_kg_m2 + m.gear_ratio * m.gear_ratio * m.rotor_inertia_kg_m2


def current_a(volts: float, motor_speed_rad_s: float, motor: MotorParams) -> float:
    """Steady armature current (L di/dt = 0) at a voltage and motor shaft speed: (V - k_e w) / R."""
    return (volts - motor.back_emf_v_s_per_rad * motor_speed_rad_s) / motor.resistance_ohm


def voltage_v(current: float, motor_speed_rad_s: float, motor: MotorParams) -> float:
    """Voltage that drives ``current`` at a motor shaft speed (steady): R i + k_e w."""
    return motor.resistance_ohm * current + motor.back_emf_v_s_per_rad * motor_speed_rad_s


def shaft_torque_nm(volts: float, motor_speed_rad_s: float, motor: MotorParams) -> float:
    """Steady torque at the motor shaft: k_t (V - k_e w) / R (N m)."""
    return motor.torque_constant_nm_per_a * current_a(volts, motor_speed_rad_s, motor)


def wheel_torque_nm(current: float, motor: MotorParams) -> float:
    """Motor torque referred to the wheel, before the gearhead's losses: n k_t i (N m)."""
    return motor.gear_ratio * motor.torque_constant_nm_per_a * current


def current_for_wheel_torque_a(torque_nm: float, motion_sign: float, motor: MotorParams) -> float:
    """Current that puts ``torque_nm`` on the wheel after the gearhead's losses (steady, N m -> A).

    The inverse of the drive law at the wheel, tau = n k_t i - s (n tau_c + (1 - eta) n k_t |i|),
    with ``motion_sign`` s = tanh(omega / omega_eps) in [-1, 1] the sign of the wheel's motion
    relative to its link (the losses oppose it).
    """
    n, kt = motor.gear_ratio, motor.torque_constant_nm_per_a
    s = max(-1.0, min(1.0, motion_sign))
    num = torque_nm + s * n * motor.coulomb_friction_nm
    loss = 1.0 - motor.gear_efficiency
    return num / (n * kt * (1.0 - s * loss)) if num >= 0.0 else num / (n * kt * (1.0 + s * loss))


def damping_nm_s_per_rad(motor: MotorParams) -> float:
    """Back-EMF damping of the law at the motor shaft: k_t k_e / R (N m s/rad)."""
    return motor.torque_constant_nm_per_a * motor.back_emf_v_s_per_rad / motor.resistance_ohm


def wheel_speed_closed_form(params: RoverParams, volts: float, load_torque_nm: float) -> float:
    """Steady wheel speed (rad/s, relative to its link) at a constant voltage and wheel load torque.

    Motor: V = R i + k_e n omega; wheel: n k_t i = tau_load + n tau_c + (1 - eta) n k_t |i|
    (for omega > 0 and i > 0), so i = (tau_load + n tau_c) / (eta n k_t).
    """
    m = params.motor
    n = m.gear_ratio
    i = (load_torque_nm + n * m.coulomb_friction_nm) / (m.gear_efficiency * n * m.torque_constant_nm_per_a)
    return (volts - m.resistance_ohm * i) / (m.back_emf_v_s_per_rad * n)
