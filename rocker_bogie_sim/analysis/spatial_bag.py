"""A spatial run from a bag (the recorder's or ``simulate --model spatial --bag``): its track plot and GIF.

Read with the project's bag reader (rosbags' deserialiser, :mod:`..bag.reader`): the pose from
``/odom`` (G and the body quaternion) joined on the stamp with ``/joint_states`` (the rockers,
bogies and steering), the commands from ``/cmd_vel`` and ``/steering_angles``, the terrain from
metadata.yaml's ``terrain`` (custom_data). Times are the plant's stamps (of /odom; the simulated
time in an offline bag) and the controller's stamps on ``/steering_angles``; an unstamped message
(``/cmd_vel``, or ``/steering_angles`` in a bag recorded before the controller stamped it) is put
at the plant's stamp of the instant the recorder received it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..bag.reader import read_bag
from ..errors import RockerBogieError
from ..physics.spatial.simplant3d import STEERED_NAMES, joints_from_named
from .spatial_anim import Poses3D

TOPICS = {"/odom", "/joint_states", "/cmd_vel", "/steering_angles"}


class SpatialBagError(RockerBogieError):
    """The bag lacks what a spatial track needs."""


@dataclass
class Track3D:
    """A spatial run read from a bag (times in s of the log times, from the first pose's)."""

    poses: Poses3D
    speed_m_s: np.ndarray  # odom twist linear.x (base_link)
    yaw_rate_rad_s: np.ndarray  # odom twist angular.z (base_link)
    steer_rad: dict[str, np.ndarray]  # measured, from joint_states, per steered wheel
    cmd_t_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cmd_v_m_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cmd_yaw_rate_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    steer_cmd_t_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    steer_cmd_rad: dict[str, np.ndarray] = field(default_factory=dict)
    custom_data: dict[str, str] = field(default_factory=dict)

    @property
    def t_s(self) -> np.ndarray:
        return self.poses.t


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _custom_data(bag: Path) -> dict[str, str]:
    meta = bag / "metadata.yaml"
    if not meta.is_file():
        return {}
    import yaml

    try:
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    except Exception:
        return {}
    return {str(k): str(v) for k, v in (info.get("custom_data") or {}).items()}


def track_from_bag(bag: str | Path) -> Track3D:
    """The spatial run recorded in ``bag`` (a bag folder)."""
    path = Path(bag)
    msgs, _, _ = read_bag(path, TOPICS)
    missing = [t for t in ("/odom", "/joint_states") if not msgs.get(t)]
    if missing:
        raise SpatialBagError(f"{path}: no {', '.join(missing)} in the bag")
    joints = {_stamp_ns(m): dict(zip(m.name, (float(v) for v in m.position), strict=True))
              for _, m in msgs["/joint_states"]}
    if "rocker_left" not in next(iter(joints.values())):
        raise SpatialBagError(f"{path}: joint_states has no rocker_left: not a spatial run")
    rows = []
    for ts, m in msgs["/odom"]:
        q = joints.get(_stamp_ns(m))
        if q is None:
            continue
        p, o, tw = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
        rows.append((_stamp_ns(m), (p.x, p.y, p.z), (o.w, o.x, o.y, o.z), tw.linear.x, tw.angular.z, q, ts))
    if not rows:
        raise SpatialBagError(f"{path}: odom and joint_states share no stamp")
    # The time axis is the plant's stamps; an unstamped message (cmd_vel, steering_angles of older bags) is put
    # where the plant's stamps were when the bag received it.
    log_ns = np.array([r[6] for r in rows], dtype=float)
    stamp_ns = np.array([r[0] for r in rows], dtype=float)

    def stamp_of(ts: int, m: Any) -> float:
        header = getattr(m, "header", None)
        if header is not None and (header.stamp.sec or header.stamp.nanosec):
            return float(_stamp_ns(m))
        return float(np.interp(float(ts), log_ns, stamp_ns))

    t0_ns = rows[0][0]
    poses = Poses3D(np.array([(r[0] - t0_ns) * 1e-9 for r in rows]), np.array([r[1] for r in rows], dtype=float),
                    np.array([r[2] for r in rows], dtype=float), [joints_from_named(r[5]) for r in rows])
    track = Track3D(poses, np.array([r[3] for r in rows]), np.array([r[4] for r in rows]),
                    {n: np.array([r[5].get(f"steer_{n}", np.nan) for r in rows]) for n in STEERED_NAMES},
                    custom_data=_custom_data(path))
    cmds = msgs.get("/cmd_vel", [])
    if cmds:
        track.cmd_t_s = np.array([(stamp_of(ts, m) - t0_ns) * 1e-9 for ts, m in cmds])
        track.cmd_v_m_s = np.array([float(m.linear.x) for _, m in cmds])
        track.cmd_yaw_rate_rad_s = np.array([float(m.angular.z) for _, m in cmds])
    steer = msgs.get("/steering_angles", [])
    if steer:
        track.steer_cmd_t_s = np.array([(stamp_of(ts, m) - t0_ns) * 1e-9 for ts, m in steer])
        track.steer_cmd_rad = {n: np.array([dict(zip(m.names, m.angles, strict=False)).get(n, np.nan)
                                            for _, m in steer], dtype=float) for n in STEERED_NAMES}
    return track


def save_track_plot(track: Track3D, terrain: Any, path: Path, title: str = "") -> None:
    """``path`` (PNG): the path seen from above over the terrain's heights; the measured and commanded
    yaw rate and speed; the measured and commanded steering angles of the front and rear left wheels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    G = track.poses.position_m
    t = track.t_s
    fig, (top, mid, bottom) = plt.subplots(3, 1, figsize=(7, 9.5), gridspec_kw={"height_ratios": [2, 1, 1]})
    pad = 0.6
    xs = np.linspace(G[:, 0].min() - pad, G[:, 0].max() + pad, 160)
    ys = np.linspace(G[:, 1].min() - pad, G[:, 1].max() + pad, 160)
    X, Y = np.meshgrid(xs, ys)
    Z = np.asarray(terrain.evaluate(X.ravel(), Y.ravel())[0], dtype=float).reshape(X.shape)
    mesh = top.pcolormesh(X, Y, 100 * Z, cmap="terrain", shading="auto")
    fig.colorbar(mesh, ax=top, label="terrain height (cm)")
    top.plot(G[:, 0], G[:, 1], color="tab:red", lw=2, label="body CoM G (/odom)")
    top.plot(G[0, 0], G[0, 1], "ko", label="start")
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title(title or "spatial rover, from the bag")
    top.legend(loc="best", fontsize=8)
    mid.plot(t, track.yaw_rate_rad_s, label="yaw rate (/odom)")
    mid.plot(t, track.speed_m_s, label="speed (/odom)")
    if len(track.cmd_t_s):
        mid.step(track.cmd_t_s, track.cmd_yaw_rate_rad_s, "--", where="post", label="cmd_vel angular.z")
        mid.step(track.cmd_t_s, track.cmd_v_m_s, ":", where="post", label="cmd_vel linear.x")
    mid.set_ylabel("rad/s, m/s")
    mid.legend(loc="best", fontsize=7, ncol=2)
    for name, color in (("front_left", "tab:blue"), ("rear_left", "tab:orange")):
        bottom.plot(t, np.degrees(track.steer_rad[name]), color=color, label=f"{name} (joint_states)")
        if name in track.steer_cmd_rad and len(track.steer_cmd_t_s):
            bottom.step(track.steer_cmd_t_s, np.degrees(track.steer_cmd_rad[name]), "--", color=color, where="post",
                        lw=0.9, label=f"{name} (steering_angles)")
    bottom.set_ylabel("steering (deg)")
    bottom.set_xlabel("time (s, the bag's log times)")
    bottom.legend(loc="best", fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
