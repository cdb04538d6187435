"""Climb maps with a control law as an axis: one closed-loop run per (law, height, friction).

The cells are those of :mod:`physics.climbmap` (the same obstacle, start and outcomes), driven by a
law (:mod:`.laws`) at a commanded speed in closed loop with the fixed-step plant
(:func:`.offline.run_closed_loop`) instead of a constant voltage. A run ends when the rear wheel has
crossed, or after long enough to cross at the commanded speed with half as much time again and
4 s, plus :data:`CLIMB_EXTRA_S` for ``climb`` (its back-offs and run-ups).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

from ..errors import RockerBogieError
from ..physics.climbmap import Cell, ClimbMap, check_axes, obstacle, run_cells
from ..physics.params import RoverParams
from ..physics.simulate import held_wheel, stall_time
from .laws import LAWS, make_law
from .offline import run_closed_loop

CLIMB_EXTRA_S = 30.0
"""Extra time a ``climb`` cell gets: four attempts of a stall window, a back-off and a run-up."""


def cell_duration_s(law: str, distance_m: float, speed_m_s: float) -> float:
    return min(600.0, 1.5 * distance_m / speed_m_s + 4.0 + (CLIMB_EXTRA_S if law == "climb" else 0.0))


def run_law_cell(params: RoverParams, kind: str, height_m: float, friction: float, law: str, speed_m_s: float,
                 voltage_limit_v: float, width_m: float = 0.4, oracle: bool = False) -> Cell:
    """One closed-loop run at (height, friction) and its outcome."""
    p = dataclasses.replace(params, ground=dataclasses.replace(params.ground, friction_coefficient=friction))
    terrain, goal_x = obstacle(kind, height_m, p, width_m)
    res = run_closed_loop(p, terrain, make_law(law, p, voltage_limit_v=voltage_limit_v),
                          cell_duration_s(law, goal_x + 0.05, speed_m_s), speed_m_s, oracle=oracle,
                          stop=lambda s: s["x_C"] > goal_x + 0.02)
    tr = res.traj
    x_c = float(tr["x_C"][-1])
    dist = float(tr["x_G"][-1] - tr["x_G"][0])
    if x_c > goal_x:
        return Cell(height_m, friction, "crossed", None, None, x_c, dist, "")
    if res.error:
        return Cell(height_m, friction, "error", None, None, x_c, dist, res.error)
    st = stall_time(tr)
    if st is None:
        return Cell(height_m, friction, "unfinished", None, None, x_c, dist, "")
    held = held_wheel(tr, {w: res.extra[f"alphaN_{w}"] for w in ("A", "B", "C")}, st)
    return Cell(height_m, friction, "stalled", held, st, x_c, dist, "")


def _cell(args: tuple[RoverParams, str, float, float, str, float, float, float, bool]) -> Cell:
    return run_law_cell(*args)


def law_climb_maps(params: RoverParams, kind: str, heights_m: Sequence[float], frictions: Sequence[float],
                   laws: Sequence[str], speed_m_s: float, voltage_limit_v: float, width_m: float = 0.4,
                   workers: int = 1, oracle: bool = False,
                   progress: Callable[[int, int], None] | None = None) -> dict[str, ClimbMap]:
    """A climb map per law (cells on a pool of ``workers`` processes), each with the quasi-static limits."""
    check_axes(params, kind, heights_m)
    for law in laws:
        if law not in LAWS:
            raise RockerBogieError(f"--control '{law}' is unknown: use one of {', '.join(LAWS)}")
    if not (math.isfinite(speed_m_s) and 0.0 < speed_m_s <= 2.0):
        raise RockerBogieError(f"speed {speed_m_s} m/s is out of range: use 0 < speed <= 2")
    jobs = [(params, kind, float(h), float(mu), law, float(speed_m_s), float(voltage_limit_v), float(width_m),
             oracle) for law in laws for h in heights_m for mu in frictions]
    cells, limits = run_cells(_cell, jobs, params, heights_m, workers, progress)
    n = len(heights_m) * len(frictions)
    return {law: ClimbMap(kind=kind, voltage_v=float(voltage_limit_v), width_m=float(width_m),
                          heights_m=tuple(float(h) for h in heights_m), frictions=tuple(float(m) for m in frictions),
                          cells=tuple(cells[k * n:(k + 1) * n]), limits=limits)
            for k, law in enumerate(laws)}


def largest_crossed_m(cmap: ClimbMap, friction: float) -> float | None:
    """The largest height of the map crossed at ``friction`` (every lower one crossed too), or None."""
    best = None
    for h in cmap.heights_m:
        cell = next((c for c in cmap.cells if c.height_m == h and abs(c.friction - friction) < 1e-9), None)
        if cell is None or cell.outcome != "crossed":
            break
        best = h
    return best
