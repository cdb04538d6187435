# The largest step the rover crosses at mu = 0.6 (rover.yaml; open loop, nominal voltage) over the pivot K's
# position and the middle wheel's x (s1 = C->B, s2 = B->A follow from it), by differential evolution.
#   rocker-bogie optimize config/sweeps/pivot_optimize.yaml --out out/pivot_optimize
description: largest step at mu 0.6 over the pivot K and the middle wheel
terrain: {kind: step}
duration_s: auto
sample_hz: 50
axes:
  geometry.pivot_K[0]: {range: [0.45, 0.6]}
  geometry.pivot_K[1]: {range: [0.04, 0.14]}
  geometry.middle_wheel_B[0]: {range: [0.33, 0.44]}
objective:
  kind: largest_step
  heights_m: [0.08, 0.1, 0.12, 0.14, 0.16, 0.18]
  maxiter: 4
  popsize: 4
  seed: 0
