"""The spatial rover on terrain with vertical faces: the wheel's section contact against closed forms,
C = Python bit for bit, the power balance, and the planar rover at half the mass on the step and ditch
scenarios."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rocker_bogie_sim.physics.scenario import load_scenario
from rocker_bogie_sim.physics.simulate import detect_events, held_wheel, run_offline, stall_time
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.plant3d import build_model3d
from rocker_bogie_sim.physics.spatial.run3d import inputs3d, run_spatial, start_state3d
from rocker_bogie_sim.physics.spatial.section25d import has_edges, section_contact_function
from rocker_bogie_sim.physics.spatial.steering import corner_steering, yaw_rate_for_radius
from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d

from .energy import power_residual
from .native_check import assert_c_equals_python

P3 = load_params3d()
R = P3.planar.wheel_radius_m
W = 3.0 * R


def test_only_terrain_with_faces_or_kinks_takes_the_section_contact():
    for spec in ("step:height=0.1,start=1", "ditch:depth=0.1,width=0.4,start=1", "oblique_step:height=0.05",
                 "slope:angle=30,start=1",
                 "flat+oblique_step:height=0.05+rock:x=1,y=0,height=0.05,radius=0.2"):
        assert has_edges(parse_terrain25d(spec)), spec
    for spec in ("flat", "rock:x=1,y=0,height=0.05,radius=0.2", "flat+rough:rms=0.02"):
        assert not has_edges(parse_terrain25d(spec)), spec


def test_the_section_sees_a_face_its_edge_and_the_floor():
    sec = section_contact_function(parse_terrain25d("step:height=0.3,start=1.0"))
    # Centre 0.04 m before a face higher than the wheel: the face, normal -x; the floor, normal +z.
    out = sec(0.96, 0.25, 0.1, 1.0, 0.0, W)
    d1, nx, ny, nz, d2, mx, my, mz = (*out[:4], *out[8:12])
    assert d1 == pytest.approx(0.04, abs=1e-12) and (nx, ny, nz) == pytest.approx((-1.0, 0.0, 0.0))
    assert d2 == pytest.approx(0.1, abs=1e-12) and (mx, my, mz) == pytest.approx((0.0, 0.0, 1.0))
    # Centre above the floor, past the foot, below the edge's level and beyond it: the edge corner.
    sec = section_contact_function(parse_terrain25d("step:height=0.05,start=1.0"))
    d1, nx, _, nz = sec(0.94, 0.0, 0.1, 1.0, 0.0, W)[:4]
    assert d1 == pytest.approx(math.hypot(0.06, 0.05), abs=1e-12)
    assert (nx, nz) == pytest.approx((-0.06 / d1, 0.05 / d1))
    # Heading backwards (-x) the same geometry: the section is read along the heading.
    assert sec(0.94, 0.0, 0.1, -1.0, 0.0, W)[:4] == pytest.approx((d1, nx, 0.0, nz))
    # An oblique step at 30 deg: driving along x at y the face is met at x = start - y tan(30 deg).
    sec = section_contact_function(parse_terrain25d("oblique_step:height=0.2,start=1.0,angle=30"))
    y = 0.2
    x_face = 1.0 - y * math.tan(math.radians(30.0))
    d1, nx, ny, nz = sec(x_face - 0.05, y, 0.1, 1.0, 0.0, W)[:4]
    assert d1 == pytest.approx(0.05, abs=1e-12) and (nx, ny, nz) == pytest.approx((-1.0, 0.0, 0.0))
    # A smooth component rides on the section as its tangent: flat floor lifted by a wide rock's top.
    sec = section_contact_function(parse_terrain25d("step:height=0.2,start=5.0+rock:x=1,y=0,height=0.03,radius=2"))
    d1, nx, ny, nz = sec(1.0, 0.0, 0.12, 1.0, 0.0, W)[:4]
    assert d1 == pytest.approx(0.09, abs=1e-12) and (nx, ny, nz) == pytest.approx((0.0, 0.0, 1.0))


def test_a_smooth_tilt_on_a_terrain_with_faces_gives_the_plane_distance_and_normal(tmp_path: Path):
    # A heightmap plane z = a x beside a far step: the section is that line, the wheel centre's
    # distance (c_z - a c_x) cos(theta) and the normal (-sin theta, 0, cos theta), tan theta = a.
    a = 0.2
    i = np.arange(41) * 0.1 - 2.0
    np.save(tmp_path / "tilt.npy", a * i[None, :] + 0.0 * i[:, None])
    terrain = parse_terrain25d(f"step:height=0.1,start=9+heightmap:{tmp_path / 'tilt.npy'},resolution=0.1,"
                               "origin_x=-2,origin_y=-2")
    sec = section_contact_function(terrain)
    theta = math.atan(a)
    cx, cz = 0.33, 0.2
    d1, nx, ny, nz = sec(cx, 0.1, cz, 1.0, 0.0, W)[:4]
    assert d1 == pytest.approx((cz - a * cx) * math.cos(theta), abs=1e-12)
    assert (nx, ny, nz) == pytest.approx((-math.sin(theta), 0.0, math.cos(theta)), abs=1e-12)


@pytest.fixture(scope="module")
def step_model():
    model = build_model3d(P3, parse_terrain25d(load_scenario("step").terrain.spec))
    if model.native is None:
        pytest.skip("no C compiler")
    return model


def test_c_and_python_agree_bit_for_bit_at_faces(step_model):
    # A profile step, an oblique step and a rock together (every branch of the section), the rover
    # placed so that its wheels meet faces and edges; random momenta, voltages and steering.
    terrain = parse_terrain25d("step:height=0.1,start=0.962+oblique_step:height=0.04,start=0.4,angle=25"
                               "+rock:x=0.1,y=-0.25,height=0.03,radius=0.2")
    # 0.02 m a sample: the front wheels sweep past the oblique step, then the step.
    assert_c_equals_python(P3, terrain, seed=5, samples=24, x0=start_state3d(step_model, 0.0), x_step_m=0.02)


def _compare(model, scenario: str, duration_s: float) -> dict[str, object]:
    """Spatial (both sides identical, steering straight) against planar (half the mass): the checks."""
    sc = load_scenario(scenario)
    spatial = run_spatial(model, inputs3d(sc.voltage_v), duration_s, start_state3d(model, sc.x_rear_m))
    planar = run_offline(P3.side_params(), sc.terrain, sc.voltage_v, duration_s, x_rear_m=sc.x_rear_m)
    assert not spatial.error and not planar.error
    t = planar.traj["t"]
    assert np.allclose(spatial.t, t)
    x3, x2 = spatial.state("x_G"), planar.traj["x_G"]
    travelled = x2 - x2[0]
    assert np.all(np.abs((x3 - x3[0]) - travelled) <= 0.01 * np.maximum(travelled, 1e-3))
    m = P3.body.mass_kg
    vx, vz = spatial.state("p_I_mx") / m, spatial.state("p_I_mz") / m
    v3 = np.hypot(vx, vz) * np.sign(vx)  # as the planar v_G: the CoM's speed in the plane
    v_mean = float(np.mean(np.abs(planar.traj["v_G"])))
    assert np.max(np.abs(v3 - planar.traj["v_G"])) < 0.01 * v_mean
    # Normal forces per wheel pair, every sample (steady and not): within 2 % of the pair's mean, or
    # of the force itself at an impact's peak (the ditch's landing reaches 850 N against a 31 N mean).
    for w in ("A", "B", "C"):
        n2 = planar.traj[f"N_{w}"]
        bound = 0.02 * np.maximum(np.abs(n2), float(np.mean(n2)))
        for side in "LR":
            assert np.all(np.abs(spatial.probe(f"N_{w}{side}") - n2) < bound)
    rpy = spatial.rpy()
    assert np.max(np.abs(rpy[:, 0])) < 1e-6 and np.max(np.abs(rpy[:, 2])) < 1e-6
    assert np.max(np.abs(spatial.state("y_G"))) < 1e-6
    tr3 = {"t": spatial.t, "x_G": x3, **{f"N_{w}": spatial.probe(f"N_{w}L") for w in "ABC"}}
    ex3 = {f"alpha_{w}": spatial.probe(f"alpha_{w}L") for w in "ABC"}
    events3 = [(e["time"], e["wheel"], e["what"]) for e in detect_events(tr3, ex3)]
    events2 = [(e["time"], e["wheel"], e["what"]) for e in detect_events(planar.traj, planar.extra)]
    assert events3 == events2
    st3, st2 = stall_time(tr3), stall_time(planar.traj)
    assert st3 == st2
    held3 = held_wheel(tr3, {w: spatial.probe(f"alphaN_{w}L") for w in "ABC"}, st3) if st3 is not None else None
    held2 = held_wheel(planar.traj, {w: planar.extra[f"alphaN_{w}"] for w in "ABC"}, st2) if st2 is not None else None
    assert held3 == held2
    return {"events": events2, "stall": st2, "held": held2}


def test_step_reduces_to_the_planar_rover(step_model):
    # The front wheel meets the 0.1 m face (thesis 6.4) and tops its edge within 3 s.
    out = _compare(step_model, "step", 3.0)
    assert [(w, what) for _, w, what in out["events"]] == [("front", "meets the obstacle"), ("front", "tops the edge")]


def test_ditch_reduces_to_the_planar_rover_and_stalls_alike(step_model):
    sc = load_scenario("ditch")
    model = build_model3d(P3, parse_terrain25d(sc.terrain.spec))
    out = _compare(model, "ditch", 8.0)
    assert out["stall"] is not None  # the planar rover stalls in this ditch (thesis 6.5): so does the spatial


@pytest.mark.parametrize(("spec", "alpha_deg"), [("step:height=0.1,start=0.962", 90.0),
                                                 ("slope:angle=30,start=0.888", 30.0)])
def test_power_balance_on_the_section_contact(spec, alpha_deg):
    # The front wheels drive into the step's face (the resultant normal force horizontal) or over the
    # slope's foot (the concave kink: two slots, then the slope's normal): supplied = dissipated + stored.
    model = build_model3d(P3, parse_terrain25d(spec))
    watch = ("alphaN_AL", "alphaN_AR")
    residual, supplied, peak = power_residual(model, 0.8, 9.5, x_rear_m=0.15, watch=watch)
    assert supplied > 5.0
    assert residual < 1e-4 * supplied
    for name in watch:
        assert peak[name] == pytest.approx(math.radians(alpha_deg), abs=math.radians(1.0))


@pytest.mark.parametrize(("spec", "centre", "heading_deg"), [
    ("step:height=0.3,start=1.0", (0.94, 0.1, 0.1), 20.0),  # the face, seen obliquely
    ("step:height=0.05,start=1.0", (0.93, 0.1, 0.1), -25.0),  # the face's top edge (a vertex)
    ("slope:angle=30,start=-5", (0.3, 0.2, 3.16), 35.0),  # a tilted plane across the heading
    ("oblique_step:height=0.3,start=1.0,angle=30", (0.9, 0.2, 0.1), 10.0),  # an oblique face
    ("oblique_step:height=0.05,start=1.0,angle=30", (0.86, 0.2, 0.12), -15.0),  # its edge line
])
def test_the_section_distance_gradient_is_its_derivative(spec, centre, heading_deg):
    # terrain_sec's (gx, gy, gz, gpsi): the derivatives of the first slot's distance d with respect to
    # the wheel centre and the heading's angle, against central differences of d itself.
    sec = section_contact_function(parse_terrain25d(spec))

    def d_of(c: tuple[float, float, float], psi: float) -> float:
        return sec(*c, math.cos(psi), math.sin(psi), W)[0]

    psi = math.radians(heading_deg)
    out = sec(*centre, math.cos(psi), math.sin(psi), W)
    assert out[0] < R  # in contact
    eps = 1e-6
    for k in range(3):
        cp, cm = list(centre), list(centre)
        cp[k] += eps
        cm[k] -= eps
        fd = (d_of(tuple(cp), psi) - d_of(tuple(cm), psi)) / (2 * eps)
        assert out[4 + k] == pytest.approx(fd, abs=1e-7)
    fd = (d_of(centre, psi + eps) - d_of(centre, psi - eps)) / (2 * eps)
    assert out[7] == pytest.approx(fd, abs=1e-7)
    assert out[7] != 0.0 or heading_deg == 0.0 or spec.startswith("slope")


@pytest.mark.parametrize(("spec", "duration_s", "turn", "face"), [
    ("step:height=0.1,start=0.962", 0.8, True, True),
    ("oblique_step:height=0.08,start=0.9,angle=25", 1.0, False, True),
    ("step:height=0.1,start=5+rock:x=1.1,y=0.25,height=0.03,radius=0.2", 1.2, True, False),
])
def test_power_balance_turned_against_the_section(spec, duration_s, turn, face):
    # Turning at a 1.5 m radius into the step's face, straight into a step oblique to the heading, or
    # turning over a rock read through the section (its tangent at the contact point, five passes):
    # the contact's potential is a function of the wheel centre and heading, its normal row the
    # gradient's (docs/spatial.md): supplied = dissipated + stored change.
    model = build_model3d(P3, parse_terrain25d(spec))
    steer = corner_steering(P3, 0.16, yaw_rate_for_radius(0.16, 1.5)).steer_rad if turn else None
    watch = ("alphaN_AL", "alphaN_AR")
    residual, supplied, peak = power_residual(model, duration_s, 9.5, steer, x_rear_m=0.15, watch=watch)
    assert supplied > 5.0
    assert residual < (1e-6 if face else 1e-4) * supplied
    if face:
        assert max(peak.values()) > math.radians(60.0)  # a face pushed the wheel
    else:
        assert peak["alphaN_AL"] > math.radians(5.0)  # the left front wheel climbed the rock's flank
