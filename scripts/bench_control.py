"""What each control law buys, measured: python scripts/bench_control.py [--quick] [--workers N]

Writes docs/img/control_*.png and docs/data/control_results.json, and prints every figure of
docs/control.md:

1. climb maps (step and ditch; open, traction, climb at 0.16 m/s, limit 24 V) with the quasi-static
   limits, and the largest step and ditch each law crosses at mu = 0.4, 0.6, 0.8;
2. traction against speed (and coordinated, open): energy per metre and mean slip on the 30-degree
   slope and over a 0.05 m step, mu = 0.8;
3. the contact-angle estimator against the plant's angles (RMS and largest error) on the step, the
   ditch and the slope, for the IMU estimator the laws use and the wheel-speed one; traction with
   the estimator against traction with the true angles (--oracle): energy per metre and crossed cells.

Every number comes from the runs of this invocation (closed loop with the 4 kHz fixed-step plant).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this source tree, not an installed copy

from rocker_bogie_sim.analysis.climbmap_plot import save_climb_map
from rocker_bogie_sim.control.climbmap import largest_crossed_m, law_climb_maps
from rocker_bogie_sim.control.estimate import WheelSpeedEstimator
from rocker_bogie_sim.control.laws import make_law
from rocker_bogie_sim.control.measurements import from_snapshot
from rocker_bogie_sim.control.offline import (
    control_summary,
    estimator_error_deg,
    obstacle_goal_x,
    run_closed_loop,
)
from rocker_bogie_sim.physics.params import RoverParams, load_params
from rocker_bogie_sim.physics.plant import SimPlant
from rocker_bogie_sim.physics.scenario import load_scenario
from rocker_bogie_sim.physics.terrain import Terrain, parse_terrain

ROOT = Path(__file__).resolve().parents[1]
IMG = ROOT / "docs" / "img"
OUT = ROOT / "docs" / "data"
SPEED = 0.16
LIMIT_V = 24.0
MAP_LAWS = ("open", "traction", "climb")
TABLE_MUS = (0.4, 0.6, 0.8)


def with_mu(p: RoverParams, mu: float) -> RoverParams:
    return dataclasses.replace(p, ground=dataclasses.replace(p.ground, friction_coefficient=mu))


def maps(p: RoverParams, quick: bool, workers: int, kinds: list[str], stride_m: float, oracle_too: bool,
         results: dict, path: Path, laws: tuple[str, ...] = MAP_LAWS) -> dict:
    heights = [0.04, 0.1, 0.16] if quick else [round(stride_m * k, 2) for k in range(1, round(0.2 / stride_m) + 1)]
    mus = list(TABLE_MUS)
    out: dict = results.setdefault("maps", {})
    for kind in kinds:
        t0 = time.perf_counter()
        res = law_climb_maps(p, kind, heights, mus, laws, SPEED, LIMIT_V, workers=workers)
        oracle = law_climb_maps(p, kind, heights, mus, ("traction",), SPEED, LIMIT_V, workers=workers,
                                oracle=True) if oracle_too else None
        prev = out.get(kind, {})
        kept = prev.get("laws", {}) if prev.get("heights_m") == heights else {}  # the other laws' maps stay
        out[kind] = {"heights_m": heights, "frictions": mus, "wall_s": time.perf_counter() - t0, "laws": kept}
        for law, cmap in res.items():
            save_climb_map(cmap, IMG / f"control_climbmap_{kind}_{law}.png",
                           drive=f"'{law}' at {SPEED:g} m/s (limit {LIMIT_V:g} V)")
            out[kind]["laws"][law] = {
                "largest_m": {f"{mu:g}": largest_crossed_m(cmap, mu) for mu in mus},
                "crossed": sorted((c.height_m, c.friction) for c in cmap.cells if c.outcome == "crossed"),
                "outcomes": {f"{c.height_m:g}@{c.friction:g}": c.outcome + (f" ({c.wheel})" if c.wheel else "")
                             for c in cmap.cells}}
        for law in laws:
            print(f"{kind} {law:<9} largest crossed (m) at mu " +
                  ", ".join(f"{mu:g}: {out[kind]['laws'][law]['largest_m'][f'{mu:g}']}" for mu in mus), flush=True)
        if oracle is not None and "traction" in out[kind]["laws"]:
            oc = oracle["traction"]
            out[kind]["laws"]["traction_oracle"] = {
                "largest_m": {f"{mu:g}": largest_crossed_m(oc, mu) for mu in mus},
                "crossed": sorted((c.height_m, c.friction) for c in oc.cells if c.outcome == "crossed")}
            same = out[kind]["laws"]["traction"]["crossed"] == out[kind]["laws"]["traction_oracle"]["crossed"]
            print(f"{kind} traction with the estimator and with the true angles cross the same cells: {same}")
        path.write_text(json.dumps(results, indent=1) + "\n")  # each kind as it is done
    return out


def efficiency(p: RoverParams) -> dict:
    cases = {"slope30 (mu 0.8)": ("slope:angle=30,start=0.888", 14.0),
             "step 0.05 m (mu 0.8)": ("step:height=0.05,start=0.8", 10.0)}
    pm = with_mu(p, 0.8)
    out: dict = {}
    for name, (spec, duration) in cases.items():
        terrain = parse_terrain(spec)
        out[name] = {}
        for label, law, oracle in (("speed", "speed", False), ("coordinated", "coordinated", False),
                                   ("traction", "traction", False), ("traction --oracle", "traction", True),
                                   ("open", "open", False)):
            res = run_closed_loop(pm, terrain, make_law(law, pm, voltage_limit_v=LIMIT_V), duration, SPEED,
                                  oracle=oracle)
            s = control_summary(res, pm, obstacle_goal_x(terrain, pm.wheel_radius_m))
            slip = s["mean_slip_m_s"]
            out[name][label] = {"energy_per_m_j": s["energy_per_m_j"], "mean_slip_m_s": slip,
                                "mean_slip_all_m_s": float(np.mean(list(slip.values()))),
                                "crossed": s["crossed"], "error": res.error}
        sp, tr, orc = out[name]["speed"], out[name]["traction"], out[name]["traction --oracle"]
        saving = 1.0 - tr["energy_per_m_j"] / sp["energy_per_m_j"]
        out[name]["traction_saving"] = saving
        out[name]["oracle_difference"] = tr["energy_per_m_j"] / orc["energy_per_m_j"] - 1.0
        for label, r in out[name].items():
            if isinstance(r, dict):
                print(f"{name:<22} {label:<18} {r['energy_per_m_j']:7.1f} J/m, mean slip "
                      + ", ".join(f"{1e3 * v:.1f}" for v in r["mean_slip_m_s"].values()) + " mm/s")
        print(f"{name:<22} traction uses {100 * saving:.1f}% less energy per metre than speed; "
              f"the estimator's traction is {100 * out[name]['oracle_difference']:+.1f}% against --oracle", flush=True)
    return out


def wheel_speed_estimator_error(p: RoverParams, terrain: Terrain, duration: float) -> dict:
    """The wheel-speed (kinematic) estimator on an open-loop run, for comparison."""
    plant = SimPlant(p, terrain, 4000.0)
    est = WheelSpeedEstimator(p)
    plant.set_voltages([p.motor.nominal_voltage_v] * 3)
    errs: list[np.ndarray] = []
    v_prev = None
    for k in range(round(duration * 100)):
        s = plant.snapshot()
        v = (s.v_Gx, s.v_Gy)
        acc = (0.0, 0.0) if v_prev is None else ((v[0] - v_prev[0]) / 0.01, (v[1] - v_prev[1]) / 0.01)
        v_prev = v
        a = est.update(from_snapshot(s, SPEED, acc, p.gravity_m_s2))
        touching = np.array(s.normal_force) > 1.0
        e = np.degrees(np.abs(np.angle(np.exp(1j * (a - np.array(s.contact_angle))))))  # wrapped to 180 deg
        errs.append(np.where(touching, e, np.nan))
        plant.advance_to((k + 1) * 0.01, 10 ** 7)
    arr = np.array(errs)
    names = ("front", "middle", "rear")
    return {names[j]: {"rms_deg": float(np.sqrt(np.nanmean(arr[:, j] ** 2))), "max_deg": float(np.nanmax(arr[:, j]))}
            for j in range(3)}


def estimator(p: RoverParams) -> dict:
    out: dict = {}
    for name in ("step", "ditch", "slope30"):
        sc = load_scenario(name)
        res = run_closed_loop(p, sc.terrain, make_law("open", p), sc.duration_s, SPEED)
        out[name] = {"imu": estimator_error_deg(res), "wheel_speed": wheel_speed_estimator_error(p, sc.terrain,
                                                                                                 sc.duration_s)}
        for kind, r in out[name].items():
            print(f"estimator {kind:<11} {name:<8} " + ", ".join(
                f"{w} {v['rms_deg']:.2f} / {v['max_deg']:.1f} deg" for w, v in r.items()) + " (RMS / max)", flush=True)
    return out


def figures(results: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eff = results.get("efficiency", {})
    labels = ["open", "speed", "coordinated", "traction", "traction --oracle"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.0))
    for ax, (case, r) in zip(axes, eff.items(), strict=False):  # none before the efficiency part ran
        e = [r[k]["energy_per_m_j"] for k in labels]
        s = [1e3 * r[k]["mean_slip_all_m_s"] for k in labels]
        x = np.arange(len(labels))
        ax.bar(x, e, color=["#bdbdbd", "#e41a1c", "#377eb8", "#4daf4a", "#a6d96a"])
        for xi, ei, si in zip(x, e, s, strict=True):
            ax.text(xi, ei, f"{ei:.0f} J/m\nslip {si:.1f} mm/s", ha="center", va="bottom", fontsize=7)
        ax.set_xticks(x, labels, rotation=20, fontsize=8)
        ax.set_ylabel("electrical energy per metre (J/m)")
        ax.set_ylim(0, max(e) * 1.3)
        ax.set_title(f"{case}: traction {100 * r['traction_saving']:.0f}% below speed", fontsize=9)
    fig.tight_layout()
    if eff:
        fig.savefig(IMG / "control_energy.png", dpi=110)
    plt.close(fig)
    import matplotlib.image as mpimg

    for kind in results.get("maps", {}):  # the three laws' maps side by side (the README's picture)
        paths = [IMG / f"control_climbmap_{kind}_{law}.png" for law in MAP_LAWS]
        if all(q.exists() for q in paths):
            fig, axes = plt.subplots(1, len(paths), figsize=(6.0 * len(paths), 4.6))
            for ax, q in zip(axes, paths, strict=True):
                ax.imshow(mpimg.imread(q))
                ax.axis("off")
            fig.tight_layout()
            fig.savefig(IMG / f"control_climbmaps_{kind}.png", dpi=90)
            plt.close(fig)
    for kind, m in results.get("maps", {}).items():
        fig, ax = plt.subplots(figsize=(6, 3.6))
        for law, colour in (("open", "#bdbdbd"), ("traction", "#4daf4a"), ("climb", "#984ea3")):
            if law not in m["laws"]:
                continue
            lg = m["laws"][law]["largest_m"]
            mus = [float(k) for k in lg]
            ax.plot(mus, [100 * (v or 0.0) for v in lg.values()], "o-", color=colour, label=law)
        ax.set_xlabel("ground friction coefficient mu")
        ax.set_ylabel(f"largest {'step' if kind == 'step' else 'ditch'} crossed (cm)")
        ax.set_title(f"{kind}: every lower one crossed too (0.16 m/s, limit 24 V)", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(IMG / f"control_largest_{kind}.png", dpi=110)
        plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 heights instead of 10 (a smoke run)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--only", choices=("maps", "efficiency", "estimator"), help="one part (results merged)")
    ap.add_argument("--kinds", default="step,ditch", help="the maps' obstacles (default step,ditch)")
    ap.add_argument("--stride", type=float, default=0.02, help="the maps' height step, from it to 0.2 m (default 0.02)")
    ap.add_argument("--no-oracle-map", action="store_true", help="skip traction --oracle on the maps")
    ap.add_argument("--results", type=Path, default=OUT / "control_results.json",
                    help="the results file (default docs/data/control_results.json)")
    ap.add_argument("--laws", default=",".join(MAP_LAWS),
                    help=f"the maps' laws (default {','.join(MAP_LAWS)}; the others' maps in the results stay)")
    args = ap.parse_args()
    IMG.mkdir(parents=True, exist_ok=True)
    OUT.mkdir(parents=True, exist_ok=True)
    path = args.results
    results = json.loads(path.read_text()) if path.exists() and args.only else {}
    p = load_params()
    t0 = time.perf_counter()
    if args.only in (None, "efficiency"):
        results["efficiency"] = efficiency(p)
    if args.only in (None, "estimator"):
        results["estimator"] = estimator(p)
    if args.only in (None, "maps"):
        results["maps"] = maps(p, args.quick, args.workers, args.kinds.split(","), args.stride,
                               not args.no_oracle_map, results, path, tuple(args.laws.split(",")))
    path.write_text(json.dumps(results, indent=1) + "\n")
    figures(results)
    print(f"wrote {path} and docs/img/control_*.png in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
