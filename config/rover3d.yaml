# Spatial rocker-bogie rover (MER-like): two rockers joined by a differential, a bogie on each
# rocker, six driven wheels, four corner steering servos. SI units.
#
# Frames (REP 103): X forward, Y left, Z up; body roll, pitch, yaw about X, Y, Z (ZYX order).
# Each side's geometry in its plane is the planar rover's: the file named by `planar` (relative
# to this file) gives the design points, the wheel radius, the joint limits, the drive motor
# (the same R-L dynamics on all six wheels), the ground and the bogie inertia and end stops.
# The left side lies in the plane y = +track_width_m / 2, the right side in y = -track_width_m / 2.
# What follows are the documented choices the spatial model needs beyond it (docs/model.md,
# "The spatial rover").
planar: rover.yaml

# Lateral distance between the left and the right wheel planes (wheel centre to wheel centre).
# MER's track is about 0.85 of its wheelbase; 0.5 m against this rover's 0.648 m is 0.77.
track_width_m: 0.5

body:
  # The whole rover's mass (Table 6.1's 17.5 kg is the rover, not one side): each side carries
  # half of it, so each side is the planar rover at half the mass.
  mass_kg: 17.5
  # A 0.6 m (X) x 0.4 m (Y) x 0.25 m (Z) box of 17.5 kg about its CoM, m (a^2 + b^2) / 12;
  # the pitch inertia is the planar model's 0.616 kg m^2 (the same box seen from the side).
  roll_inertia_kg_m2: 0.3245        # 17.5 (0.4^2 + 0.25^2) / 12
  pitch_inertia_kg_m2: 0.616        # 17.5 (0.6^2 + 0.25^2) / 12
  yaw_inertia_kg_m2: 0.7583         # 17.5 (0.6^2 + 0.4^2) / 12

links:
  # About the rocker pivot D (the lateral axis): a 1 kg, 0.65 m aluminium tube, m L^2 / 12.
  rocker_inertia_kg_m2: 0.035
  # About the differential's own axis: a 0.3 kg, 0.4 m bar turning about its middle, m L^2 / 12.
  differential_inertia_kg_m2: 0.004
  # The bogie (about K) is the planar model's links.bogie_inertia_kg_m2.

# Corner steering: one position servo on each front (A) and rear (C) wheel, turning the wheel
# about its link's vertical axis through the wheel centre (the Open Source Rover's corners).
# Positive angle: counter-clockwise seen from above (towards a left turn).
steering:
  angle_limit_rad: 1.5708           # +-90 deg: every turning radius, down to turning on the spot
  rate_limit_rad_s: 2.0             # servo speed limit (a hobby-class servo: 60 deg in 0.5 s)
  torque_limit_nm: 6.0              # servo stall torque
  position_gain_1_per_s: 20.0       # rate command = gain x angle error, clipped to the rate limit
  velocity_gain_nm_s_per_rad: 3.0   # torque = gain x (rate command - rate), clipped to the torque limit
  steer_inertia_kg_m2: 0.004        # wheel, motor and fork about the steering axis

# The CAN controllers of the hardware backends (backend vesc | odrive with model spatial; the sim
# backend ignores this section): one drive controller per wheel and one position-controlled
# steering controller per corner, by wheel name; every id once. An ODrive node id is 0 ... 63.
can:
  drive_ids: {front_left: 1, front_right: 2, middle_left: 3, middle_right: 4, rear_left: 5, rear_right: 6}
  steer_ids: {front_left: 7, front_right: 8, rear_left: 9, rear_right: 10}
  # Steering motor turns per turn of the steering axis: the ODrive's encoder is on the motor, so
  # Set_Input_Pos takes angle x gear / 2 pi turns. (The VESC's position PID reads an encoder on
  # the steering axis itself, in degrees: this ratio does not enter its frames.)
  steer_gear_ratio: 50.0
