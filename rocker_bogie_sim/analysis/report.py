"""``rocker-bogie analyze``: plots, a CSV per topic and summary.json for a run, or two runs overlaid.

Single run: the thesis-style plots of ``simulate`` (trajectories.png, velocity.png,
forces.png) plus motors.png (currents and voltages) and slip.png; ``--compare`` draws
each plot with both runs overlaid (compare_*.png). summary.json has the keys of
``simulate``'s summary, plus what was read and the notes.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..physics.params import WHEEL_NAMES, WHEELS, RoverParams
from ..physics.simulate import detect_events, motion_summary
from ..physics.terrain import Terrain, parse_terrain
from .run_data import RunData
from .sim_plots import COLORS, STYLES, _draw_ground, _pyplot, _save, save_all

RUN_STYLES = ("-", "--")
RUN_ALPHA = (1.0, 0.8)


def topic_csv_name(topic: str) -> str:
    return (re.sub(r"[^A-Za-z0-9_]+", "_", topic).strip("_") or "topic") + ".csv"


def write_csvs(run: RunData, out: Path) -> list[Path]:
    """One CSV per topic: the union of the messages' flat columns, in order of appearance."""
    paths = []
    for topic, rows in run.tables.items():
        keys: dict[str, None] = {}
        for r in rows:
            keys.update(dict.fromkeys(r))
        path = out / topic_csv_name(topic)
        with path.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(keys), restval="")
            w.writeheader()
            for r in rows:
                w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
        paths.append(path)
    return paths


def terrain_of(run: RunData, override: str | None) -> tuple[Terrain, str | None]:
    spec = override or run.summary_in.get("terrain")
    if spec:
        try:
            return parse_terrain(str(spec)), None
        except Exception as exc:  # a terrain of another machine (a profile path): flat, with a note
            return parse_terrain("flat"), f"terrain '{spec}' cannot be loaded ({exc}): drawn as flat ground"
    return parse_terrain("flat"), "the run does not name its terrain: drawn as flat ground (give --terrain SPEC)"


def summary(run: RunData, params: RoverParams, terrain: Terrain) -> dict[str, Any]:
    """The keys of simulate's summary.json, from whatever the run has."""
    s_in = run.summary_in
    traj = run.traj
    out: dict[str, Any] = {
        "scenario": s_in.get("scenario", run.name), "terrain": s_in.get("terrain", terrain.spec),
        "voltage_v": s_in.get("voltage_v"),
        "friction_coefficient": s_in.get("friction_coefficient", params.ground.friction_coefficient),
        "duration_s": None, "distance_m": None, "mean_speed_m_s": None, "final_x_G": None,
        "stalled": None, "stall_time": None, "stalled_wheel": None, "events": s_in.get("events", []),
        "error": s_in.get("error"),
        "real_time_factor": s_in.get("real_time_factor"),
    }
    for k in ("voltage_v", "friction_coefficient", "real_time_factor"):
        if isinstance(out[k], str):
            try:
                out[k] = float(out[k])
            except ValueError:
                pass
    if traj is not None and len(traj["t"]):
        alpha = {w: run.extra[f"alpha_{w}"] for w in WHEELS} if "alpha_A" in run.extra else None
        out.update(motion_summary(traj, alpha))
        if run.kind == "bag" and "alpha_A" in run.extra:
            out["events"] = detect_events(traj, run.extra)
        if out["voltage_v"] is None and "volt_A" in run.extra:
            out["voltage_v"] = float(np.mean([run.extra[f"volt_{w}"] for w in WHEELS]))
    if out["real_time_factor"] is None and run.status:
        out["real_time_factor"] = float(np.median([m.real_time_factor for m in run.status]))
    rep = run.report
    if rep is not None:
        if not rep.complete and out["error"] is None:
            out["error"] = "incomplete bag: " + rep.describe()
        out["read"] = {"messages": rep.messages, "bytes_read": rep.bytes_read, "bytes_total": rep.bytes_total,
                       "complete": rep.complete, "problems": rep.problems}
    out["source"] = str(run.source)
    out["notes"] = run.notes
    return out


# ---------------------------------------------------------------------- plots of one or two runs
def _series_plot(runs: Sequence[RunData], path: Path, panels: list[tuple[str, str, float]], title: str) -> Path:
    """Panels of per-wheel series: (key prefix, y label, scale)."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.6 * len(panels) + 0.6), sharex=True, squeeze=False)
    for ax, (prefix, ylabel, scale) in zip(axes[:, 0], panels, strict=True):
        for r, run in enumerate(runs):
            data = {**(run.traj or {}), **run.extra}
            t = (run.traj or {}).get("t")
            for w in WHEELS:
                y = data.get(f"{prefix}_{w}")
                if t is None or y is None or len(y) != len(t):
                    continue
                label = WHEEL_NAMES[w] + (f" ({run.name})" if len(runs) > 1 else "")
                ax.plot(t, y * scale, color=COLORS[w], ls=RUN_STYLES[r] if len(runs) > 1 else STYLES[w], lw=1.3,
                        alpha=RUN_ALPHA[r], label=label)
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(fontsize=7, ncol=3 if len(runs) == 1 else 2, loc="best")
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].set_title(title)
    fig.tight_layout()
    return _save(fig, path)


def plot_motors(runs: Sequence[RunData], path: Path) -> Path:
    panels = [("i", "current (A)", 1.0)]
    if all("volt_A" in r.extra for r in runs):
        panels.append(("volt", "voltage (V)", 1.0))
    return _series_plot(runs, path, panels, "Motor currents and voltages"
                        if len(panels) == 2 else "Motor currents")


def plot_slip(runs: Sequence[RunData], path: Path) -> Path:
    return _series_plot(runs, path, [("slip", "slip r omega - v_t (cm/s)", 100.0)], "Wheel slip")


def compare_trajectories(runs: Sequence[RunData], terrain: Terrain, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.2))
    xs = np.concatenate([r.traj[f"x_{w}"] for r in runs if r.traj is not None for w in ("A", "B", "C", "G")])
    ys = np.concatenate([r.traj[f"y_{w}"] for r in runs if r.traj is not None for w in ("A", "B", "C", "G")])
    x0, x1 = float(xs.min()) - 0.3, float(xs.max()) + 0.3
    _draw_ground(ax, terrain, x0, x1, float(ys.min()) - 0.1)
    for r, run in enumerate(runs):
        if run.traj is None:
            continue
        for w in ("A", "B", "C", "G"):
            ax.plot(run.traj[f"x_{w}"], run.traj[f"y_{w}"], color=COLORS[w], ls=RUN_STYLES[r], lw=1.3,
                    label=f"{WHEEL_NAMES.get(w, 'CoM')} ({run.name})")
    ax.set_aspect("equal")
    ax.set_xlim(x0, x1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=4, fontsize=7, frameon=False)
    ax.set_title(f"Wheel and CoM paths: {' vs '.join(r.name for r in runs)}", pad=40)
    fig.tight_layout()
    return _save(fig, path)


def compare_speed(runs: Sequence[RunData], path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    for r, run in enumerate(runs):
        if run.traj is not None:
            ax.plot(run.traj["t"], 100 * run.traj["v_G"], ls=RUN_STYLES[r], lw=1.5, label=f"v_G ({run.name})")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("v_G (cm/s)")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=8)
    ax.set_title("Rover speed")
    fig.tight_layout()
    return _save(fig, path)


def compare_forces(runs: Sequence[RunData], path: Path) -> Path:
    return _series_plot(runs, path, [("N", "normal force N (N)", 1.0), ("T", "tangential force T (N)", 1.0)],
                        "Contact forces")


def analyze(run: RunData, params: RoverParams, out: Path, other: RunData | None = None,
            terrain_spec: str | None = None) -> tuple[list[Path], dict[str, Any]]:
    """Write the CSVs, the plots and summary.json of ``run`` (and the comparison with ``other``)."""
    import json

    out.mkdir(parents=True, exist_ok=True)
    terrain, note = terrain_of(run, terrain_spec)
    if note and run.traj is not None:
        run.notes.append(note)
    paths = write_csvs(run, out)
    summ = summary(run, params, terrain)
    if run.traj is not None and len(run.traj["t"]) > 1:
        paths += save_all(run.traj, params, terrain, out, events=summ["events"] or None)
        paths.append(plot_motors([run], out / "motors.png"))
        if "slip_A" in run.extra:
            paths.append(plot_slip([run], out / "slip.png"))
    if other is not None:
        runs = [r for r in (run, other) if r.traj is not None and len(r.traj["t"]) > 1]
        if len(runs) == 2:
            paths.append(compare_trajectories(runs, terrain, out / "compare_trajectories.png"))
            paths.append(compare_speed(runs, out / "compare_velocity.png"))
            paths.append(compare_forces(runs, out / "compare_forces.png"))
            paths.append(plot_motors(runs, out / "compare_motors.png"))
            if all("slip_A" in r.extra for r in runs):
                paths.append(plot_slip(runs, out / "compare_slip.png"))
            else:
                run.notes.append("slip is not in both runs: compare_slip.png skipped")
        else:
            run.notes.append("one of the runs has no trajectory: no comparison plots")
        o_terrain, _ = terrain_of(other, terrain_spec)
        summ["compare"] = summary(other, params, o_terrain)
    (out / "summary.json").write_text(json.dumps(summ, indent=2, default=float) + "\n")
    paths.append(out / "summary.json")
    return paths, summ
