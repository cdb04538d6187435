# How the pivot position and the middle wheel change what the rover climbs: a Latin hypercube over
# the pivot K (x, y) and the middle wheel's x, at mu = 0.6, on a 0.12 m step.
#   rocker-bogie sweep config/sweeps/pivot_design.yaml --out out/pivot_design
description: pivot K and middle wheel B against a 0.12 m step at mu 0.6
terrain: {kind: step, height_m: 0.12}
duration_s: auto
sample_hz: 50
control: open
axes:
  geometry.pivot_K[0]: {range: [0.45, 0.6]}
  geometry.pivot_K[1]: {range: [0.05, 0.13]}
  geometry.middle_wheel_B[0]: {range: [0.33, 0.42]}
  friction: {values: [0.6]}
design: {kind: lhs, n: 64, seed: 1}
