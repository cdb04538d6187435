"""``rocker-bogie optimize``: a design search over rover fields with scipy's differential evolution.

The SPEC is a sweep's (base scenario, ``axes`` as ``range: [lo, hi]`` bounds), plus an
``objective``::

    objective:
      kind: largest_step        # the largest step of heights_m crossed, climbing them in order
      heights_m: [0.08, 0.1, 0.12, 0.14, 0.16]
      maxiter: 6
      popsize: 5
      seed: 0

or ``kind: min_energy_per_m`` (the lowest electrical energy per metre on the base terrain). A design
whose geometry cannot close scores worst. The population is evaluated with the sweep's executor as
``workers`` (a local process pool or a Dask cluster), so the search runs unchanged on either.
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RockerBogieError
from ..physics.loader import load_yaml, show
from ..physics.params import params_from_dict
from .run import run_point
from .spec import Base, SweepError, parse_spec, rover_tree

OBJECTIVES = ("largest_step", "min_energy_per_m")
WORST = 1e3


@dataclass(frozen=True)
class Search:
    base: Base
    names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    kind: str
    heights_m: tuple[float, ...]
    maxiter: int
    popsize: int
    seed: int


def _int(tree: Mapping[str, Any], key: str, default: int, lo: int, hi: int) -> int:
    v = tree.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise SweepError(f"objective.{key} must be a whole number {lo} ... {hi}, got {show(v)}")
    return v


def load_search(path: str | Path) -> Search:
    path = Path(path)
    tree = load_yaml(path, "optimize spec", SweepError)
    if not isinstance(tree, Mapping):
        raise SweepError("the optimize spec must be a mapping")
    obj = tree.get("objective")
    if not isinstance(obj, Mapping):
        raise SweepError("the optimize spec needs an 'objective' mapping (kind, heights_m, maxiter, popsize, seed)")
    unknown = sorted(set(obj) - {"kind", "heights_m", "maxiter", "popsize", "seed"})
    if unknown:
        raise SweepError(f"unknown field '{unknown[0]}' in 'objective'; allowed: heights_m, kind, maxiter, popsize, "
                         "seed")
    kind = obj.get("kind")
    if kind not in OBJECTIVES:
        raise SweepError(f"objective kind {show(kind)} is unknown; allowed: {', '.join(OBJECTIVES)}")
    rest = {k: v for k, v in tree.items() if k not in ("objective", "design")}
    spec = parse_spec({**rest, "design": {"kind": "random", "n": 1}}, path.parent)
    for a in spec.axes:
        if a.bounds is None:
            raise SweepError(f"axis '{a.name}': optimize needs range: [lo, hi] bounds")
    heights: tuple[float, ...] = ()
    if kind == "largest_step":
        if spec.base.terrain.kind != "step":
            raise SweepError("objective largest_step needs terrain kind step")
        hs = obj.get("heights_m")
        if not isinstance(hs, list) or not hs or any(isinstance(h, bool) or not isinstance(h, (int, float))
                                                     or not 0.0 < h <= 0.25 for h in hs):
            raise SweepError(f"objective.heights_m must be a non-empty list of heights in (0, 0.25] m, got {show(hs)}")
        heights = tuple(sorted(float(h) for h in hs))
    return Search(base=spec.base, names=tuple(a.name for a in spec.axes),
                  bounds=tuple(a.bounds for a in spec.axes if a.bounds is not None), kind=kind, heights_m=heights,
                  maxiter=_int(obj, "maxiter", 6, 1, 1000), popsize=_int(obj, "popsize", 5, 2, 100),
                  seed=_int(obj, "seed", 0, 0, 2**31 - 1))


def evaluate(search: Search, x: Sequence[float]) -> float:
    """The objective of a design (smaller is better): minus the largest step crossed (with the
    distance driven on the first step not crossed, in mm, as a tie-breaker), or the energy per metre."""
    point = dict(zip(search.names, (float(v) for v in x), strict=True))
    try:
        params_from_dict(rover_tree(search.base, point))
    except RockerBogieError:
        return WORST  # a geometry that cannot close
    if search.kind == "min_energy_per_m":
        m = run_point(search.base, point)
        e = m["energy_per_m_j"]
        return float(e) if not m["error"] and math.isfinite(e) else WORST
    best, extra = 0.0, 0.0
    for h in search.heights_m:
        m = run_point(search.base, {**point, "step_height_m": h})
        if m["error"] or not m["crossed"]:
            extra = 1e-3 * min(max(float(m["distance_m"]) if math.isfinite(m["distance_m"]) else 0.0, 0.0), 1.0)
            break
        best = h
    return -(best + extra)


def optimize(search: Search, mapper: Callable[[Callable[[Any], float], Iterable[Any]], Sequence[float]]
             ) -> tuple[Any, list[tuple[list[float], float]]]:
    """Run differential evolution with ``mapper`` as its ``workers``; (result, history of (x, f))."""
    from scipy.optimize import differential_evolution

    history: list[tuple[list[float], float]] = []

    def recording(func: Callable[[Any], float], xs: Iterable[Any]) -> list[float]:
        xs = [np.asarray(x, dtype=float) for x in xs]
        fs = [float(f) for f in mapper(func, xs)]
        history.extend((x.tolist(), f) for x, f in zip(xs, fs, strict=True))
        return fs

    kw: dict[str, Any] = {"maxiter": search.maxiter, "popsize": search.popsize, "polish": False,
                          "updating": "deferred", "workers": recording, "init": "sobol"}
    seed_key = "rng" if "rng" in inspect.signature(differential_evolution).parameters else "seed"
    kw[seed_key] = search.seed
    result = differential_evolution(functools.partial(evaluate, search), list(search.bounds), **kw)
    return result, history


def save_outputs(search: Search, result: Any, history: list[tuple[list[float], float]], out: Path) -> dict[str, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyarrow as pa
    import pyarrow.parquet as pq
    import yaml

    out.mkdir(parents=True, exist_ok=True)
    best_point = dict(zip(search.names, (float(v) for v in result.x), strict=True))
    tree = rover_tree(search.base, best_point)
    params_from_dict(tree)
    (out / "best_rover.yaml").write_text("# the best design found by rocker-bogie optimize\n"
                                         + yaml.safe_dump(tree, sort_keys=False))
    cols: dict[str, list[Any]] = {"evaluation": list(range(len(history)))}
    for k, name in enumerate(search.names):
        cols[name] = [x[k] for x, _ in history]
    cols["objective"] = [f for _, f in history]
    pq.write_table(pa.table(cols), out / "history.parquet")
    fs = np.array(cols["objective"])
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    ax.plot(fs, ".", alpha=0.4, label="each design")
    ax.plot(np.minimum.accumulate(fs), "-", label="best so far")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("objective (-largest step crossed, m)" if search.kind == "largest_step" else "energy per metre (J/m)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=110)
    plt.close(fig)
    base = params_from_dict(dict(search.base.rover))
    return {"objective": search.kind, "best": best_point, "best_objective": float(result.fun),
            "evaluations": len(history), "base_objective": evaluate(search, [_base_value(base, n, search)
                                                                             for n in search.names])}


def _base_value(params: Any, name: str, search: Search) -> float:
    """The base rover's value of an axis (to score the base design beside the best)."""
    from .spec import _PAIR_FIELD

    if name == "friction":
        return float(params.ground.friction_coefficient)
    if name == "voltage_v":
        return float(search.base.voltage_v if search.base.voltage_v is not None else params.motor.nominal_voltage_v)
    m = _PAIR_FIELD.match(name)
    path = m.group("path") if m else name
    node: Any = search.base.rover
    for part in path.split("."):
        node = node[part]
    return float(node[int(m.group("i"))] if m else node)
