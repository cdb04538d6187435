"""Terrain: exact heights and slopes, wheel contact on faces and corners, spec grammar."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rocker_bogie_sim.errors import TerrainError
from rocker_bogie_sim.physics.terrain import Terrain, ditch, flat, parse_terrain, profile, slope, step

R = 0.1


def test_flat_is_flat_everywhere():
    t = flat()
    for x in (-100.0, 0.0, 3.3, 1000.0):
        assert t.height(x) == 0.0
        assert t.slope_angle(x) == 0.0


@given(st.floats(-40.0, 40.0).filter(lambda a: abs(a) > 0.1), st.floats(-5.0, 5.0), st.floats(0.0, 20.0))
def test_slope_height_and_angle_are_exact(angle_deg, start, dx):
    t = slope(angle_deg, start)
    a = math.radians(angle_deg)
    assert math.isclose(t.height(start + dx), dx * math.tan(a), abs_tol=1e-9)
    if dx > 1e-9:
        assert math.isclose(t.slope_angle(start + dx), a, abs_tol=1e-12)
    assert t.height(start - 1.0 - dx) == 0.0


def test_step_and_ditch_heights():
    s = step(0.15, 1.0)
    assert s.height(0.999) == 0.0 and s.height(1.0) == 0.15 and s.height(7.0) == 0.15
    d = ditch(0.1, 0.4, 2.0)
    assert d.height(1.9) == 0.0
    assert d.height(2.0) == -0.1 and d.height(2.39) == -0.1
    assert d.height(2.4) == 0.0 and d.height(9.0) == 0.0


@given(st.floats(-30.0, 30.0).filter(lambda a: abs(a) > 0.1), st.floats(0.2, 5.0), st.floats(0.0, 0.05))
def test_wheel_on_a_slope_has_the_slope_as_contact_angle(angle_deg, along, clearance):
    t = slope(angle_deg, 0.0)
    a = math.radians(angle_deg)
    foot = np.array([along * math.cos(a), along * math.sin(a)])
    n = np.array([-math.sin(a), math.cos(a)])
    c = t.contact(foot + (R + clearance) * n, R)
    assert math.isclose(c.angle_rad, a, abs_tol=1e-9)
    assert math.isclose(c.gap_m, clearance, abs_tol=1e-9)
    assert np.allclose(c.point, foot, atol=1e-9)


def test_vertical_face_has_contact_angle_90_degrees():
    t = step(0.3, 1.0)
    c = t.contact(np.array([1.0 - R, 0.15]), R)  # against the face, mid-height
    assert math.isclose(c.angle_rad, math.pi / 2, abs_tol=1e-12)
    assert np.allclose(c.point, [1.0, 0.15])
    assert math.isclose(c.gap_m, 0.0, abs_tol=1e-12)
    d = ditch(0.3, 1.0, 1.0)
    far_wall = d.contact(np.array([2.0 - R, -0.15]), R)  # inside the ditch, against its far wall
    assert math.isclose(far_wall.angle_rad, math.pi / 2, abs_tol=1e-12)
    near_wall = d.contact(np.array([1.0 + R, -0.15]), R)  # against the near wall, facing back
    assert math.isclose(near_wall.angle_rad, -math.pi / 2, abs_tol=1e-12)


@given(st.floats(0.0, math.acos(1.0 - 0.05 / R) - 1e-6))
def test_corner_contact_normal_points_from_edge_to_centre(theta):
    """A wheel resting on the step edge (above the floor): alpha is the direction of edge -> centre."""
    H = 0.05
    t = step(H, 1.0)
    centre = np.array([1.0 - R * math.sin(theta), H + R * math.cos(theta)])
    c = t.contact(centre, R)
    assert np.allclose(c.point, [1.0, H], atol=1e-12)
    assert math.isclose(c.angle_rad, theta, abs_tol=1e-9)
    assert math.isclose(c.gap_m, 0.0, abs_tol=1e-12)


def test_wheel_in_a_corner_takes_the_obstacle():
    t = step(0.3, 1.0)
    c = t.contact(np.array([1.0 - R, R]), R)  # on the floor and against the face
    assert math.isclose(c.angle_rad, math.pi / 2, abs_tol=1e-12)


def test_penetration_is_negative_gap():
    t = flat()
    assert math.isclose(t.gap(np.array([0.0, 0.07]), R), -0.03)
    assert math.isclose(t.gap(np.array([0.0, -0.05]), R), -0.15)
    assert math.isclose(t.contact(np.array([0.0, -0.05]), R).angle_rad, 0.0, abs_tol=1e-12)


TERRAINS = [flat(), slope(30.0, 1.0), slope(-20.0, 0.5), step(0.05, 1.0), step(0.25, 1.0), step(-0.1, 1.0),
            ditch(0.1, 0.4, 1.0), ditch(0.3, 0.15, 1.0)]


@pytest.mark.parametrize("terrain", TERRAINS, ids=lambda t: t.spec)
@given(x=st.floats(-1.0, 3.0))
def test_centre_height_is_where_a_lowered_wheel_touches(terrain, x):
    y = terrain.center_height(x, R)
    assert math.isclose(terrain.gap(np.array([x, y]), R), 0.0, abs_tol=1e-9)
    assert terrain.gap(np.array([x, y + 1e-4]), R) > 0.0  # free above
    assert terrain.gap(np.array([x, y - 1e-4]), R) < 0.0  # penetrates below


def test_spec_grammar():
    assert parse_terrain("flat").height(5.0) == 0.0
    s = parse_terrain("slope:angle=30,start=1.0")
    assert math.isclose(s.height(2.0), math.tan(math.radians(30)))
    assert parse_terrain("step:height=0.1,start=1.0").height(1.5) == 0.1
    assert parse_terrain("ditch:depth=0.1,width=0.4,start=1.0").height(1.2) == -0.1
    assert parse_terrain(" step : height = 0.2 ").height(1.5) == 0.2  # defaults and spaces


@pytest.mark.parametrize(("spec", "match"), [
    ("bump", "unknown terrain kind 'bump'; allowed: flat, slope, step, ditch, rough, profile"),
    ("slope:angel=30", "terrain 'slope' has no key 'angel'; allowed: angle, start"),
    ("step:height=high", "height='high' is not a number"),
    ("step:height=nan", "must be finite"),
    ("slope:angle=75", "angle=75 deg is out of range"),
    ("ditch:depth=-0.1", "depth=-0.1 m is out of range"),
    ("step:height", "expected key=value"),
    ("flat:x=1", "terrain 'flat' has no key 'x'; allowed: none"),
    ("profile:", "needs a file"),
])
def test_bad_specs_name_the_value(spec, match):
    with pytest.raises(TerrainError, match=match) as err:
        parse_terrain(spec)
    assert "\n" not in str(err.value)


def test_profile_csv(tmp_path: Path):
    p = tmp_path / "bump.csv"
    p.write_text("x,y\n0,0\n1,0\n1.2,0.1\n1.4,0.1\n1.4,0.0\n3,0\n")
    t = parse_terrain(f"profile:{p}")
    assert math.isclose(t.height(1.1), 0.05)
    assert math.isclose(t.slope_angle(1.1), math.atan2(0.1, 0.2))
    assert t.height(1.4) == 0.0  # right of the vertical face
    # On the floor and touching the top of the 0.1 m face behind it: the obstacle carries it.
    assert math.isclose(t.contact(np.array([1.4 + R, R]), R).angle_rad, -math.pi / 2)


@pytest.mark.parametrize(("text", "match"), [
    ("x,y\n0,0\n", "needs at least two"),
    ("0,0\n1,abc\n", "line 2: not a number"),
    ("0,0\n1,2,3\n", "line 2: expected 2 columns"),
    ("0,0\n1,inf\n", "line 2: x and y must be finite"),
    ("0,0\n1,0\n0.5,0\n", "x must not decrease"),
    ("0,0\n0,1\n", "must not be vertical"),
])
def test_corrupt_profiles_are_rejected(tmp_path: Path, text, match):
    p = tmp_path / "p.csv"
    p.write_text(text)
    with pytest.raises(TerrainError, match=match):
        profile(p)


def test_missing_profile_file(tmp_path: Path):
    with pytest.raises(TerrainError, match="cannot read terrain profile"):
        parse_terrain(f"profile:{tmp_path / 'none.csv'}")


def test_terrain_rejects_bad_vertices():
    with pytest.raises(TerrainError, match="at least two"):
        Terrain(np.zeros((1, 2)))
    with pytest.raises(TerrainError, match="finite"):
        Terrain(np.array([[0.0, 0.0], [1.0, np.nan]]))


@pytest.mark.parametrize("terrain", [flat(), slope(-60.0, 1.0), step(-2.0, 1.0), step(0.1, 1.0), ditch(0.1, 0.4, 1.0)],
                         ids=["flat", "slope-60", "drop", "step", "ditch"])
def test_heights_is_height_vectorised_and_the_extent_is_the_ends_of_the_rays(terrain):
    lo, hi = terrain.extent()
    v = terrain.vertices
    first = (v[1] - v[0]) / np.hypot(*(v[1] - v[0]))
    last = (v[-1] - v[-2]) / np.hypot(*(v[-1] - v[-2]))
    assert lo == pytest.approx(v[0, 0] - 1e4 * first[0]) and hi == pytest.approx(v[-1, 0] + 1e4 * last[0])
    xs = np.concatenate([np.linspace(lo, np.nextafter(hi, lo), 5001), v[:, 0], v[:, 0] - 1e-9, v[:, 0] + 1e-9])
    got = terrain.heights(xs.reshape(-1, 3))
    assert got.shape == (len(xs) // 3, 3)
    assert np.allclose(got.ravel(), [terrain.height(float(x)) for x in xs], rtol=0.0, atol=1e-9)
    with pytest.raises(TerrainError, match="outside the terrain"):
        terrain.height(hi)


def test_rough_is_the_section_of_the_spatial_rough_field_and_reproducible():
    """``rough:`` is the y = 0 section of the 2.5D ``rough`` field with the same rms, correlation and seed;
    the same spec always gives the same profile, another seed another one."""
    from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d

    t = parse_terrain("rough:rms=0.03,correlation=0.2,seed=7,length=3")
    assert t.vertices[0, 0] == -1.0 and t.vertices[-1, 0] == 3.0
    assert np.all(np.diff(t.vertices[:, 0]) <= 0.2 / 8 + 1e-12)  # a vertex every correlation / 8
    h, _, _ = parse_terrain25d("rough:rms=0.03,correlation=0.2,seed=7").evaluate(t.vertices[:, 0],
                                                                               np.zeros(len(t.vertices)))
    assert np.array_equal(t.vertices[:, 1], h)
    assert np.array_equal(parse_terrain("rough:rms=0.03,correlation=0.2,seed=7,length=3").vertices, t.vertices)
    other = parse_terrain("rough:rms=0.03,correlation=0.2,seed=8,length=3")
    assert not np.array_equal(other.vertices[:, 1], t.vertices[:, 1])
    # The heights scale with rms (the same modes): twice the rms, twice every height.
    double = parse_terrain("rough:rms=0.06,correlation=0.2,seed=7,length=3")
    assert np.allclose(double.vertices[:, 1], 2.0 * t.vertices[:, 1], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(("spec", "named"), [
    ("rough:rms=0", "rms=0 is out of range"), ("rough:rms=2", "rms=2 is out of range"),
    ("rough:correlation=0.001", "correlation=0.001 is out of range"), ("rough:seed=1.5", "seed=1.5 is out of range"),
    ("rough:seed=-1", "seed=-1 is out of range"), ("rough:length=0.1", "length=0.1 is out of range"),
    ("rough:sead=3", "no key 'sead'"), ("rough:rms=x", "rms='x' is not a number"),
    ("rough:correlation=0.01,length=900", "segments"),
])
def test_bad_rough_specs_name_the_field(spec, named):
    with pytest.raises(TerrainError, match=named.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")):
        parse_terrain(spec)


def test_the_settling_gap_function_is_gap_bit_for_bit_on_a_long_profile():
    """gap_function searches only the segments near x (outward, stopping where none can be closer):
    on a rough profile of 280 segments it gives gap's and gaps' values exactly."""
    t = parse_terrain("rough:rms=0.06,correlation=0.2,seed=1,length=6")
    g = t.gap_function(R)
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-1.5, 6.5, 1500), rng.uniform(-0.3, 0.5, 1500)])
    got = np.array([g(x, y) for x, y in pts.tolist()])
    assert np.array_equal(got, np.array([t.gap(p, R) for p in pts]))
    assert np.array_equal(got, t.gaps(pts[:, 0], pts[:, 1], R))
