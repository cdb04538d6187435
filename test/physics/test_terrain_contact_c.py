"""The terrain contact in C (physics/terrain_contact.c, what the C engine calls) and in Python
(``terrain_contact_function``, what the Python engine calls) agree on dense grids of points
around every kind of profile, the corners and the faces included."""

from __future__ import annotations

import ctypes
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from rocker_bogie_sim.physics.bondgraph.native import CFLAGS, compile_c, compiler
from rocker_bogie_sim.physics.rover_model import terrain_contact_c, terrain_contact_function, terrain_segments
from rocker_bogie_sim.physics.terrain import Terrain, ditch, profile, slope, step

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")

WRAPPER = """
void rb_contacts(const double* T, int nT, const double* p, int n, double* o) {
    for (int i = 0; i < n; ++i) terrain_contact(T, nT, p[2 * i], p[2 * i + 1], o + 6 * i);
}
"""
FACES_CSV = "x,y\n-1.0,0.0\n0.5,0.0\n0.5,0.15\n0.8,0.15\n1.0,0.05\n1.0,-0.1\n1.3,-0.1\n1.3,0.0\n1.6,0.3\n2.5,0.3\n"
"""Vertical faces up and down, a face between two slopes, a ditch with a slope out of it."""


@pytest.fixture(scope="module")
def c_contacts(tmp_path_factory: pytest.TempPathFactory):
    folder = tmp_path_factory.mktemp("contact")
    src = folder / "contact.c"
    src.write_text(terrain_contact_c() + WRAPPER)
    cc = compiler()
    assert cc is not None
    proc = compile_c(cc, src, folder / "contact.so", (*CFLAGS, "-Werror"))
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    fn = ctypes.CDLL(str(folder / "contact.so")).rb_contacts
    fn.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p]
    fn.restype = None

    def contacts(terrain: Terrain, points: np.ndarray) -> np.ndarray:
        seg = np.ascontiguousarray(terrain_segments(terrain))
        pts = np.ascontiguousarray(points, dtype=float)
        out = np.empty((len(pts), 6))
        fn(seg.ctypes.data, len(seg) // 7, pts.ctypes.data, len(pts), out.ctypes.data)
        return out

    return contacts


def _points(terrain: Terrain, nx: int, ny: int) -> np.ndarray:
    """A grid over the profile (above it and inside the solid), every vertex with points a hair
    around it, points on each face and on the bisectors of the corners, and far points."""
    v = terrain.vertices
    xs = np.linspace(v[0, 0] - 0.6, v[-1, 0] + 0.6, nx)
    ys = np.linspace(v[:, 1].min() - 0.3, v[:, 1].max() + 0.6, ny)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    near = []
    for px, py in v:
        for r in (0.0, 1e-13, 1e-9, 1e-4, 0.05, 0.1):
            for k in range(16):
                a = 2.0 * math.pi * k / 16
                near.append((px + r * math.cos(a), py + r * math.sin(a)))
    for (ax, ay), (bx, by) in itertools.pairwise(v.tolist()):
        for s in np.linspace(0.0, 1.0, 11):
            near.append((ax + s * (bx - ax), ay + s * (by - ay)))
    far = [(v[0, 0], v[:, 1].max() + 3.0), (v[-1, 0] + 5.0, v[-1, 1] - 2.0)]
    return np.vstack([grid, np.array(near), np.array(far)])


def _profile(tmp_path: Path, name: str, text: str) -> Terrain:
    path = tmp_path / name
    path.write_text(text)
    return profile(path)


def _rough_csv() -> str:
    """More segments (120) than the C query caches from its first pass (64)."""
    xs = np.linspace(0.0, 6.0, 121)
    ys = 0.04 * np.sin(7.0 * xs) + 0.02 * np.sign(np.sin(23.0 * xs))
    return "x,y\n" + "".join(f"{x!r},{y!r}\n" for x, y in zip(xs.tolist(), ys.tolist(), strict=True))


@pytest.mark.parametrize("kind", ["step", "drop", "ditch", "slope", "slope_down", "faces", "rough"])
def test_c_and_python_contacts_agree_on_a_dense_grid(kind: str, c_contacts, tmp_path: Path):
    terrains = {"step": lambda: step(0.1, 1.0), "drop": lambda: step(-0.15, 1.0),
                "ditch": lambda: ditch(0.1, 0.4, 1.0), "slope": lambda: slope(30.0, 1.0),
                "slope_down": lambda: slope(-20.0, 0.5), "faces": lambda: _profile(tmp_path, "faces.csv", FACES_CSV),
                "rough": lambda: _profile(tmp_path, "rough.csv", _rough_csv())}
    terrain = terrains[kind]()
    pts = _points(terrain, *((61, 31) if kind == "rough" else (181, 101)))
    py = terrain_contact_function(terrain)
    ref = np.array([py(x, y) for x, y in pts.tolist()])
    got = c_contacts(terrain, pts)
    np.testing.assert_allclose(got, ref, rtol=0.0, atol=1e-12)
    # The grid reaches every case: inside the solid, a second contact, and none.
    assert (ref[:, 0] < 0.0).any() and (ref[:, 3] < 1e3).any() and (ref[:, 3] == 1e3).any()
