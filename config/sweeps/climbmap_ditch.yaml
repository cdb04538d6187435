# The ditch climb map as a sweep: one run per (friction, ditch depth), a 0.4 m wide ditch.
#   rocker-bogie sweep config/sweeps/climbmap_ditch.yaml --out out/climbmap_ditch
description: ditch climb map, friction x depth, open loop at the nominal voltage
terrain: {kind: ditch, width_m: 0.4}
duration_s: auto
sample_hz: 50
control: open
axes:
  friction: {range: [0.3, 1.0], count: 8}
  ditch_depth_m: {range: [0.02, 0.14], count: 7}
design: {kind: grid}
