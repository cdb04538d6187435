"""The climb map: one offline run per (obstacle height, friction coefficient), and its outcome.

Each cell drives the rover at a constant voltage from rest (rear wheel at x = 0) towards a step
or a ditch whose near edge stands :data:`APPROACH_M` ahead of the front wheel's rim, and says
how the run ended:

* ``crossed``: the rear wheel's centre ended more than a wheel radius past the obstacle (the
  step's face, or the ditch's far wall);
* ``stalled``: the rover stopped making progress (:func:`.simulate.stall_time`), with the wheel
  that holds it (:func:`.simulate.held_wheel`: front, middle or rear);
* ``unfinished``: neither by the end of the run (the run is long enough for the rover to cross
  at its flat-ground speed with half as much time again, so this means a very slow climb);
* ``error``: the integration stopped (a blow-up), with its message.

The quasi-static limit of each wheel, the friction coefficient it needs to climb a step of the
same height (:func:`.climb.climb`), is what the map is compared with.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import RockerBogieError
from .climb import WHEEL_KEYS, climb
from .motor import wheel_speed_closed_form
from .params import WHEELS, RoverParams
from .simulate import RUN_MAX_STEP_S, RUN_RTOL, held_wheel, run_offline, stall_time
from .terrain import Terrain, ditch, step

KINDS = ("step", "ditch")
OUTCOMES = ("crossed", "stalled", "unfinished", "error")
APPROACH_M = 0.05
"""Gap between the front wheel's rim and the obstacle's near edge at the start (m)."""
MAX_CELLS = 10_000


@dataclass(frozen=True)
class Cell:
    """One run of the map."""

    height_m: float
    friction: float
    outcome: str  # one of OUTCOMES
    wheel: str | None  # the holding wheel of a stalled run (front, middle, rear), else None
    stall_time_s: float | None
    final_x_rear_m: float
    distance_m: float
    error: str


def parse_range(text: str, name: str, lo: float, hi: float) -> list[float]:
    """``START:STOP:STEP`` (STOP included when it falls on the grid) or a single value."""
    parts = text.split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise RockerBogieError(f"{name} '{text}': use START:STOP:STEP or one number") from None
    if len(values) not in (1, 3) or not all(math.isfinite(v) for v in values):
        raise RockerBogieError(f"{name} '{text}': use START:STOP:STEP or one number (finite)")
    if len(values) == 1:
        grid = values
    else:
        start, stop, stride = values
        if not stride > 0.0 or stop < start:
            raise RockerBogieError(f"{name} '{text}': STEP must be > 0 and STOP >= START")
        count = math.floor((stop - start) / stride + 1e-9) + 1
        if count > MAX_CELLS:
            raise RockerBogieError(f"{name} '{text}': {count} values, at most {MAX_CELLS}")
        grid = [round(start + k * stride, 12) for k in range(count)]
    for v in grid:
        if not lo < v <= hi:
            raise RockerBogieError(f"{name} value {v:g} is out of range: use {lo:g} < value <= {hi:g}")
    return grid


def obstacle(kind: str, height_m: float, params: RoverParams, width_m: float) -> tuple[Terrain, float]:
    """The terrain of a cell and the x (m) the rear wheel must pass to have crossed."""
    r = params.wheel_radius_m
    start = float(params.geometry.vec("C", "A")[0]) + r + APPROACH_M
    if kind == "step":
        return step(height_m, start), start + r
    if kind == "ditch":
        return ditch(height_m, width_m, start), start + width_m + r
    raise RockerBogieError(f"unknown climb-map terrain '{kind}': use one of {', '.join(KINDS)}")


def run_duration_s(params: RoverParams, voltage_v: float, distance_m: float) -> float:
    """Long enough to drive ``distance_m`` at the flat-ground speed, with half as much again and 4 s."""
    load = params.ground.rolling_resistance * params.wheel_radius_m * params.weight_n / 3.0
    speed = params.wheel_radius_m * wheel_speed_closed_form(params, voltage_v, load)
    if not speed > 1e-3:
        raise RockerBogieError(f"voltage {voltage_v} V does not drive the rover on flat ground "
                               f"(flat-ground speed {speed:.4f} m/s)")
    return min(600.0, 1.5 * distance_m / speed + 4.0)


def run_cell(params: RoverParams, kind: str, height_m: float, friction: float, voltage_v: float,
             width_m: float = 0.4) -> Cell:
    """One offline run at (height, friction) and its outcome."""
    p = dataclasses.replace(params, ground=dataclasses.replace(params.ground, friction_coefficient=friction))
    terrain, goal_x = obstacle(kind, height_m, p, width_m)
    duration = run_duration_s(p, voltage_v, goal_x + 0.05)
    res = run_offline(p, terrain, voltage_v, duration, x_rear_m=0.0, sample_hz=100.0, rtol=RUN_RTOL,
                      max_step_s=RUN_MAX_STEP_S)
    tr = res.traj
    x_c = float(tr["x_C"][-1])
    dist = float(tr["x_G"][-1] - tr["x_G"][0])
    if res.error:
        return Cell(height_m, friction, "error", None, None, x_c, dist, res.error)
    if x_c > goal_x:
        return Cell(height_m, friction, "crossed", None, None, x_c, dist, "")
    st = stall_time(tr)
    if st is None:
        return Cell(height_m, friction, "unfinished", None, None, x_c, dist, "")
    held = held_wheel(tr, {w: res.extra[f"alphaN_{w}"] for w in WHEELS}, st)
    return Cell(height_m, friction, "stalled", held, st, x_c, dist, "")


def _run_cell_args(args: tuple[RoverParams, str, float, float, float, float]) -> Cell:
    return run_cell(*args)


def _limit_args(args: tuple[RoverParams, float, str]) -> tuple[float, str, float | None]:
    params, height, wheel = args
    return height, wheel, climb(params, height, wheel).min_friction


@dataclass(frozen=True)
class ClimbMap:
    kind: str
    voltage_v: float
    width_m: float
    heights_m: tuple[float, ...]
    frictions: tuple[float, ...]
    cells: tuple[Cell, ...]
    limits: dict[str, tuple[float | None, ...]]  # wheel -> quasi-static min friction per height


def check_axes(params: RoverParams, kind: str, heights_m: Sequence[float]) -> None:
    """The terrain kind and the heights of a climb map, each refused in one line."""
    if kind not in KINDS:
        raise RockerBogieError(f"unknown climb-map terrain '{kind}': use one of {', '.join(KINDS)}")
    r = params.wheel_radius_m
    for h in heights_m:
        if not (math.isfinite(h) and 0.0 < h <= 2.5 * r):
            raise RockerBogieError(f"height {h} m is out of range: use 0 < height <= {2.5 * r:g} m (2.5 r)")


def run_cells(cell: Callable[[Any], Cell], jobs: Sequence[Any], params: RoverParams, heights_m: Sequence[float],
              workers: int = 1, progress: Callable[[int, int], None] | None = None
              ) -> tuple[list[Cell], dict[str, tuple[float | None, ...]]]:
    """``cell`` of every job (in a pool of ``workers`` processes), then the quasi-static limit of every
    wheel per height; ``progress(done, total)`` after each."""
    limit_jobs = [(params, float(h), w) for h in heights_m for w in WHEEL_KEYS]
    total = len(jobs) + len(limit_jobs)
    done = 0
    cells: list[Cell] = []
    limit_rows: list[tuple[float, str, float | None]] = []

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total)

    if workers <= 1:
        for job in jobs:
            cells.append(cell(job))
            tick()
        for lj in limit_jobs:
            limit_rows.append(_limit_args(lj))
            tick()
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for c in pool.map(cell, jobs):
                cells.append(c)
                tick()
            for row in pool.map(_limit_args, limit_jobs):
                limit_rows.append(row)
                tick()
    limits = {w: tuple(mu for h0 in heights_m for (h, ww, mu) in limit_rows if ww == w and h == float(h0))
              for w in WHEEL_KEYS}
    return cells, limits


def climb_map(params: RoverParams, kind: str, heights_m: Sequence[float], frictions: Sequence[float],
              voltage_v: float, width_m: float = 0.4, workers: int = 1,
              progress: Callable[[int, int], None] | None = None) -> ClimbMap:
    """Every cell (in a pool of ``workers`` processes) and the quasi-static limits per wheel."""
    check_axes(params, kind, heights_m)
    r = params.wheel_radius_m
    if not (math.isfinite(voltage_v) and 0.0 < voltage_v <= 48.0):
        raise RockerBogieError(f"voltage {voltage_v} V is out of range: use 0 < voltage <= 48")
    if not (math.isfinite(width_m) and 2.0 * r < width_m <= 5.0):
        raise RockerBogieError(f"ditch width {width_m} m is out of range: use {2 * r:g} < width <= 5")
    run_duration_s(params, voltage_v, 1.0)  # refuses a voltage that does not move the rover
    jobs = [(params, kind, float(h), float(mu), float(voltage_v), float(width_m)) for h in heights_m
            for mu in frictions]
    cells, limits = run_cells(_run_cell_args, jobs, params, heights_m, workers, progress)
    return ClimbMap(kind=kind, voltage_v=float(voltage_v), width_m=float(width_m),
                    heights_m=tuple(float(h) for h in heights_m), frictions=tuple(float(m) for m in frictions),
                    cells=tuple(cells), limits=limits)


def outcome_grid(cmap: ClimbMap) -> np.ndarray:
    """Codes per (height, friction): 0 crossed, 1 front, 2 middle, 3 rear stalled, 4 stalled
    with no wheel named, 5 unfinished, 6 error."""
    code = {"front": 1, "middle": 2, "rear": 3}
    grid = np.zeros((len(cmap.heights_m), len(cmap.frictions)), dtype=int)
    for k, c in enumerate(cmap.cells):
        i, j = divmod(k, len(cmap.frictions))
        if c.outcome == "crossed":
            grid[i, j] = 0
        elif c.outcome == "stalled":
            grid[i, j] = code.get(c.wheel or "", 4)
        else:
            grid[i, j] = 5 if c.outcome == "unfinished" else 6
    return grid
