# Stuck rate on random rough ground: one run per seeded profile (physics.terrain.rough: the y = 0 section
# of the spatial model's 2.5D rough field, the same rms, correlation and seed), 200 seeds, open loop at
# the nominal voltage for 10 s. summary.json's "stalled" fraction is the stuck rate.
#   rocker-bogie sweep config/sweeps/rough_montecarlo.yaml --out out/rough_montecarlo
description: stuck rate on 200 seeded rough profiles (rms 6 cm, correlation 0.2 m, mu 0.5)
terrain: {kind: rough, rms_m: 0.06, correlation_m: 0.2, length_m: 4}
duration_s: 10
sample_hz: 50
control: open
axes:
  terrain_seed: {range: [0, 199], count: 200}
  friction: {values: [0.5]}
design: {kind: grid}
metrics: [crossed, stalled, stalled_wheel, stall_time_s, distance_m, mean_speed_m_s, energy_per_m_j, peak_current_a,
          peak_slip_m_s, min_normal_force_n]
