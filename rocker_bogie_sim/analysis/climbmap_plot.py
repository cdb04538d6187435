"""The climb map as a picture: outcome per (friction, height), the quasi-static limits drawn over it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..physics.climbmap import ClimbMap, outcome_grid

LABELS = ("crossed", "front stalls", "middle stalls", "rear stalls", "stalled (no wheel named)", "unfinished",
          "error")
COLOURS = ("#4daf4a", "#e41a1c", "#377eb8", "#984ea3", "#ff7f00", "#bdbdbd", "#000000")
LIMIT_STYLE = {"front": ("#e41a1c", "-"), "middle": ("#377eb8", "--"), "rear": ("#984ea3", ":")}


def save_climb_map(cmap: ClimbMap, path: Path, drive: str | None = None) -> Path:
    """A heatmap of the outcomes with each wheel's quasi-static limit mu*(H) as a line.

    ``drive``: what drove the rover, for the title (default: the map's constant voltage)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    grid = outcome_grid(cmap)
    mus, hs = np.array(cmap.frictions), np.array(cmap.heights_m)

    def edges(v: np.ndarray) -> np.ndarray:
        if len(v) == 1:
            return np.array([v[0] - 0.5 * max(abs(v[0]) * 0.1, 1e-3), v[0] + 0.5 * max(abs(v[0]) * 0.1, 1e-3)])
        mid = 0.5 * (v[1:] + v[:-1])
        return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])

    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    cmap_c = ListedColormap(COLOURS)
    ax.pcolormesh(edges(mus), edges(hs) * 100.0, grid, cmap=cmap_c,
                  norm=BoundaryNorm(np.arange(-0.5, len(COLOURS) + 0.5), len(COLOURS)), edgecolors="white",
                  linewidth=0.3)
    for wheel, limits in cmap.limits.items():
        colour, style = LIMIT_STYLE[wheel]
        pts = [(mu, h * 100.0) for mu, h in zip(limits, hs, strict=True) if mu is not None]
        if pts:
            x, y = zip(*pts, strict=True)
            ax.plot(x, y, "-", color="white", linewidth=4.0)
            ax.plot(x, y, style, color=colour, linewidth=2.0, label=f"{wheel} wheel: quasi-static limit")
    present = sorted(set(grid.ravel().tolist()))
    handles = [Patch(color=COLOURS[k], label=LABELS[k]) for k in present]
    line_handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + line_handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.set_xlim(edges(mus)[0], edges(mus)[-1])
    ax.set_ylim(edges(hs)[0] * 100.0, edges(hs)[-1] * 100.0)
    ax.set_xlabel("ground friction coefficient mu")
    what = "step height" if cmap.kind == "step" else f"ditch depth (width {cmap.width_m:g} m)"
    ax.set_ylabel(f"{what} (cm)")
    head = f"{cmap.kind} at {cmap.voltage_v:g} V" if drive is None else f"{cmap.kind}, {drive}"
    ax.set_title(f"{head}: the outcome of each run\nlines: the friction each wheel "
                 "needs to climb a step of that height quasi-statically", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
