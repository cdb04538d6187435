"""The spatial rover against the planar rover at half the mass on the planar scenarios (terrain uniform
in y, steering straight, both sides identical): prints the docs/spatial.md table.

    .venv/bin/python scripts/spatial_planar_table.py [flat slope30 step ditch]

Per scenario, over its whole duration: the largest |x_G| difference, the largest speed difference
(the CoM's speed in the x-z plane, as the planar v_G) over the mean speed, the largest normal-force
difference per wheel pair over the pair's mean, the events and stall of both, and the largest roll,
yaw and lateral drift."""

from __future__ import annotations

import sys

import numpy as np

from rocker_bogie_sim.physics.scenario import load_scenario
from rocker_bogie_sim.physics.simulate import detect_events, held_wheel, run_offline, stall_time
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.plant3d import build_model3d
from rocker_bogie_sim.physics.spatial.run3d import inputs3d, run_spatial, start_state3d
from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d


def row(name: str) -> str:
    p3 = load_params3d()
    sc = load_scenario(name)
    model = build_model3d(p3, parse_terrain25d(sc.terrain.spec))
    sp = run_spatial(model, inputs3d(sc.voltage_v), sc.duration_s, start_state3d(model, sc.x_rear_m))
    pl = run_offline(p3.side_params(), sc.terrain, sc.voltage_v, sc.duration_s, x_rear_m=sc.x_rear_m)
    if sp.error or pl.error:
        return f"| {name} | error: {sp.error or pl.error} |"
    x3, x2 = sp.state("x_G"), pl.traj["x_G"]
    m = p3.body.mass_kg
    vx, vz = sp.state("p_I_mx") / m, sp.state("p_I_mz") / m
    v3 = np.hypot(vx, vz) * np.sign(vx)
    dv = float(np.max(np.abs(v3 - pl.traj["v_G"]))) / float(np.mean(np.abs(pl.traj["v_G"])))
    dn = max(float(np.max(np.abs(sp.probe(f"N_{w}{s}") - pl.traj[f"N_{w}"]))) / float(np.mean(pl.traj[f"N_{w}"]))
             for w in "ABC" for s in "LR")
    tr3 = {"t": sp.t, "x_G": x3, **{f"N_{w}": sp.probe(f"N_{w}L") for w in "ABC"}}
    ev3 = [(e["time"], e["wheel"], e["what"]) for e in detect_events(tr3, {f"alpha_{w}": sp.probe(f"alpha_{w}L")
                                                                         for w in "ABC"})]
    ev2 = [(e["time"], e["wheel"], e["what"]) for e in detect_events(pl.traj, pl.extra)]
    st3, st2 = stall_time(tr3), stall_time(pl.traj)
    held = "-"
    if st2 is not None:
        held = str(held_wheel(pl.traj, {w: pl.extra[f"alphaN_{w}"] for w in "ABC"}, st2))
    if st3 is not None:
        held += " / " + str(held_wheel(tr3, {w: sp.probe(f"alphaN_{w}L") for w in "ABC"}, st3))
    rpy = sp.rpy()
    drift = max(float(np.max(np.abs(rpy[:, 0]))), float(np.max(np.abs(rpy[:, 2]))),
                float(np.max(np.abs(sp.state("y_G")))))
    stall = "none" if st2 is None and st3 is None else f"{st2} s / {st3} s, held by {held}"
    return (f"| {name} ({sc.duration_s:g} s) | {np.max(np.abs(x3 - x2)):.1e} m after {x2[-1] - x2[0]:.3f} m | "
            f"{100 * dv:.1e} % | {100 * dn:.1e} % | {len(ev2)} / {len(ev3)}, "
            f"{'identical' if ev2 == ev3 else 'different'} | {stall} | {drift:.0e} |")


if __name__ == "__main__":
    names = sys.argv[1:] or ["flat", "slope30", "step", "ditch"]
    print("| scenario | max x_G difference | max speed difference / mean speed | max N difference / pair mean "
          "| events planar / spatial | stall (planar / spatial) | max roll, yaw, drift |")
    print("|---|---|---|---|---|---|---|")
    for n in names:
        print(row(n), flush=True)
