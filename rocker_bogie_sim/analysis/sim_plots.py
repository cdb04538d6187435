"""Plots of a dynamic simulation run (thesis figs. 6.2-6.13): paths, speed, contact forces, animation.

A trajectory is a mapping of equal-length 1-D float arrays with the keys of :data:`TRAJECTORY_KEYS`
(SI units: s, m, m/s, rad, rad/s, A, N). Every public function checks it once, up front, and raises
a one-line :class:`ValueError` naming the offending key. Matplotlib runs on the Agg backend.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..physics.kinematics import Pose, points
from ..physics.params import WHEEL_NAMES, WHEELS, RoverParams
from ..physics.simulate import COLUMNS
from ..physics.terrain import Terrain

TRAJECTORY_KEYS = COLUMNS
"""Keys a trajectory must have (extra keys are ignored)."""

EVENT_KEYS = ("time", "wheel", "what")
"""Keys of an event dict for :func:`plot_velocity`: time (s), wheel ('A'/'front', ...), what (text)."""

COLORS = {"A": "tab:blue", "B": "tab:orange", "C": "tab:green", "G": "k"}
STYLES = {"A": "-", "B": "--", "C": "-."}
"""Line styles of the wheels in the force plots, so that equal forces (A and B on flat ground) both show."""
_GROUND_FILL = "#d9c9a8"
_GROUND_LINE = "#6b5a3a"
_LINK = "#3b5b92"
_WINDOW_MARGIN_M = 0.4
"""The animation shows this much ground (m) behind the rearmost and ahead of the frontmost wheel."""

Trajectory = Mapping[str, Any]
Progress = Callable[[int, int], object]


# ------------------------------------------------------------------------ input checks
def check_trajectory(traj: Trajectory) -> dict[str, np.ndarray]:
    """Validate a trajectory and return its arrays as 1-D float arrays (same keys).

    Raises a one-line ValueError naming the first missing key, a key that is not 1-D or not of
    the length of ``t``, an empty trajectory, or a ``t`` that is not finite and non-decreasing.
    """
    if not isinstance(traj, Mapping):
        raise ValueError(f"trajectory must be a mapping of key -> array, got {type(traj).__name__}")
    for key in TRAJECTORY_KEYS:
        if key not in traj:
            raise ValueError(f"trajectory is missing key '{key}'")
    out: dict[str, np.ndarray] = {}
    for key in TRAJECTORY_KEYS:
        try:
            arr = np.asarray(traj[key], dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"trajectory key '{key}' is not an array of numbers") from None
        if arr.ndim != 1:
            raise ValueError(f"trajectory key '{key}' must be a 1-D array, got shape {arr.shape}")
        out[key] = arr
    n = len(out["t"])
    if n == 0:
        raise ValueError("trajectory is empty: key 't' has no samples")
    for key in TRAJECTORY_KEYS:
        if len(out[key]) != n:
            raise ValueError(f"trajectory key '{key}' has {len(out[key])} samples, but 't' has {n}")
    t = out["t"]
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0.0):
        raise ValueError("trajectory key 't' must be finite and non-decreasing")
    return out


def _check_events(events: Sequence[Mapping[str, Any]] | None) -> list[tuple[float, str]]:
    """(time s, label) of each event; ValueError naming the event and key if one is malformed."""
    out: list[tuple[float, str]] = []
    for i, ev in enumerate(events or ()):
        if not isinstance(ev, Mapping):
            raise ValueError(f"event {i} must be a dict with keys {', '.join(EVENT_KEYS)}")
        for key in EVENT_KEYS:
            if key not in ev:
                raise ValueError(f"event {i} is missing key '{key}'")
        try:
            time = float(ev["time"])
        except (TypeError, ValueError):
            raise ValueError(f"event {i}: key 'time' must be a number, got {ev['time']!r}") from None
        wheel = str(ev["wheel"])
        out.append((time, f"{WHEEL_NAMES.get(wheel, wheel)} {ev['what']}"))
    return out


# ------------------------------------------------------------------------ helpers
def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: str | Path, dpi: int = 130) -> Path:
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    _pyplot().close(fig)
    return out


def _profile(terrain: Terrain, x0: float, x1: float, n: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """Ground profile on [x0, x1] (m): a fine grid plus the terrain vertices in the range.

    Vertices keep their polyline order at equal x, so vertical faces (steps up or down, ditch
    walls) are drawn in the right direction.
    """
    lo, hi = terrain.extent()
    x0, x1 = min(max(x0, lo), hi), max(min(x1, float(np.nextafter(hi, lo))), lo)  # the terrain ends there
    verts = np.asarray(terrain.vertices, dtype=float)
    inside = verts[(verts[:, 0] >= x0) & (verts[:, 0] <= x1)]
    grid = np.linspace(x0, x1, n)
    grid = grid[~np.isin(grid, inside[:, 0])]
    gy = np.array([terrain.height(float(x)) for x in grid])
    xs = np.concatenate([grid, inside[:, 0]])
    ys = np.concatenate([gy, inside[:, 1]])
    order = np.argsort(xs, kind="stable")  # only vertices tie, and they stay in polyline order
    return xs[order], ys[order]


def _draw_ground(ax: Any, terrain: Terrain, x0: float, x1: float, bottom: float) -> tuple[float, float]:
    """Draw the profile on [x0, x1] filled down to ``bottom`` (m); return its (min, max) height."""
    px, py = _profile(terrain, x0, x1)
    ax.fill_between(px, py, min(bottom, float(py.min())), color=_GROUND_FILL, zorder=0, lw=0)
    ax.plot(px, py, color=_GROUND_LINE, lw=1.5, zorder=1, label="_ground")
    return float(py.min()), float(py.max())


def _label(w: str) -> str:
    return f"{w} ({WHEEL_NAMES[w]} wheel)" if w in WHEEL_NAMES else f"{w} (body CoM)"


def _frame_indices(t: np.ndarray, max_frames: int) -> np.ndarray:
    """Indices of at most ``max_frames`` samples, the nearest to evenly spaced times."""
    n = len(t)
    if n <= max_frames:
        return np.arange(n)
    targets = np.linspace(t[0], t[-1], max_frames)
    right = np.clip(np.searchsorted(t, targets), 1, n - 1)
    left = right - 1
    idx = np.where(targets - t[left] <= t[right] - targets, left, right)
    return np.unique(idx)


# ------------------------------------------------------------------------ figures
def plot_trajectories(traj: Trajectory, terrain: Terrain, path: str | Path, title: str = "") -> Path:
    """Paths of the wheel centres A, B, C and of the body CoM G over the terrain (m, equal aspect).

    ``path``: output image (.png/.svg/.pdf). Returns it as a Path.
    """
    tr = check_trajectory(traj)
    plt = _pyplot()
    xs = np.concatenate([tr[f"x_{p}"] for p in ("A", "B", "C", "G")])
    ys = np.concatenate([tr[f"y_{p}"] for p in ("A", "B", "C", "G")])
    x0, x1 = float(xs.min()) - 0.15, float(xs.max()) + 0.15
    span_x = x1 - x0
    # Size the figure for the equal-aspect box, within readable bounds.
    ground = _profile(terrain, x0, x1)[1]
    y0 = min(float(ground.min()), float(ys.min())) - 0.05
    y1 = max(float(ground.max()), float(ys.max())) + 0.08
    height_in = min(7.0, max(2.8, 8.2 * (y1 - y0) / span_x + 1.3))
    fig, ax = plt.subplots(figsize=(9, height_in), constrained_layout=True)
    _draw_ground(ax, terrain, x0, x1, y0 - 1.0)
    for p in ("A", "B", "C", "G"):
        x, y = tr[f"x_{p}"], tr[f"y_{p}"]
        ax.plot(x, y, color=COLORS[p], lw=1.6, ls="--" if p == "G" else "-", label=_label(p), zorder=3)
        ax.plot(x[0], y[0], marker="o", ms=4, color=COLORS[p], zorder=4)
    ax.set_aspect("equal")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=4, fontsize=8, frameon=False)
    ax.set_title(title or f"Wheel and CoM paths on {terrain.spec} (dots: start)", pad=22)
    return _save(fig, path)


def plot_velocity(traj: Trajectory, path: str | Path, title: str = "",
                  events: Sequence[Mapping[str, Any]] | None = None) -> Path:
    """Forward speed of the CoM v_G (cm/s) against time (s), with optional event markers.

    ``events``: dicts with ``time`` (s), ``wheel`` ('A' or 'front', ...) and ``what`` (text); each is
    drawn as a thin vertical line labelled e.g. "front meets obstacle". Events outside the time
    range of the run are not drawn.
    """
    tr = check_trajectory(traj)
    marks = _check_events(events)
    plt = _pyplot()
    t, v_cm = tr["t"], 100.0 * tr["v_G"]
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    ax.plot(t, v_cm, color="tab:blue", lw=1.6, label="v_G (CoM)")
    lo, hi = float(v_cm.min()), float(v_cm.max())
    pad = max(0.15 * (hi - lo), 1.0)
    ax.set_ylim(0.0 if lo >= 0.0 else lo - pad, hi + pad)  # from 0 (a speed), labels below the curve
    if t[-1] > t[0]:
        ax.set_xlim(float(t[0]), float(t[-1]))
    for time, text in marks:
        if not t[0] <= time <= t[-1]:
            continue
        ax.axvline(time, color="0.35", lw=0.7, ls=":", zorder=1)
        ax.text(time, 0.03, text, rotation=90, ha="right", va="bottom", fontsize=7, color="0.25",
                transform=ax.get_xaxis_transform())
    ax.set_xlabel("t (s)")
    ax.set_ylabel("v_G (cm/s)")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.set_title(title or "Rover speed")
    return _save(fig, path)


def plot_forces(traj: Trajectory, path: str | Path, title: str = "") -> Path:
    """Normal (top) and tangential (bottom) contact forces of the three wheels (N) against time (s)."""
    tr = check_trajectory(traj)
    plt = _pyplot()
    t = tr["t"]
    fig, (ax_n, ax_t) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5), constrained_layout=True)
    for w in WHEELS:
        style = {"color": COLORS[w], "ls": STYLES[w], "lw": 1.5, "label": f"{WHEEL_NAMES[w]} ({w})"}
        ax_n.plot(t, tr[f"N_{w}"], **style)
        ax_t.plot(t, tr[f"T_{w}"], **style)
    ax_n.set_ylabel("normal force N (N)")
    ax_t.set_ylabel("tangential force T (N)")
    ax_t.set_xlabel("t (s)")
    if t[-1] > t[0]:
        ax_t.set_xlim(float(t[0]), float(t[-1]))
    for ax in (ax_n, ax_t):
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(fontsize=8, ncol=3, loc="best")
    ax_n.set_title(title or "Contact forces")
    return _save(fig, path)


# ------------------------------------------------------------------------ animation
def animate(traj: Trajectory, params: RoverParams, terrain: Terrain, path: str | Path, fps: int = 20,
            max_frames: int = 200, progress: Progress | None = None) -> Path:
    """Animated GIF of the rover driving over the terrain.

    The run is subsampled to at most ``max_frames`` frames evenly spaced in time, played at
    ``fps`` frames per second. Wheels are circles of radius ``params.wheel_radius_m`` with a spoke
    that turns with the integrated wheel speed; the pivots K and D come from the kinematics. The
    window follows the rover: it is centred on the wheels and always shows at least 0.4 m behind
    the rear and ahead of the front wheel (its width is fixed, the widest such window of the run,
    so the picture does not jump); y covers the whole run. ``progress(i, n)`` is called after
    frame i = 1 ... n is written. Returns ``path``.
    """
    tr = check_trajectory(traj)
    if fps <= 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    if max_frames < 1:
        raise ValueError(f"max_frames must be >= 1, got {max_frames}")
    plt = _pyplot()
    from matplotlib.animation import PillowWriter
    from matplotlib.patches import Circle

    r = params.wheel_radius_m
    t = tr["t"]
    idx = _frame_indices(t, max_frames)
    n = len(idx)
    # Wheel spin angle (rad, counter-clockwise): the spoke turns clockwise when the wheel drives
    # forward. omega_* is relative to the link that carries the motor (the encoder's), so the
    # link's own angle (bogie psi = rho + beta for A and B, rocker rho for C) is added.
    dt = np.diff(t)
    spin = {w: np.concatenate([[0.0], -np.cumsum(0.5 * (tr[f"omega_{w}"][1:] + tr[f"omega_{w}"][:-1]) * dt)])
            + (tr["rho"] + (tr["beta"] if w in ("A", "B") else 0.0)) for w in WHEELS}
    frames = []
    for i in idx:
        pose = Pose(x_C=float(tr["x_C"][i]), y_C=float(tr["y_C"][i]), rho=float(tr["rho"][i]),
                    beta=float(tr["beta"][i]), phi=float(tr["phi"][i]))
        kin = points(params.geometry, pose)
        pts = {p: np.array([tr[f"x_{p}"][i], tr[f"y_{p}"][i]]) for p in ("A", "B", "C", "G")}
        pts["K"], pts["D"] = kin["K"], kin["D"]
        frames.append(pts)

    wheel_x = np.array([[f[w][0] for w in WHEELS] for f in frames])
    width = float((wheel_x.max(axis=1) - wheel_x.min(axis=1)).max()) + 2.0 * _WINDOW_MARGIN_M
    centres = 0.5 * (wheel_x.max(axis=1) + wheel_x.min(axis=1))
    gx0, gx1 = float(centres.min()) - width, float(centres.max()) + width
    wheel_y = np.array([f[w][1] for f in frames for w in WHEELS])
    body_y = np.array([f[p][1] for f in frames for p in ("K", "D", "G")])
    ground = _profile(terrain, gx0, gx1)[1]
    y0 = min(float(ground.min()), float(wheel_y.min()) - r) - 0.06
    y1 = max(float(ground.max()), float(wheel_y.max()) + r, float(body_y.max())) + 0.06
    fig_w = 8.0
    fig_h = min(8.0, max(2.6, fig_w * (y1 - y0) / width + 1.0))
    fig, ax = plt.subplots(figsize=(fig_w, fig_h), dpi=80, constrained_layout=True)
    _draw_ground(ax, terrain, gx0, gx1, y0 - 1.0)
    ax.set_aspect("equal")
    ax.set_ylim(y0, y1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    link = {"color": _LINK, "lw": 3, "solid_capstyle": "round", "zorder": 3}
    links = [(a, b, ax.plot([], [], **link)[0]) for a, b in (("C", "K"), ("K", "A"), ("K", "B"), ("C", "D"),
                                                             ("D", "K"))]
    links.append(("D", "G", ax.plot([], [], color="#444", lw=1.5, zorder=3)[0]))
    wheels = {w: ax.add_patch(Circle((0.0, 0.0), r, fill=True, fc="white", ec="#222", lw=2, zorder=2))
              for w in WHEELS}
    spokes = {w: ax.plot([], [], color="#222", lw=1.2, zorder=2.5)[0] for w in WHEELS}
    com = ax.plot([], [], marker="o", ms=8, mfc="#f2b705", mec="k", ls="", zorder=4)[0]
    joints = ax.plot([], [], marker="o", ms=4, color="k", ls="", zorder=4)[0]
    name = terrain.spec

    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi=80):
        for k, (i, pts) in enumerate(zip(idx, frames, strict=True)):
            for a, b, line in links:
                line.set_data([pts[a][0], pts[b][0]], [pts[a][1], pts[b][1]])
            for w in WHEELS:
                c = pts[w]
                wheels[w].center = (float(c[0]), float(c[1]))
                ang = spin[w][i]
                spokes[w].set_data([c[0], c[0] + r * np.cos(ang)], [c[1], c[1] + r * np.sin(ang)])
            com.set_data([pts["G"][0]], [pts["G"][1]])
            joints.set_data([pts["K"][0], pts["D"][0]], [pts["K"][1], pts["D"][1]])
            mid = float(centres[k])
            ax.set_xlim(mid - 0.5 * width, mid + 0.5 * width)
            ax.set_title(f"{name}   t = {t[i]:5.2f} s   v_G = {100.0 * tr['v_G'][i]:5.1f} cm/s")
            if k == 0:
                fig.canvas.draw()
                fig.set_layout_engine(None)  # freeze the layout: no jitter, and one draw per frame
            writer.grab_frame()
            if progress is not None:
                progress(k + 1, n)
    plt.close(fig)
    return Path(path)


def save_all(traj: Trajectory, params: RoverParams, terrain: Terrain, out_dir: str | Path,
             events: Sequence[Mapping[str, Any]] | None = None, gif: bool = False,
             progress: Progress | None = None) -> list[Path]:
    """Write trajectories.png, velocity.png, forces.png (and animation.gif if ``gif``) to ``out_dir``.

    ``out_dir`` is created if needed. ``progress`` is passed to :func:`animate`. Returns the paths.
    """
    check_trajectory(traj)
    _check_events(events)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        plot_trajectories(traj, terrain, out / "trajectories.png"),
        plot_velocity(traj, out / "velocity.png", title=f"Rover speed on {terrain.spec}", events=events),
        plot_forces(traj, out / "forces.png", title=f"Contact forces on {terrain.spec}"),
    ]
    if gif:
        paths.append(animate(traj, params, terrain, out / "animation.gif", progress=progress))
    return paths
