"""A wheel's contact with the terrain's section in its plane, for terrains with vertical faces and kinks.

The height field's contact (the lowest rim point under the local normal, :mod:`.plant3d`) does not
see a wall: a step's face is a jump of h, and the normal on either side of it is vertical; at a
concave kink (a slope's foot) it has one contact where the planar wheel has two. On a terrain with
faces or kinks (:func:`has_edges`: a planar step, ditch, slope or profile extruded across y, other
than a single straight line; an ``oblique_step``) each wheel instead meets the **section** of the
terrain in its plane, z = h(c + s u) along its horizontal heading u, as the planar model's wheel
meets its profile
(:func:`..rover_model.terrain_contact_function`): the signed distance from the wheel centre to the
section's polyline, with two contact slots (a wheel in the corner of a step touches the floor and the
edge at once). The polyline is built over a window |s| < W around the centre (W > r: nothing
farther can touch); the smooth components (rock, rough, heightmap) are added as their tangent,
under the centre and then (more passes, :data:`SECTION_SMOOTH_PASSES`) at the last pass's contact
point. The section's normal becomes 3D with the terrain's lateral slope at the contact point (``section25d.c`` header).

Approximations (documented in docs/spatial.md): the wheel is the circle of radius r in the vertical
plane through its centre along its heading (its tilt about the heading is left out of the section);
the smooth components are linear across the wheel's footprint (their tangent at the contact point).

Python (:func:`section_contact_function`, for the generated Python) and C (``section25d.c``, for the
generated C) do the same arithmetic in the same order: bit for bit.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from importlib import resources
from typing import Any

import numpy as np

from ...errors import TerrainError
from ..terrain import closest_on_segment
from .native25d import terrain25d_c
from .terrain25d import Extruded, ObliqueStep, Terrain25D

SECOND_CONTACT_DEG = 20.0
"""A second contact of a wheel must push in a direction this different from the first's (as planar)."""
SECTION_SMOOTH_PASSES = 5
"""Passes of the section on a terrain with smooth components (``RB25_SEC_PASSES`` in C): each takes their
tangent at the last pass's contact point. The distance's gradient is exact at the fixed point (the tangent
taken at the contact point itself), so the energy balance follows how close the passes come to it."""
SECTION_MAX_BREAKPOINTS = 256
"""Most breakpoints (profile vertices, step edges) of a section window (``RB25_SEC_MAX`` in C)."""


def has_edges(terrain: Terrain25D) -> bool:
    """True when the terrain has an edge the height field's contact misses: a vertical face (an oblique
    step; an extruded profile with a vertical segment: step, ditch) or a kink of an extruded profile
    (a slope's foot, a profile's vertex), where the planar wheel has two contacts at a concave corner."""
    for comp in terrain.components:
        if isinstance(comp, ObliqueStep):
            return True
        if isinstance(comp, Extruded):
            t = comp.profile
            d = t._p1 - t._p0
            vertical = d[:, 0] == 0.0
            if np.any(vertical) or len(np.unique(t._slope)) > 1:
                return True
    return False


def check_section(terrain: Terrain25D, window_m: float) -> None:
    """Raise when a section window of 2 ``window_m`` could hold more breakpoints than the C keeps."""
    count = 0
    for comp in terrain.components:
        if isinstance(comp, ObliqueStep):
            count += 1
        elif isinstance(comp, Extruded):
            x0 = np.unique(comp.profile._p0[1:, 0])
            if len(x0):
                hi = np.searchsorted(x0, x0 + 2.0 * window_m, side="right")
                count += int(np.max(hi - np.arange(len(x0))))
    if count > SECTION_MAX_BREAKPOINTS:
        raise TerrainError(f"terrain '{terrain.spec[:80]}' has up to {count} vertices within "
                           f"{2.0 * window_m:g} m, more than {SECTION_MAX_BREAKPOINTS} (the wheel's section window)")


def section_contact_c() -> str:
    """The C of the section contact ``terrain_sec`` (terrain25d.c, then section25d.c)."""
    text = resources.files("rocker_bogie_sim.physics.spatial").joinpath("section25d.c").read_text(encoding="utf-8")
    return (f"#define RB25_SECOND_COS {math.cos(math.radians(SECOND_CONTACT_DEG))!r}\n"
            f"#define RB25_SEC_PASSES {SECTION_SMOOTH_PASSES}\n" + terrain25d_c() + "\n" + text)


def _prof_lim(rows: list[tuple[float, float, float]], xs: list[float], x: float, right: bool) -> float:
    n = len(rows)
    lo, hi = 0, n
    if right:
        while lo < hi:
            mid = (lo + hi) // 2
            if xs[mid] <= x:
                lo = mid + 1
            else:
                hi = mid
    else:
        while lo < hi:
            mid = (lo + hi) // 2
            if xs[mid] < x:
                lo = mid + 1
            else:
                hi = mid
    i = min(max(lo - 1, 0), n - 1)
    r = rows[i]
    return r[1] + (x - r[0]) * r[2]


def section_contact_function(terrain: Terrain25D) -> Callable[..., tuple[float, ...]]:
    """(d1, n1x, n1y, n1z, g1x, g1y, g1z, g1psi, d2, ..., g2psi) for a wheel centre (cx, cy, cz), a
    horizontal heading (hx, hy) (not normalised) and the window W: per slot the signed distance d from
    the centre to the section, the 3D unit normal, and the gradient of d with respect to the centre
    (gx, gy, gz) and to the heading's angle about z (gpsi): the same arithmetic as ``terrain_sec`` in C."""
    cos_sep = math.cos(math.radians(SECOND_CONTACT_DEG))
    sqrt = math.sqrt
    faces: list[tuple[int, Any]] = []  # (component index, ("profile", rows, xs) or ("oblique", payload))
    for k, comp in enumerate(terrain.components):
        if isinstance(comp, Extruded):
            pay = comp.payload()
            n = int(pay[0])
            rows = [tuple(float(v) for v in pay[1 + 3 * i:4 + 3 * i]) for i in range(n)]
            faces.append((k, ("profile", rows, [r[0] for r in rows])))
        elif isinstance(comp, ObliqueStep):
            faces.append((k, ("oblique", tuple(float(v) for v in comp.payload()))))
    smooth = Terrain25D(tuple(c for c in terrain.components if not isinstance(c, (Extruded, ObliqueStep))))

    def face_lim(cx: float, cy: float, ux: float, uy: float, s: float, right: bool, own: int, xb: float) -> float:
        z = 0.0
        for k, data in faces:
            if data[0] == "profile":
                x = xb if k == own else cx + s * ux
                rx = right if ux > 0.0 else ((not right) if ux < 0.0 else True)
                z += _prof_lim(data[1], data[2], x, rx)
            else:
                p = data[1]
                if k == own:
                    dd = ux * p[2] + uy * p[3]
                    if (dd > 0.0) == right:
                        z += p[0]
                elif (cx + s * ux - p[1]) * p[2] + (cy + s * uy) * p[3] >= 0.0:
                    z += p[0]
        return z

    def grad(x: float, y: float) -> tuple[float, float]:
        _, gx, gy = terrain.evaluate(x, y)
        return float(gx), float(gy)

    def to_3d(cx: float, cy: float, ux: float, uy: float, o: tuple[float, float, float], kind: int,
              fx: float, fy: float) -> tuple[float, ...]:
        sq = -o[0] * o[1]
        gx, gy = grad(cx + sq * ux, cy + sq * uy)
        ht = gy * ux - gx * uy
        mx = o[1] * ux + o[2] * ht * uy
        my = o[1] * uy - o[2] * ht * ux
        mz = o[2]
        inv = 1.0 / sqrt(mx * mx + my * my + mz * mz)
        if kind == 0:  # a sloped segment: a plane
            return o[0], mx * inv, my * inv, mz * inv, mx, my, mz, o[0] * o[1] * o[2] * ht
        if kind == 1:  # a vertical segment: a face with the horizontal normal (fx, fy)
            fu = fx * ux + fy * uy
            fv = fy * ux - fx * uy
            return o[0], mx * inv, my * inv, mz * inv, o[1] * fx / fu, o[1] * fy / fu, 0.0, -o[0] * fv / fu
        # a vertex: the edge line along (-fy, fx) in plan, climbing with the terrain's slope there
        ex, ey = -fy, fx
        ez = gx * ex + gy * ey
        ax, ay, az = o[1] * ux, o[1] * uy, o[2]
        me = ax * ex + ay * ey + az * ez
        q = me / (ey * ux - ex * uy)
        return o[0], mx * inv, my * inv, mz * inv, ax + q * uy, ay - q * ux, az, -q * sq

    has_smooth = bool(smooth.components)

    def section(cx: float, cy: float, cz: float, hx: float, hy: float, w: float) -> tuple[float, ...]:
        hl = sqrt(hx * hx + hy * hy)
        ux, uy = hx / hl, hy / hl
        out, sq, sq2 = one_pass(cx, cy, cz, ux, uy, w, 0.0)
        if not has_smooth:
            return out
        # more passes, each with the smooth components' tangent at the last pass's first contact point; then
        # the second slot's own, with the tangent at its contact point (its output alone kept)
        for _ in range(SECTION_SMOOTH_PASSES - 1):
            out, sq, sq2 = one_pass(cx, cy, cz, ux, uy, w, sq)
        s2 = sq2
        for _ in range(SECTION_SMOOTH_PASSES - 1):
            if s2 >= 1e299:
                break
            o2, _, q2 = one_pass(cx, cy, cz, ux, uy, w, s2)
            if q2 >= 1e299:
                break
            out = (*out[:8], *o2[8:])
            s2 = q2
        return out

    def one_pass(cx: float, cy: float, cz: float, ux: float, uy: float, w: float,
                 sl: float) -> tuple[tuple[float, ...], float, float]:
        bps: list[tuple[float, float, int, float, float]] = []  # (s, x, component, its face's plan normal)
        for k, data in faces:
            if data[0] == "profile":
                if ux == 0.0:
                    continue
                xs = data[2]
                n = len(xs)
                reach = w * abs(ux)
                xa, xe = cx - reach, cx + reach
                lo, hi = 0, n
                while lo < hi:
                    mid = (lo + hi) // 2
                    if xs[mid] <= xa:
                        lo = mid + 1
                    else:
                        hi = mid
                i = max(lo, 1)
                while i < n and xs[i] < xe:
                    if xs[i] != xs[i - 1]:
                        s = (xs[i] - cx) / ux
                        if -w < s < w and len(bps) < SECTION_MAX_BREAKPOINTS:
                            bps.append((s, xs[i], k, 1.0, 0.0))
                    i += 1
            else:
                p = data[1]
                dd = ux * p[2] + uy * p[3]
                if dd != 0.0:
                    s = -((cx - p[1]) * p[2] + cy * p[3]) / dd
                    if -w < s < w and len(bps) < SECTION_MAX_BREAKPOINTS:
                        bps.append((s, 0.0, k, p[2], p[3]))
        bps.sort(key=lambda b: b[0])  # stable, as the C insertion sort
        h0, g0x, g0y = (float(v) for v in smooth.evaluate(cx + sl * ux, cy + sl * uy))
        gs = g0x * ux + g0y * uy
        # vertices (s, z, the plan normal of the face or edge they lie on: the window's ends, the heading)
        verts: list[list[float]] = [[-w, face_lim(cx, cy, ux, uy, -w, True, -1, 0.0), ux, uy]]
        for s, xb, k, fx, fy in bps:
            zl = face_lim(cx, cy, ux, uy, s, False, k, xb)
            zr = face_lim(cx, cy, ux, uy, s, True, k, xb)
            verts.append([s, zl, fx, fy])
            if zr != zl:
                verts.append([s, zr, fx, fy])
        verts.append([w, face_lim(cx, cy, ux, uy, w, False, -1, 0.0), ux, uy])
        for v in verts:
            v[1] += h0 + gs * (v[0] - sl)
        segs: list[tuple[float, ...]] = []
        for a, b in itertools.pairwise(verts):
            ax, az = a[0], a[1]
            dx, dz = b[0] - ax, b[1] - az
            if dx == 0.0 and dz == 0.0:
                continue
            l2 = dx * dx + dz * dz
            ln = sqrt(l2)
            segs.append((ax, az, dx, dz, 1.0 / l2, -dz / ln, dx / ln, a[2], a[3], b[2], b[3]))
        px, py = 0.0, cz

        def below() -> bool:
            for s0, z0, dx, dz, *_ in segs:
                if dx > 0.0 and s0 <= px < s0 + dx:
                    return py < z0 + (px - s0) / dx * dz
            return False

        def one(seg: tuple[float, ...], qx: float, qy: float, d2: float, at_end: int) -> tuple[float, float, float]:
            dist = sqrt(d2)
            if dist > 1e-12:
                nx, ny = (px - qx) / dist, (py - qy) / dist
                inside = below() if at_end else nx * seg[5] + ny * seg[6] < 0.0
                if inside:
                    return -dist, -nx, -ny
                return dist, nx, ny
            return 0.0, seg[5], seg[6]

        best = 1e300
        bq: tuple[float, float, tuple[float, ...], int] = (0.0, 0.0, segs[0], 0)
        cand = []
        for seg in segs:
            qx, qy, d2, end = closest_on_segment(px, py, seg)
            cand.append((qx, qy, d2, end, seg))
            if d2 < best:
                best, bq = d2, (qx, qy, seg, end)
        o1 = one(bq[2], bq[0], bq[1], best, bq[3])
        second = 1e300
        cq = bq
        found = False
        sgn = 1.0 if o1[0] >= 0.0 else -1.0
        for qx, qy, d2, end, seg in cand:
            if d2 >= second or d2 > 1.0:
                continue
            dist = sqrt(d2)
            if dist <= 1e-12:
                continue
            if ((px - qx) * o1[1] + (py - qy) * o1[2]) / dist * sgn > cos_sep:
                continue
            second, cq, found = d2, (qx, qy, seg, end), True
        def feature(o: tuple[float, float, float], seg: tuple[float, ...], end: int) -> tuple[float, ...]:
            if end == 0:
                return to_3d(cx, cy, ux, uy, o, 1 if seg[2] == 0.0 else 0, seg[7], seg[8])
            return to_3d(cx, cy, ux, uy, o, 2, seg[5 + 2 * end], seg[6 + 2 * end])

        first = feature(o1, bq[2], bq[3])
        sq = -o1[0] * o1[1]
        if not found:
            return (*first, 1e3, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0), sq, 1e300
        o2 = one(cq[2], cq[0], cq[1], second, cq[3])
        return (*first, *feature(o2, cq[2], cq[3])), sq, -o2[0] * o2[1]

    return section
