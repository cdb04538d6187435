"""Checks that stop an offline run the model cannot describe: impossible states and the terrain's end.

The plant touches the ground only with its wheels, has no stop on the body's pitch, and its
motors are linear machines: a run that drives the body through the ground, flips the rover or
spins a wheel far beyond its motor's rating is outside the model, however well the integrator
converges. The offline runners check their samples with :meth:`Guard.check` (vectorised: about
ten numpy operations per block of samples; LSODA after each 0.25 s chunk, the C integrator
every :data:`CHECK_INTERVAL_S`) and stop at the first sample that fails one of:

* **below the ground:** a body or link point (the CoM G, the bogie pivot K, the body joint D)
  more than :data:`DEPTH_TOLERANCE_M` inside the terrain (a wheel centre in the ground is a
  wheel sunk by its radius, which the integrators' 5 cm penetration bound stops first);
* **flipped:** the pitch |rho| past 90 degrees (:data:`FLIP_PITCH_RAD`), or the bogie angle
  beta beyond its stops by more than :data:`BOGIE_STOP_MARGIN_RAD` (the stops hold it within a
  few mrad). The rocker turns with the body here (phi = rho): its configured limits are the
  statics' bounds on the pitch, not a stop of the plant, so only the 90 degrees apply to rho;
* **wheel speed:** a wheel turning (relative to its link, as its motor turns) faster than
  :data:`WHEEL_SPEED_MARGIN` times the motor's no-load speed at the supply voltage,
  ``can.supply_voltage_v / (k_e n)`` (4.17 rad/s for the default rover, so 6.25 rad/s);
* **the terrain's end:** a wheel centre within a wheel radius of either end of the terrain
  (the ends of its rays, :meth:`.Terrain.extent`). This is an event too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .events import Event
from .motor import reflected_inertia_kg_m2
from .params import WHEEL_NAMES, WHEELS, RoverParams
from .rover_model import RoverModel

DEPTH_TOLERANCE_M = 1e-3
"""A body or link point deeper than this inside the terrain stops the run."""
FLIP_PITCH_RAD = math.pi / 2
"""A pitch |rho| beyond this (90 degrees) is a flipped rover."""
BOGIE_STOP_MARGIN_RAD = 0.1
"""The bogie angle beyond its stops by more than this is a flipped bogie (rad)."""
WHEEL_SPEED_MARGIN = 1.5
"""The wheel speed bound: this times the motor's no-load wheel speed at the supply voltage."""
END_EVENT = "reaches the end of the terrain"
CHECK_INTERVAL_S = 2.0
"""The C integrator's samples are checked once per this much simulated time (and at the end or an
error): a check costs 30-40 us, the integration of 2 s of a steady run (flat) about 1 ms. A run
that fails goes on for up to this long before it stops; the samples after the failure are dropped."""

_POINTS = ("G", "K", "D")
"""The points checked against the ground."""
_POINT_NAMES = {"G": "body's CoM G", "K": "bogie pivot K", "D": "body joint D"}


def rated_wheel_speed_rad_s(params: RoverParams) -> float:
    """The motor's no-load speed at the supply voltage, at the wheel (rad/s)."""
    m = params.motor
    return params.can.supply_voltage_v / (m.back_emf_v_s_per_rad * m.gear_ratio)


def max_wheel_speed_rad_s(params: RoverParams) -> float:
    """The wheel speed beyond which a run stops (rad/s): :data:`WHEEL_SPEED_MARGIN` x the rated speed."""
    return WHEEL_SPEED_MARGIN * rated_wheel_speed_rad_s(params)


@dataclass(frozen=True)
class Stop:
    """Why and where a run stops: ``index`` is the first failing sample of the checked block."""

    index: int
    message: str
    events: list[Event] = field(default_factory=list)


class Guard:
    """The checks of one model (indices and bounds, computed once: :meth:`of`)."""

    @classmethod
    def of(cls, model: RoverModel) -> Guard:
        """The model's guard, built on first use and kept with the model."""
        cache = vars(model)  # kept beside the dataclass' fields
        guard = cache.get("_guard")
        if not isinstance(guard, Guard) or guard.terrain is not model.terrain or guard.params is not model.params:
            guard = cls(model)
            cache["_guard"] = guard
        return guard

    def __init__(self, model: RoverModel) -> None:
        p = model.params
        c = model.compiled
        self.params = p
        self.terrain = model.terrain
        self._j_eq = reflected_inertia_kg_m2(p)
        self.max_wheel_speed_rad_s = max_wheel_speed_rad_s(p)
        self.x_end_m = model.terrain.extent()
        r = p.wheel_radius_m
        # The columns checked (no matrix product: BLAS wakes its threads for it), states x_G, y_G,
        # rho, psi and the wheels' momenta, probes x, y of K and D and the wheels' x; of them the
        # bounded quantities q = rho, psi, the wheels' momenta and x, and beta = psi - rho.
        st, pb = c.states.index, c.probes.index
        self._si = np.array([st(n) for n in ("x_G", "y_G", "rho", "psi", *(f"p_I_w{w}" for w in WHEELS))])
        self._pi = np.array([pb(n) for n in ("x_K", "x_D", "y_K", "y_D", *(f"x_{w}" for w in WHEELS))])
        beta_lo, beta_hi = p.limits.bogie_rad
        p_max = self.max_wheel_speed_rad_s * self._j_eq
        lo = np.array([-FLIP_PITCH_RAD, -1e300, -p_max, -p_max, -p_max, *[self.x_end_m[0] + r] * 3,
                       beta_lo - BOGIE_STOP_MARGIN_RAD])
        hi = np.array([FLIP_PITCH_RAD, 1e300, p_max, p_max, p_max, *[self.x_end_m[1] - r] * 3,
                       beta_hi + BOGIE_STOP_MARGIN_RAD])
        self._lo, self._hi = lo, hi
        self._mid, self._half = 0.5 * (lo + hi), 0.5 * (hi - lo)  # psi: unbounded
        # The ground's height less the tolerance, linearly interpolated between the vertices (the
        # ends of the rays included); a vertical face moves by one ulp to the right.
        t = model.terrain
        xv = np.append(t._p0[:, 0], t._p1[-1, 0])
        for i in range(1, len(xv)):
            if not xv[i] > xv[i - 1]:
                xv[i] = np.nextafter(xv[i - 1], math.inf)
        self._xv = xv
        self._yv = np.append(t._p0[:, 1], t._p1[-1, 1]) - DEPTH_TOLERANCE_M

    def check(self, ts: np.ndarray, xs: np.ndarray, pr: np.ndarray) -> Stop | None:
        """The first of the samples (times ``ts``, states ``xs`` (n x states), probes ``pr``
        (n x probes)) that fails a check, or None."""
        if len(ts) == 0:
            return None
        a, b = xs[:, self._si], pr[:, self._pi]
        q = np.concatenate((a[:, 2:], b[:, 4:], (a[:, 3] - a[:, 2])[:, None]), axis=1)
        px, py = np.concatenate((a[:, :1], b[:, :2]), axis=1), np.concatenate((a[:, 1:2], b[:, 2:4]), axis=1)
        low = py < np.interp(px, self._xv, self._yv)  # a candidate: the vertical depth bounds the depth
        out = np.abs(q - self._mid) > self._half
        if not (out.any() or low.any()):
            return None
        rows = np.nonzero(out.any(axis=1))[0]
        first = int(rows[0]) if len(rows) else len(ts)
        for k, j in zip(*np.nonzero(low[:first]), strict=True):  # in time order
            point = np.array([px[k, j], py[k, j]])
            depth = -self.terrain.signed_distance(point)
            if depth > DEPTH_TOLERANCE_M:
                return Stop(int(k), f"physically impossible at t = {ts[k]:.3f} s: the {_POINT_NAMES[_POINTS[j]]} "
                                    f"is {1e3 * depth:.1f} mm inside the ground at x = {point[0]:.3f} m "
                                    "(only the wheels touch the ground in this model)")
        if first == len(ts):
            return None
        excess = np.abs(q[first] - self._mid) - self._half
        i = int(np.argmax(excess))
        return self._stop(first, float(ts[first]), q[first], i, bool(q[first, i] < self._mid[i]))

    def _stop(self, k: int, t: float, q: np.ndarray, i: int, below: bool) -> Stop:
        """The stop at sample ``k`` (time ``t``): ``q`` holds rho, psi, the wheels' momenta and x,
        and beta; ``q[i]`` is the one most beyond its bounds (``below``: its lower bound)."""
        head = f"physically impossible at t = {t:.3f} s: "
        if i == 0:
            return Stop(k, head + f"the rover flipped: its pitch rho = {q[0]:.2f} rad is past 90 degrees")
        if i == 8:
            lim = self.params.limits.bogie_rad[0 if below else 1]
            return Stop(k, head + f"the bogie flipped: beta = {q[8]:.2f} rad is {abs(q[8] - lim):.2f} rad beyond "
                                  f"its stop at {lim:g} rad")
        w = WHEELS[(i - 2) % 3]
        if i < 5:
            return Stop(k, head + f"the {WHEEL_NAMES[w]} wheel turns at {abs(q[i]) / self._j_eq:.2f} rad/s, beyond "
                                  f"its motor's rated maximum of {self.max_wheel_speed_rad_s:.2f} rad/s "
                                  f"({WHEEL_SPEED_MARGIN:g} x the no-load speed at the "
                                  f"{self.params.can.supply_voltage_v:g} V supply)")
        name = WHEEL_NAMES[w]
        return Stop(k, f"the {name} wheel reached the end of the terrain at t = {t:.3f} s "
                       f"(x = {q[i]:.3f} m; the terrain ends at x = {self.x_end_m[0 if below else 1]:g} m)",
                    [{"time": t, "wheel": name, "what": END_EVENT}])
