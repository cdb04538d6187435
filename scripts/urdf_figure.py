"""The URDF's figure: python scripts/urdf_figure.py  (writes docs/img/urdf.png).

The rover of ``urdf/rover.urdf`` (both sides, the right one by its mimic joints) settled on the
0.1 m step with its front wheel on top, drawn from the link transforms the plant publishes on /tf
(``physics/urdf.py``) and the URDF's own boxes and cylinders, over the terrain surface.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this source tree, not an installed copy

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from rocker_bogie_sim.hal.tf import terrain_profile, terrain_triangles
from rocker_bogie_sim.physics.params import load_params
from rocker_bogie_sim.physics.settle import settle
from rocker_bogie_sim.physics.terrain import parse_terrain
from rocker_bogie_sim.physics.urdf import MATERIALS, Shape, Transform, odom_to_base_link, planar_robot

OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "urdf.png"


def matrix(t: Transform) -> np.ndarray:
    x, y, z, w = t.rotation
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = t.translation
    return m


def rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]) @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]) \
        @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])


def faces(shape: Shape) -> list[np.ndarray]:
    """The shape's faces in its own frame (a cylinder as a 24-sided prism along z)."""
    if shape.kind == "box":
        hx, hy, hz = (s / 2 for s in shape.size)
        c = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
        return [c[list(q)] for q in quads]
    r, length = shape.size
    a = np.linspace(0, 2 * np.pi, 25)[:-1]
    rim = np.c_[r * np.cos(a), r * np.sin(a)]
    top, bottom = np.c_[rim, np.full(24, length / 2)], np.c_[rim, np.full(24, -length / 2)]
    sides = [np.array([bottom[k], bottom[(k + 1) % 24], top[(k + 1) % 24], top[k]]) for k in range(24)]
    return [top, bottom, *sides]


def main() -> int:
    params = load_params()
    terrain = parse_terrain("step:height=0.1,start=1.0")
    s = settle(params, terrain, 0.5)
    robot = planar_robot(params)
    g = s.points["G"]
    poses = {"odom": np.eye(4)}
    pending = [odom_to_base_link(float(g[0]), float(g[1]), s.pose.phi), *robot.fixed_transforms(),
               *robot.joint_transforms({"rocker": s.pose.rho, "bogie": s.pose.beta, "wheel_front": 0.4,
                                        "wheel_middle": 1.1, "wheel_rear": 2.0})]
    while pending:
        t = next(t for t in pending if t.parent in poses)
        pending.remove(t)
        poses[t.child] = poses[t.parent] @ matrix(t)
    fig = plt.figure(figsize=(9, 5.5))
    ax = fig.add_subplot(projection="3d")
    # One collection for everything, so that matplotlib orders every face by its depth.
    profile = [(x, z) for x, z in terrain_profile(terrain) if -0.4 <= x <= 1.8]
    ground = np.array(terrain_triangles([(-0.4, 0.0), *profile, (1.8, terrain.height(1.8))])).reshape(-1, 3, 3)
    polys: list[np.ndarray] = [tri * [1.0, 0.6, 1.0] for tri in ground]  # the surface, 0.6 of its width
    colors: list[tuple[float, ...]] = [(0.78, 0.72, 0.6, 0.55)] * len(polys)
    for link in robot.links:
        for shape in link.shapes:
            local = np.eye(4)
            local[:3, :3], local[:3, 3] = rpy(*shape.rpy), shape.xyz
            m = poses[link.name] @ local
            for f in faces(shape):
                polys.append((m[:3, :3] @ f.T).T + m[:3, 3])
                colors.append(MATERIALS[shape.material])
    ax.add_collection3d(Poly3DCollection(polys, facecolors=colors, edgecolors=(0, 0, 0, 0.12), linewidths=0.3))
    ax.set_xlim(-0.4, 1.8)
    ax.set_ylim(-0.55, 0.55)
    ax.set_zlim(-0.05, 0.5)
    ax.set_box_aspect((2.2, 1.1, 0.55))
    ax.view_init(elev=18, azim=-58)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"urdf/rover.urdf on the 0.1 m step: rho = {s.pose.rho:.3f} rad, beta = {s.pose.beta:.3f} rad "
                 "(right side: mimic joints)", fontsize=9)
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=110, bbox_inches="tight")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
