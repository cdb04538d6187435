"""A picture of a large bond graph with matplotlib (no Graphviz needed): the spatial rover's.

Two panels:

* **the sub-graphs**: one box per group (body, orientation, differential, each bogie, each steering
  servo, each wheel's motor and ground contact), placed as on the rover seen from above (front to
  the right, left side up), listing the elements it holds by kind; a line between two boxes for the
  bonds that join them, labelled with their count;
* **one wheel in full** (``detail`` groups, default the front-left wheel's motor and contact): every
  element (boxes coloured by kind as in the DOT picture, junctions as circles) and bond, with the
  arrow of the power direction and the causal stroke that SCAP assigned, at the end where the
  effort acts; the junctions of other groups it is bonded to are shown once, greyed, on the left.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from ..physics.bondgraph.core import BondGraph

COLOURS = {"Se": "#f6d365", "Sf": "#f6d365", "I": "#9fd0f5", "C": "#b7e4a0", "R": "#f4a6a6", "GY": "#d9c2f2",
           "MGY": "#d9c2f2", "TF": "#dddddd", "MTF": "#dddddd", "0": "white", "1": "white"}

# Group placement of the overview (x forward, y left), in panel units.
_WHEEL_XY = {"A": 3.2, "B": 0.0, "C": -3.2}
_SIDE_Y = {"L": 1.0, "R": -1.0}


def _group_xy(group: str) -> tuple[float, float]:
    if group == "body":
        return 0.0, 0.0
    if group == "orientation":
        return -1.6, 0.0
    if group == "differential":
        return 1.6, 0.0
    kind, _, tag = group.partition("_")
    if kind == "bogie":
        return 1.6, 2.6 * _SIDE_Y[tag]
    if kind == "steer":
        return _WHEEL_XY[tag[0]] + 1.2 * (1 if tag[0] == "A" else -1), 5.9 * _SIDE_Y[tag[1]]
    if kind in ("motor", "ground"):
        return _WHEEL_XY[tag[0]], (3.2 if kind == "motor" else 5.0) * _SIDE_Y[tag[1]]
    return 0.0, -7.0


def _kind(g: BondGraph, name: str) -> str:
    e = g.elements[name]
    return "MGY" if e.kind == "GY" and name.startswith("MGY") else e.kind


def render_bond_graph(g: BondGraph, out: Path, title: str, detail: tuple[str, ...] = ("motor_AL", "ground_AL")) -> None:
    """Draw ``g`` (causality assigned) to ``out`` (.png or .svg; the format from the suffix)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, FancyBboxPatch

    fig = plt.figure(figsize=(22, 15))
    ax1 = fig.add_axes((0.01, 0.03, 0.46, 0.86))
    ax2 = fig.add_axes((0.49, 0.01, 0.5, 0.88))
    fig.suptitle(f"{title}: {len(g.elements)} elements, {len(g.bonds)} bonds (causality by SCAP)", fontsize=15,
                 y=0.985)
    # ---- overview
    groups = sorted({e.group or "other" for e in g.elements.values()})
    kinds: dict[str, Counter[str]] = defaultdict(Counter)
    for name, e in g.elements.items():
        kinds[e.group or "other"][_kind(g, name)] += 1
    links: Counter[tuple[str, str]] = Counter()
    for b in g.bonds:
        ga, gb = g.elements[b.src].group or "other", g.elements[b.dst].group or "other"
        if ga != gb:
            links[(ga, gb) if ga < gb else (gb, ga)] += 1
    pos = {grp: _group_xy(grp) for grp in groups}
    for (ga, gb), count in links.items():
        (xa, ya), (xb, yb) = pos[ga], pos[gb]
        ax1.plot([xa, xb], [ya, yb], "-", color="#777777", lw=0.6 + 0.5 * np.log2(count), zorder=1)
        ax1.text(0.5 * (xa + xb), 0.5 * (ya + yb), str(count), fontsize=7, ha="center", va="center", zorder=3,
                 bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none"})
    order = ("Se", "Sf", "I", "C", "R", "GY", "MGY", "TF", "MTF", "0", "1")
    for grp in groups:
        x, y = pos[grp]
        text = grp + "\n" + "  ".join(f"{k} {kinds[grp][k]}" for k in order if kinds[grp][k])
        colour = "#fff4d6" if grp.startswith(("motor", "steer")) else ("#e8f6e1" if grp.startswith("ground")
                                                                         else "#e4effa")
        ax1.text(x, y, text, fontsize=7.5, ha="center", va="center", zorder=4,
                 bbox={"boxstyle": "round,pad=0.4", "fc": colour, "ec": "#333333", "lw": 1.2 if grp in detail else 0.6})
    ax1.set_xlim(-5.3, 5.3)
    ax1.set_ylim(-6.8, 6.8)
    ax1.set_aspect("equal")
    ax1.axis("off")
    ax1.set_title("the sub-graphs, placed as on the rover seen from above (front to the right, left side up);\n"
                  "a line: the bonds between two sub-graphs, with their count", fontsize=10)
    # ---- one wheel in full
    inside = [n for n, e in g.elements.items() if e.group in detail]
    inner = set(inside)
    nbrs: dict[str, list[str]] = defaultdict(list)
    for b in g.bonds:
        nbrs[b.src].append(b.dst)
        nbrs[b.dst].append(b.src)
    # Blocks: each inner 0-junction fed by modulated transformers (a contact direction, the rolling
    # resistance's absolute spin) gets one row per feeding bond, the feeding junction drawn as a copy
    # on the row's left (grey: another sub-graph's; it is one junction, bonded to every block).
    blocks = [n for n in inside if g.elements[n].kind == "0" and
              sum(1 for m in nbrs[n] if g.elements[m].kind == "MTF") >= 2]
    xy: dict[str, tuple[float, float]] = {}
    copies: list[tuple[str, str, tuple[float, float]]] = []  # (junction, the element it feeds, position)
    rows_total = sum(len(nbrs[z]) + 1 for z in blocks)
    top = 0.82
    dy = top / max(rows_total, 1)
    y = top
    for z in blocks:
        feeds = sorted(m for m in nbrs[z] if g.elements[m].kind == "MTF" or
                       (m not in inner or g.elements[m].group != g.elements[z].group) or
                       (g.elements[m].kind == "1" and m.startswith("1_r")))
        chain = [m for m in nbrs[z] if m not in feeds]
        y0 = y
        for m in feeds:
            y -= dy
            if g.elements[m].kind == "MTF":
                xy[m] = (0.3, y)
                src = next(j for j in nbrs[m] if j != z)
                copies.append((src, m, (0.05, y)))
            else:
                copies.append((m, z, (0.05, y)))
        yc = 0.5 * (y0 - dy + y)
        xy[z] = (0.5, yc)
        for k, c in enumerate(sorted(chain)):
            xy[c] = (0.65, yc - k * dy)
            leaves = sorted(x for x in nbrs[c] if x != z and x in inner and x not in xy)
            for i, leaf in enumerate(leaves):
                xy[leaf] = (0.85, yc - k * dy + (i - 0.5 * (len(leaves) - 1)) * 1.4 * dy)
        y -= dy
    # The rest (the motor's chain) along the top, breadth first from the voltage source.
    rest = [n for n in inside if n not in xy]
    start = next((n for n in rest if n.startswith("Se_u")), rest[0] if rest else "")
    layer = {start: 0} if start else {}
    frontier = [start] if start else []
    while frontier:
        nxt = []
        for n in frontier:
            for m in sorted(nbrs[n]):
                if m in rest and m not in layer:
                    layer[m] = layer[n] + 1
                    nxt.append(m)
        frontier = nxt
    cols: dict[int, list[str]] = defaultdict(list)
    for n in rest:
        cols[layer.get(n, max(layer.values(), default=0) + 1)].append(n)
    n_cols = max(cols, default=0) + 1
    for k, names in cols.items():
        for i, n in enumerate(sorted(names, key=lambda s: (g.elements[s].kind not in ("0", "1"), s))):
            xy[n] = (0.05 + 0.9 * k / max(n_cols - 1, 1), 0.97 - i * 0.035)

    box_w, box_h, ring = 0.1, 0.013, 0.009

    def clip(c: tuple[float, float], towards: tuple[float, float], name: str) -> np.ndarray:
        """The point where the line from the centre ``c`` towards ``towards`` leaves the drawing of ``name``."""
        d = np.array(towards) - np.array(c)
        length = float(np.hypot(*d))
        if length == 0.0:
            return np.array(c)
        if _kind(g, name) in ("0", "1"):
            t = ring / length
        else:
            t = min(0.5 * box_w / abs(d[0]) if d[0] else np.inf, 0.5 * box_h / abs(d[1]) if d[1] else np.inf)
        return np.array(c) + min(t, 0.5) * d

    def bond_line(a: tuple[float, float], na: str, b: tuple[float, float], nb: str, stroke_at_b: bool) -> None:
        pa, pb = clip(a, b, na), clip(b, a, nb)
        ax2.annotate("", xy=tuple(pb), xytext=tuple(pa), zorder=1,
                     arrowprops={"arrowstyle": "-|>,head_width=0.12,head_length=0.4", "lw": 0.6, "color": "#444444",
                                 "shrinkA": 0, "shrinkB": 0})
        end, other = (pb, pa) if stroke_at_b else (pa, pb)
        d = end - other
        length = float(np.hypot(*d))
        if length > 0:
            u = d / length
            nrm = np.array([-u[1], u[0]]) * 0.006
            ax2.plot([end[0] - nrm[0], end[0] + nrm[0]], [end[1] - nrm[1], end[1] + nrm[1]], "-", color="#c0392b",
                     lw=1.6, zorder=2)

    copy_of = {(j, m): pos for j, m, pos in copies}
    for b in g.bonds:
        # The causal stroke at the end where the effort acts (the end that does not impose it).
        stroke_at_dst = b.effort_from == b.src
        if (b.src, b.dst) in copy_of:
            bond_line(copy_of[(b.src, b.dst)], b.src, xy[b.dst], b.dst, stroke_at_dst)
        elif (b.dst, b.src) in copy_of:
            bond_line(xy[b.src], b.src, copy_of[(b.dst, b.src)], b.dst, stroke_at_dst)
        elif b.src in xy and b.dst in xy:
            bond_line(xy[b.src], b.src, xy[b.dst], b.dst, stroke_at_dst)

    def draw(n: str, x: float, yy: float, grey: bool) -> None:
        k = _kind(g, n)
        if k in ("0", "1"):
            ax2.add_patch(Circle((x, yy), ring, fc="#eeeeee" if grey else "white", ec="#333333", lw=0.8, zorder=3))
            ax2.text(x, yy, k, fontsize=6, ha="center", va="center", zorder=4)
            ax2.text(x - (0.013 if grey else 0.0), yy - (0.0 if grey else 0.013), n, fontsize=5.5,
                     ha="right" if grey else "center", va="center" if grey else "top", zorder=4,
                     color="#777777" if grey else "#222222")
        else:
            w, h = box_w, box_h
            ax2.add_patch(FancyBboxPatch((x - w / 2, yy - h / 2), w, h, boxstyle="square,pad=0",
                                         fc=COLOURS.get(k, "white"), ec="#333333", lw=0.6, zorder=3))
            ax2.text(x, yy, n, fontsize=5.5, ha="center", va="center", zorder=4)

    for n, (x, yy) in xy.items():
        draw(n, x, yy, False)
    for j, _, (x, yy) in copies:
        draw(j, x, yy, True)
    ax2.set_xlim(-0.06, 1.06)
    ax2.set_ylim(-0.02, 1.02)
    ax2.set_aspect("equal", adjustable="box")
    ax2.axis("off")
    ax2.set_title(f"one wheel in full ({', '.join(detail)}): arrow = power direction, red stroke = causal "
                  "stroke;\ngrey on the left: the junctions feeding each block (one junction each, drawn once per "
                  "block)", fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110 if out.suffix.lower() == ".png" else None)
    plt.close(fig)
