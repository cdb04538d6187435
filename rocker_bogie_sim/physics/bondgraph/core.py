"""Bond graphs: elements connected by bonds, and causality assigned by SCAP.

Elements (``kind``):

* ``Se`` / ``Sf``: effort / flow source; ``law`` is an expression (inputs, signals, numbers).
* ``I``: inertia. Integral causality: its state is the momentum p, ``f = p / inertia``,
  ``dp/dt = e``. ``inertia`` is a number or the name of a model parameter.
* ``C``: capacitance. Integral causality. Either linear (``compliance`` number: state q,
  ``e = q / compliance``, ``dq/dt = f``), or *geometric*: ``law`` gives the effort from signals
  because its displacement is a known function of the configuration (the exact integral of
  its flow); then it has no state of its own and its ``energy`` expression is given.
* ``R``: resistance. ``law`` gives the effort from the flow (variable ``f`` in the expression,
  resistance causality); it may read signals and other bond variables. Conductance
  causality is not supported: a graph needing it raises :class:`CausalityError`.
* ``TF`` / ``MTF``: transformer, ``modulus`` (number or expression of signals): with bonds
  in -> out, ``f_out = m f_in`` and ``e_in = m e_out``.
* ``GY``: gyrator, ``modulus`` r: ``e_in = r f_out``, ``e_out = r f_in``.
* ``0`` / ``1``: common-effort / common-flow junctions.

Bonds carry power from ``src`` to ``dst`` (the half arrow). A sensor ``integrate`` on a
1-junction adds a displacement state whose derivative is the junction's flow (positions and
angles needed by modulated elements).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ...errors import RockerBogieError

KINDS = ("Se", "Sf", "I", "C", "R", "TF", "MTF", "GY", "0", "1")


class CausalityError(RockerBogieError, ValueError):
    """The graph cannot be given integral causality (derivative causality or a conflict)."""


@dataclass
class Element:
    name: str
    kind: str
    law: str = ""  # Se, Sf, geometric C, R: expression
    inertia: float | str | None = None  # I: a number, or a parameter's name (its value comes at run time)
    compliance: float | str | None = None  # linear C: the same
    modulus: str = ""  # TF, MTF, GY: expression (a number for TF and GY)
    energy: str = ""  # geometric C: stored energy expression (J), for power balance
    doc: str = ""  # what it models, with units; shown in the DOT picture and in the equations
    group: str = ""  # sub-graph it belongs to (motor_A, ground_A, body, ...)


@dataclass
class Bond:
    name: str
    src: str
    dst: str
    # Causality: the element that imposes the effort on this bond ("src" or "dst" name).
    effort_from: str | None = None

    def other(self, element: str) -> str:
        return self.dst if element == self.src else self.src


@dataclass
class BondGraph:
    """A bond graph under construction. Names are unique across elements."""

    elements: dict[str, Element] = field(default_factory=dict)
    bonds: list[Bond] = field(default_factory=list)
    integrators: dict[str, str] = field(default_factory=dict)  # state name -> 1-junction name

    def add(self, name: str, kind: str, **kw: object) -> str:
        if kind not in KINDS:
            raise ValueError(f"unknown bond-graph element kind '{kind}'; allowed: {', '.join(KINDS)}")
        if name in self.elements:
            raise ValueError(f"bond-graph element '{name}' exists already")
        self.elements[name] = Element(name=name, kind=kind, **kw)  # type: ignore[arg-type]
        return name

    def bond(self, src: str, dst: str, name: str | None = None) -> str:
        for end in (src, dst):
            if end not in self.elements:
                raise ValueError(f"bond to unknown element '{end}'")
        name = name or f"b{len(self.bonds) + 1}"
        if any(b.name == name for b in self.bonds):
            raise ValueError(f"bond '{name}' exists already")
        self.bonds.append(Bond(name=name, src=src, dst=dst))
        return name

    def integrate(self, state: str, junction: str) -> None:
        """Add a displacement state whose derivative is the flow of 1-junction ``junction``."""
        if self.elements.get(junction) is None or self.elements[junction].kind != "1":
            raise ValueError(f"'{junction}' is not a 1-junction")
        self.integrators[state] = junction

    def bonds_of(self, element: str) -> list[Bond]:
        """The bonds at ``element``, in bond order (an index, rebuilt when the bond list changed: the causality
        assignment asks tens of thousands of times, and a scan per call made the spatial graph's build slow)."""
        key = (id(self.bonds), len(self.bonds))
        index = self.__dict__.get("_bond_index")
        if index is None or index[0] != key:
            by: dict[str, list[Bond]] = {}
            for b in self.bonds:
                by.setdefault(b.src, []).append(b)
                if b.dst != b.src:
                    by.setdefault(b.dst, []).append(b)
            index = (key, by)
            self.__dict__["_bond_index"] = index
        return list(index[1].get(element, ()))

    def remove(self, prefix: str) -> None:
        """Remove every element whose group is ``prefix`` (swapping a sub-graph)."""
        gone = {n for n, e in self.elements.items() if e.group == prefix}
        self.elements = {n: e for n, e in self.elements.items() if n not in gone}
        self.bonds = [b for b in self.bonds if b.src not in gone and b.dst not in gone]

    # ------------------------------------------------------------------ checks
    def validate(self) -> None:
        for e in self.elements.values():
            n = len(self.bonds_of(e.name))
            one_port = e.kind in ("Se", "Sf", "I", "C", "R")
            two_port = e.kind in ("TF", "MTF", "GY")
            if one_port and n != 1:
                raise ValueError(f"element '{e.name}' ({e.kind}) needs exactly one bond, has {n}")
            if two_port:
                ins = [b for b in self.bonds if b.dst == e.name]
                outs = [b for b in self.bonds if b.src == e.name]
                if len(ins) != 1 or len(outs) != 1:
                    raise ValueError(f"element '{e.name}' ({e.kind}) needs one bond in and one out")
            if e.kind in ("0", "1") and n < 2:
                raise ValueError(f"junction '{e.name}' needs at least two bonds, has {n}")
            if e.kind == "I" and (e.inertia is None or (not isinstance(e.inertia, str) and not e.inertia > 0)):
                raise ValueError(f"I element '{e.name}' needs inertia > 0")

    # ------------------------------------------------------------------ SCAP
    def assign_causality(self) -> None:
        """Sequential causality assignment procedure (Karnopp, Margolis & Rosenberg).

        1. Sources get their required causality; 2. each I and C in turn gets integral
        causality; 3. each R in turn gets resistance causality; after each choice the
        implications are propagated through junctions, TF, MTF and GY. A conflict, or an
        I or C left in derivative causality, raises :class:`CausalityError` naming it.
        """
        self.validate()
        for b in self.bonds:
            b.effort_from = None
        order = [("Se", "Sf"), ("I", "C"), ("R",)]
        for kinds in order:
            for e in self.elements.values():
                if e.kind not in kinds:
                    continue
                (b,) = self.bonds_of(e.name)
                want = self._preferred(e, b)
                if b.effort_from is None:
                    self._set(b, want)
                    self._propagate()
                elif b.effort_from != want:
                    what = {"I": "derivative causality", "C": "derivative causality",
                            "R": "conductance causality (not supported)"}.get(e.kind, "a causality conflict")
                    raise CausalityError(f"bond-graph element '{e.name}' ({e.kind}) is forced into {what}")
        for b in self.bonds:
            if b.effort_from is None:
                raise CausalityError(f"bond '{b.name}' ({b.src} -> {b.dst}) has no causality (a loop of "
                                     f"junctions without storage or source)")

    def _preferred(self, e: Element, b: Bond) -> str:
        other = b.other(e.name)
        if e.kind in ("Se", "C", "R"):
            return e.name  # Se, C (integral) and R (resistance) impose the effort
        return other  # Sf and I (integral) take the effort and impose the flow

    def _set(self, b: Bond, effort_from: str) -> None:
        if b.effort_from is None:
            b.effort_from = effort_from
        elif b.effort_from != effort_from:
            raise CausalityError(f"causality conflict on bond '{b.name}' ({b.src} -> {b.dst})")

    def _propagate(self) -> None:
        changed = True
        while changed:
            changed = False
            for e in self.elements.values():
                bonds = self.bonds_of(e.name)
                if e.kind == "0":  # exactly one bond imposes effort on the junction
                    imposing = [b for b in bonds if b.effort_from not in (None, e.name)]
                    free = [b for b in bonds if b.effort_from is None]
                    if len(imposing) > 1:
                        raise CausalityError(f"0-junction '{e.name}' gets its effort from two bonds")
                    if len(imposing) == 1 and free:
                        for b in free:
                            self._set(b, e.name)
                        changed = True
                    elif not imposing and len(free) == 1 and all(b.effort_from == e.name
                                                                  for b in bonds if b is not free[0]):
                        self._set(free[0], free[0].other(e.name))
                        changed = True
                elif e.kind == "1":  # exactly one bond imposes flow: it takes effort from the junction
                    flow_in = [b for b in bonds if b.effort_from == e.name]
                    free = [b for b in bonds if b.effort_from is None]
                    if len(flow_in) > 1:
                        raise CausalityError(f"1-junction '{e.name}' gets its flow from two bonds")
                    if len(flow_in) == 1 and free:
                        for b in free:
                            self._set(b, b.other(e.name))
                        changed = True
                    elif not flow_in and len(free) == 1 and all(b.effort_from not in (None, e.name)
                                                                for b in bonds if b is not free[0]):
                        self._set(free[0], e.name)
                        changed = True
                elif e.kind in ("TF", "MTF"):
                    b_in = next(b for b in bonds if b.dst == e.name)
                    b_out = next(b for b in bonds if b.src == e.name)
                    # Effort passes through: either the TF imposes effort on b_in (taken from b_out)...
                    if b_in.effort_from is not None and b_out.effort_from is None:
                        self._set(b_out, e.name if b_in.effort_from != e.name else b_out.dst)
                        changed = True
                    elif b_out.effort_from is not None and b_in.effort_from is None:
                        self._set(b_in, e.name if b_out.effort_from != e.name else b_in.src)
                        changed = True
                elif e.kind == "GY":
                    b_in = next(b for b in bonds if b.dst == e.name)
                    b_out = next(b for b in bonds if b.src == e.name)
                    if b_in.effort_from is not None and b_out.effort_from is None:
                        self._set(b_out, e.name if b_in.effort_from == e.name else b_out.dst)
                        changed = True
                    elif b_out.effort_from is not None and b_in.effort_from is None:
                        self._set(b_in, e.name if b_out.effort_from == e.name else b_in.src)
                        changed = True
