# Sobol design over friction and voltage on a 0.1 m step (a quick look at how the drive voltage
# trades against the ground's grip).
#   rocker-bogie sweep config/sweeps/friction_voltage.yaml --out out/friction_voltage
description: friction x voltage on a 0.1 m step, Sobol design
terrain: {kind: step, height_m: 0.1}
duration_s: 12
sample_hz: 50
control: open
axes:
  friction: {range: [0.3, 1.0]}
  voltage_v: {range: [6.0, 12.0]}
design: {kind: sobol, n: 64, seed: 0}
