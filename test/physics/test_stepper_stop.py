"""The real-time stepper at the node's default 1 kHz, with the bogie against its end stop."""

from __future__ import annotations

import itertools
import math

import numpy as np

from rocker_bogie_sim.physics.params import load_params
from rocker_bogie_sim.physics.rover_model import build_model
from rocker_bogie_sim.physics.simulate import Stepper, start_state
from rocker_bogie_sim.physics.terrain import flat

P = load_params()


def test_a_bogie_released_past_its_stop_at_1_khz_creeps_back_at_k_over_c() -> None:
    """The rover in the air (no contact), at rest, its bogie 20 mrad past the upper stop. The stop is
    a spring k over and a Hunt-Crossley damper c |over| over_dot: far overdamped (c over / J = 20 /ms
    against sqrt(k / J) = 0.3 /ms), so after a short transient the bogie creeps back at the rate
    where they balance, over_dot = -k / c (0.1 rad/s), whatever the overshoot. Explicit, that damping
    makes the 1 ms step diverge at once (the node's climb run-up into a 0.16 m step blew up so)."""
    model = build_model(P, flat())
    s = model.states
    x0 = start_state(model, 0.0)
    over_rad = 0.02
    hi = P.limits.bogie_rad[1]
    x0[s.index("y_G")] += 0.5  # every wheel clear of the ground
    x0[s.index("psi")] = x0[s.index("rho")] + hi + over_rad
    stepper = Stepper(model, x0, 1e-3)
    creep = -P.links.bogie_stop_stiffness_nm_per_rad / P.links.bogie_stop_damping_nm_s_per_rad2
    j_b, j_r = P.links.bogie_inertia_kg_m2, P.pitch_inertia_kg_m2
    betas = []
    for k in range(100):  # 0.1 s: the rover falls 5 cm, still in the air
        stepper.advance(1, np.zeros(len(model.compiled.inputs)))
        x = stepper.x
        assert np.all(np.isfinite(x))
        betas.append(x[s.index("psi")] - x[s.index("rho")])
        if k >= 10:
            rate = x[s.index("p_I_bogie")] / j_b - x[s.index("p_I_J")] / j_r
            assert math.isclose(rate, creep, rel_tol=0.03), (k, rate)
    assert all(b1 < b0 for b0, b1 in itertools.pairwise(betas))
    assert hi < betas[-1] < hi + over_rad
