"""``rocker-bogie statics`` and ``rocker-bogie climb``: the quasi-static force analysis."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from ..physics.climb import WHEEL_KEYS, climb
from ..physics.params import POINTS, WHEEL_NAMES, WHEELS, RoverParams, load_params
from ..physics.settle import settle
from ..physics.statics import solve_statics
from ..physics.terrain import parse_terrain

CLIMB_TABLE_H_OVER_R = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)


def add_commands(sub: Any, finite: Any, config: argparse.ArgumentParser) -> None:
    st = sub.add_parser("statics", parents=[config],
                        help="settle the rover on a terrain and solve the quasi-static forces",
                        description="Settle the rover with its rear wheel at X on a terrain and solve the "
                                    "optimal-traction quasi-static contact forces.")
    st.add_argument("--terrain", required=True, metavar="SPEC",
                    help="flat | slope:angle=30,start=1.0 | step:height=0.1,start=1.0 | "
                         "ditch:depth=0.1,width=0.4,start=1.0 | profile:PATH.csv (deg, m)")
    st.add_argument("--x-rear", required=True, type=finite, metavar="X", help="rear wheel centre x (m)")
    st.add_argument("--fx", type=finite, default=0.0, metavar="N", help="external force along X at the CoM (N)")
    st.add_argument("--fy", type=finite, default=0.0, metavar="N", help="external force along Y at the CoM (N)")
    st.add_argument("--moment", type=finite, default=0.0, metavar="NM", help="external moment at the CoM (N m)")
    st.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    st.add_argument("--plot", metavar="FILE", help="also draw the pose and the forces to FILE (.png, .svg, .pdf)")
    st.set_defaults(func=_cmd_statics)

    cl = sub.add_parser("climb", parents=[config], help="minimum friction coefficient to climb a step",
                        description="Minimum friction coefficient with which a wheel climbs a step of height H "
                                    "quasi-statically. Without --height: a table over H/r = 0.25 ... 2.0.")
    cl.add_argument("--height", type=finite, metavar="H", help="step height (m)")
    cl.add_argument("--wheel", choices=list(WHEEL_KEYS), help="climbing wheel (default: front; all three "
                                                              "in the table)")
    cl.add_argument("--points", type=int, default=40, metavar="N", help="points along the climbing path (40)")
    cl.add_argument("--json", action="store_true", help="print JSON instead of a table")
    cl.set_defaults(func=_cmd_climb)


def _round(value: float | None, digits: int = 9) -> float | None:
    return None if value is None else round(float(value), digits) + 0.0  # + 0.0: no "-0.0"


def statics_report(params: RoverParams, terrain_spec: str, x_rear_m: float, fx_n: float = 0.0,
                   fy_n: float = 0.0, moment_nm: float = 0.0, plot_path: str | None = None) -> dict[str, Any]:
    """The statics result as the JSON object of ``rocker-bogie statics --json``."""
    terrain = parse_terrain(terrain_spec)
    settled = settle(params, terrain, x_rear_m)
    result = solve_statics(params, settled, fx_n, fy_n, moment_nm)
    if plot_path is not None:
        from ..analysis.pose_plot import save_pose_figure

        _check_plot_path(plot_path)
        save_pose_figure(plot_path, params, terrain, settled, result)
    pose = settled.pose
    return {
        "terrain": terrain.spec,
        "points": {k: [_round(settled.points[k][0]), _round(settled.points[k][1])] for k in POINTS},
        "rho": _round(pose.rho),
        "beta": _round(pose.beta),
        "phi": _round(pose.phi),
        "contact_angles": {w: _round(settled.contacts[w].angle_rad) for w in WHEELS},
        "in_contact": settled.in_contact,
        "normal_forces": {w: _round(result.normal_n[w]) for w in WHEELS},
        "tangential_forces": {w: _round(result.tangential_n[w]) for w in WHEELS},
        "min_friction": _round(result.min_friction),
        "wheel_radius": params.wheel_radius_m,
        "mass": params.mass_kg,
        "gravity": params.gravity_m_s2,
    }


def _check_plot_path(path: str) -> None:
    from ..paths import check_output_file

    check_output_file(path, "--plot", (".png", ".svg", ".pdf"))


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def _print_statics(rep: dict[str, Any]) -> None:
    print(f"terrain {rep['terrain']}   mass {rep['mass']} kg   g {rep['gravity']} m/s^2   "
          f"wheel radius {rep['wheel_radius']} m")
    print(f"pose: rho {math.degrees(rep['rho']):+.3f} deg   beta {math.degrees(rep['beta']):+.3f} deg   "
          f"phi {math.degrees(rep['phi']):+.3f} deg")
    print("point     x (m)      y (m)")
    for k in POINTS:
        x, y = rep["points"][k]
        print(f"  {k}   {x:+9.4f}  {y:+9.4f}")
    print("wheel     contact angle (deg)  in contact   N (N)       T (N)      |T|/N")
    for w in WHEELS:
        n, t = rep["normal_forces"][w], rep["tangential_forces"][w]
        ratio = abs(t) / n if (n is not None and t is not None and n > 1e-9) else None
        print(f"  {w} {WHEEL_NAMES[w]:<7}{math.degrees(rep['contact_angles'][w]):+10.3f}"
              f"{'yes' if rep['in_contact'][w] else 'NO (hangs)':>19}   {_fmt(n, '9.3f')}   {_fmt(t, '9.3f')}"
              f"   {_fmt(ratio, '.4f')}")
    mu = rep["min_friction"]
    print("minimum friction coefficient: " + ("no equilibrium" if mu is None else f"{mu:.6f}"))


def _cmd_statics(args: argparse.Namespace) -> int:
    if args.plot is not None:
        _check_plot_path(args.plot)
    params = load_params(args.config)
    rep = statics_report(params, args.terrain, args.x_rear, args.fx, args.fy, args.moment, plot_path=args.plot)
    if args.json:
        print(json.dumps(rep))
    else:
        _print_statics(rep)
    return 0


def _progress_bar(total: int, desc: str) -> Any:
    from tqdm import tqdm

    # disable=None: a bar on a terminal, nothing in logs and pipes.
    return tqdm(total=total, desc=desc, file=sys.stderr, leave=False, unit="pose", disable=None)


def _cmd_climb(args: argparse.Namespace) -> int:
    params = load_params(args.config)
    r = params.wheel_radius_m
    if args.height is not None:
        wheels = [args.wheel or "front"]
        heights = [args.height]
    else:
        wheels = [args.wheel] if args.wheel else list(WHEEL_KEYS)
        heights = [k * r for k in CLIMB_TABLE_H_OVER_R]
    rows = []
    bar = _progress_bar(len(wheels) * len(heights) * args.points, "climb analysis")
    try:
        for h in heights:
            for w in wheels:
                res = climb(params, h, w, n_points=args.points, progress=lambda i, n: bar.update(1))
                rows.append({"height": h, "wheel": w, "min_friction": _round(res.min_friction),
                             "onset_contact_angle": _round(res.onset_contact_angle_rad), "reason": res.reason})
    finally:
        bar.close()
    if args.json:
        if args.height is not None:
            rows[0].pop("reason")
            print(json.dumps(rows[0]))
        else:
            print(json.dumps([{k: v for k, v in row.items() if k != "reason"} for row in rows]))
        return 0
    print(f"minimum friction coefficient to climb a step (wheel radius r = {r} m); '-': cannot climb")
    print("  H (m)    H/r   " + "".join(f"{w:>10}" for w in wheels) + "   onset angle (deg)")
    for h in heights:
        cells = [row for row in rows if row["height"] == h]
        onset = math.degrees(cells[0]["onset_contact_angle"])
        print(f"  {h:6.4f}  {h / r:5.2f}  " + "".join(f"{_fmt(c['min_friction'], '10.4f')}" for c in cells)
              + f"   {onset:8.2f}")
    for row in rows:
        if row["reason"]:
            print(f"  note: H = {row['height']:.4f} m, {row['wheel']}: {row['reason']}")
    return 0
