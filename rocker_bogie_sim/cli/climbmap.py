"""``rocker-bogie climbmap``: the outcome of a step or ditch crossing over heights and frictions."""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

from ..errors import RockerBogieError
from ..paths import check_output_dir
from ..physics.climbmap import KINDS, check_axes, parse_range, run_duration_s
from ..physics.params import load_params

CSV_COLUMNS = ("height_m", "friction", "outcome", "wheel", "stall_time_s", "final_x_rear_m", "distance_m", "error")


def add_commands(sub: Any, finite: Any, config: argparse.ArgumentParser) -> None:
    cm = sub.add_parser("climbmap", parents=[config],
                        help="outcome of a step or ditch crossing over heights and frictions",
                        description="One offline run per (height, friction) cell, on a process pool: crossed, "
                                    "stalled (with the wheel that holds the rover), unfinished or error. Writes "
                                    "climbmap.csv, climbmap.json and climbmap.png (the quasi-static limit of each "
                                    "wheel drawn over the map) to DIR.")
    cm.add_argument("--terrain", choices=KINDS, default="step", help="obstacle (default: step)")
    cm.add_argument("--heights", default="0.02:0.14:0.01", metavar="A:B:S",
                    help="step heights or ditch depths in m, START:STOP:STEP (default 0.02:0.14:0.01)")
    cm.add_argument("--frictions", default="0.3:1.0:0.05", metavar="A:B:S",
                    help="friction coefficients, START:STOP:STEP (default 0.3:1.0:0.05)")
    cm.add_argument("--voltage", type=finite, metavar="V", help="voltage on every motor (default: nominal)")
    cm.add_argument("--width", type=finite, default=0.4, metavar="M", help="ditch width (m, default 0.4)")
    cm.add_argument("--workers", type=int, default=os.cpu_count() or 1, metavar="N",
                    help="processes (default: the number of cores)")
    cm.add_argument("--out", metavar="DIR", default="out/climbmap", help="output folder (default: out/climbmap)")
    cm.add_argument("--control", metavar="LAWS",
                    help="comma-separated control laws (open, speed, coordinated, traction, climb) as an axis: "
                         "one closed-loop map per law at --speed, instead of the constant --voltage "
                         "(climbmap_<law>.csv and .png)")
    cm.add_argument("--speed", type=finite, default=0.16, metavar="M_S", help="--control: commanded speed (m/s)")
    cm.add_argument("--voltage-limit", type=finite, default=24.0, metavar="V",
                    help="--control: the laws' output clamp (V; default 24)")
    cm.add_argument("--oracle", action="store_true", help="--control: the plant's true contact angles to the laws")
    cm.set_defaults(func=cmd_climbmap)


def cmd_climbmap(args: argparse.Namespace) -> int:
    out = Path(args.out)
    check_output_dir(out, "--out")
    params = load_params(args.config)
    r = params.wheel_radius_m
    heights = parse_range(args.heights, "--heights", 0.0, 2.5 * r)
    frictions = parse_range(args.frictions, "--frictions", 0.0, 5.0)
    if not 1 <= args.workers <= 256:
        raise RockerBogieError(f"--workers {args.workers} is out of range: use 1 ... 256")
    check_axes(params, args.terrain, heights)
    if not (math.isfinite(args.width) and 2.0 * r < args.width <= 5.0):
        raise RockerBogieError(f"ditch width {args.width} m is out of range: use {2 * r:g} < width <= 5")
    if args.control is not None:
        if args.voltage is not None:
            raise RockerBogieError("--voltage is the constant-voltage map: with --control give --speed "
                                   "(and --voltage-limit)")
        return _law_maps(args, heights, frictions, out)
    if args.oracle:
        raise RockerBogieError("--oracle needs --control LAWS")
    voltage = params.motor.nominal_voltage_v if args.voltage is None else args.voltage
    if not (math.isfinite(voltage) and 0.0 < voltage <= 48.0):
        raise RockerBogieError(f"voltage {voltage} V is out of range: use 0 < voltage <= 48")
    run_duration_s(params, voltage, 1.0)  # refuses a voltage that does not move the rover
    out.mkdir(parents=True, exist_ok=True)
    cmap = sweep_map(args, heights, frictions, out, "open", {"voltage_v": float(voltage)})
    _write_csv(cmap, out / "climbmap.csv")
    counts = {o: sum(c.outcome == o for c in cmap.cells) for o in ("crossed", "stalled", "unfinished", "error")}
    summary = {"terrain": cmap.kind, "voltage_v": cmap.voltage_v, "width_m": cmap.width_m,
               "heights_m": list(cmap.heights_m), "frictions": list(cmap.frictions),
               "quasi_static_limits": {k: list(v) for k, v in cmap.limits.items()},
               "counts": counts}
    (out / "climbmap.json").write_text(json.dumps(summary, indent=2) + "\n")
    from ..analysis.climbmap_plot import save_climb_map

    save_climb_map(cmap, out / "climbmap.png")
    print(f"climb map ({cmap.kind}, {voltage:g} V): {len(cmap.cells)} runs: " +
          ", ".join(f"{n} {k}" for k, n in counts.items()))
    print(f"wrote {out}/climbmap.csv, climbmap.json, climbmap.png")
    return 0


def sweep_map(args: argparse.Namespace, heights: list[float], frictions: list[float], out: Path, control: str,
              drive: dict[str, Any]) -> Any:
    """One climb map as a sweep (the engine of ``rocker-bogie sweep``: its pool, its resumable rows in
    ``DIR/.sweep-<digest>``): a grid over the obstacle's height and friction, ``control`` a SPEC law
    with its ``drive`` fields (voltage_v, or speed_m_s, voltage_limit_v, oracle)."""
    from tqdm import tqdm

    from ..physics.climb import WHEEL_KEYS
    from ..physics.climbmap import _limit_args
    from ..physics.params import params_from_dict
    from ..sweep.engine import LocalPool, Store, run_sweep
    from ..sweep.figures import climb_map_of
    from ..sweep.spec import parse_spec

    height_axis = "step_height_m" if args.terrain == "step" else "ditch_depth_m"
    tree: dict[str, Any] = {"terrain": {"kind": args.terrain, "width_m": float(args.width)}, "duration_s": "auto",
                            "sample_hz": 100.0, "control": control, "design": {"kind": "grid"},
                            "axes": {height_axis: {"values": heights}, "friction": {"values": frictions}}, **drive}
    if args.config is not None:
        tree["config"] = str(Path(args.config).resolve())
    spec = parse_spec(tree, Path.cwd())
    folder = out / f".sweep-{spec.digest}"
    bar = tqdm(total=len(heights) * len(frictions), desc=f"climb map ({args.terrain}, {control})", unit="run",
               file=sys.stderr, disable=None)
    params = params_from_dict(dict(spec.base.rover))
    jobs = [(params, float(h), w) for h in sorted(heights) for w in WHEEL_KEYS]
    try:
        if args.workers > 1:  # the runs, then the quasi-static limits, on one pool
            with LocalPool(args.workers, spec.base) as pool:
                run_sweep(spec, folder, pool=pool,
                          progress=lambda done, failed, skipped, total: bar.update(done + skipped - bar.n))
                found = list(pool.executor.map(_limit_args, jobs))
        else:
            run_sweep(spec, folder, workers=1,
                      progress=lambda done, failed, skipped, total: bar.update(done + skipped - bar.n))
            found = [_limit_args(job) for job in jobs]
    finally:
        bar.close()
    limits = {w: tuple(mu for (_, ww, mu) in found if ww == w) for w in WHEEL_KEYS}
    cmap = climb_map_of(spec, Store(folder, spec).merged().to_pylist(), limits)
    assert cmap is not None
    return cmap


def _write_csv(cmap: Any, path: Path) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for c in cmap.cells:
            w.writerow([f"{c.height_m:.6g}", f"{c.friction:.6g}", c.outcome, c.wheel or "",
                        "" if c.stall_time_s is None else f"{c.stall_time_s:.3f}", f"{c.final_x_rear_m:.4f}",
                        f"{c.distance_m:.4f}", c.error])


def _law_maps(args: argparse.Namespace, heights: list[float], frictions: list[float], out: Path) -> int:
    """``--control``: a closed-loop map per law, each a sweep."""
    from ..analysis.climbmap_plot import save_climb_map
    from ..control.climbmap import largest_crossed_m
    from ..control.laws import LAWS

    laws = [name.strip() for name in args.control.split(",") if name.strip()]
    if not laws:
        raise RockerBogieError("--control: name at least one law (open, speed, coordinated, traction, climb)")
    if len(set(laws)) != len(laws):
        raise RockerBogieError(f"--control '{args.control}': a law repeats")
    for law in laws:
        if law not in LAWS:
            raise RockerBogieError(f"--control '{law}' is unknown: use one of {', '.join(LAWS)}")
    if not (math.isfinite(args.speed) and 0.0 < args.speed <= 2.0):
        raise RockerBogieError(f"speed {args.speed} m/s is out of range: use 0 < speed <= 2")
    out.mkdir(parents=True, exist_ok=True)
    drive = {"speed_m_s": float(args.speed), "voltage_limit_v": float(args.voltage_limit), "oracle": bool(args.oracle)}
    # control/laws.py's open law is the SPEC's feedforward (the SPEC's open is the constant voltage)
    maps = {law: sweep_map(args, heights, frictions, out, "feedforward" if law == "open" else law, drive)
            for law in laws}
    summary: dict[str, Any] = {"terrain": args.terrain, "speed_m_s": args.speed, "voltage_limit_v": args.voltage_limit,
                               "oracle": args.oracle, "width_m": args.width, "heights_m": heights,
                               "frictions": frictions, "laws": {}}
    for law, cmap in maps.items():
        _write_csv(cmap, out / f"climbmap_{law}.csv")
        save_climb_map(cmap, out / f"climbmap_{law}.png",
                       drive=f"'{law}' at {args.speed:g} m/s (limit {args.voltage_limit:g} V)")
        counts = {o: sum(c.outcome == o for c in cmap.cells) for o in ("crossed", "stalled", "unfinished", "error")}
        summary["laws"][law] = {"counts": counts,
                                "largest_crossed_m": {f"{mu:g}": largest_crossed_m(cmap, mu) for mu in frictions}}
        print(f"{law}: {len(cmap.cells)} runs: " + ", ".join(f"{n} {k}" for k, n in counts.items()))
    summary["quasi_static_limits"] = {k: list(v) for k, v in next(iter(maps.values())).limits.items()}
    (out / "climbmap.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {out}/climbmap.json, " + ", ".join(f"climbmap_{law}.csv/.png" for law in laws))
    return 0
