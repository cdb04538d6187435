"""Planar terrain: a piecewise-linear ground profile y(x), solid below, with vertical faces.

Every terrain (flat, slope, step, ditch, CSV profile) is a polyline of vertices with x
non-decreasing; equal consecutive x make a vertical face. The first and last segments are
extended as rays, so a slope keeps rising forever and a flat stays flat.

Conventions (errata): the contact angle alpha is the direction of the outward contact
normal n = (-sin alpha, cos alpha); the tangent is t = (cos alpha, sin alpha); the contact
point is the wheel centre minus r n. A wheel on a vertical face facing +X has alpha = 90 deg.

Spec grammar (CLI and node parameter): ``flat``, ``slope:angle=30,start=1.0`` (deg, m),
``step:height=0.1,start=1.0``, ``ditch:depth=0.1,width=0.4,start=1.0``, ``profile:PATH.csv``,
``rough:rms=0.02,correlation=0.3,seed=0,length=6`` (m; seeded random ground, :func:`rough`).
A key may appear once; ``start`` is within +-``START_LIMIT_M``.

Extent: every vertex lies within |x|, |y| <= ``EXTENT_M`` (10 km), and the end rays reach
``_RAY_M`` beyond the first and last vertex. A profile CSV is read by ``loader.read_csv_rows``
(UTF-8, at most 1 MiB and 10,000 lines).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import TerrainError
from .loader import clip, read_csv_rows

EXTENT_M = 1.0e4
"""Every terrain vertex lies within |x|, |y| <= EXTENT_M (m)."""
START_LIMIT_M = 1.0e3
"""``start`` of a slope, step or ditch: within +-START_LIMIT_M (m), as the rover's start x."""
_RAY_M = 1.0e4
"""Length (m) by which the end segments are extended: the rays of the profile."""
_TIE_M = 1e-7
"""Two contact features closer than this to the same wheel count as touching together."""


@dataclass(frozen=True)
class Contact:
    """Contact of a wheel (circle) with the profile."""

    point: np.ndarray  # closest point on the profile (m)
    normal: np.ndarray  # outward unit normal, from the profile towards the wheel centre
    angle_rad: float  # contact angle alpha: n = (-sin alpha, cos alpha)
    gap_m: float  # signed distance from the wheel rim to the ground; < 0 is penetration


@dataclass(frozen=True)
class Terrain:
    """A ground profile. ``vertices`` is (n, 2), n >= 2, x non-decreasing (m)."""

    vertices: np.ndarray
    spec: str = "profile"
    _p0: np.ndarray = field(init=False, repr=False, compare=False)
    _p1: np.ndarray = field(init=False, repr=False, compare=False)
    _slope: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 2:
            raise TerrainError(f"terrain needs at least two (x, y) vertices, got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise TerrainError("terrain vertices must be finite numbers")
        if np.any(np.abs(v) > EXTENT_M):
            i = int(np.argmax(np.any(np.abs(v) > EXTENT_M, axis=1)))
            raise TerrainError(f"terrain vertex {i} ({v[i, 0]:g}, {v[i, 1]:g}) is outside the terrain's extent "
                               f"|x|, |y| <= {EXTENT_M:g} m")
        if np.any(np.diff(v[:, 0]) < 0):
            i = int(np.argmax(np.diff(v[:, 0]) < 0)) + 1
            raise TerrainError(f"terrain x must not decrease: vertex {i} has x = {v[i, 0]} after {v[i - 1, 0]}")
        # Drop repeated vertices, which would make zero-length segments.
        keep = np.ones(len(v), dtype=bool)
        keep[1:] = np.any(np.diff(v, axis=0) != 0.0, axis=1)
        v = v[keep]
        if len(v) < 2:
            raise TerrainError("terrain needs two distinct vertices")
        for end in (0, -1):
            d = v[end + 1 if end == 0 else -1] - v[end if end == 0 else -2]
            if d[0] <= 0.0:
                raise TerrainError("the first and last terrain segments must not be vertical")
        first_dir = (v[1] - v[0]) / np.hypot(*(v[1] - v[0]))
        last_dir = (v[-1] - v[-2]) / np.hypot(*(v[-1] - v[-2]))
        ext = np.vstack([v[0] - _RAY_M * first_dir, v[1:-1], v[-1] + _RAY_M * last_dir]) if len(v) > 2 else \
            np.vstack([v[0] - _RAY_M * first_dir, v[-1] + _RAY_M * last_dir])
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "_p0", ext[:-1].copy())
        object.__setattr__(self, "_p1", ext[1:].copy())
        d = np.diff(ext, axis=0)
        object.__setattr__(self, "_slope", np.divide(d[:, 1], d[:, 0], out=np.zeros(len(d)), where=d[:, 0] > 0.0))

    # ----------------------------------------------------------------- profile
    def _segment_at(self, x: float) -> int:
        """Index of the non-vertical segment with x0 <= x < x1 (right-continuous at faces)."""
        x0, x1 = self._p0[:, 0], self._p1[:, 0]
        hits = np.nonzero((x0 <= x) & (x < x1))[0]
        if len(hits) == 0:
            raise TerrainError(f"x = {x} m is outside the terrain, which ends {_RAY_M:g} m beyond its first and "
                               f"last vertex: [{x0[0]:g}, {x1[-1]:g}] m")
        return int(hits[-1])

    def height(self, x: float) -> float:
        """Ground height y(x) (m). At a vertical face the value right of it is returned."""
        i = self._segment_at(x)
        p0, p1 = self._p0[i], self._p1[i]
        s = (x - p0[0]) / (p1[0] - p0[0])
        return float(p0[1] + s * (p1[1] - p0[1]))

    def heights(self, x: np.ndarray) -> np.ndarray:
        """:meth:`height` of an array of x (m), vectorised; beyond the ends, the end rays' lines."""
        x0 = self._p0[:, 0]
        i = np.clip(np.searchsorted(x0, x, side="right") - 1, 0, len(x0) - 1)
        return self._p0[i, 1] + (x - x0[i]) * self._slope[i]

    def slope_angle(self, x: float) -> float:
        """Ground slope angle at x (rad, counter-clockwise from +X)."""
        i = self._segment_at(x)
        d = self._p1[i] - self._p0[i]
        return float(math.atan2(d[1], d[0]))

    # ----------------------------------------------------------------- wheels
    def _closest(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest point on every segment to p, and the distances: ((m, 2), (m,))."""
        d = self._p1 - self._p0
        t = np.einsum("ij,ij->i", p - self._p0, d) / np.einsum("ij,ij->i", d, d)
        q = self._p0 + np.clip(t, 0.0, 1.0)[:, None] * d
        return q, np.hypot(p[0] - q[:, 0], p[1] - q[:, 1])

    def is_below(self, p: np.ndarray) -> bool:
        """True if the point is inside the solid (strictly below the profile)."""
        return bool(p[1] < self.height(float(p[0])))

    def signed_distance(self, p: np.ndarray) -> float:
        """Distance (m) from a point to the profile; negative inside the solid."""
        p = np.asarray(p, dtype=float)
        _, dist = self._closest(p)
        dmin = float(dist.min())
        return -dmin if self.is_below(p) else dmin

    def contact(self, center: np.ndarray, radius_m: float) -> Contact:
        """Contact of a wheel of radius r centred at ``center`` with the profile.

        The contact is at the closest point of the profile. When two features touch the
        wheel together (a wheel in a corner, against a wall and on the floor), the one with
        the steeper normal (the obstacle) is taken.
        """
        c = np.asarray(center, dtype=float)
        q, dist = self._closest(c)
        inside = self.is_below(c)
        dmin = float(dist.min())
        best = int(np.argmin(dist))
        ties = np.nonzero(dist <= dmin + _TIE_M)[0]
        if len(ties) > 1:
            best_angle = -1.0
            for i in ties:
                n_i = self._normal(c, q[i], int(i), inside)
                a_i = abs(math.atan2(-n_i[0], n_i[1]))
                if a_i > best_angle + 1e-12:
                    best, best_angle = int(i), a_i
        n = self._normal(c, q[best], best, inside)
        gap = (-dmin if inside else dmin) - radius_m
        return Contact(point=q[best].copy(), normal=n, angle_rad=math.atan2(-n[0], n[1]), gap_m=gap)

    def _normal(self, c: np.ndarray, q: np.ndarray, seg: int, inside: bool) -> np.ndarray:
        diff = c - q
        norm = float(np.hypot(*diff))
        if norm > 1e-12:
            n = diff / norm
            return -n if inside else n
        d = self._p1[seg] - self._p0[seg]
        n = np.array([-d[1], d[0]]) / float(np.hypot(*d))
        return n

    def gap(self, center: np.ndarray, radius_m: float) -> float:
        """Signed rim clearance (m): distance from centre to ground minus r; < 0 penetrates."""
        return self.signed_distance(center) - radius_m

    def gaps(self, px: np.ndarray, py: np.ndarray, radius_m: float) -> np.ndarray:
        """:meth:`gap` of many centres at once (arrays of x and y, m), vectorised over the segments
        with the same arithmetic as :meth:`gap`."""
        p0, p1 = self._p0, self._p1
        d = p1 - p0
        dd = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
        x, y = px[:, None], py[:, None]
        t = np.clip(((x - p0[None, :, 0]) * d[None, :, 0] + (y - p0[None, :, 1]) * d[None, :, 1]) / dd[None, :],
                    0.0, 1.0)
        dist = np.hypot(x - (p0[None, :, 0] + t * d[None, :, 0]), y - (p0[None, :, 1] + t * d[None, :, 1])).min(axis=1)
        inside = (p0[None, :, 0] <= x) & (x < p1[None, :, 0])
        if not np.all(inside.any(axis=1)):
            bad = float(px[~inside.any(axis=1)][0])
            self._segment_at(bad)  # raises the TerrainError naming x
        seg = inside.shape[1] - 1 - np.argmax(inside[:, ::-1], axis=1)  # the last segment holding x
        s = (px - p0[seg, 0]) / (p1[seg, 0] - p0[seg, 0])
        height = p0[seg, 1] + s * (p1[seg, 1] - p0[seg, 1])
        return np.where(py < height, -dist, dist) - radius_m

    def gap_function(self, radius_m: float) -> Callable[[float, float], float]:
        """:meth:`gap` of a centre (x, y) as a plain-float function (no arrays): the same closest point
        and inside test, for the searches that call it thousands of times (settling)."""
        raw = [(float(a[0]), float(a[1]), float(b[0] - a[0]), float(b[1] - a[1]))
               for a, b in zip(self._p0, self._p1, strict=True)]
        segs = [(ax, ay, dx, dy, dx * dx + dy * dy) for ax, ay, dx, dy in raw]
        spans = [(float(a[0]), float(b[0]), float(a[1]), float(b[1])) for a, b in zip(self._p0, self._p1, strict=True)]
        first, last = spans[0][0], spans[-1][1]
        hypot, np_hypot, r = math.hypot, np.hypot, float(radius_m)

        starts = [seg[0] for seg in segs]
        n_seg = len(segs)

        def gap(px: float, py: float) -> float:
            # The segments in x order, outward from the last one starting at or left of px; a side stops
            # where the horizontal distance to a segment's span alone exceeds the best so far (ties to the
            # lower index: the result of a scan in index order).
            best, bx, by, bi = math.inf, 0.0, 0.0, -1
            i0 = max(0, bisect.bisect_right(starts, px) - 1)
            for rng in (range(i0, -1, -1), range(i0 + 1, n_seg)):
                for i in rng:
                    ax, ay, dx, dy, dd = segs[i]
                    h = ax - px if px < ax else (px - ax - dx if px > ax + dx else 0.0)
                    if h > best * (1.0 + 1e-9):
                        break
                    t = ((px - ax) * dx + (py - ay) * dy) / dd
                    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                    ex, ey = px - (ax + t * dx), py - (ay + t * dy)
                    d = hypot(ex, ey)
                    if d < best or (d == best and i < bi):
                        best, bx, by, bi = d, ex, ey, i
            best = float(np_hypot(bx, by))  # numpy's hypot, as gap (math.hypot can differ in the last bit)
            if not first <= px < last:
                raise TerrainError(f"x = {px} m is outside the terrain, which ends {_RAY_M:g} m beyond its first "
                                   f"and last vertex: [{first:g}, {last:g}] m")
            height = 0.0
            for k in range(max(0, bisect.bisect_right(starts, px) - 1), -1, -1):  # the last span holding px
                x0, x1, y0, y1 = spans[k]
                if x0 <= px < x1:
                    height = y0 + (px - x0) / (x1 - x0) * (y1 - y0)
                    break
                if x1 < px - 1e-9 * max(1.0, abs(px)):
                    break
            return (-best if py < height else best) - r

        return gap

    def center_height(self, x: float, radius_m: float) -> float:
        """Lowest centre height (m) of a wheel at x that does not penetrate the ground.

        This is the upper envelope of the profile dilated by r: offset segments and the
        circles of radius r around the vertices. A wheel lowered from above at x rests here.
        """
        r = radius_m
        best = -math.inf
        d = self._p1 - self._p0
        length = np.hypot(d[:, 0], d[:, 1])
        nx, ny = -d[:, 1] / length, d[:, 0] / length
        for i in range(len(self._p0)):
            if d[i, 0] <= 0.0:
                continue  # vertical faces add nothing that their end vertices do not
            a0 = self._p0[i] + r * np.array([nx[i], ny[i]])
            a1 = self._p1[i] + r * np.array([nx[i], ny[i]])
            if a0[0] <= x <= a1[0]:
                best = max(best, float(a0[1] + (x - a0[0]) / (a1[0] - a0[0]) * (a1[1] - a0[1])))
        for vx, vy in self.vertices:
            dx = x - vx
            if abs(dx) <= r:
                best = max(best, float(vy + math.sqrt(r * r - dx * dx)))
        if best == -math.inf:
            raise TerrainError(f"x = {x} m is outside the terrain's extent")
        return best

    def extent(self) -> tuple[float, float]:
        """x of the terrain's two ends (m): the ends of its rays, ``_RAY_M`` beyond the first and last vertex."""
        return float(self._p0[0, 0]), float(self._p1[-1, 0])

    def x_range(self) -> tuple[float, float]:
        """x of the first and last vertex (m): where the profile has features."""
        return float(self.vertices[0, 0]), float(self.vertices[-1, 0])


# --------------------------------------------------------------------- factories
def closest_on_segment(px: float, py: float, seg: tuple[float, ...]) -> tuple[float, float, float, int]:
    """The closest point (qx, qy) of a contact segment (a, d, 1 / |d|^2, unit normal: its first seven
    numbers, as ``terrain_contact.c`` packs them) to (px, py), its squared distance, and where it lies:
    0 inside, 1 at the start vertex, 2 at the end vertex. The same arithmetic as the C contacts'."""
    ax, ay, dx, dy, inv, snx, sny = seg[:7]
    t = ((px - ax) * dx + (py - ay) * dy) * inv
    end = 0
    if t <= 0.0 or t >= 1.0:
        t = 0.0 if t < 0.0 else 1.0
        end = 1 if t == 0.0 else 2
        qx = ax + t * dx
        qy = ay + t * dy
    else:
        # Foot of the perpendicular from the normal component: a + t d would lose the last digits
        # for long segments (|a| ~ 1e4 m), a noise that stalls adaptive steps.
        h = (px - ax) * snx + (py - ay) * sny
        qx = px - h * snx
        qy = py - h * sny
    return qx, qy, (px - qx) * (px - qx) + (py - qy) * (py - qy), end


def _check_start(kind: str, start_m: float) -> None:
    if not abs(start_m) <= START_LIMIT_M:
        raise TerrainError(f"{kind} start={start_m:g} m is out of range: use |start| <= {START_LIMIT_M:g}")


def flat() -> Terrain:
    return Terrain(np.array([[0.0, 0.0], [1.0, 0.0]]), spec="flat")


def slope(angle_deg: float = 30.0, start_m: float = 1.0) -> Terrain:
    """Flat ground up to ``start_m``, then a uniform incline of ``angle_deg`` (negative: down)."""
    if not -60.0 <= angle_deg <= 60.0 or angle_deg == 0.0:
        raise TerrainError(f"slope angle={angle_deg:g} deg is out of range: use -60 <= angle <= 60, not 0")
    _check_start("slope", start_m)
    a = math.radians(angle_deg)
    v = np.array([[start_m - 1.0, 0.0], [start_m, 0.0], [start_m + math.cos(a), math.sin(a)]])
    return Terrain(v, spec=f"slope:angle={angle_deg:g},start={start_m:g}")


def step(height_m: float = 0.1, start_m: float = 1.0) -> Terrain:
    """A vertical step of ``height_m`` (negative: a drop) at ``start_m``."""
    if height_m == 0.0 or abs(height_m) > 2.0:
        raise TerrainError(f"step height={height_m:g} m is out of range: use 0 < |height| <= 2")
    _check_start("step", start_m)
    v = np.array([[start_m - 1.0, 0.0], [start_m, 0.0], [start_m, height_m], [start_m + 1.0, height_m]])
    return Terrain(v, spec=f"step:height={height_m:g},start={start_m:g}")


def ditch(depth_m: float = 0.1, width_m: float = 0.4, start_m: float = 1.0) -> Terrain:
    """A rectangular ditch with vertical walls, ``width_m`` wide at the top."""
    if not 0.0 < depth_m <= 2.0:
        raise TerrainError(f"ditch depth={depth_m:g} m is out of range: use 0 < depth <= 2")
    if not 0.0 < width_m <= 20.0:
        raise TerrainError(f"ditch width={width_m:g} m is out of range: use 0 < width <= 20")
    _check_start("ditch", start_m)
    s = start_m
    v = np.array([[s - 1.0, 0.0], [s, 0.0], [s, -depth_m], [s + width_m, -depth_m], [s + width_m, 0.0],
                  [s + width_m + 1.0, 0.0]])
    return Terrain(v, spec=f"ditch:depth={depth_m:g},width={width_m:g},start={start_m:g}")


def profile(path: str | Path) -> Terrain:
    """A profile from a CSV file with x,y columns (m); a header line is allowed."""
    path = Path(path)
    name = clip(str(path), 400)
    rows: list[tuple[float, float]] = []
    seen_header = False
    for lineno, row in read_csv_rows(path, "terrain profile", TerrainError):
        if not row or all(not cell.strip() for cell in row) or row[0].lstrip().startswith("#"):
            continue
        if len(row) != 2:
            raise TerrainError(f"terrain profile '{name}' line {lineno}: expected 2 columns x,y, got {len(row)}")
        try:
            x, y = float(row[0]), float(row[1])
        except ValueError:
            if not rows and not seen_header:
                seen_header = True
                continue  # header (the first line that is not a comment)
            raise TerrainError(f"terrain profile '{name}' line {lineno}: not a number: {clip(','.join(row))!r}") \
                from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise TerrainError(f"terrain profile '{name}' line {lineno}: x and y must be finite, got {x}, {y}")
        if abs(x) > EXTENT_M or abs(y) > EXTENT_M:
            raise TerrainError(f"terrain profile '{name}' line {lineno}: x, y = {x:g}, {y:g} is outside the "
                               f"terrain's extent |x|, |y| <= {EXTENT_M:g} m")
        rows.append((x, y))
    if len(rows) < 2:
        raise TerrainError(f"terrain profile '{name}' needs at least two x,y rows, has {len(rows)}")
    try:
        return Terrain(np.array(rows), spec=f"profile:{path}")
    except TerrainError as exc:
        raise TerrainError(f"terrain profile '{name}': {exc}") from None


ROUGH_BEHIND_M = 1.0
"""A rough profile starts this far behind x = 0 (where a run's rear wheel starts)."""
ROUGH_MODES = 64
"""Cosine modes of a rough profile: those of the 2.5D field (spatial.terrain25d.ROUGH_MODES)."""
MAX_SEED = 2 ** 63 - 1
MAX_ROUGH_SEGMENTS = 4000
"""Most segments of a rough profile (the contact's cost grows with them)."""


def rough(rms_m: float = 0.02, correlation_m: float = 0.3, seed: int = 0, length_m: float = 6.0) -> Terrain:
    """Seeded random ground: the section y = 0 of the 2.5D ``rough`` field with the same rms, correlation
    and seed (:class:`.spatial.terrain25d.Rough`: a Gaussian random field of covariance
    rms^2 exp(-d^2 / correlation^2), random-phase method), as a polyline from ``ROUGH_BEHIND_M`` behind
    x = 0 to ``length_m`` ahead, one vertex every correlation / 8 (at least 5 mm); the end segments run
    on as rays. The same four values always give the same profile."""
    def bad(key: str, value: float, allowed: str) -> TerrainError:
        return TerrainError(f"terrain 'rough': {key}={value:g} is out of range: use {allowed}")

    if not 0.0 < rms_m <= 1.0:
        raise bad("rms", rms_m, "0 < rms <= 1 (m)")
    if not 0.01 <= correlation_m <= 100.0:
        raise bad("correlation", correlation_m, "0.01 <= correlation <= 100 (m)")
    if not (seed == int(seed) and 0 <= seed <= MAX_SEED):
        raise bad("seed", seed, f"a whole number 0 ... {MAX_SEED}")
    if not 0.5 <= length_m <= 1000.0:
        raise bad("length", length_m, "0.5 <= length <= 1000 (m)")
    spacing = max(0.005, correlation_m / 8.0)
    n = math.ceil((length_m + ROUGH_BEHIND_M) / spacing) + 1
    if n - 1 > MAX_ROUGH_SEGMENTS:
        raise TerrainError(f"terrain 'rough': length={length_m:g} with correlation={correlation_m:g} makes {n - 1} "
                           f"segments (one per correlation / 8), at most {MAX_ROUGH_SEGMENTS}: use a shorter length")
    x = np.linspace(-ROUGH_BEHIND_M, length_m, n)
    # The 2.5D field's modes (spatial.terrain25d.Rough: the same draws from the same generator) at y = 0,
    # with its arithmetic (a test holds the two equal); not imported from there, which imports this module.
    rng = np.random.default_rng(int(seed))
    k = rng.normal(0.0, math.sqrt(2.0) / correlation_m, size=(ROUGH_MODES, 2))
    phase = rng.uniform(0.0, 2.0 * math.pi, size=ROUGH_MODES)
    a = rms_m * math.sqrt(2.0 / ROUGH_MODES)
    h = np.empty(n)
    for lo in range(0, n, 8192):
        sl = slice(lo, lo + 8192)
        arg = np.outer(x[sl], k[:, 0].copy()) + np.outer(np.zeros(n)[sl], k[:, 1].copy()) + phase
        h[sl] = (a * np.cos(arg)).sum(axis=1)
    return Terrain(np.column_stack([x, h]),
                   spec=f"rough:rms={rms_m:g},correlation={correlation_m:g},seed={int(seed)},length={length_m:g}")


_KINDS: dict[str, dict[str, float]] = {
    "flat": {},
    "slope": {"angle": 30.0, "start": 1.0},
    "step": {"height": 0.1, "start": 1.0},
    "ditch": {"depth": 0.1, "width": 0.4, "start": 1.0},
    "rough": {"rms": 0.02, "correlation": 0.3, "seed": 0.0, "length": 6.0},
}


def parse_terrain(spec: str) -> Terrain:
    """Build a terrain from a spec string (grammar in the module docstring)."""
    spec = spec.strip()
    kind, _, rest = spec.partition(":")
    kind = kind.strip()
    if kind == "profile":
        if not rest:
            raise TerrainError("terrain 'profile' needs a file: profile:PATH.csv")
        return profile(rest)
    if kind not in _KINDS:
        raise TerrainError(f"unknown terrain kind '{clip(kind)}'; allowed: {', '.join([*_KINDS, 'profile'])}")
    values = dict(_KINDS[kind])
    given: set[str] = set()
    if rest.strip():
        for item in rest.split(","):
            key, eq, raw = item.partition("=")
            key = key.strip()
            if not eq:
                raise TerrainError(f"terrain '{kind}': expected key=value, got '{clip(item)}'")
            if key not in values:
                allowed = ", ".join(values) if values else "none"
                raise TerrainError(f"terrain '{kind}' has no key '{clip(key)}'; allowed: {allowed}")
            if key in given:
                raise TerrainError(f"terrain '{kind}': key '{key}' is given twice")
            given.add(key)
            try:
                value = float(raw)
            except ValueError:
                raise TerrainError(f"terrain '{kind}': {key}={clip(raw)!r} is not a number") from None
            if not math.isfinite(value):
                raise TerrainError(f"terrain '{kind}': {key}={clip(raw.strip())} must be finite")
            values[key] = value
    if kind == "flat":
        return flat()
    if kind == "slope":
        return slope(values["angle"], values["start"])
    if kind == "step":
        return step(values["height"], values["start"])
    if kind == "rough":
        return rough(values["rms"], values["correlation"], values["seed"], values["length"])  # type: ignore[arg-type]
    return ditch(values["depth"], values["width"], values["start"])
