"""A bond graph in Graphviz DOT: one cluster per sub-graph (group), half arrows for the power
direction and the causal strokes (a tee where the effort acts)."""

from __future__ import annotations

from .core import BondGraph


def to_dot(g: BondGraph, name: str = "bondgraph") -> str:
    """``g`` (causality assigned) as a DOT digraph."""
    colors = {"Se": "#f6d365", "Sf": "#f6d365", "I": "#9ad0f5", "C": "#b5e7a0", "R": "#f7a8a8", "TF": "#dcdcdc",
              "MTF": "#dcdcdc", "GY": "#e0c3fc", "0": "white", "1": "white"}
    lines = [f"digraph {name} {{", '  graph [rankdir=LR, fontname="Helvetica", fontsize=10, overlap=false];',
             '  node [fontname="Helvetica", fontsize=9, style=filled, shape=box];', "  edge [arrowsize=0.6];"]
    groups: dict[str, list[str]] = {}
    for el in g.elements.values():
        groups.setdefault(el.group or "other", []).append(el.name)
    for grp, names in groups.items():
        lines.append(f'  subgraph "cluster_{grp}" {{ label="{grp}"; color="#999999";')
        for name in names:
            el = g.elements[name]
            shape = "circle" if el.kind in ("0", "1") else "box"
            label = el.kind if el.kind in ("0", "1") else f"{el.kind}: {name}"
            tip = el.doc.replace('"', "'")
            lines.append(f'    "{name}" [label="{label}", shape={shape}, fillcolor="{colors[el.kind]}", '
                         f'tooltip="{tip}"];')
        lines.append("  }")
    for b in g.bonds:
        # Half arrow: power direction. Causal stroke (tee) at the end where the effort acts.
        stroke_at_head = b.effort_from == b.src
        attrs = ["arrowhead=lnormal" + ("tee" if stroke_at_head else "")]
        if not stroke_at_head:
            attrs += ["dir=both", "arrowtail=tee"]
        lines.append(f'  "{b.src}" -> "{b.dst}" [{", ".join(attrs)}, tooltip="{b.name}"];')
    lines.append("}")
    return "\n".join(lines) + "\n"
