"""2.5D terrain: the ground is a height field z = h(x, y), solid below, with its gradient and normal.

Frames: X forward, Y left, Z up. A terrain is a sum of components, written as specs joined by
``+`` (``flat+rock:x=2,y=0.25,height=0.08,radius=0.2``):

* the planar specs ``flat``, ``slope:``, ``step:``, ``ditch:``, ``profile:PATH.csv``
  (:mod:`..terrain`), extruded across y: h(x, y) = y_planar(x);
* ``oblique_step:height=0.1,start=1.0,angle=30``: a vertical step (height m, negative a drop)
  whose edge passes through (start, 0) and is turned by ``angle`` (deg, |angle| <= 80) from the
  y axis: the ground is raised where (x - start) cos a + y sin a >= 0, so with a > 0 the left
  wheels (y > 0) reach it first;
* ``rock:x=,y=,height=,radius=``: a smooth bump (a raised cosine of revolution), h = H (1 +
  cos(pi rho / R)) / 2 within rho < R of (x, y), continuous with its gradient everywhere;
* ``rough:rms=,correlation=,seed=``: a seeded, reproducible Gaussian random field (the random-
  phase method): h = sum_k a cos(k_k . p + phi_k) over ``ROUGH_MODES`` modes, the wave vectors
  drawn from the spectrum of the covariance rms^2 exp(-r^2 / correlation^2) (normal, standard
  deviation sqrt(2) / correlation per axis), the phases uniform, a = rms sqrt(2 / modes): the
  spatial rms of every realisation is ``rms`` and the ensemble covariance is that exponential;
  defined everywhere, smooth, with an exact gradient;
* ``heightmap:PATH,resolution=0.05[,origin_x=0][,origin_y=0]``: a grid of heights (m) from a
  ``.npy`` file (a 2-D array of real numbers) or a ``.csv`` file (rows of numbers, the same count
  in each row); cell [j, i] is the height at x = origin_x + i res, y = origin_y + j res (rows
  along y, columns along x); bilinear between the nodes; beyond the grid the edge values continue
  (the gradient across the edge is zero).

Vertical faces (step, ditch, oblique_step) are discontinuities of h: at a face the height of the
higher-x side is returned (as the planar profile's, right-continuous) and the gradient is that of
the flat on either side. A wheel that meets a face meets it with its rim (the contact of the
spatial model), not through the gradient.

Height and normal are evaluated in Python (vectorised, :meth:`Terrain25D.evaluate`) and in C
(``terrain25d.c``, the same arithmetic, on the flat array :meth:`Terrain25D.pack`); a test holds
the two equal on random points.

Every bad spec, file or cell is one line that names the field.
"""

from __future__ import annotations

import math
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import TerrainError
from .. import terrain as planar_terrain
from ..loader import clip, read_text

ROUGH_MODES = 64
"""Number of cosine modes of a ``rough`` field."""
MAX_HEIGHTMAP_CELLS = 4096 * 4096
"""Largest heightmap grid (cells)."""
MAX_HEIGHTMAP_BYTES = 256 << 20
"""Largest heightmap file (bytes): 256 MiB (a 1000 x 1000 float64 grid is 8 MB)."""
MAX_SEED = 2 ** 63 - 1
PLANAR_KINDS = ("flat", "slope", "step", "ditch", "profile")
KINDS = (*PLANAR_KINDS, "oblique_step", "rock", "rough", "heightmap")

# Component codes of the packed array (terrain25d.c): [count, (code, payload length, payload...)...].
_PROFILE, _OBLIQUE, _ROCK, _ROUGH, _HEIGHTMAP = 0, 1, 2, 3, 4


class Component:
    """One summand of a terrain: heights and gradient, vectorised, and its packed payload for C."""

    code: int
    uniform_in_y: bool = False

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def payload(self) -> np.ndarray:
        raise NotImplementedError


@dataclass(frozen=True)
class Extruded(Component):
    """A planar profile y(x) extruded across y."""

    profile: planar_terrain.Terrain
    code = _PROFILE
    uniform_in_y = True

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = self.profile
        x0 = t._p0[:, 0]
        i = np.clip(np.searchsorted(x0, x, side="right") - 1, 0, len(x0) - 1)
        h = t._p0[i, 1] + (x - x0[i]) * t._slope[i]
        return h, t._slope[i].copy(), np.zeros_like(h)

    def payload(self) -> np.ndarray:
        t = self.profile
        rows = np.column_stack([t._p0[:, 0], t._p0[:, 1], t._slope])
        return np.concatenate([[len(rows)], rows.ravel()])


@dataclass(frozen=True)
class ObliqueStep(Component):
    height_m: float
    start_m: float
    angle_rad: float
    code = _OBLIQUE

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        h = np.where((x - self.start_m) * c + y * s >= 0.0, self.height_m, 0.0)
        return h, np.zeros_like(h), np.zeros_like(h)

    def payload(self) -> np.ndarray:
        return np.array([self.height_m, self.start_m, math.cos(self.angle_rad), math.sin(self.angle_rad)])


@dataclass(frozen=True)
class Rock(Component):
    x_m: float
    y_m: float
    height_m: float
    radius_m: float
    code = _ROCK

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        dx, dy = x - self.x_m, y - self.y_m
        rho = np.sqrt(dx * dx + dy * dy)
        inside = rho < self.radius_m
        k = math.pi / self.radius_m
        h = np.where(inside, 0.5 * self.height_m * (1.0 + np.cos(k * rho)), 0.0)
        # dh/drho = -H k sin(k rho) / 2; the gradient is dh/drho (dx, dy) / rho (0 at the top).
        g = np.where(inside & (rho > 0.0), -0.5 * self.height_m * k * np.sin(k * rho) / np.where(rho > 0.0, rho, 1.0),
                     0.0)
        return h, g * dx, g * dy

    def payload(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.height_m, self.radius_m])


@dataclass(frozen=True)
class Rough(Component):
    rms_m: float
    correlation_m: float
    seed: int
    kx: np.ndarray = field(init=False, repr=False, compare=False)
    ky: np.ndarray = field(init=False, repr=False, compare=False)
    phase: np.ndarray = field(init=False, repr=False, compare=False)
    amplitude_m: float = field(init=False, repr=False, compare=False)
    code = _ROUGH

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.seed)
        k = rng.normal(0.0, math.sqrt(2.0) / self.correlation_m, size=(ROUGH_MODES, 2))
        object.__setattr__(self, "kx", k[:, 0].copy())
        object.__setattr__(self, "ky", k[:, 1].copy())
        object.__setattr__(self, "phase", rng.uniform(0.0, 2.0 * math.pi, size=ROUGH_MODES))
        object.__setattr__(self, "amplitude_m", self.rms_m * math.sqrt(2.0 / ROUGH_MODES))

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xf, yf = np.ravel(x), np.ravel(y)
        h, hx, hy = np.empty(len(xf)), np.empty(len(xf)), np.empty(len(xf))
        a = self.amplitude_m
        for lo in range(0, len(xf), 8192):  # (points x modes) blocks
            sl = slice(lo, lo + 8192)
            arg = np.outer(xf[sl], self.kx) + np.outer(yf[sl], self.ky) + self.phase
            s = a * np.sin(arg)
            h[sl] = (a * np.cos(arg)).sum(axis=1)
            hx[sl] = -(s * self.kx).sum(axis=1)
            hy[sl] = -(s * self.ky).sum(axis=1)
        shape = np.shape(x)
        return h.reshape(shape), hx.reshape(shape), hy.reshape(shape)

    def payload(self) -> np.ndarray:
        modes = np.column_stack([self.kx, self.ky, self.phase])
        return np.concatenate([[ROUGH_MODES, self.amplitude_m], modes.ravel()])


@dataclass(frozen=True)
class Heightmap(Component):
    """A grid z[j, i] at x = origin_x + i res, y = origin_y + j res; bilinear; edges continue beyond."""

    grid: np.ndarray = field(repr=False, compare=False)
    resolution_m: float
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0
    source: str = ""
    code = _HEIGHTMAP

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        z = self.grid
        ny, nx = z.shape
        inv = 1.0 / self.resolution_m
        fx = (x - self.origin_x_m) * inv
        fy = (y - self.origin_y_m) * inv
        in_x = (fx > 0.0) & (fx < nx - 1)
        in_y = (fy > 0.0) & (fy < ny - 1)
        fx = np.clip(fx, 0.0, nx - 1.0)
        fy = np.clip(fy, 0.0, ny - 1.0)
        i = np.minimum(np.floor(fx).astype(np.int64), nx - 2)
        j = np.minimum(np.floor(fy).astype(np.int64), ny - 2)
        t = fx - i
        u = fy - j
        z00, z10, z01, z11 = z[j, i], z[j, i + 1], z[j + 1, i], z[j + 1, i + 1]
        h = (1.0 - u) * ((1.0 - t) * z00 + t * z10) + u * ((1.0 - t) * z01 + t * z11)
        hx = np.where(in_x, ((1.0 - u) * (z10 - z00) + u * (z11 - z01)) * inv, 0.0)
        hy = np.where(in_y, ((1.0 - t) * (z01 - z00) + t * (z11 - z10)) * inv, 0.0)
        return h, hx, hy

    def payload(self) -> np.ndarray:
        ny, nx = self.grid.shape
        head = [nx, ny, self.origin_x_m, self.origin_y_m, 1.0 / self.resolution_m]
        return np.concatenate([head, self.grid.ravel()])


@dataclass(frozen=True)
class Terrain25D:
    """A height field: the sum of its components (module docstring)."""

    components: tuple[Component, ...]
    spec: str = ""

    @property
    def uniform_in_y(self) -> bool:
        """True when every component is a planar profile extruded across y."""
        return all(c.uniform_in_y for c in self.components)

    def evaluate(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Height h (m) and gradient (dh/dx, dh/dy) at points (x, y), broadcast together."""
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        h = np.zeros(xa.shape)
        hx = np.zeros(xa.shape)
        hy = np.zeros(xa.shape)
        for comp in self.components:
            a, b, c = comp.evaluate(xa, ya)
            h += a
            hx += b
            hy += c
        return h, hx, hy

    def height(self, x: float, y: float) -> float:
        return float(self.evaluate(x, y)[0])

    def normal(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Outward unit normal (-h_x, -h_y, 1) / |.| at (x, y): shape (..., 3)."""
        _, hx, hy = self.evaluate(x, y)
        return normal_from_gradient(hx, hy)

    def pack(self) -> np.ndarray:
        """The flat float64 array ``terrain25d.c`` reads: [count, (code, length, payload...)...]."""
        parts: list[np.ndarray] = [np.array([len(self.components)], dtype=float)]
        for comp in self.components:
            data = np.asarray(comp.payload(), dtype=float)
            parts.append(np.array([comp.code, len(data)], dtype=float))
            parts.append(data)
        return np.ascontiguousarray(np.concatenate(parts))


def normal_from_gradient(hx: np.ndarray, hy: np.ndarray) -> np.ndarray:
    """Unit normal (-h_x, -h_y, 1) / sqrt(1 + h_x^2 + h_y^2) of a height field, shape (..., 3)."""
    inv = 1.0 / np.sqrt(1.0 + hx * hx + hy * hy)
    return np.stack([-hx * inv, -hy * inv, inv], axis=-1)


# --------------------------------------------------------------------------- specs
_NUMBER_KEYS: dict[str, dict[str, float | None]] = {
    "oblique_step": {"height": 0.1, "start": 1.0, "angle": 30.0},
    "rock": {"x": None, "y": None, "height": None, "radius": None},
    "rough": {"rms": 0.02, "correlation": 0.3, "seed": 0.0},
    "heightmap": {"resolution": None, "origin_x": 0.0, "origin_y": 0.0},
}
_KIND_AT = re.compile(r"\s*[A-Za-z_]+\s*(?::|$)")


def split_spec(spec: str) -> list[str]:
    """The component specs of ``a+b+c``: a ``+`` starts a new one only before a word followed by
    ``:`` or the end (a kind's name), so ``1e+3`` and file names such as ``a+b/map.npy`` stay whole."""
    pieces = spec.split("+")
    out = [pieces[0]]
    for piece in pieces[1:]:
        if _KIND_AT.match(piece):
            out.append(piece)
        else:
            out[-1] += "+" + piece
    return out


def _values(kind: str, items: list[str]) -> dict[str, float]:
    """``key=value`` items of a kind as numbers (every key once, known, finite; required ones given)."""
    defaults = _NUMBER_KEYS[kind]
    values: dict[str, float] = {}
    for item in items:
        key, eq, raw = item.partition("=")
        key = key.strip()
        if not eq:
            raise TerrainError(f"terrain '{kind}': expected key=value, got '{clip(item)}'")
        if key not in defaults:
            raise TerrainError(f"terrain '{kind}' has no key '{clip(key)}'; allowed: {', '.join(defaults)}")
        if key in values:
            raise TerrainError(f"terrain '{kind}': key '{key}' is given twice")
        try:
            value = float(raw)
        except ValueError:
            raise TerrainError(f"terrain '{kind}': {key}={clip(raw.strip())!r} is not a number") from None
        if not math.isfinite(value):
            raise TerrainError(f"terrain '{kind}': {key}={clip(raw.strip())} must be finite")
        values[key] = value
    for key, default in defaults.items():
        if key not in values:
            if default is None:
                raise TerrainError(f"terrain '{kind}' needs {key}=")
            values[key] = default
    return values


def _check(kind: str, key: str, value: float, ok: bool, allowed: str) -> None:
    if not ok:
        raise TerrainError(f"terrain '{kind}': {key}={value:g} is out of range: use {allowed}")


def _component(text: str) -> Component:
    kind, _, rest = text.strip().partition(":")
    kind = kind.strip()
    if kind not in KINDS:
        raise TerrainError(f"unknown terrain kind '{clip(kind)}'; allowed: {', '.join(KINDS)}")
    if kind in PLANAR_KINDS:
        return Extruded(planar_terrain.parse_terrain(text))
    if kind == "heightmap":
        return _heightmap_spec(rest)
    v = _values(kind, [item for item in rest.split(",") if item.strip()] if rest.strip() else [])
    lim = planar_terrain.START_LIMIT_M
    if kind == "oblique_step":
        _check(kind, "height", v["height"], v["height"] != 0.0 and abs(v["height"]) <= 2.0, "0 < |height| <= 2 (m)")
        _check(kind, "start", v["start"], abs(v["start"]) <= lim, f"|start| <= {lim:g} (m)")
        _check(kind, "angle", v["angle"], abs(v["angle"]) <= 80.0, "|angle| <= 80 (deg)")
        return ObliqueStep(v["height"], v["start"], math.radians(v["angle"]))
    if kind == "rock":
        _check(kind, "x", v["x"], abs(v["x"]) <= lim, f"|x| <= {lim:g} (m)")
        _check(kind, "y", v["y"], abs(v["y"]) <= lim, f"|y| <= {lim:g} (m)")
        _check(kind, "height", v["height"], 0.0 < v["height"] <= 2.0, "0 < height <= 2 (m)")
        _check(kind, "radius", v["radius"], 0.0 < v["radius"] <= 20.0, "0 < radius <= 20 (m)")
        return Rock(v["x"], v["y"], v["height"], v["radius"])
    _check(kind, "rms", v["rms"], 0.0 < v["rms"] <= 1.0, "0 < rms <= 1 (m)")
    _check(kind, "correlation", v["correlation"], 0.01 <= v["correlation"] <= 100.0, "0.01 <= correlation <= 100 (m)")
    seed = v["seed"]
    _check(kind, "seed", seed, seed == int(seed) and 0 <= seed <= MAX_SEED, f"a whole number 0 ... {MAX_SEED}")
    return Rough(v["rms"], v["correlation"], int(seed))


def _heightmap_spec(rest: str) -> Heightmap:
    """``PATH[,resolution=R][,origin_x=X][,origin_y=Y]``: the trailing key=value items are options."""
    items = rest.split(",")
    options: list[str] = []
    while len(items) > 1 and re.match(r"\s*(resolution|origin_x|origin_y)\s*=", items[-1]):
        options.insert(0, items.pop())
    path = ",".join(items).strip()
    if not path:
        raise TerrainError("terrain 'heightmap' needs a file: heightmap:PATH.npy,resolution=0.05")
    v = _values("heightmap", options)
    _check("heightmap", "resolution", v["resolution"], 1e-4 <= v["resolution"] <= 100.0,
           "1e-4 <= resolution <= 100 (m)")
    for key in ("origin_x", "origin_y"):
        _check("heightmap", key, v[key], abs(v[key]) <= planar_terrain.EXTENT_M, f"|{key}| <= "
               f"{planar_terrain.EXTENT_M:g} (m)")
    grid = load_heightmap(path)
    return Heightmap(grid, v["resolution"], v["origin_x"], v["origin_y"], source=path)


def load_heightmap(path: str | Path) -> np.ndarray:
    """A heightmap grid (m) from a .npy or .csv file: 2-D, at least 2 x 2, every cell a finite number."""
    path = Path(path)
    name = clip(str(path), 400)
    suffix = path.suffix.lower()
    if suffix not in (".npy", ".csv"):
        raise TerrainError(f"heightmap '{name}' must be a .npy or .csv file")
    if suffix == ".csv":
        grid = _csv_grid(path, name)
    else:
        grid = _npy_grid(path, name)
    if grid.ndim != 2 or grid.shape[0] < 2 or grid.shape[1] < 2:
        raise TerrainError(f"heightmap '{name}' must be a 2-D grid of at least 2 x 2 cells, got shape {grid.shape}")
    if grid.size > MAX_HEIGHTMAP_CELLS:
        raise TerrainError(f"heightmap '{name}' has {grid.size} cells, more than {MAX_HEIGHTMAP_CELLS}")
    bad = ~np.isfinite(grid)
    if bad.any():
        j, i = (int(k) for k in np.argwhere(bad)[0])
        raise TerrainError(f"heightmap '{name}' cell (row {j}, column {i}) is {grid[j, i]}, not a finite number")
    big = np.abs(grid) > planar_terrain.EXTENT_M
    if big.any():
        j, i = (int(k) for k in np.argwhere(big)[0])
        raise TerrainError(f"heightmap '{name}' cell (row {j}, column {i}) = {grid[j, i]:g} m is outside "
                           f"|z| <= {planar_terrain.EXTENT_M:g} m")
    return np.ascontiguousarray(grid, dtype=float)


def _npy_grid(path: Path, name: str) -> np.ndarray:
    try:
        info = os.stat(path)
    except OSError as exc:
        raise TerrainError(f"cannot read heightmap '{name}': {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise TerrainError(f"heightmap '{name}' is not a regular file")
    if info.st_size > MAX_HEIGHTMAP_BYTES:
        raise TerrainError(f"heightmap '{name}' is {info.st_size} bytes, over the limit of {MAX_HEIGHTMAP_BYTES}")
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise TerrainError(f"heightmap '{name}' is not a .npy array: {clip(str(exc), 80)}") from None
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "iuf":
        kind = arr.dtype if isinstance(arr, np.ndarray) else type(arr).__name__
        raise TerrainError(f"heightmap '{name}' must hold real numbers, got {kind}")
    return arr.astype(float)


def _csv_grid(path: Path, name: str) -> np.ndarray:
    text = read_text(path, "heightmap", MAX_HEIGHTMAP_BYTES, TerrainError)
    rows: list[list[float]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = line.split(",")
        try:
            row = [float(c) for c in cells]
        except ValueError:
            raise TerrainError(f"heightmap '{name}' line {lineno}: not a row of numbers: {clip(line)!r}") from None
        if rows and len(row) != len(rows[0]):
            raise TerrainError(f"heightmap '{name}' line {lineno} has {len(row)} cells, the first row "
                               f"{len(rows[0])}: not a grid")
        rows.append(row)
        if len(rows) * len(row) > MAX_HEIGHTMAP_CELLS:
            raise TerrainError(f"heightmap '{name}' has more than {MAX_HEIGHTMAP_CELLS} cells")
    return np.array(rows, dtype=float) if rows else np.zeros((0, 0))


def parse_terrain25d(spec: str) -> Terrain25D:
    """A 2.5D terrain from its spec (grammar in the module docstring)."""
    if not isinstance(spec, str) or not spec.strip():
        raise TerrainError("terrain spec is empty; e.g. flat, slope:angle=30, rock:x=2,y=0.25,height=0.1,radius=0.2")
    return Terrain25D(tuple(_component(part) for part in split_spec(spec.strip())), spec=spec.strip())
