"""A sweep's SPEC file: the base scenario, the axes, the design and the metrics, checked strictly.

Every problem (an unknown field, an empty range, a value out of its range, a geometry that cannot
close at some point of the design) is one line naming the field, raised as :class:`SweepError`
before any run starts. The fields (docs/sweep.md has an example of each)::

    model: planar              # planar, or spatial (the 3D rover, open or speed; not stalled_wheel)
    control: open              # open = a constant voltage on every motor; or a closed-loop law of
                               # control/laws.py (speed, coordinated, traction, climb, feedforward:
                               # its open law) at speed_m_s (default 0.16) with the clamp
                               # voltage_limit_v (default 24; oracle: true for the true angles)
    config: rover.yaml         # optional base rover config (relative to the SPEC file)
    terrain:                   # the base terrain
      kind: step               # step | ditch | flat | rough | spec
      height_m: 0.1            # step; ditch: depth_m, width_m; spec: spec: "slope:angle=20,start=1"
                               # (a relative profile:PATH is relative to the SPEC file);
                               # rough: rms_m, correlation_m, seed, length_m (physics.terrain.rough)
      start_m: 0.8             # optional: the obstacle's near edge (default: 5 cm ahead of the front rim)
    duration_s: 10             # or auto: long enough to cross at the flat-ground speed, and 4 s more
    sample_hz: 50
    x_rear_m: 0.0
    voltage_v: 9.5             # default: the motor's nominal voltage
    axes:                      # each: values: [...] or range: [lo, hi] (with count: N for a grid)
      friction: {range: [0.3, 1.0], count: 8}
      step_height_m: {values: [0.05, 0.1]}
      geometry.pivot_K[0]: {range: [0.45, 0.6], count: 4}
      terrain_seed: {range: [0, 199], count: 200}   # terrain kind rough: one random ground per seed
    design: {kind: grid}       # grid | random | lhs | sobol (with n: and seed:)
    metrics: [crossed, distance_m]   # optional: the metrics to keep (default: all)
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RockerBogieError
from ..physics.loader import clip, load_yaml, show
from ..physics.params import RANGES, default_config_path, params_from_dict
from .laws import CLOSED_LOOP_LAWS, law_names

SPATIAL_LAWS = ("open", "speed")
"""The control laws of model spatial: open loop, or the six wheel speed loops (control.offline3d)."""
MODELS = ("planar", "spatial")
"""Model structures a sweep can run: the planar rover, or the 3D one (physics.spatial, config/rover3d.yaml,
its planar half from the SPEC's rover) driven open loop on the 2.5D extrusion of the terrain."""
SPATIAL_METRICS_MISSING = {"stalled_wheel": "the 3D rover has no contact-angle probe to name the holding wheel"}
"""Metrics the spatial model cannot give, with why."""
TERRAIN_KINDS = ("step", "ditch", "flat", "rough", "spec")
DESIGNS = ("grid", "random", "lhs", "sobol")
SPECIAL_AXES = {
    "friction": (0.0, 5.0, "ground friction coefficient mu"),
    "voltage_v": (-48.0, 48.0, "voltage on every motor (V)"),
    "step_height_m": (0.0, 0.25, "step height (m; terrain kind step)"),
    "ditch_depth_m": (0.0, 0.25, "ditch depth (m; terrain kind ditch)"),
    "ditch_width_m": (0.2, 5.0, "ditch width (m; terrain kind ditch)"),
    "speed_m_s": (0.01, 2.0, "commanded speed of a closed-loop control law (m/s)"),
    "terrain_seed": (0.0, 2.0 ** 53, "seed of the random ground (a whole number; terrain kind rough)"),
    "rough_rms_m": (1e-4, 1.0, "rms height of the random ground (m; terrain kind rough)"),
    "rough_correlation_m": (0.01, 100.0, "correlation length of the random ground (m; terrain kind rough)"),
}
"""Axes that are not rover.yaml fields: name -> (lo, hi, what). Any numeric rover.yaml field is an
axis too, by its dotted path (``ground.rolling_resistance``; a point's x or y as ``geometry.pivot_K[0]``
or ``[1]``)."""
WHOLE_AXES = ("terrain_seed",)
"""Axes whose values are whole numbers (a grid's must be; a sampled design draws whole numbers)."""
METRICS = ("crossed", "stalled", "stalled_wheel", "stall_time_s", "final_x_rear_m", "distance_m", "mean_speed_m_s",
           "energy_per_m_j", "peak_current_a", "peak_slip_m_s", "min_normal_force_n", "error")
"""What one run reports (:func:`.run.run_point`); ``error`` is always kept."""
SPEC_KEYS = {"model", "control", "config", "terrain", "duration_s", "sample_hz", "x_rear_m", "voltage_v", "axes",
             "design", "metrics", "description", "speed_m_s", "voltage_limit_v", "oracle"}
MAX_RUNS = 1_000_000
_PAIR_FIELD = re.compile(r"^(?P<path>[a-z_]+\.[a-z_A-Z]+)\[(?P<i>[01])\]$")


class SweepError(RockerBogieError, ValueError):
    """A sweep SPEC is invalid, or the output folder holds another sweep."""


@dataclass(frozen=True)
class Axis:
    name: str
    values: tuple[float, ...] | None  # discrete values (grid: these; other designs: sampled among them)
    bounds: tuple[float, float] | None  # a continuous range (random, lhs, sobol)


@dataclass(frozen=True)
class TerrainSpec:
    kind: str
    height_m: float = 0.1
    depth_m: float = 0.1
    width_m: float = 0.4
    start_m: float | None = None  # None: APPROACH_M ahead of the front wheel's rim
    spec: str = ""  # kind spec: a terrain spec string (physics.terrain.parse_terrain)
    rms_m: float = 0.02  # kind rough (physics.terrain.rough)
    correlation_m: float = 0.3
    seed: int = 0
    length_m: float = 6.0


@dataclass(frozen=True)
class Base:
    """Everything a run needs besides its point: picklable, the same on every worker."""

    rover: Mapping[str, Any]  # the parsed rover.yaml tree
    terrain: TerrainSpec
    duration_s: float | None  # None: auto
    sample_hz: float
    x_rear_m: float
    voltage_v: float | None  # None: the nominal voltage
    control: str
    model: str
    speed_m_s: float = 0.16  # a closed-loop law's commanded speed
    voltage_limit_v: float = 24.0  # a closed-loop law's output clamp
    oracle: bool = False  # a closed-loop law sees the plant's true contact angles


@dataclass(frozen=True)
class SweepSpec:
    base: Base
    axes: tuple[Axis, ...]
    design: str
    n: int  # points of a random, lhs or sobol design
    seed: int
    metrics: tuple[str, ...]
    digest: str  # identity of the sweep (what a resumed sweep must match)

    def points(self) -> list[dict[str, float]]:
        """The design's points, in order: run k is always the same point (``--limit N`` runs the first N)."""
        if self.design == "grid":
            grids = [a.values or () for a in self.axes]
            return [dict(zip((a.name for a in self.axes), combo, strict=True)) for combo in itertools.product(*grids)]
        d = len(self.axes)
        if self.design == "random":
            unit = np.random.default_rng(self.seed).random((self.n, d))
        else:
            from scipy.stats import qmc

            engine = (qmc.LatinHypercube(d, rng=np.random.default_rng(self.seed)) if self.design == "lhs"
                      else qmc.Sobol(d, scramble=True, rng=np.random.default_rng(self.seed)))
            unit = engine.random(self.n)
        out = []
        for row in unit:
            point = {}
            for a, u in zip(self.axes, row.tolist(), strict=True):
                if a.bounds is not None and a.name in WHOLE_AXES:  # the whole numbers lo ... hi, evenly
                    lo, hi = a.bounds
                    point[a.name] = float(min(hi, math.floor(lo + u * (hi - lo + 1.0))))
                elif a.bounds is not None:
                    lo, hi = a.bounds
                    point[a.name] = float(lo + u * (hi - lo))
                else:
                    vals = a.values or ()
                    point[a.name] = float(vals[min(int(u * len(vals)), len(vals) - 1)])
            out.append(point)
        return out


def _num(value: Any, where: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SweepError(f"{where} must be a finite number, got {show(value)}")
    if not lo <= value <= hi:
        raise SweepError(f"{where} = {show(value)} is out of range [{lo:g}, {hi:g}]")
    return float(value)


def _flag(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise SweepError(f"{where} must be true or false, got {show(value)}")
    return value


def _keys(tree: Any, where: str, allowed: set[str]) -> Mapping[str, Any]:
    if not isinstance(tree, Mapping):
        raise SweepError(f"{where} must be a mapping")
    unknown = sorted(set(tree) - allowed)
    if unknown:
        raise SweepError(f"unknown field '{clip(str(unknown[0]))}' in {where}; allowed: {', '.join(sorted(allowed))}")
    return tree


def axis_range(name: str) -> tuple[float, float]:
    """The range an axis' values must lie in (or a SweepError naming an unknown axis)."""
    if name in SPECIAL_AXES:
        lo, hi, _ = SPECIAL_AXES[name]
        return lo, hi
    m = _PAIR_FIELD.match(name)
    path = m.group("path") if m else name
    if path not in RANGES or (m is None) == path.startswith(("geometry.", "joint_limits.")):
        allowed = ", ".join([*SPECIAL_AXES, "a rover.yaml field such as ground.rolling_resistance or "
                             "geometry.pivot_K[0]"])
        raise SweepError(f"unknown axis '{clip(name)}'; allowed: {allowed}")
    lo, hi, _ = RANGES[path]
    return lo, hi


def _axis(name: str, tree: Any, design: str) -> Axis:
    axis = _axis_values(name, tree, design)
    if name in WHOLE_AXES:
        bad = [v for v in (axis.values or ()) + (axis.bounds or ()) if v != math.floor(v)]
        if bad:
            raise SweepError(f"axis '{name}': {bad[0]:g} is not a whole number (seeds are whole numbers)")
    return axis


def _axis_values(name: str, tree: Any, design: str) -> Axis:
    where = f"axis '{clip(name)}'"
    _keys(tree, where, {"values", "range", "count"})
    lo, hi = axis_range(name)
    if "values" in tree:
        if "range" in tree or "count" in tree:
            raise SweepError(f"{where}: give values, or range (and count), not both")
        vals = tree["values"]
        if not isinstance(vals, list) or not vals:
            raise SweepError(f"{where}: empty range (values must be a non-empty list)")
        return Axis(name, tuple(_num(v, f"{where} value", lo, hi) for v in vals), None)
    if "range" not in tree:
        raise SweepError(f"{where} needs values: [...] or range: [lo, hi]")
    rng = tree["range"]
    if not isinstance(rng, list) or len(rng) != 2:
        raise SweepError(f"{where}: range must be [lo, hi], got {show(rng)}")
    a, b = (_num(v, f"{where} range", lo, hi) for v in rng)
    if not a < b:
        raise SweepError(f"{where}: empty range [{a:g}, {b:g}] (lo must be below hi)")
    if design == "grid":
        count = tree.get("count")
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 10_000:
            raise SweepError(f"{where}: a grid needs count: N (a whole number 1 ... 10000) with its range, "
                             f"got {show(count)}")
        return Axis(name, tuple(float(v) for v in np.linspace(a, b, count)) if count > 1 else (a,), None)
    if "count" in tree:
        raise SweepError(f"{where}: count is for a grid design (design {design} samples the range)")
    return Axis(name, None, (a, b))


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a SPEC file (see the module docstring)."""
    path = Path(path)
    tree = load_yaml(path, "sweep spec", SweepError)
    return parse_spec(tree, path.parent)


def parse_spec(tree: Any, folder: Path) -> SweepSpec:
    tree = _keys(tree, "the sweep spec", SPEC_KEYS)
    model = tree.get("model", "planar")
    if model not in MODELS:
        raise SweepError(f"unknown model {show(model)}; allowed: {', '.join(MODELS)}")
    control = tree.get("control", "open")
    if control not in law_names():
        raise SweepError(f"unknown control law {show(control)}; allowed: {', '.join(law_names())}")
    if model == "spatial" and control not in SPATIAL_LAWS:
        raise SweepError(f"control law {control} is planar only: model spatial drives {' or '.join(SPATIAL_LAWS)} "
                         "(control: open or speed)")
    config = tree.get("config")
    if config is not None and not isinstance(config, str):
        raise SweepError(f"field 'config' must be a path (text), got {show(config)}")
    config_path = default_config_path() if config is None else (folder / config)
    rover = load_yaml(config_path, "rover config", SweepError)
    try:
        params_from_dict(rover)
    except RockerBogieError as exc:
        raise SweepError(f"config {clip(str(config_path), 200)}: {exc}") from None
    # terrain
    ttree = _keys(tree.get("terrain", {"kind": "flat"}), "field 'terrain'",
                  {"kind", "height_m", "depth_m", "width_m", "start_m", "spec", "rms_m", "correlation_m", "seed",
                   "length_m"})
    kind = ttree.get("kind")
    if kind not in TERRAIN_KINDS:
        raise SweepError(f"terrain kind {show(kind)} is unknown; allowed: {', '.join(TERRAIN_KINDS)}")
    terrain = TerrainSpec(
        kind=kind,
        height_m=_num(ttree.get("height_m", 0.1), "terrain.height_m", 0.0, 0.25),
        depth_m=_num(ttree.get("depth_m", 0.1), "terrain.depth_m", 0.0, 0.25),
        width_m=_num(ttree.get("width_m", 0.4), "terrain.width_m", 0.2, 5.0),
        start_m=None if ttree.get("start_m") is None else _num(ttree["start_m"], "terrain.start_m", -1e3, 1e3),
        spec=_terrain_spec(ttree.get("spec", ""), folder),
        rms_m=_num(ttree.get("rms_m", 0.02), "terrain.rms_m", 1e-4, 1.0),
        correlation_m=_num(ttree.get("correlation_m", 0.3), "terrain.correlation_m", 0.01, 100.0),
        seed=int(_num(ttree.get("seed", 0), "terrain.seed", 0.0, 2.0 ** 53)),
        length_m=_num(ttree.get("length_m", 6.0), "terrain.length_m", 0.5, 1000.0))
    if ttree.get("seed", 0) != terrain.seed:
        raise SweepError(f"terrain.seed = {show(ttree.get('seed'))} is not a whole number")
    if kind == "spec":
        if not terrain.spec:
            raise SweepError("terrain kind spec needs a terrain spec string in field 'terrain.spec'")
        if model == "spatial":
            from ..physics.spatial.terrain25d import parse_terrain25d

            parse_terrain25d(terrain.spec)
        else:
            from ..physics.terrain import parse_terrain

            parse_terrain(terrain.spec)
    if kind == "rough":
        from ..physics.terrain import rough

        try:  # refuses a bad one here
            rough(terrain.rms_m, terrain.correlation_m, terrain.seed, terrain.length_m)
        except RockerBogieError as exc:
            raise SweepError(f"field 'terrain': {exc}") from None
    dur = tree.get("duration_s", "auto")
    duration = None if dur == "auto" else _num(dur, "field 'duration_s'", 0.01, 600.0)
    if duration is None and kind in ("flat", "spec"):
        raise SweepError("field 'duration_s': auto needs an obstacle (terrain kind step or ditch); give seconds")
    base = Base(rover=rover, terrain=terrain, duration_s=duration,
                sample_hz=_num(tree.get("sample_hz", 50.0), "field 'sample_hz'", 1.0, 10_000.0),
                x_rear_m=_num(tree.get("x_rear_m", 0.0), "field 'x_rear_m'", -1e3, 1e3),
                voltage_v=None if tree.get("voltage_v") is None else _num(tree["voltage_v"], "field 'voltage_v'",
                                                                           -48.0, 48.0),
                control=control, model=model,
                speed_m_s=_num(tree.get("speed_m_s", 0.16), "field 'speed_m_s'", 0.01, 2.0),
                voltage_limit_v=_num(tree.get("voltage_limit_v", 24.0), "field 'voltage_limit_v'", 0.1, 48.0),
                oracle=_flag(tree.get("oracle", False), "field 'oracle'"))
    if model == "spatial" and "oracle" in tree:
        raise SweepError("field 'oracle' is planar only: model spatial's speed loops read the wheel encoders")
    for name in ("speed_m_s", "voltage_limit_v", "oracle"):
        if name in tree and control not in CLOSED_LOOP_LAWS:
            raise SweepError(f"field '{name}' is for a closed-loop control law ({', '.join(CLOSED_LOOP_LAWS)}), "
                             f"not {control}")
    # design
    dtree = _keys(tree.get("design", {"kind": "grid"}), "field 'design'", {"kind", "n", "seed"})
    design = dtree.get("kind")
    if design not in DESIGNS:
        raise SweepError(f"design kind {show(design)} is unknown; allowed: {', '.join(DESIGNS)}")
    n: Any = 0
    seed: Any = 0
    if design != "grid":
        n = dtree.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_RUNS:
            raise SweepError(f"design {design} needs n: the number of runs (1 ... {MAX_RUNS}), got {show(n)}")
        seed = dtree.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise SweepError(f"design seed must be a whole number >= 0, got {show(seed)}")
    elif "n" in dtree or "seed" in dtree:
        raise SweepError("design grid takes no n or seed (the axes' values make the grid)")
    atree = tree.get("axes")
    if not isinstance(atree, Mapping) or not atree:
        raise SweepError("field 'axes' must name at least one axis")
    axes = tuple(_axis(str(name), sub, design) for name, sub in atree.items())
    if design == "grid":
        total = math.prod(len(a.values or ()) for a in axes)
        if total > MAX_RUNS:
            raise SweepError(f"the grid has {total} runs, at most {MAX_RUNS}")
    for a in axes:
        if a.name.startswith("step_height") and kind != "step":
            raise SweepError(f"axis '{a.name}' needs terrain kind step, got {kind}")
        if a.name.startswith("ditch_") and kind != "ditch":
            raise SweepError(f"axis '{a.name}' needs terrain kind ditch, got {kind}")
        if (a.name == "terrain_seed" or a.name.startswith("rough_")) and kind != "rough":
            raise SweepError(f"axis '{a.name}' needs terrain kind rough, got {kind}")
    for a in axes:
        if a.name == "speed_m_s" and control not in CLOSED_LOOP_LAWS:
            raise SweepError(f"axis 'speed_m_s' needs a closed-loop control law ({', '.join(CLOSED_LOOP_LAWS)}), "
                             f"got {control}")
        if a.name == "voltage_v" and control in CLOSED_LOOP_LAWS:
            raise SweepError(f"axis 'voltage_v' is the open-loop drive: control law {control} takes speed_m_s")
    default = [m for m in METRICS if model != "spatial" or m not in SPATIAL_METRICS_MISSING]
    metrics = tree.get("metrics", default)
    if not isinstance(metrics, list) or not metrics:
        raise SweepError("field 'metrics' must be a non-empty list of metric names")
    for m in metrics:
        if m not in METRICS:
            raise SweepError(f"unknown metric {show(m)}; allowed: {', '.join(METRICS)}")
        if model == "spatial" and m in SPATIAL_METRICS_MISSING:
            raise SweepError(f"metric {m} is not available with model spatial ({SPATIAL_METRICS_MISSING[m]}): "
                             "leave it out of 'metrics'")
    keep = tuple(dict.fromkeys([*metrics, "error"]))
    from ..physics.simulate import DEFAULT_METHOD, RUN_MAX_STEP_S, RUN_RTOL

    # The integrator's settings are part of the identity: rows of other settings are other results.
    normal = {"base": {**{k: v for k, v in base.__dict__.items() if k != "terrain"}, "terrain": terrain.__dict__},
              "axes": [a.__dict__ for a in axes], "design": design, "n": n, "seed": seed, "metrics": keep,
              "integrator": [DEFAULT_METHOD, RUN_RTOL, RUN_MAX_STEP_S]}
    digest = hashlib.sha256(json.dumps(normal, sort_keys=True, default=str).encode()).hexdigest()[:16]
    spec = SweepSpec(base=base, axes=axes, design=design, n=n, seed=seed, metrics=keep, digest=digest)
    check_points(spec, spec.points())
    return spec


def _terrain_spec(value: Any, folder: Path) -> str:
    """The SPEC's terrain spec string, a relative ``profile:`` path resolved from the SPEC's folder."""
    if not isinstance(value, str):
        raise SweepError(f"field 'terrain.spec' must be a terrain spec (text), got {show(value)}")
    kind, sep, rest = value.strip().partition(":")
    if kind.strip() == "profile" and sep and rest.strip() and not Path(rest.strip()).expanduser().is_absolute():
        return f"profile:{folder / rest.strip()}"
    return value


def rover_tree(base: Base, point: Mapping[str, float]) -> dict[str, Any]:
    """The rover.yaml tree of a point: the base's, with the point's rover fields set."""
    tree = copy.deepcopy(dict(base.rover))
    for name, value in point.items():
        if name in SPECIAL_AXES:
            continue
        m = _PAIR_FIELD.match(name)
        path = m.group("path") if m else name
        node = tree
        parts = path.split(".")
        for part in parts[:-1]:
            node = node[part]
        if m:
            pair = list(node[parts[-1]])
            pair[int(m.group("i"))] = value
            node[parts[-1]] = pair
        else:
            node[parts[-1]] = value
    if "friction" in point:
        tree["ground"]["friction_coefficient"] = point["friction"]
    return tree


def check_points(spec: SweepSpec, points: Sequence[Mapping[str, float]]) -> None:
    """Every point's rover must be valid (a geometry that closes, limits that make sense): the
    first that is not is one line naming it, before any run."""
    rover_axes = [a.name for a in spec.axes if a.name not in SPECIAL_AXES or a.name == "friction"]
    if not rover_axes:
        return
    seen: set[tuple[float, ...]] = set()
    for k, point in enumerate(points):
        key = tuple(point[a] for a in rover_axes)
        if key in seen:
            continue
        seen.add(key)
        try:
            params_from_dict(rover_tree(spec.base, point))
        except RockerBogieError as exc:
            shown = ", ".join(f"{a} = {point[a]:g}" for a in rover_axes)
            raise SweepError(f"design point {k} ({shown}): {exc}") from None
