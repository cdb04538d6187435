# Planar rocker-bogie rover (the MER-like rover of the thesis, Table 6.1). SI units.
#
# Geometry is given as design points in the NOMINAL POSE: flat ground, rocker angle
# rho = 0, bogie angle beta = 0, rear wheel axle C at the origin, X forward (C -> A),
# Y up. The thesis' Fig. 6.1, which would fix the whole geometry, is missing; the
# choices below and their reasons (see also docs/model.md, "Model choices"):
#   * s1 = C->B = 0.389 m and s2 = B->A = 0.259 m (Table 6.1), all axles level.
#   * D (rocker-body joint) at x = 0.344 m, y_b = 0.229 m and the body CoM G at
#     x = 0.344 m, y_c = 0.220 m, both measured from the rear axle (Table 6.1).
#   * The pivot K (rocker-bogie joint) is not given. K sits midway between A and B
#     and 0.08 m above the axles. A 45-degree bogie (K 0.1295 m up) can keep its front
#     wheel loaded only while traction/load < a/(h + r) = 0.564 < tan(30 deg), so the
#     thesis' 30-degree slope would unload the front wheel. At 0.08 m the bogie holds
#     equilibrium up to atan(0.1295/0.18) = 35.7 degrees.
geometry:
  rear_wheel_C: [0.0, 0.0]
  middle_wheel_B: [0.389, 0.0]
  front_wheel_A: [0.648, 0.0]
  pivot_K: [0.5185, 0.08]
  body_joint_D: [0.344, 0.229]
  body_com_G: [0.344, 0.220]

wheel:
  radius_m: 0.1              # Table 6.1: wheel diameter 0.2 m

body:
  mass_kg: 17.5              # Table 6.1; wheels, rocker and bogie are massless (thesis 5.1)
  # Not in the thesis: a 0.6 m x 0.25 m box of 17.5 kg about its CoM, m (a^2 + b^2) / 12.
  pitch_inertia_kg_m2: 0.616

# Joint limits (end stops). Not in the thesis; MER-like travel.
joint_limits:
  rocker_rad: [-0.7, 0.7]    # rho, absolute
  bogie_rad: [-0.9, 0.9]     # beta, relative to the rocker

gravity_m_s2: 9.81

# ---------------------------------------------------------------- dynamics (bond-graph plant)
# Drive motor of each wheel: maxon RE 25, 20 W, graphite brushes, order no. 118752 (24 V
# winding), with a maxon GP 32 planetary gearhead, 4 stages, 246:1 (the kind of Maxon
# brushed motor and planetary gearhead the Mars Exploration Rovers drove their wheels with).
# Datasheet values; the Coulomb friction is k_t times the no-load current (36.9 mA).
motor:
  part: "maxon RE 25 118752 + GP 32 246:1"
  resistance_ohm: 2.32
  inductance_h: 0.238e-3
  torque_constant_nm_per_a: 0.0234
  back_emf_v_s_per_rad: 0.02341       # 60 / (2 pi 408 rpm/V)
  rotor_inertia_kg_m2: 1.15e-6        # rotor 1.08e-6 + gearhead 0.07e-6 (estimate), at the motor shaft
  coulomb_friction_nm: 8.63e-4        # at the motor shaft: k_t x no-load current
  gear_ratio: 246.0
  gear_efficiency: 0.6                # gearhead max efficiency (4 stages)
  # The voltage at which the rover drives at the thesis' 16 cm/s on flat ground (closed form
  # of the motor steady state with the rolling resistance below; see docs/model.md).
  nominal_voltage_v: 9.5
  # Pole pairs for the ERPM a VESC reports: a brushed DC motor counts as one pole pair.
  pole_pairs: 1

# CAN motor controllers (VESC or ODrive; see docs/can.md) and their emulator.
can:
  supply_voltage_v: 24.0              # battery: the controllers' bus voltage (24 V winding)
  min_bus_voltage_v: 12.0             # below it a CAN backend faults: the 12 V command limit is out of reach
  max_duty: 0.95                      # VESC duty-cycle limit
  # ODrive: velocity = Set_Input_Vel(V / k_e) with the ODrive's vel_gain = 2 pi k_t k_e / R (N m per
  # turn/s) and vel_integrator_gain 0: its own loop is the motor law. torque = Set_Input_Torque of the
  # law at the measured speed, computed by the host each tick (needs the node at >= 200 Hz, and is
  # sensitive to host stalls: see hal/odrive.py).
  odrive_control: velocity

wheel_dynamics:
  inertia_kg_m2: 2.0e-3               # 0.3 kg rim-heavy wheel, 0.1 m radius (estimate)

# Small physical link inertia that keeps every storage element in integral causality (see
# docs/model.md, "Causality"): the bogie (about K). The rocker moves with the body (phi = rho).
links:
  bogie_inertia_kg_m2: 0.02
  bogie_stop_stiffness_nm_per_rad: 2000.0
  bogie_stop_damping_nm_s_per_rad2: 20000.0   # Hunt-Crossley: damping grows with the overshoot

# Ground, per wheel: unilateral spring-damper along the contact normal (Hunt-Crossley damping,
# never pulls), regularised Coulomb traction on the slip velocity, rolling resistance.
ground:
  stiffness_n_per_m: 2.0e5
  damping_n_s_per_m2: 3.7e6           # damping ratio about 0.5 at the static load
  friction_coefficient: 0.6
  slip_velocity_m_s: 0.01             # tanh regularisation of Coulomb friction
  rolling_resistance: 0.05            # rolling-resistance coefficient (torque = c N r)
  wheel_speed_rad_s: 0.05             # tanh regularisation of the rolling and gear friction signs
