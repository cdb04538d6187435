"""State equations generated from a causal bond graph, as straight-line Python source.

After causality assignment every bond variable (effort ``e_<bond>``, flow ``f_<bond>``) has
exactly one defining equation, written by the element that imposes it (see :mod:`.core`).
The equations, the model's signals (geometry computed from the displacement states) and the
state derivatives are sorted by dependency into one sequence of assignments, and compiled
into a function ``rhs(t, x, u, dx, probes)`` that writes into preallocated arrays. The numeric
parameters (``ModelSpec.parameters``) appear in the equations by name and come at run time as an
array (``make_rhs(P, externals)``, :meth:`CompiledModel.bind`), as in the C engine. Every
line of the generated source names the element that wrote it, so each term of the equations
can be traced to its junction, modulus or element (``CompiledModel.source``).

Expressions use a small common subset: numbers, names, + - * /, and the functions sqrt, sin,
cos, tanh, exp, atan2, fabs, fmax, fmin, and ``when(c, a)``: a where c > 0, else 0.0 (the C engine
and the generated Python evaluate a only then: ``c/rbs.h``, :func:`_py_expr`). A signal may
also be a call of an external function that returns several values (the terrain contact).
"""

from __future__ import annotations

import ast
import dataclasses
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .core import Bond, BondGraph, CausalityError

_NAME = re.compile(r"(?<![0-9.])\b[A-Za-z_][A-Za-z_0-9]*")  # not the e of 1e-4
FUNCTIONS = {"sqrt", "sin", "cos", "tanh", "exp", "atan2", "fabs", "fmax", "fmin", "when"}


@dataclass(frozen=True)
class Assign:
    """``targets = expr``; ``call`` set for an external multi-output function."""

    targets: tuple[str, ...]
    expr: str
    origin: str  # the element, junction or signal that defines it
    call: tuple[str, tuple[str, ...]] | None = None  # (function name, argument expressions)
    partials_of: tuple[str, ...] = ()
    """Set on a derivative assignment of an external call (:func:`derivative_assignments`): the call's
    outputs; the targets are then their partial derivatives by the call's arguments, by forward
    differences of the call (``_p_<output>__<argument index>``, outputs first)."""

    def names_used(self) -> list[str]:
        """The names the expression reads, each once, in the order they appear (so that the
        equations, and the C source built from them, come out the same in every process)."""
        text = self.expr if self.call is None else " ".join(self.call[1])
        if self.partials_of:
            text += " " + " ".join(self.partials_of)
        return list(dict.fromkeys(m for m in _NAME.findall(text) if m not in FUNCTIONS))


@dataclass
class ModelSpec:
    """What the graph does not say: signals, inputs, parameters, probes, stiff rates."""

    inputs: Sequence[str] = ()
    signals: Sequence[Assign] = ()
    parameters: dict[str, float] = field(default_factory=dict)
    probes: dict[str, str] = field(default_factory=dict)  # name -> expression
    stiff_rates: dict[str, str] = field(default_factory=dict)  # I/C element -> -d(state')/d(state) (1/s)
    externals: dict[str, Callable[..., Any]] = field(default_factory=dict)


@dataclass
class CompiledModel:
    """A generated model: ``rhs(t, x, u, dx, probes)`` and its bookkeeping."""

    graph: BondGraph
    states: list[str]  # state names, in x order
    state_origin: dict[str, str]  # state -> element or junction it belongs to
    momentum_states: list[str]  # states of I elements (updated first by the stepper)
    inputs: list[str]
    probes: list[str]
    source: str
    equations: list[Assign]
    rhs: Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None], None]
    stiff_rate_index: dict[int, int]  # state index -> probe index of its stiff rate
    parameters: dict[str, float] = field(default_factory=dict)  # name -> value, in the order of P
    make_rhs: Callable[[Sequence[float], dict[str, Callable[..., Any]]], Callable[..., None]] | None = None

    def bind(self, parameters: dict[str, float], externals: dict[str, Callable[..., Any]]) -> CompiledModel:
        """The same equations with other parameter values and externals (no code generation): the
        generated function takes the parameters as an array ``P``, in the order of :attr:`parameters`."""
        if list(parameters) != list(self.parameters):
            raise ValueError("bind: the parameters must be the model's, in its order")
        assert self.make_rhs is not None
        values = {k: float(v) for k, v in parameters.items()}
        return dataclasses.replace(self, parameters=values, rhs=self.make_rhs(list(values.values()), externals))

    def value(self, v: float | str | None) -> float:
        """An element's number, or the value of the parameter it names."""
        return self.parameters[v] if isinstance(v, str) else float(v or 0.0)

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        dx = np.empty(len(self.states))
        self.rhs(t, x, u, dx, None)
        return dx

    def evaluate_probes(self, t: float, x: np.ndarray, u: np.ndarray) -> dict[str, float]:
        dx = np.empty(len(self.states))
        pr = np.empty(len(self.probes))
        self.rhs(t, x, u, dx, pr)
        return dict(zip(self.probes, pr.tolist(), strict=True))


def _py_expr(expr: str) -> str:
    """An expression as Python: ``when(c, a)`` becomes ``((a) if (c) > 0.0 else 0.0)``, which evaluates a
    only where c > 0, as the C macro (``c/rbs.h``) does (a may divide by a zero that c rules out)."""
    k = expr.find("when(")
    while k >= 0:
        if k > 0 and (expr[k - 1].isalnum() or expr[k - 1] == "_"):
            k = expr.find("when(", k + 1)
            continue
        depth, comma, i = 0, -1, k + 5
        while True:
            ch = expr[i]
            if ch == "(":
                depth += 1
            elif ch == ")":
                if depth == 0:
                    break
                depth -= 1
            elif ch == "," and depth == 0 and comma < 0:
                comma = i
            i += 1
        cond, arg = _py_expr(expr[k + 5:comma].strip()), _py_expr(expr[comma + 1:i].strip())
        expr = f"{expr[:k]}(({arg}) if ({cond}) > 0.0 else 0.0){expr[i + 1:]}"
        k = expr.find("when(", k + 1)
    return expr


def _value(v: float | str | None) -> str:
    """A number as a literal, or a parameter's name as it is."""
    return v if isinstance(v, str) else repr(v)


def _signed_sum(terms: list[tuple[int, str]]) -> str:
    if not terms:
        return "0.0"
    out = ""
    for sign, name in terms:
        out += (" + " if sign > 0 else " - ") + name if out else ("" if sign > 0 else "-") + name
    return out


def bond_equations(g: BondGraph) -> tuple[list[Assign], dict[str, tuple[str, int]]]:
    """Defining equation of every bond variable, and the derivatives of the storage states.

    Returns (equations, derivatives) with derivatives: state -> (variable, sign).
    """
    eqs: list[Assign] = []
    deriv: dict[str, tuple[str, int]] = {}

    def e(b: Bond) -> str:
        return f"e_{b.name}"

    def f(b: Bond) -> str:
        return f"f_{b.name}"

    for el in g.elements.values():
        bonds = g.bonds_of(el.name)
        k = el.kind
        if k in ("Se", "Sf", "I", "C", "R"):
            (b,) = bonds
            into = b.dst == el.name
            if k == "Se":
                eqs.append(Assign((e(b),), f"({el.law})" if into is False else f"-({el.law})", el.name))
            elif k == "Sf":
                eqs.append(Assign((f(b),), f"({el.law})" if not into else f"-({el.law})", el.name))
            elif k == "I":
                state = f"p_{el.name}"
                eqs.append(Assign((f(b),), f"{state} / {_value(el.inertia)}" if into else
                                  f"-{state} / {_value(el.inertia)}", el.name))
                deriv[state] = (e(b), 1)
            elif k == "C":
                if el.compliance is not None:
                    state = f"q_{el.name}"
                    eqs.append(Assign((e(b),), f"{state} / {_value(el.compliance)}" if into else
                                      f"-{state} / {_value(el.compliance)}", el.name))
                    deriv[state] = (f(b), 1)
                else:
                    eqs.append(Assign((e(b),), f"({el.law})" if into else f"-({el.law})", el.name))
            else:  # R, resistance causality: effort from flow
                if b.effort_from != el.name:
                    raise CausalityError(f"R element '{el.name}' needs resistance causality")
                law = re.sub(r"(?<![0-9.])\bf\b", f(b) if into else f"(-{f(b)})", el.law)
                eqs.append(Assign((e(b),), f"({law})" if into else f"-({law})", el.name))
        elif k in ("TF", "MTF", "GY"):
            b_in = next(b for b in bonds if b.dst == el.name)
            b_out = next(b for b in bonds if b.src == el.name)
            m = f"({el.modulus})"
            if k in ("TF", "MTF"):
                if b_in.effort_from == el.name:
                    eqs.append(Assign((e(b_in),), f"{m} * {e(b_out)}", el.name))
                    eqs.append(Assign((f(b_out),), f"{m} * {f(b_in)}", el.name))
                else:
                    eqs.append(Assign((e(b_out),), f"{e(b_in)} / {m}", el.name))
                    eqs.append(Assign((f(b_in),), f"{f(b_out)} / {m}", el.name))
            else:
                if b_in.effort_from == el.name:
                    eqs.append(Assign((e(b_in),), f"{m} * {f(b_out)}", el.name))
                    eqs.append(Assign((e(b_out),), f"{m} * {f(b_in)}", el.name))
                else:
                    eqs.append(Assign((f(b_out),), f"{e(b_in)} / {m}", el.name))
                    eqs.append(Assign((f(b_in),), f"{e(b_out)} / {m}", el.name))
        else:  # junctions
            if k == "0":
                strong = next(b for b in bonds if b.effort_from != el.name)
                for b in bonds:
                    if b is not strong:
                        eqs.append(Assign((e(b),), e(strong), el.name))
                var, make = f, f
            else:
                strong = next(b for b in bonds if b.effort_from == el.name)
                for b in bonds:
                    if b is not strong:
                        eqs.append(Assign((f(b),), f(strong), el.name))
                var, make = e, e
            # Balance: sum over bonds in = sum over bonds out (flows at 0, efforts at 1).
            s_in = 1 if strong.dst == el.name else -1
            terms = []
            for b in bonds:
                if b is strong:
                    continue
                sign = 1 if b.dst == el.name else -1
                terms.append((-sign * s_in, make(b)))
            eqs.append(Assign((var(strong),), _signed_sum(terms), el.name))
    return eqs, deriv


def _topo(assigns: list[Assign], known: set[str]) -> list[Assign]:
    defined: dict[str, Assign] = {}
    for a in assigns:
        for t in a.targets:
            if t in defined:
                raise CausalityError(f"'{t}' is defined twice (by {defined[t].origin} and {a.origin})")
            defined[t] = a
    out: list[Assign] = []
    done: set[int] = set()
    visiting: set[int] = set()

    def visit(a: Assign) -> None:
        if id(a) in done:
            return
        if id(a) in visiting:
            raise CausalityError(f"algebraic loop through '{a.targets[0]}' (defined by {a.origin})")
        visiting.add(id(a))
        for name in a.names_used():
            if name in known:
                continue
            dep = defined.get(name)
            if dep is None:
                raise CausalityError(f"'{name}', used by {a.origin}, is not defined")
            visit(dep)
        visiting.discard(id(a))
        done.add(id(a))
        out.append(a)

    for a in assigns:
        visit(a)
    return out


def generate(g: BondGraph, spec: ModelSpec) -> CompiledModel:
    """Assign causality, derive the equations and compile them into Python."""
    g.assign_causality()
    eqs, deriv = bond_equations(g)
    states = [s for s in deriv if s.startswith("p_")] + list(g.integrators) + \
        [s for s in deriv if s.startswith("q_")]
    origin = {s: s[2:] for s in deriv}
    junction_flow: dict[str, str] = {}
    for state, junction in g.integrators.items():
        b = next(iter(g.bonds_of(junction)))
        junction_flow[state] = f"f_{b.name}"
        origin[state] = junction
    known = set(states) | set(spec.inputs) | set(spec.parameters) | {"t"}
    probe_exprs = dict(spec.probes)
    # Power bookkeeping: every source's delivered power, every R's dissipation, stored energy.
    src, diss, stored = [], [], []
    for el in g.elements.values():
        if el.kind in ("Se", "Sf", "R", "I", "C"):
            (b,) = g.bonds_of(el.name)
            power = f"e_{b.name} * f_{b.name}"
            if el.kind in ("Se", "Sf"):
                src.append(power if b.src == el.name else f"-({power})")
            elif el.kind == "R":
                diss.append(power if b.dst == el.name else f"-({power})")
            elif el.kind == "I":
                stored.append(f"0.5 * p_{el.name} * p_{el.name} / {_value(el.inertia)}")
            elif el.compliance is not None:
                stored.append(f"0.5 * q_{el.name} * q_{el.name} / {_value(el.compliance)}")
            elif el.energy:
                stored.append(f"({el.energy})")
    probe_exprs["P_source"] = " + ".join(src) or "0.0"
    probe_exprs["P_dissipated"] = " + ".join(diss) or "0.0"
    probe_exprs["E_stored"] = " + ".join(stored) or "0.0"
    stiff_index: dict[int, int] = {}
    for el_name, rate in spec.stiff_rates.items():
        owner = next((s for s in states if origin[s] == el_name), None)
        if owner is None:
            raise ValueError(f"stiff rate for '{el_name}', which has no state")
        probe_exprs[f"lambda_{el_name}"] = rate
        stiff_index[states.index(owner)] = list(probe_exprs).index(f"lambda_{el_name}")
    outputs = [Assign((f"__dx_{i}",), deriv[s][0] if s in deriv else junction_flow[s], f"d{s}/dt")
               for i, s in enumerate(states)]
    probes = [Assign((f"__pr_{i}",), expr, f"probe {name}") for i, (name, expr) in enumerate(probe_exprs.items())]
    ordered = _topo([*spec.signals, *eqs, *outputs, *probes], known)
    externals = [a.call[0] for a in ordered if a.call is not None]
    source = _python_source(ordered, states, list(spec.inputs), spec.parameters, len(probe_exprs),
                            list(dict.fromkeys(externals)))
    namespace: dict[str, Any] = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tanh": math.tanh,
                                 "exp": math.exp, "atan2": math.atan2, "fabs": abs, "fmax": max, "fmin": min}
    exec(compile(source, "<bond-graph>", "exec"), namespace)
    make_rhs = namespace["make_rhs"]
    values = {k: float(v) for k, v in spec.parameters.items()}
    return CompiledModel(graph=g, states=states, state_origin=origin,
                         momentum_states=[s for s in states if s.startswith("p_")], inputs=list(spec.inputs),
                         probes=list(probe_exprs), source=source, equations=ordered,
                         rhs=make_rhs(list(values.values()), dict(spec.externals)),
                         stiff_rate_index=stiff_index, parameters=values, make_rhs=make_rhs)


def _python_source(ordered: list[Assign], states: list[str], inputs: list[str], params: dict[str, float],
                   n_probes: int, externals: list[str]) -> str:
    """``make_rhs(P, externals)``: the parameters from the array P (in the order of ``params``) and the
    external functions bound once, then ``rhs(t, x, u, dx, probes)`` over them."""
    lines = ["def make_rhs(P, externals):"]
    lines += [f"    {name} = externals[{name!r}]" for name in externals]
    if params:
        lines.append(f"    {', '.join(params)}, = P")
    else:
        lines.append("    del P")
    lines.append("")
    lines.append("    def rhs(t, x, u, dx, probes):")
    if states:
        lines.append(f"        {', '.join(states)}, = x" if len(states) > 1 else f"        {states[0]} = x[0]")
    if inputs:
        lines.append(f"        {', '.join(inputs)}, = u" if len(inputs) > 1 else f"        {inputs[0]} = u[0]")
    probe_lines = []
    for a in ordered:
        if a.targets[0].startswith("__pr_"):
            probe_lines.append(f"            probes[{a.targets[0][5:]}] = {_py_expr(a.expr)}  # {a.origin}")
            continue
        if a.targets[0].startswith("__dx_"):
            lines.append(f"        dx[{a.targets[0][5:]}] = {_py_expr(a.expr)}  # {a.origin}")
            continue
        if a.call is not None:
            lines.append(f"        {', '.join(a.targets)} = {a.call[0]}({', '.join(a.call[1])})  # {a.origin}")
        else:
            lines.append(f"        {a.targets[0]} = {_py_expr(a.expr)}  # {a.origin}")
    if n_probes:
        lines.append("        if probes is not None:")
        lines.extend(probe_lines)
    lines.append("")
    lines.append("    return rhs")
    return "\n".join(lines) + "\n"


class NotDifferentiable(ValueError):
    """An expression the derivative generator does not handle (an operator or function outside the subset,
    an external multi-output call on the differentiated path)."""


def _add(a: str | None, b: str | None, sign: str = "+") -> str | None:
    if a is None and b is None:
        return None
    if b is None:
        return a
    if a is None:
        return f"-({b})" if sign == "-" else b
    return f"({a}) {sign} ({b})"


def _mul(a: str | None, b: str) -> str | None:
    """a * b where a may be zero (None)."""
    return None if a is None else f"({a}) * ({b})"


def _derivative(node: ast.expr, wrt: str, dname: Callable[[str], str | None]) -> str | None:
    """The derivative of an expression node with respect to the variable ``wrt``, as an expression in the
    common subset (C and Python), or None where it is zero. ``dname(name)``: the expression of a name's
    derivative (its own variable, "1.0" for ``wrt`` itself), None when the name does not depend on it.
    Piecewise functions take the derivative of the branch they are on (fabs, fmax, fmin, when: at a tie,
    fmax and fmin that of their second argument, fabs and when 0)."""
    text = ast.unparse
    if isinstance(node, ast.Constant):
        return None
    if isinstance(node, ast.Name):
        return dname(node.id)
    if isinstance(node, ast.UnaryOp):
        d = _derivative(node.operand, wrt, dname)
        if isinstance(node.op, ast.USub):
            return None if d is None else f"-({d})"
        if isinstance(node.op, ast.UAdd):
            return d
        raise NotDifferentiable(f"operator {type(node.op).__name__} in {text(node)}")
    if isinstance(node, ast.BinOp):
        da, db = _derivative(node.left, wrt, dname), _derivative(node.right, wrt, dname)
        a, b = text(node.left), text(node.right)
        if isinstance(node.op, ast.Add):
            return _add(da, db)
        if isinstance(node.op, ast.Sub):
            return _add(da, db, "-")
        if isinstance(node.op, ast.Mult):
            return _add(_mul(da, b), _mul(db, a))
        if isinstance(node.op, ast.Div):
            # (a / b)' = (a' - (a / b) b') / b
            num = _add(da, _mul(db, f"({a}) / ({b})"), "-")
            return None if num is None else f"({num}) / ({b})"
        raise NotDifferentiable(f"operator {type(node.op).__name__} in {text(node)}")
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
        fn, args = node.func.id, node.args
        ds = [_derivative(x, wrt, dname) for x in args]
        xs = [text(x) for x in args]
        if all(d is None for d in ds):
            return None
        if fn == "sqrt":
            return f"({ds[0]}) / (2.0 * sqrt({xs[0]}))"
        if fn == "sin":
            return f"({ds[0]}) * cos({xs[0]})"
        if fn == "cos":
            return f"-({ds[0]}) * sin({xs[0]})"
        if fn == "exp":
            return f"({ds[0]}) * exp({xs[0]})"
        if fn == "tanh":
            return f"({ds[0]}) * (1.0 - tanh({xs[0]}) * tanh({xs[0]}))"
        if fn == "atan2":  # atan2(y, x)' = (x y' - y x') / (x^2 + y^2)
            num = _add(_mul(ds[0], xs[1]), _mul(ds[1], xs[0]), "-")
            return f"({num}) / (({xs[0]}) * ({xs[0]}) + ({xs[1]}) * ({xs[1]}))"
        if fn == "fabs":
            return f"when({xs[0]}, {ds[0]}) - when(-({xs[0]}), {ds[0]})"
        if fn in ("fmax", "fmin"):
            first, second = ds[0] or "0.0", ds[1] or "0.0"
            cond = f"({xs[0]}) - ({xs[1]})" if fn == "fmax" else f"({xs[1]}) - ({xs[0]})"
            return f"({second}) + when({cond}, ({first}) - ({second}))"
        if fn == "when":
            return None if ds[1] is None else f"when({xs[0]}, {ds[1]})"
        raise NotDifferentiable(f"function {fn} in {text(node)}")
    raise NotDifferentiable(f"expression {text(node)}")


EXTERNAL_STEP = 1.4901161193847656e-08
"""The relative step (sqrt of the machine epsilon) of an external call's forward differences: argument a
moves by EXTERNAL_STEP * max(|a|, 1e-3), as the finite-difference Jacobian's states do."""


def derivative_assignments(ordered: list[Assign], states: list[str], wrt: Sequence[str]
                           ) -> tuple[list[Assign], list[tuple[int, int]]]:
    """Forward-mode derivatives of the ordered assignments with respect to the states ``wrt``: the
    assignments ``d_<name>__<s> = ...`` of every variable that depends on a state s of ``wrt``, in
    dependency order, then ``__J_<i>_<j>`` = d(dx_i)/d(x_j) (the Jacobian entries; i, j indices into
    ``states``). Returns them and the (i, j) of the entries. Probes are left out. An external call on the
    way (the terrain contact) is differentiated by forward differences of the call alone (an assignment
    with ``partials_of``, :data:`EXTERNAL_STEP`), the rest exactly."""
    wrt_set = set(wrt)
    order = {s: k for k, s in enumerate(wrt)}
    deps: dict[str, set[str]] = {s: {s} for s in wrt}
    out: list[Assign] = []
    entries: list[tuple[int, int]] = []
    for a in ordered:
        target = a.targets[0]
        if target.startswith("__pr_"):
            continue
        used = a.names_used()
        dep: set[str] = set().union(*(deps.get(n, set()) for n in used)) if used else set()
        if not dep:
            continue
        for t in a.targets:
            deps[t] = dep
        have: dict[str, set[str]] = {}
        if a.call is not None:  # an external: its partials by forward differences, then the chain rule
            args = a.call[1]
            out.append(Assign(tuple(f"_p_{t}__{m}" for t in a.targets for m in range(len(args))), "",
                              f"partials of {a.origin}", call=a.call, partials_of=a.targets))
            trees = [ast.parse(x, mode="eval").body for x in args]
            for s in sorted(dep, key=order.__getitem__):
                def dname_c(name: str, s: str = s) -> str | None:
                    if name == s:
                        return "1.0"
                    return f"d_{name}__{s}" if s in deps.get(name, ()) and name not in wrt_set else None
                d_args = [_derivative(tr, s, dname_c) for tr in trees]
                for t in a.targets:
                    terms = [f"_p_{t}__{m} * ({d})" for m, d in enumerate(d_args) if d is not None]
                    if terms:
                        out.append(Assign((f"d_{t}__{s}",), " + ".join(terms), f"d/d{s} {a.origin}"))
                        have.setdefault(t, set()).add(s)
            for t in a.targets:  # only the derivatives written (a zero one is not referred to)
                deps[t] = have.get(t, set())
            continue
        tree = ast.parse(a.expr, mode="eval").body
        for s in sorted(dep, key=order.__getitem__):
            def dname(name: str, s: str = s) -> str | None:
                if name == s:
                    return "1.0"
                return f"d_{name}__{s}" if s in deps.get(name, ()) and name not in wrt_set else None
            d = _derivative(tree, s, dname)
            if d is None:
                continue
            if target.startswith("__dx_"):
                i, j = int(target[5:]), states.index(s)
                out.append(Assign((f"__J_{i}_{j}",), d, f"d(d{states[i]}/dt)/d{s}"))
                entries.append((i, j))
            else:
                out.append(Assign((f"d_{target}__{s}",), d, f"d/d{s} {a.origin}"))
                have.setdefault(target, set()).add(s)
        deps[target] = have.get(target, set())  # a derivative that is zero (not written) is not referred to
    return out, entries


def jacobian_function(model: CompiledModel, wrt: Sequence[str], externals: dict[str, Callable[..., Any]]
                      ) -> Callable[..., None]:
    """``jac(t, x, u, J)``: the columns ``wrt`` of the Jacobian d(dx)/dx (J: n x n, only those entries
    written) in Python, from the same derivative assignments as the C engine's ``rbs_jac_a``
    (:func:`derivative_assignments`), bound to the model's parameters and these externals (the model's)."""
    extra, _ = derivative_assignments(model.equations, model.states, wrt)
    ordered = [a for a in model.equations if not a.targets[0].startswith("__pr_")] + extra
    lines = ["def make_jac(P, externals):"]
    lines += [f"    {name} = externals[{name!r}]" for name in dict.fromkeys(a.call[0] for a in ordered if a.call)]
    lines.append(f"    {', '.join(model.parameters)}, = P" if model.parameters else "    del P")
    lines.append("    def jac(t, x, u, J):")
    lines.append(f"        {', '.join(model.states)}, = x")
    if model.inputs:
        lines.append(f"        {', '.join(model.inputs)}, = u")
    for a in ordered:
        target = a.targets[0]
        if target.startswith("__dx_"):
            continue
        if target.startswith("__J_"):
            i, j = target[4:].split("_")
            lines.append(f"        J[{i}, {j}] = {_py_expr(a.expr)}")
        elif a.partials_of:
            assert a.call is not None
            fn, args = a.call
            for m in range(len(args)):
                moved = [f"_x{k}" if k != m else f"_x{k} + _h" for k in range(len(args))]
                lines.append(f"        {', '.join(f'_x{k}' for k in range(len(args)))}, = {', '.join(args)},")
                lines.append(f"        _h = ({EXTERNAL_STEP!r} * max(abs(_x{m}), 1e-3) + _x{m}) - _x{m}")
                lines.append(f"        _o = {fn}({', '.join(moved)})")
                for k, t_name in enumerate(a.partials_of):
                    lines.append(f"        _p_{t_name}__{m} = (_o[{k}] - {t_name}) / _h")
        elif a.call is not None:
            lines.append(f"        {', '.join(a.targets)} = {a.call[0]}({', '.join(a.call[1])})")
        else:
            lines.append(f"        {target} = {_py_expr(a.expr)}")
    lines.append("    return jac")
    namespace: dict[str, Any] = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tanh": math.tanh,
                                 "exp": math.exp, "atan2": math.atan2, "fabs": abs, "fmax": max, "fmin": min}
    exec(compile("\n".join(lines) + "\n", "<bond-graph jacobian>", "exec"), namespace)
    return namespace["make_jac"](list(model.parameters.values()), dict(externals))
