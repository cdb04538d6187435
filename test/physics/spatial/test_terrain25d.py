"""2.5D terrain: extruded planar specs, oblique step, rock, rough field, heightmap; C against Python."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rocker_bogie_sim.errors import TerrainError
from rocker_bogie_sim.physics.spatial.native25d import native_terrain
from rocker_bogie_sim.physics.spatial.terrain25d import (
    ROUGH_MODES,
    load_heightmap,
    normal_from_gradient,
    parse_terrain25d,
    split_spec,
)
from rocker_bogie_sim.physics.terrain import parse_terrain

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("spec", ["flat", "slope:angle=30,start=1", "step:height=0.1,start=1",
                                  "ditch:depth=0.1,width=0.4,start=1", "slope:angle=-20,start=-2"])
def test_planar_specs_are_extruded_across_y(spec):
    t = parse_terrain25d(spec)
    planar = parse_terrain(spec)
    assert t.uniform_in_y
    x = RNG.uniform(-3.0, 5.0, 400)
    for y in (-3.0, 0.0, 0.25, 7.5):
        h, hx, hy = t.evaluate(x, np.full_like(x, y))
        np.testing.assert_allclose(h, [planar.height(float(v)) for v in x], atol=1e-12)
        np.testing.assert_allclose(hx, [math.tan(planar.slope_angle(float(v))) for v in x], atol=1e-12)
        assert np.all(hy == 0.0)


def test_slope_normal_is_tilted_by_the_angle():
    t = parse_terrain25d("slope:angle=30,start=0")
    n = t.normal(2.0, 1.0)
    # Outward normal of a 30 degree incline rising along +X: (-sin 30, 0, cos 30).
    np.testing.assert_allclose(n, [-0.5, 0.0, math.sqrt(3) / 2], atol=1e-12)


def test_oblique_step_edge_line():
    t = parse_terrain25d("oblique_step:height=0.12,start=1.0,angle=30")
    a = math.radians(30.0)
    y = RNG.uniform(-1.0, 1.0, 300)
    edge = 1.0 - y * math.tan(a)  # x of the edge at each y: (x - start) cos a + y sin a = 0
    h_before = t.evaluate(edge - 1e-6, y)[0]
    h_after = t.evaluate(edge + 1e-6, y)[0]
    assert np.all(h_before == 0.0) and np.all(h_after == 0.12)
    # The left wheels (y > 0) meet it first: at y = +0.25 the edge is nearer than at y = -0.25.
    assert t.height(0.9, 0.25) == 0.12 and t.height(0.9, -0.25) == 0.0
    assert not t.uniform_in_y


def test_rock_is_a_smooth_raised_cosine():
    t = parse_terrain25d("flat+rock:x=2,y=0.25,height=0.1,radius=0.2")
    assert math.isclose(t.height(2.0, 0.25), 0.1)
    assert math.isclose(t.height(2.1, 0.25), 0.05)  # half the height at half the radius
    assert t.height(2.2001, 0.25) == 0.0 and t.height(2.0, -0.25) == 0.0
    # The gradient is the derivative of the height (central differences) and zero at the top and rim.
    x = RNG.uniform(1.75, 2.25, 200)
    y = RNG.uniform(0.0, 0.5, 200)
    _, hx, hy = t.evaluate(x, y)
    e = 1e-6
    np.testing.assert_allclose(hx, (t.evaluate(x + e, y)[0] - t.evaluate(x - e, y)[0]) / (2 * e), atol=1e-7)
    np.testing.assert_allclose(hy, (t.evaluate(x, y + e)[0] - t.evaluate(x, y - e)[0]) / (2 * e), atol=1e-7)
    assert t.evaluate(2.0, 0.25)[1] == 0.0


def test_rough_field_is_reproducible_and_has_its_rms():
    a = parse_terrain25d("rough:rms=0.02,correlation=0.3,seed=5")
    b = parse_terrain25d("rough:rms=0.02,correlation=0.3,seed=5")
    c = parse_terrain25d("rough:rms=0.02,correlation=0.3,seed=6")
    x = RNG.uniform(-50, 50, 20000)
    y = RNG.uniform(-50, 50, 20000)
    assert np.array_equal(a.evaluate(x, y)[0], b.evaluate(x, y)[0])
    assert not np.allclose(a.evaluate(x, y)[0], c.evaluate(x, y)[0])
    # Every realisation has the spatial rms exactly (sum of cosines of distinct wave vectors): a
    # large sample of points gets within a few per cent.
    h = a.evaluate(x, y)[0]
    assert abs(math.sqrt(np.mean(h * h)) / 0.02 - 1.0) < 0.05
    assert abs(np.mean(h)) < 0.1 * 0.02


def test_rough_field_correlation_follows_the_covariance():
    # Ensemble covariance rms^2 exp(-r^2 / l^2): averaged over seeds, the covariance at lag l along
    # x is rms^2 / e, at lag 2 l rms^2 / e^4 (the spread of the average over 30 seeds x 64 modes is
    # about 0.015 rms^2).
    rms, corr = 0.03, 0.4
    x = RNG.uniform(-40, 40, 4000)
    y = RNG.uniform(-40, 40, 4000)
    ratios = {1.0: [], 2.0: []}
    for seed in range(30):
        t = parse_terrain25d(f"rough:rms={rms},correlation={corr},seed={seed}")
        h0 = t.evaluate(x, y)[0]
        for lag in ratios:
            ratios[lag].append(np.mean(h0 * t.evaluate(x + lag * corr, y)[0]) / rms ** 2)
    assert abs(np.mean(ratios[1.0]) - math.exp(-1.0)) < 0.06
    assert abs(np.mean(ratios[2.0]) - math.exp(-4.0)) < 0.06


def test_rough_gradient_is_the_derivative():
    t = parse_terrain25d("rough:rms=0.02,correlation=0.3,seed=1")
    x = RNG.uniform(-5, 5, 100)
    y = RNG.uniform(-5, 5, 100)
    _, hx, hy = t.evaluate(x, y)
    e = 1e-6
    np.testing.assert_allclose(hx, (t.evaluate(x + e, y)[0] - t.evaluate(x - e, y)[0]) / (2 * e), atol=1e-6)
    np.testing.assert_allclose(hy, (t.evaluate(x, y + e)[0] - t.evaluate(x, y - e)[0]) / (2 * e), atol=1e-6)


def _plane_grid(nx: int, ny: int, res: float, a: float, b: float, c: float) -> np.ndarray:
    i = np.arange(nx)
    j = np.arange(ny)
    return a * (i[None, :] * res) + b * (j[:, None] * res) + c


def test_heightmap_is_bilinear_and_exact_on_a_plane(tmp_path: Path):
    # A bilinear interpolant of a plane is the plane: heights and gradients exact inside the grid.
    grid = _plane_grid(40, 30, 0.05, 0.3, -0.2, 0.1)
    np.save(tmp_path / "plane.npy", grid)
    t = parse_terrain25d(f"heightmap:{tmp_path / 'plane.npy'},resolution=0.05,origin_x=-1,origin_y=0.5")
    x = RNG.uniform(-1.0, -1.0 + 39 * 0.05, 500)
    y = RNG.uniform(0.5, 0.5 + 29 * 0.05, 500)
    h, hx, hy = t.evaluate(x, y)
    np.testing.assert_allclose(h, 0.3 * (x + 1.0) - 0.2 * (y - 0.5) + 0.1, atol=1e-12)
    np.testing.assert_allclose(hx, 0.3, atol=1e-12)
    np.testing.assert_allclose(hy, -0.2, atol=1e-12)
    # Cell centre of a saddle: the mean of its four corners.
    np.savetxt(tmp_path / "saddle.csv", np.array([[0.0, 1.0], [1.0, 0.0]]), delimiter=",")
    s = parse_terrain25d(f"heightmap:{tmp_path / 'saddle.csv'},resolution=2")
    assert math.isclose(s.height(1.0, 1.0), 0.5)
    # Beyond the grid the edge continues, flat across the edge.
    h, hx, hy = t.evaluate(np.array([-5.0]), np.array([1.0]))
    assert math.isclose(h[0], -0.2 * 0.5 + 0.1, abs_tol=1e-12) and hx[0] == 0.0 and math.isclose(hy[0], -0.2)


def test_specs_combine_with_plus(tmp_path: Path):
    t = parse_terrain25d("slope:angle=10,start=0+rock:x=2,y=0,height=0.1,radius=0.3+oblique_step:height=0.05,"
                         "start=5,angle=0")
    assert len(t.components) == 3
    assert math.isclose(t.height(2.0, 0.0), 2.0 * math.tan(math.radians(10)) + 0.1)
    assert math.isclose(t.height(6.0, 3.0), 6.0 * math.tan(math.radians(10)) + 0.05)
    # A + inside a number or a file name does not split.
    assert split_spec("step:height=1e+0,start=1+flat") == ["step:height=1e+0,start=1", "flat"]
    odd = tmp_path / "a+b"
    odd.mkdir()
    np.save(odd / "m.npy", np.zeros((3, 3)))
    assert len(parse_terrain25d(f"flat+heightmap:{odd / 'm.npy'},resolution=1").components) == 2


def test_normal_is_unit_and_perpendicular_to_the_surface():
    t = parse_terrain25d("rough:rms=0.05,correlation=0.5,seed=3+rock:x=0,y=0,height=0.2,radius=1")
    x = RNG.uniform(-2, 2, 300)
    y = RNG.uniform(-2, 2, 300)
    n = t.normal(x, y)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-14)
    _, hx, hy = t.evaluate(x, y)
    # Tangents (1, 0, h_x) and (0, 1, h_y) are perpendicular to n.
    np.testing.assert_allclose(n[:, 0] + n[:, 2] * hx, 0.0, atol=1e-14)
    np.testing.assert_allclose(n[:, 1] + n[:, 2] * hy, 0.0, atol=1e-14)
    assert np.array_equal(normal_from_gradient(hx, hy), n)


def test_c_agrees_with_python_on_random_points(tmp_path: Path):
    grid = RNG.normal(0.0, 0.02, (60, 80))
    np.save(tmp_path / "g.npy", grid)
    spec = ("step:height=0.1,start=1+ditch:depth=0.1,width=0.4,start=3+oblique_step:height=0.05,start=2,angle=25"
            "+rock:x=2,y=0.25,height=0.1,radius=0.2+rough:rms=0.02,correlation=0.3,seed=4"
            f"+heightmap:{tmp_path / 'g.npy'},resolution=0.05,origin_x=-1,origin_y=-1.5")
    t = parse_terrain25d(spec)
    c = native_terrain(t)
    if c is None:
        pytest.skip("no C compiler")
    x = RNG.uniform(-3.0, 6.0, 20000)
    y = RNG.uniform(-3.0, 3.0, 20000)
    x[:50] = 1.0  # on the step's face: the higher-x side in both
    x[50:100] = np.linspace(1.8, 2.2, 50)
    y[50:100] = 0.25  # across the rock's top
    h, hx, hy = t.evaluate(x, y)
    out = c.evaluate(x, y)
    np.testing.assert_allclose(out[:, 0], h, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(out[:, 1], hx, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(out[:, 2], hy, rtol=1e-12, atol=1e-13)
    nrm = c.normals(x, y)
    np.testing.assert_allclose(nrm[:, 1:], t.normal(x, y), rtol=1e-12, atol=1e-13)
    # On the step's face both take the higher-x side (the planar profile's right-continuity).
    step_only = parse_terrain25d("step:height=0.1,start=1")
    c_step = native_terrain(step_only)
    assert c_step is not None
    assert np.all(c_step.evaluate(x[:50], y[:50])[:, 0] == 0.1) and np.all(step_only.evaluate(x[:50], y[:50])[0] == 0.1)


@pytest.mark.parametrize(("spec", "match"), [
    ("", "terrain spec is empty"),
    ("hill:x=1", "unknown terrain kind 'hill'"),
    ("flat+hill", "unknown terrain kind 'hill"),
    ("rock:x=1,y=0,height=0.1", "terrain 'rock' needs radius="),
    ("rock:x=1,y=0,height=0.1,radius=-1", "terrain 'rock': radius=-1 is out of range"),
    ("rock:x=1,y=0,height=nan,radius=1", "terrain 'rock': height=nan must be finite"),
    ("rock:x=1,y=0,height=0.1,radius=1,z=2", "terrain 'rock' has no key 'z'"),
    ("rock:x=1,x=2,y=0,height=0.1,radius=1", "terrain 'rock': key 'x' is given twice"),
    ("oblique_step:angle=85", "terrain 'oblique_step': angle=85 is out of range"),
    ("oblique_step:height=0", "terrain 'oblique_step': height=0 is out of range"),
    ("rough:rms=0.02,seed=1.5", "terrain 'rough': seed=1.5 is out of range"),
    ("rough:rms=abc", "terrain 'rough': rms='abc' is not a number"),
    ("rough:correlation=0", "terrain 'rough': correlation=0 is out of range"),
    ("heightmap:", "terrain 'heightmap' needs a file"),
    ("heightmap:/no/such.npy,resolution=0.1", "cannot read heightmap '/no/such.npy'"),
    ("heightmap:map.png,resolution=0.1", "heightmap 'map.png' must be a .npy or .csv file"),
    ("slope:angle=99", "slope angle=99 deg is out of range"),
])
def test_bad_specs_name_the_field(spec, match):
    with pytest.raises(TerrainError, match=match) as info:
        parse_terrain25d(spec)
    assert "\n" not in str(info.value)


def test_bad_heightmap_files_name_the_problem(tmp_path: Path):
    (tmp_path / "ragged.csv").write_text("0,0,0\n0,0\n")
    with pytest.raises(TerrainError, match="line 2 has 2 cells, the first row 3: not a grid"):
        load_heightmap(tmp_path / "ragged.csv")
    (tmp_path / "text.csv").write_text("0,0\n0,high\n")
    with pytest.raises(TerrainError, match="line 2: not a row of numbers"):
        load_heightmap(tmp_path / "text.csv")
    (tmp_path / "nan.csv").write_text("0,0,0\n0,0,nan\n")
    with pytest.raises(TerrainError, match=r"cell \(row 1, column 2\) is nan, not a finite number"):
        load_heightmap(tmp_path / "nan.csv")
    np.save(tmp_path / "vec.npy", np.zeros(5))
    with pytest.raises(TerrainError, match=r"must be a 2-D grid of at least 2 x 2 cells, got shape \(5,\)"):
        load_heightmap(tmp_path / "vec.npy")
    np.save(tmp_path / "row.npy", np.zeros((1, 5)))
    with pytest.raises(TerrainError, match="2-D grid of at least 2 x 2"):
        load_heightmap(tmp_path / "row.npy")
    np.save(tmp_path / "inf.npy", np.array([[0.0, np.inf], [0.0, 0.0]]))
    with pytest.raises(TerrainError, match=r"cell \(row 0, column 1\) is inf"):
        load_heightmap(tmp_path / "inf.npy")
    np.save(tmp_path / "str.npy", np.array([["a", "b"], ["c", "d"]]))
    with pytest.raises(TerrainError, match="must hold real numbers"):
        load_heightmap(tmp_path / "str.npy")
    (tmp_path / "junk.npy").write_bytes(b"not numpy at all")
    with pytest.raises(TerrainError, match=r"is not a \.npy array"):
        load_heightmap(tmp_path / "junk.npy")
    with pytest.raises(TerrainError, match="needs resolution="):
        parse_terrain25d(f"heightmap:{tmp_path / 'inf.npy'}")


def test_rough_has_its_modes():
    t = parse_terrain25d("rough:rms=0.02,correlation=0.3,seed=1")
    assert len(t.components[0].kx) == ROUGH_MODES
