"""Settling: the pose in which the rover rests on a terrain, every wheel touching if it can.

The rule (also in docs/model.md, "Model choices"):

1. The rear wheel C is lowered vertically at the given x onto the terrain (the upper envelope
   of the profile dilated by r).
2. The rocker turns down about C to the lowest angle at which the bogie clears the ground,
   the bogie taking the angle about K that maximises the smaller rim clearance of A and B
   (both zero at rest). Among several poses (a wheel against a wall, or on top of it) this is
   the lowest centre of mass, the pose of a rover that drove forward into the wall.
3. If a bogie wheel hangs there, the lowest pose with both bogie wheels down is searched
   (root finding from a grid of starts) and preferred: pushed past the foot of a tall wall,
   the front wheel goes onto the edge rather than leaving the middle wheel in the air.
4. If no pose with every wheel down exists within the joint limits, the pose returned rests on
   a limit and the hanging wheel is flagged ``in_contact = False``: a bogie loaded on one wheel
   turns the way that wheel's normal force turns it, onto its stop, and the rocker is lowered
   until a bogie wheel touches; a bogie that hangs with the rocker on its stop stays there; if
   even the highest rocker stop cannot lift the bogie clear, the rear wheel hangs instead.
   Such a pose is at a limit, not necessarily in equilibrium.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import brentq, minimize_scalar, root

from ..errors import PoseError
from .kinematics import Pose, differential_pitch, points, rot
from .params import WHEELS, RoverParams
from .terrain import Contact, Terrain

if TYPE_CHECKING:
    from .bondgraph.native import NativeModel

CONTACT_TOL_M = 1e-6
"""A wheel whose rim clearance is below this touches the ground (m)."""
_XTOL = 1e-13
_BOGIE_GRID = 25


@dataclass(frozen=True)
class Settled:
    """A rover pose with its wheel contacts."""

    pose: Pose
    points: dict[str, np.ndarray]
    contacts: dict[str, Contact]

    @property
    def in_contact(self) -> dict[str, bool]:
        return {w: self.contacts[w].gap_m <= CONTACT_TOL_M for w in WHEELS}


def _make(params: RoverParams, terrain: Terrain, x_c: float, y_c: float, rho: float, psi: float) -> Settled:
    pose = Pose(x_C=x_c, y_C=y_c, rho=rho, beta=psi - rho, phi=differential_pitch(rho))
    pts = points(params.geometry, pose)
    r = params.wheel_radius_m
    contacts = {w: terrain.contact(pts[w], r) for w in WHEELS}
    return Settled(pose=pose, points=pts, contacts=contacts)


def _roots(f: Callable[[float], float], lo: float, hi: float, n: int) -> list[float]:
    """All sign changes of f on a grid of n points in [lo, hi], refined with brentq."""
    xs = np.linspace(lo, hi, n)
    fs = [f(float(x)) for x in xs]
    out = []
    for i in range(n - 1):
        if fs[i] == 0.0:
            out.append(float(xs[i]))
        elif fs[i] * fs[i + 1] < 0.0:
            out.append(float(brentq(f, xs[i], xs[i + 1], xtol=_XTOL)))
    if fs[-1] == 0.0:
        out.append(float(xs[-1]))
    return out


class _Rover:
    """Closure over parameters and terrain for the settling searches."""

    def __init__(self, params: RoverParams, terrain: Terrain) -> None:
        g = params.geometry
        self.p = params
        self.t = terrain
        self.r = params.wheel_radius_m
        self.v = {k: g.vec(*k.split("-")) for k in ("C-K", "K-A", "K-B", "A-B", "A-K", "B-A", "B-K", "K-C")}
        self.rho_lim = params.limits.rocker_rad
        self.beta_lim = params.limits.bogie_rad
        self._gap = terrain.gap_function(self.r)
        self._ka = tuple(float(c) for c in self.v["K-A"])
        self._kb = tuple(float(c) for c in self.v["K-B"])
        self._arm_m = max(math.hypot(*self._ka), math.hypot(*self._kb))

    def gap(self, p: np.ndarray) -> float:
        return self._gap(float(p[0]), float(p[1]))

    def bogie_clears(self, K: np.ndarray, rho: float) -> bool:
        """Whether :meth:`bogie_on_pivot`'s clearance is >= 0, refined only when the grid cannot tell.

        A rim clearance changes by at most the arm |K - wheel| per radian of bogie angle (the distance
        to the ground is 1-Lipschitz), so no angle beats the best grid point by more than that arm times
        half the grid's spacing: a best grid value below minus that bound is a clear no.
        """
        grid, _, cs = self._bogie_grid(K, rho)
        best = float(cs.max())
        if best >= 0.0:
            return True
        if best + self._arm_m * 0.5 * float(grid[1] - grid[0]) + 1e-9 < 0.0:
            return False
        return self.bogie_on_pivot(K, rho)[1] >= 0.0

    def _bogie_grid(self, K: np.ndarray, rho: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The bogie angles of the grid, gap_A - gap_B and min(gap_A, gap_B) at each."""
        lo, hi = rho + self.beta_lim[0], rho + self.beta_lim[1]
        kx, ky = float(K[0]), float(K[1])
        (ax, ay), (bx, by) = self._ka, self._kb
        grid = np.linspace(lo, hi, _BOGIE_GRID)
        # cos and sin one by one: numpy's array loops can differ from its scalar ones in the last bit
        c = np.array([np.cos(float(x)) for x in grid])
        s = np.array([np.sin(float(x)) for x in grid])
        ga = self.t.gaps(np.concatenate([kx + (c * ax - s * ay), kx + (c * bx - s * by)]),
                         np.concatenate([ky + (s * ax + c * ay), ky + (s * bx + c * by)]), self.r)
        g = ga.reshape(2, -1).T
        return grid, g[:, 0] - g[:, 1], g.min(axis=1)

    def bogie_on_pivot(self, K: np.ndarray, rho: float) -> tuple[float, float]:
        """Bogie angle psi about a fixed pivot K that maximises the smaller rim clearance of A and B.

        At rest both clearances are zero; with K too high the bogie takes the angle that keeps
        both wheels as low as possible (equal clearance), or rests on a stop. Returns (psi, clearance).
        """

        kx, ky = float(K[0]), float(K[1])
        (ax, ay), (bx, by), gap = self._ka, self._kb, self._gap

        def gaps(psi: float) -> tuple[float, float]:
            c, s = float(np.cos(psi)), float(np.sin(psi))  # numpy's, as rot (libm's can differ in the last bit)
            return (gap(kx + (c * ax - s * ay), ky + (s * ax + c * ay)),
                    gap(kx + (c * bx - s * by), ky + (s * bx + c * by)))

        def clearance(psi: float) -> float:
            return min(gaps(psi))

        def f(psi: float) -> float:
            ga, gb = gaps(psi)
            return ga - gb

        grid, fs, cs = self._bogie_grid(K, rho)
        i = int(np.argmax(cs))
        candidates = [(float(cs[i]), float(grid[i]))]
        # The maximum of min(gA, gB) sits where the two clearances cross (f changes sign) or at
        # a smooth maximum of one of them: refine the brackets next to the best grid point.
        for j in (i - 1, i):
            if 0 <= j < len(grid) - 1 and fs[j] * fs[j + 1] < 0.0:
                psi = float(brentq(f, grid[j], grid[j + 1], xtol=_XTOL))
                candidates.append((clearance(psi), psi))
        if len(candidates) == 1 and 0 < i < len(grid) - 1:
            res = minimize_scalar(lambda x: -clearance(x), bounds=(grid[i - 1], grid[i + 1]), method="bounded",
                                  options={"xatol": 1e-12})
            candidates.append((-float(res.fun), float(res.x)))
        best_clearance, best_psi = max(candidates)
        return best_psi, best_clearance

    def rocker_grid_verdicts(self, C: np.ndarray, rhos: np.ndarray) -> list[bool | None]:
        """For each rocker angle, whether the bogie clears on its pivot (:meth:`bogie_clears`) where one
        vectorised grid over all of them decides it with a margin (1e-12 m above zero, or 1e-9 m below
        the Lipschitz bound), else None: the grid points that need the exact, one-by-one test."""
        ck = self.v["C-K"]
        c, s = np.cos(rhos), np.sin(rhos)
        kx = float(C[0]) + c * ck[0] - s * ck[1]
        ky = float(C[1]) + s * ck[0] + c * ck[1]
        psi = rhos[:, None] + np.linspace(self.beta_lim[0], self.beta_lim[1], _BOGIE_GRID)[None, :]
        cp, sp = np.cos(psi), np.sin(psi)
        (ax, ay), (bx, by) = self._ka, self._kb
        px = np.concatenate([(kx[:, None] + cp * ax - sp * ay).ravel(), (kx[:, None] + cp * bx - sp * by).ravel()])
        py = np.concatenate([(ky[:, None] + sp * ax + cp * ay).ravel(), (ky[:, None] + sp * bx + cp * by).ravel()])
        g = self.t.gaps(px, py, self.r).reshape(2, len(rhos), _BOGIE_GRID)
        best = np.minimum(g[0], g[1]).max(axis=1)
        bound = self._arm_m * 0.5 * (self.beta_lim[1] - self.beta_lim[0]) / (_BOGIE_GRID - 1)
        return [True if b > 1e-12 else (False if b + bound < -1e-9 else None) for b in best.tolist()]

    def _lowest_rho(self, clearance: Callable[[float], float],
                    clears: Callable[[float], bool] | None = None,
                    verdicts: Callable[[np.ndarray], list[bool | None]] | None = None) -> float | None:
        """Lowest rocker angle within the limits at which ``clearance(rho)`` reaches zero.

        Returns the lower limit if the clearance is already >= 0 there, None if it never is.
        ``clears(rho)``: the same as ``clearance(rho) >= 0``, cheaper (for the grid); ``verdicts(grid)``:
        the same for the whole grid at once where it can tell (None where it cannot).
        """
        lo, hi = self.rho_lim
        grid = np.linspace(lo, hi, 29)
        one = clears or (lambda r: clearance(r) >= 0.0)
        known = verdicts(grid) if verdicts is not None else [None] * len(grid)
        # The grid from the lowest angle up, stopping at the first point that clears (the points above it
        # are never looked at).
        first = next((i for i, x in enumerate(grid) if (one(float(x)) if known[i] is None else known[i])), None)
        if first is None:
            return None
        if first == 0:
            return lo
        return float(brentq(clearance, grid[first - 1], grid[first], xtol=_XTOL))

    def settle_from_rear(self, C: np.ndarray, allow_rear_hanging: bool,
                         first: tuple[float, float] | bool | None = False) -> Settled | None:
        """``first``: the pose (rho, psi) of steps 1-2 when the C search found it (None: it found none), or
        False: searched here."""
        if first is False:
            rho = self._lowest_rho(lambda r: self.bogie_on_pivot(C + rot(r) @ self.v["C-K"], r)[1],
                                   lambda r: self.bogie_clears(C + rot(r) @ self.v["C-K"], r),
                                   lambda rhos: self.rocker_grid_verdicts(C, rhos))
        else:
            rho = None if first is None or first is True else first[0]
        if rho is None:
            return self._rear_hanging(C) if allow_rear_hanging else None
        if isinstance(first, tuple):
            psi = first[1]
        else:
            psi, _ = self.bogie_on_pivot(C + rot(rho) @ self.v["C-K"], rho)
        settled = _make(self.p, self.t, float(C[0]), float(C[1]), rho, psi)
        if all(settled.in_contact.values()):
            return settled
        grounded = self._all_wheels_down(C, rho)
        if grounded is not None:
            return grounded
        return self._bogie_to_stop(C, settled)

    def _all_wheels_down(self, C: np.ndarray, rho_min: float) -> Settled | None:
        """Lowest pose above ``rho_min`` with both bogie wheels on the ground, if one exists.

        Solves gap_A = gap_B = 0 for (rho, psi) from a grid of starting points (scipy root).
        """
        def residual(q: np.ndarray) -> np.ndarray:
            K = C + rot(q[0]) @ self.v["C-K"]
            R = rot(q[1])
            return np.array([self.gap(K + R @ self.v["K-A"]), self.gap(K + R @ self.v["K-B"])])

        best: tuple[float, float] | None = None
        for rho0 in np.linspace(rho_min, self.rho_lim[1], 7):
            for beta0 in np.linspace(self.beta_lim[0], self.beta_lim[1], 7):
                sol = root(residual, np.array([rho0, rho0 + beta0]), method="hybr", options={"xtol": 1e-13})
                rho, psi = float(sol.x[0]), float(sol.x[1])
                if np.max(np.abs(residual(sol.x))) > 1e-10:
                    continue
                if not (rho_min - 1e-12 <= rho <= self.rho_lim[1] + 1e-12
                        and self.beta_lim[0] - 1e-12 <= psi - rho <= self.beta_lim[1] + 1e-12):
                    continue
                if best is None or rho < best[0]:
                    best = (rho, psi)
        if best is None:
            return None
        return _make(self.p, self.t, float(C[0]), float(C[1]), best[0], best[1])

    def _bogie_to_stop(self, C: np.ndarray, settled: Settled) -> Settled:
        """A bogie loaded on one wheel only turns until its other wheel lands or it hits a stop.

        The normal force on the touching wheel turns the bogie about K (its moment's sign says
        which way); the bogie is locked on that stop and the rocker lowered until a bogie wheel
        touches again.
        """
        moment = self._one_wheel_moment(settled)
        if moment is None:
            return settled
        beta = self.beta_lim[1] if moment > 0.0 else self.beta_lim[0]
        if abs(settled.pose.beta - beta) < 1e-12:
            return settled

        def clearance(r: float) -> float:
            K_r = C + rot(r) @ self.v["C-K"]
            R = rot(r + beta)
            return min(self.gap(K_r + R @ self.v["K-A"]), self.gap(K_r + R @ self.v["K-B"]))

        rho = self._lowest_rho(clearance)
        if rho is None:
            return settled
        return _make(self.p, self.t, float(C[0]), float(C[1]), rho, rho + beta)

    @staticmethod
    def _one_wheel_moment(settled: Settled) -> float | None:
        """Moment about K of the unit normal force on the only touching bogie wheel, if one alone touches."""
        touching = settled.in_contact
        if touching["A"] == touching["B"]:
            return None
        contact = settled.contacts["A" if touching["A"] else "B"]
        arm = contact.point - settled.points["K"]
        return float(arm[0] * contact.normal[1] - arm[1] * contact.normal[0])

    def _rear_hanging(self, C: np.ndarray) -> Settled:
        hi = self.rho_lim[1]

        def clearance(y: float) -> float:
            c = np.array([C[0], y])
            return self.bogie_on_pivot(c + rot(hi) @ self.v["C-K"], hi)[1]

        top = float(C[1]) + 4.0
        if clearance(top) < 0.0:
            raise PoseError(f"no pose at x_rear = {C[0]:.4g} m: the bogie cannot clear the terrain "
                            f"within the rocker limit {hi} rad")
        y = float(brentq(clearance, float(C[1]), top, xtol=_XTOL))
        K = np.array([C[0], y]) + rot(hi) @ self.v["C-K"]
        psi, _ = self.bogie_on_pivot(K, hi)
        return _make(self.p, self.t, float(C[0]), y, hi, psi)

    def _rocker_to_ground(self, K: np.ndarray, prev_rho: float) -> float | None:
        """Rocker angle that puts the rear wheel on the ground, for a given pivot K."""
        roots = _roots(lambda rho: self.gap(K + rot(rho) @ self.v["K-C"]), self.rho_lim[0], self.rho_lim[1], 57)
        return min(roots, key=lambda x: abs(x - prev_rho)) if roots else None

    def place(self, wheel: str, center: np.ndarray, prev: Pose | None) -> Settled | None:
        """Pose with the given wheel's centre at ``center`` and the other wheels on the ground."""
        prev_psi = prev.psi if prev is not None else 0.0
        prev_rho = prev.rho if prev is not None else 0.0
        if wheel == "C":
            return self.settle_from_rear(center, allow_rear_hanging=False)
        to_other, to_k = ("A-B", "A-K") if wheel == "A" else ("B-A", "B-K")
        span = self.rho_lim[1] - self.rho_lim[0] + self.beta_lim[1] - self.beta_lim[0]
        roots = _roots(lambda psi: self.gap(center + rot(psi) @ self.v[to_other]),
                       prev_psi - span / 2, prev_psi + span / 2, 91)
        if not roots:
            return None
        psi = min(roots, key=lambda x: abs(x - prev_psi))
        K = center + rot(psi) @ self.v[to_k]
        rho = self._rocker_to_ground(K, prev_rho)
        if rho is None:
            return None
        beta = psi - rho
        if not self.beta_lim[0] - 1e-12 <= beta <= self.beta_lim[1] + 1e-12:
            return None
        C = K + rot(rho) @ self.v["K-C"]
        return _make(self.p, self.t, float(C[0]), float(C[1]), rho, psi)


def _native_first_pose(native: NativeModel, params: RoverParams, C: np.ndarray
                       ) -> tuple[float, float] | bool | None:
    """:meth:`_Rover.settle_from_rear`'s first pose by the C search (``rbs_settle_rear``): (rho, psi),
    None when the bogie clears at no rocker angle, False when the library cannot tell (no such function, a
    point off the terrain: the Python search decides, and raises what it raises)."""
    fn: Any = _SETTLE_FN.get(str(native.library))
    if fn is None:
        p = ctypes.c_void_p
        fn = native.symbol("rbs_settle_rear", (p, ctypes.c_int, p, p), ctypes.c_int) or False
        _SETTLE_FN[str(native.library)] = fn
    if fn is False:
        return False
    g = params.geometry
    ck, ka, kb = g.vec("C", "K"), g.vec("K", "A"), g.vec("K", "B")
    lim = params.limits
    data = np.array([ck[0], ck[1], ka[0], ka[1], kb[0], kb[1], params.wheel_radius_m, lim.rocker_rad[0],
                     lim.rocker_rad[1], lim.bogie_rad[0], lim.bogie_rad[1], C[0], C[1]], dtype=float)
    out = np.zeros(2)
    status = fn(native.terrain.ctypes.data, native.n_segments, data.ctypes.data, out.ctypes.data)
    return (float(out[0]), float(out[1])) if status == 0 else (None if status == 1 else False)


_SETTLE_FN: dict[str, Any] = {}
"""The settling function per compiled library (False: the library has none)."""


def settle(params: RoverParams, terrain: Terrain, x_rear_m: float, native: NativeModel | None = None) -> Settled:
    """Resting pose with the rear wheel centre at ``x_rear_m`` (rule in the module docstring).

    ``native``: the planar model's compiled library for this terrain (``RoverModel.native``); the first
    pose's search (steps 1-2) then runs in C (``settle.c``, about 10x faster), the rest as without it.
    The two agree to the searches' tolerance (1e-13 rad; tests)."""
    if not math.isfinite(x_rear_m):
        raise PoseError(f"x_rear must be finite, got {x_rear_m}")
    C = np.array([x_rear_m, terrain.center_height(x_rear_m, params.wheel_radius_m)])
    first = _native_first_pose(native, params, C) if native is not None else False
    if isinstance(first, tuple):  # every wheel touching there: the pose (the searches below are not needed)
        settled = _make(params, terrain, float(C[0]), float(C[1]), first[0], first[1])
        if all(settled.in_contact.values()):
            return settled
    result = _Rover(params, terrain).settle_from_rear(C, allow_rear_hanging=True, first=first)
    assert result is not None
    return result


def place_wheel(params: RoverParams, terrain: Terrain, wheel: str, center: np.ndarray,
                prev: Pose | None = None) -> Settled | None:
    """Pose with wheel ``wheel`` ('A', 'B' or 'C') centred at ``center`` and the others on the ground.

    Where several poses fit, the one nearest ``prev`` is taken (continuation along a path).
    Returns None when no pose within the joint limits exists.
    """
    if wheel not in WHEELS:
        raise PoseError(f"unknown wheel '{wheel}'; allowed: {', '.join(WHEELS)}")
    return _Rover(params, terrain).place(wheel, np.asarray(center, dtype=float), prev)
