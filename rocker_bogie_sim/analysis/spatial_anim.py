"""A 3D animation of a spatial run (matplotlib mplot3d, Agg, Pillow GIF) from a chase view."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..physics.spatial.kinematics3d import WHEELS3D, Joints3D, forward_kinematics, quaternion_matrix
from ..physics.spatial.params3d import CORNERS, SIDE_SIGN, SIDES, Rover3DParams
from ..physics.spatial.run3d import SpatialRun
from ..physics.spatial.terrain25d import Terrain25D


@dataclass(frozen=True)
class Poses3D:
    """The rover's pose over time: times (s), the CoM G (n x 3, m), the body quaternions (n x 4, w x y z)
    and the joint angles, from a simulated run (:meth:`of_run`) or a bag (``analysis/spatial_bag.py``)."""

    t: np.ndarray
    position_m: np.ndarray
    quaternion_wxyz: np.ndarray
    joints: list[Joints3D]

    @classmethod
    def of_run(cls, run: SpatialRun) -> Poses3D:
        joints = []
        for k in range(len(run.t)):
            delta = float(run.state("delta")[k])
            beta = {s: float(run.state(f"psi_{s}")[k] + run.state("theta_y")[k] - SIDE_SIGN[s] * delta)
                    for s in SIDES}
            joints.append(Joints3D(delta=delta, beta_L=beta["L"], beta_R=beta["R"],
                                   steer={c: float(run.state(f"sigma_{c}")[k]) for c in CORNERS}))
        return cls(np.asarray(run.t, dtype=float), np.column_stack([run.state(f"{a}_G") for a in "xyz"]),
                   np.column_stack([run.state(f"q{i}") for i in range(4)]), joints)


def save_gif(run: SpatialRun, params: Rover3DParams, terrain: Terrain25D, path: Path, fps: float = 10.0,
             progress: Callable[[int, int], None] | None = None) -> None:
    """Write ``path`` (GIF) of a simulated run: :func:`save_poses_gif`."""
    save_poses_gif(Poses3D.of_run(run), params, terrain, path, fps, progress)


def save_poses_gif(poses: Poses3D, params: Rover3DParams, terrain: Terrain25D, path: Path, fps: float = 10.0,
                   progress: Callable[[int, int], None] | None = None, title: str = "") -> None:
    """Write ``path`` (GIF): the rover's links and wheels over the terrain, the camera behind it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    r = params.planar.wheel_radius_m
    t = poses.t - poses.t[0]
    trail_xyz = poses.position_m
    frames = np.unique(np.searchsorted(t, np.arange(0.0, t[-1] + 1e-9, 1.0 / fps)).clip(0, len(t) - 1))
    fig = plt.figure(figsize=(6.4, 4.8))
    ax = fig.add_subplot(projection="3d")
    span = 0.8
    theta = np.linspace(0.0, 2.0 * math.pi, 25)

    def draw(i: int) -> None:
        k = int(frames[i])
        ax.cla()
        G = poses.position_m[k]
        R = quaternion_matrix(poses.quaternion_wxyz[k])
        joints = poses.joints[k]
        f = forward_kinematics(params, G, R, joints)
        gx = np.linspace(G[0] - span, G[0] + span, 25)
        gy = np.linspace(G[1] - span, G[1] + span, 25)
        X, Y = np.meshgrid(gx, gy)
        Z = terrain.evaluate(X, Y)[0]
        ax.plot_surface(X, Y, Z, cmap="terrain", alpha=0.55, linewidth=0, antialiased=False, rstride=1, cstride=1)
        for s in SIDES:
            p = f.points
            for a, b in (("C", "K"), ("K", "D"), ("D", "C"), ("A", "K"), ("K", "B")):
                seg = np.array([p[f"{a}{s}"], p[f"{b}{s}"]])
                ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="tab:blue" if a in "CD" else "tab:orange", lw=2)
            ax.plot(*np.array([p["G"], p[f"D{s}"]]).T, color="k", lw=2)
        for w in WHEELS3D:
            c = f.points[w]
            Rw = f.wheels[w]
            ring = c[:, None] + r * (np.cos(theta)[None, :] * Rw[:, [0]] + np.sin(theta)[None, :] * Rw[:, [2]])
            ax.plot(ring[0], ring[1], ring[2], color="k", lw=1.2)
        trail = slice(0, k + 1)
        ax.plot(trail_xyz[trail, 0], trail_xyz[trail, 1], trail_xyz[trail, 2], "r-", lw=1)
        ax.set_xlim(G[0] - span, G[0] + span)
        ax.set_ylim(G[1] - span, G[1] + span)
        ax.set_zlim(G[2] - 0.55, G[2] + 0.35)
        yaw = math.degrees(math.atan2(R[1, 0], R[0, 0]))
        ax.view_init(elev=25.0, azim=yaw - 150.0)  # behind and to the right of the rover
        ax.set_box_aspect((1, 1, 0.55), zoom=1.5)
        ax.set_title(f"{title}t = {t[k]:.1f} s", fontsize=9)
        ax.set_axis_off()
        if progress is not None:
            progress(i, len(frames))

    anim = FuncAnimation(fig, draw, frames=len(frames), interval=1000.0 / fps)
    anim.save(str(path), writer=PillowWriter(fps=round(fps)))
    plt.close(fig)
