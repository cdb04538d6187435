"""A sweep's figures: a heatmap for every pair of axes, a main-effect plot per axis and, for a climb
map (a grid over friction and step height or ditch depth), the outcome map with each wheel's
quasi-static limit (:func:`..analysis.climbmap_plot.save_climb_map`)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..physics.params import params_from_dict
from .spec import SweepSpec

MAX_BINS = 12
"""An axis with more distinct values is binned (main effects) or drawn run by run (heatmaps)."""
EFFECT_BINS = 8


def plot_metric(spec: SweepSpec) -> str:
    """The metric the figures show: the share of runs that crossed for an obstacle, else the distance."""
    if spec.base.terrain.kind in ("step", "ditch") and "crossed" in spec.metrics:
        return "crossed"
    return "distance_m" if "distance_m" in spec.metrics else next(m for m in spec.metrics if m != "error")


def _bins(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(bin index per value, bin centres): the distinct values when few, else equal-width bins."""
    uniq = np.unique(values)
    if len(uniq) <= MAX_BINS:
        return np.searchsorted(uniq, values), uniq
    edges = np.linspace(values.min(), values.max(), EFFECT_BINS + 1)
    idx = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, EFFECT_BINS - 1)
    return idx, 0.5 * (edges[1:] + edges[:-1])


def _values(rows: list[dict[str, Any]], metric: str) -> np.ndarray:
    out = []
    for r in rows:
        v = r.get(metric)
        out.append(float(v) if v is not None and not r.get("error") else math.nan)
    return np.array(out)


def save_figures(spec: SweepSpec, table: Any, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = table.to_pylist()
    if not rows:
        return []
    metric = plot_metric(spec)
    label = "share of runs that crossed" if metric == "crossed" else metric
    y = _values(rows, metric)
    written = []
    names = [a.name for a in spec.axes]
    for a, b in itertools.combinations(names, 2):
        xa, xb = np.array([r[a] for r in rows]), np.array([r[b] for r in rows])
        fig, ax = plt.subplots(figsize=(6.0, 4.5))
        if len(np.unique(xa)) > MAX_BINS or len(np.unique(xb)) > MAX_BINS:
            # A sampled design (random, lhs, sobol): each run where it is, coloured by the metric.
            ok = np.isfinite(y)
            dots = ax.scatter(xa[ok], xb[ok], c=y[ok], cmap="viridis", s=36, edgecolors="k", linewidths=0.3)
            if (~ok).any():
                ax.scatter(xa[~ok], xb[~ok], marker="x", color="red", label="error")
                ax.legend(fontsize=8)
            fig.colorbar(dots, ax=ax, label="crossed (1) or not (0)" if metric == "crossed" else label)
            ax.set_title(f"{metric}: each run", fontsize=9)
        else:
            ia, ca = _bins(xa)
            ib, cb = _bins(xb)
            grid = np.full((len(cb), len(ca)), np.nan)
            for i in range(len(cb)):
                for j in range(len(ca)):
                    sel = (ib == i) & (ia == j) & np.isfinite(y)
                    if sel.any():
                        grid[i, j] = float(np.mean(y[sel]))
            mesh = ax.pcolormesh(_edges(ca), _edges(cb), grid, cmap="viridis", shading="flat")
            fig.colorbar(mesh, ax=ax, label=label)
            ax.set_title(f"{label}: mean over the runs in each cell", fontsize=9)
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        fig.tight_layout()
        path = out / f"heatmap_{_safe(a)}__{_safe(b)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.4), squeeze=False)
    for ax, a in zip(axes[0], names, strict=True):
        ia, ca = _bins(np.array([r[a] for r in rows]))
        mean = [float(np.nanmean(y[ia == k])) if np.isfinite(y[ia == k]).any() else math.nan for k in range(len(ca))]
        ax.plot(ca, mean, "o-")
        ax.set_xlabel(a)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    fig.suptitle("main effect of each axis (mean over the other axes)", fontsize=9)
    fig.tight_layout()
    path = out / "main_effects.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    climb = climb_map_of(spec, rows)
    if climb is not None:
        from ..analysis.climbmap_plot import save_climb_map

        written.append(save_climb_map(climb, out / "climbmap.png"))
    return written


def _edges(v: np.ndarray) -> np.ndarray:
    if len(v) == 1:
        w = max(abs(float(v[0])) * 0.1, 1e-3)
        return np.array([v[0] - w, v[0] + w])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in name)


def climb_map_of(spec: SweepSpec, rows: list[dict[str, Any]],
                 limits: dict[str, tuple[float | None, ...]] | None = None) -> Any:
    """A :class:`..physics.climbmap.ClimbMap` of a full grid over friction and the obstacle's height, else None.
    ``limits``: each wheel's quasi-static limit per height, sorted (computed here when not given)."""
    from ..physics.climb import WHEEL_KEYS, climb
    from ..physics.climbmap import Cell, ClimbMap
    from .laws import CLOSED_LOOP_LAWS

    names = {a.name for a in spec.axes}
    height_axis = {"step": "step_height_m", "ditch": "ditch_depth_m"}.get(spec.base.terrain.kind)
    if spec.design != "grid" or height_axis is None or names != {"friction", height_axis}:
        return None
    heights = sorted({float(r[height_axis]) for r in rows})
    frictions = sorted({float(r["friction"]) for r in rows})
    by = {(float(r[height_axis]), float(r["friction"])): r for r in rows}
    if len(by) != len(heights) * len(frictions):
        return None  # a partial grid (--limit)
    cells = []
    for h in heights:
        for mu in frictions:
            r = by[(h, mu)]
            outcome = ("error" if r.get("error") else "crossed" if r.get("crossed") else
                       "stalled" if r.get("stalled") else "unfinished")
            dist, st, x_rear = r.get("distance_m"), r.get("stall_time_s"), r.get("final_x_rear_m")
            cells.append(Cell(h, mu, outcome, r.get("stalled_wheel"),
                              float(st) if outcome == "stalled" and st is not None and math.isfinite(st) else None,
                              float(x_rear) if x_rear is not None else math.nan,
                              float(dist) if dist is not None else math.nan, r.get("error") or ""))
    params = params_from_dict(dict(spec.base.rover))
    if limits is None:
        limits = {w: tuple(climb(params, h, w).min_friction for h in heights) for w in WHEEL_KEYS}
    t = spec.base.terrain
    volts = spec.base.voltage_limit_v if spec.base.control in CLOSED_LOOP_LAWS else \
        (spec.base.voltage_v or params.motor.nominal_voltage_v)
    return ClimbMap(kind=t.kind, voltage_v=volts, width_m=t.width_m,
                    heights_m=tuple(heights), frictions=tuple(frictions), cells=tuple(cells), limits=limits)
