# The step climb map as a sweep: one run per (friction, step height) at the nominal voltage, long
# enough to cross at the flat-ground speed; the figures include the quasi-static limit of each wheel.
#   rocker-bogie sweep config/sweeps/climbmap_step.yaml --out out/climbmap_step
description: step climb map, friction x height, open loop at the nominal voltage
terrain: {kind: step}
duration_s: auto
sample_hz: 50
control: open
axes:
  friction: {range: [0.3, 1.0], count: 8}
  step_height_m: {range: [0.02, 0.14], count: 7}
design: {kind: grid}
