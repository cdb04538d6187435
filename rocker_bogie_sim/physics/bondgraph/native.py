"""The same generated equations as C, compiled with the system C compiler and loaded by ctypes.

The C source is produced from the very sequence of assignments that makes the Python source
(:func:`c_source`), so the two engines compute the same thing; a test compares them. A
fixed-step loop (:func:`NativeModel.steps`) runs the real-time stepper in C as well, and an
adaptive Rosenbrock integrator (:func:`NativeModel.ros`, C function ``rbs_ros``) the offline
runs: RODAS4 (or RODAS3), a Jacobian at every step (the model's derivatives, ``rbs_jac_a`` from
:func:`jacobian_c`, where the source was made with ``analytic_jacobian``; else forward differences
with the columns grouped by the equations' structure, :func:`jacobian_structure`), the stage systems
solved with the integrator rows (x' = p / m) eliminated, error control on rtol/atol (RMS norm, step rejection), and the
samples from a cubic Hermite interpolant with their probes and blow-up checks, many steps per
call. :func:`NativeModel.row` (C ``rbs_row``, ``c/rbs_row.c``) is the same loop with the Rosenbrock-W
method ROS34PW2, whose order holds with an approximate Jacobian: one Jacobian serves several steps
(the spatial model's offline runs). Without a C compiler everything still runs on the Python engine.

Like a compiler toolchain, in two steps. :func:`c_source` writes one translation unit: the fixed
C, kept as files in ``c/`` (``rbs.h``: the interface; ``rbs_steps.c``, ``rbs_ros.c``, ``rbs_row.c``:
the loops), around the generated part (:func:`generated_c`: sizes, ``rbs_rhs``, ``rbs_rhs_g``) and
the model's helpers (the rover's terrain contact, ``physics/terrain_contact.c``).
:func:`build_native` compiles it with ``CFLAGS`` (``-Wall -Wextra``; the tests add ``-Werror``)
into :func:`cache_dir` (``$ROCKER_BOGIE_CACHE``, default ``$XDG_CACHE_HOME/rocker_bogie_sim`` or
``~/.cache/rocker_bogie_sim``), keyed by the source, the compiler (path and version) and the flags.
The source holds no numeric value of the model: its parameters come at run time as an array ``P``
(in the order of the model's parameter names; the terrain segments likewise as ``T``), so one
library serves every parameter value of a model structure and a sweep compiles once
(:func:`compile_count` counts the compilations of a process). The cache is bounded
(``ROCKER_BOGIE_CACHE_MAX_MB``, default 256): a new model evicts the least recently used ones;
``rocker-bogie cache info|clear``. A compiler that fails is reported once per process with its
messages (a ``RuntimeWarning``) before the equations fall back to Python.
The generated part of a small graph is held by a golden file (test/physics/golden/,
regenerated with ``ROCKER_BOGIE_REGEN_GOLDEN=1``).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import math
import os
import re
import shutil
import subprocess
import tempfile
import warnings
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .codegen import EXTERNAL_STEP, Assign, CompiledModel, derivative_assignments

_P = ctypes.c_void_p
METHODS = {"rodas4": 0, "rodas3": 1, "ros34pw2": 2}
"""The C integrator's Rosenbrock methods (``rbs_ros_chunks``): name -> number; ``ros34pw2`` is the
Rosenbrock-W method of ``rbs_row``, which keeps a Jacobian across steps."""
CFLAGS = ("-O3", "-fno-math-errno", "-Wall", "-Wextra")
"""Compiler flags of the runtime build (the sources compile without a warning: a test adds -Werror)."""
_FIXED_C = ("rbs_steps.c", "rbs_ros.c", "rbs_row.c")
"""The fixed C of the engine (``c/``), after the generated part, in this order; ``c/rbs.h`` first."""
_INCLUDE_RBS = re.compile(r'^#include "rbs\.h"\n', re.M)


@functools.cache
def fixed_c(name: str) -> str:
    """The text of a fixed C file of the engine (``bondgraph/c/<name>``, installed as package data)."""
    return resources.files("rocker_bogie_sim.physics.bondgraph").joinpath("c", name).read_text(encoding="utf-8")


def _live(ordered: list[Assign], roots: tuple[str, ...]) -> set[str]:
    """The names the assignments whose first target starts with one of ``roots`` read, directly or
    through other assignments: what a generated function must compute (the rest is dead code)."""
    need: set[str] = set()
    for a in reversed(ordered):  # ordered by dependency: every reader comes after the writer
        if a.targets[0].startswith(roots) or need.intersection(a.targets):
            need.update(a.names_used())
    return need


def _c_locals(states: list[str], inputs: list[str], params: dict[str, float], need: set[str]) -> list[str]:
    """The C locals a generated function opens with: the states from x, inputs from u and the parameters it
    uses from P (in the order of ``params``: their values are not in the source, they come at run time)."""
    return ([f"    const double {s} = x[{i}];" for i, s in enumerate(states) if s in need]
            + [f"    const double {s} = u[{i}];" for i, s in enumerate(inputs) if s in need]
            + [f"    const double {name} = P[{i}];" for i, name in enumerate(params) if name in need])


def _c_call(a: Assign, indent: str, declare: str, need: set[str], comment: str = "") -> list[str]:
    """C lines of a multi-output terrain call: the output array, the call, then each target used
    (``declare`` is "const double " for a new local, "" to assign a declared one)."""
    assert a.call is not None
    fn, args = a.call
    out = f"_o_{a.targets[0]}"
    return ([f"{indent}double {out}[{len(a.targets)}];{comment}", f"{indent}{fn}(T, nT, {', '.join(args)}, {out});"]
            + [f"{indent}{declare}{t_name} = {out}[{k}];" for k, t_name in enumerate(a.targets) if t_name in need])


def generated_c(ordered: list[Assign], states: list[str], inputs: list[str], params: dict[str, float]) -> str:
    """The generated part of a model's C source: the sizes and the stage-system split (``RBS_*``,
    see ``c/rbs.h``), ``rbs_rhs`` and ``rbs_rhs_g``, from the ordered assignments. Assignments no
    derivative or probe needs are left out (as are, in ``rbs_rhs_g``, those only probes need)."""
    need = _live(ordered, ("__dx_", "__pr_"))
    lines = ["void rbs_rhs(double t, const double* x, const double* u, double* dx, double* probes, "
             "const double* P, const double* T, int nT) {", "    (void)t; (void)P; (void)T; (void)nT;"]
    lines += _c_locals(states, inputs, params, need)
    probe_lines = []
    for a in ordered:
        target = a.targets[0]
        if target.startswith("__pr_"):
            probe_lines.append(f"        probes[{target[5:]}] = {a.expr};  /* {a.origin} */")
        elif target.startswith("__dx_"):
            lines.append(f"    dx[{target[5:]}] = {a.expr};  /* {a.origin} */")
        elif not need.intersection(a.targets):
            continue
        elif a.call is not None:
            lines += _c_call(a, "    ", "const double ", need, f"  /* {a.origin} */")
        else:
            lines.append(f"    const double {target} = {a.expr};  /* {a.origin} */")
    lines.append("    if (probes) {")
    lines.extend(probe_lines)
    lines.append("    }")
    lines.append("}")
    n_probes = sum(1 for a in ordered if a.targets[0].startswith("__pr_"))
    geo_lines, n_geo = _geometry_rhs(ordered, states, inputs, params)
    defines = (f"#define RBS_N {len(states)}\n#define RBS_NPR {n_probes}\n#define RBS_NU {len(inputs)}\n"
               f"#define RBS_NP {max(len(params), 1)}\n"
               f"#define RBS_NG {max(n_geo, 1)}\n" + _reduction_source(ordered, states))
    return defines + "\n".join(lines) + "\n" + "\n".join(geo_lines) + "\n"


def c_source(ordered: list[Assign], states: list[str], inputs: list[str], params: dict[str, float],
             helpers: str, analytic_jacobian: bool = False, sparse_lu: bool = False) -> str:
    """The C source of a model, one translation unit: ``c/rbs.h``, the ``helpers`` (C functions the
    equations call: the rover's terrain contact), the generated part (:func:`generated_c`), then
    the fixed-step loop and the Rosenbrock integrators (``c/rbs_steps.c``, ``c/rbs_ros.c``, ``c/rbs_row.c``).
    ``analytic_jacobian``: the generated part also holds ``rbs_jac_a`` (:func:`jacobian_c`), and the
    integrators take the Jacobian from it instead of finite differences. ``sparse_lu``: it also holds
    ``rbs_lu_s`` and ``rbs_lusolve_s`` (:func:`sparse_lu_c`), the stage matrix's LU in straight-line code
    over its structure, which the integrators try before the dense LU."""
    fixed = [_INCLUDE_RBS.sub("", fixed_c(name)) for name in _FIXED_C]
    generated = generated_c(ordered, states, inputs, params)
    if analytic_jacobian:
        generated += jacobian_c(ordered, states, inputs, params)
    if sparse_lu:
        generated += sparse_lu_c(ordered, states)
    return "\n".join([fixed_c("rbs.h"), helpers, generated, *fixed])


def jacobian_c(ordered: list[Assign], states: list[str], inputs: list[str], params: dict[str, float]) -> str:
    """``rbs_jac_a``: the whole Jacobian d(dx)/dx from the forward-mode derivatives of the assignments
    (:func:`.codegen.derivative_assignments`; the Python twin is :func:`.codegen.jacobian_function`), an
    external call (the terrain contact) differentiated by forward differences of the call alone. The
    geometry's values are read from G, as ``rbs_rhs_g`` stored them at the same point (reuse 0). J is
    zeroed, then its non-zero entries written; ``RBS_JAC_A`` tells the integrators it is there."""
    extra, _ = derivative_assignments(ordered, states, states)
    base = [a for a in ordered if not a.targets[0].startswith(("__pr_", "__dx_"))]
    need = _live(base + extra, ("__J_",))
    geo_need = _live(ordered, ("__dx_",))
    geo = [a for a in geometry_assignments(ordered, states, inputs, params) if geo_need.intersection(a.targets)]
    geo_ids = {id(a) for a in geo}
    layout = [t for a in geo for t in a.targets if t in geo_need]  # rbs_rhs_g's G
    n = len(states)
    lines: list[str] = []
    in_g = set(layout)
    for a in base + extra:
        target = a.targets[0]
        used = need.intersection(a.targets)
        if not (used or target.startswith("__J_")):
            continue
        if id(a) in geo_ids and in_g.issuperset(used):
            continue
        if target.startswith("__J_"):
            i, j = target[4:].split("_")
            lines.append(f"    J[{int(i) * n + int(j)}] = {a.expr};  /* {a.origin} */")
        elif a.partials_of:
            assert a.call is not None
            fn, args = a.call
            live = [t for t in a.targets if t in need]
            lines.append(f"    double {', '.join(live)};  /* {a.origin} */")
            lines.append("    {")
            lines.append(f"        const double {', '.join(f'_x{k} = {x}' for k, x in enumerate(args))};")
            lines.append(f"        double _o[{len(a.partials_of)}], _h;")
            for m in range(len(args)):
                mine = [(k, o) for k, o in enumerate(a.partials_of) if f"_p_{o}__{m}" in need]
                if not mine:
                    continue
                moved = [f"_x{k}" if k != m else f"_x{k} + _h" for k in range(len(args))]
                lines.append(f"        _h = ({EXTERNAL_STEP!r} * fmax(fabs(_x{m}), 1e-3) + _x{m}) - _x{m};")
                lines.append(f"        {fn}(T, nT, {', '.join(moved)}, _o);")
                lines += [f"        _p_{o}__{m} = (_o[{k}] - {o}) / _h;" for k, o in mine]
            lines.append("    }")
        elif a.call is not None:  # the outputs G holds are read from it (above), the others from the call
            lines += _c_call(a, "    ", "const double ", need - in_g if id(a) in geo_ids else need)
        else:
            lines.append(f"    const double {target} = {a.expr};")
    used_names = set(_NAME_C.findall("\n".join(line.split("/*")[0] for line in lines)))
    head = ["#define RBS_JAC_A 1",
            "void rbs_jac_a(double t, const double* x, const double* u, const double* G, double* J, "
            "const double* P, const double* T, int nT) {", "    (void)t; (void)u; (void)P; (void)T; (void)nT; (void)G;"]
    head += _c_locals(states, inputs, params, need & used_names)
    head += [f"    const double {t_name} = G[{k}];" for k, t_name in enumerate(layout) if t_name in used_names]
    head.append(f"    memset(J, 0, sizeof(double) * {n * n});")
    return "\n".join([*head, *lines, "}"]) + "\n"


_NAME_C = re.compile(r"\b[A-Za-z_][A-Za-z_0-9]*\b")


def integrator_rows(pat: np.ndarray) -> tuple[list[int], list[tuple[int, int]]]:
    """Split of the stage system: kept rows, and eliminated rows d with their single column j(d).

    A row is eliminated when its only structural entry is off the diagonal, in a kept row's
    column (x_G' = p_x / m and the like).
    """
    n = len(pat)
    only = [-1] * n
    for i in range(n):
        nz = np.nonzero(pat[i])[0]
        if len(nz) == 1 and nz[0] != i:
            only[i] = int(nz[0])
    elim = [(i, only[i]) for i in range(n) if only[i] >= 0 and only[only[i]] < 0]
    gone = {d for d, _ in elim}
    return [i for i in range(n) if i not in gone], elim


SPARSE_LU_PIVOT_TOL = 0.1
"""``rbs_lu_s`` takes a diagonal pivot when it is at least this fraction of the largest entry below it in its
column (threshold pivoting; each step grows the entries by at most 1 / tol); else the integrator factors
the matrix again with the dense LU and its partial pivoting (``c/rbs_ros.c``)."""


def stage_structure(pat: np.ndarray, last: Sequence[int] = ()) -> tuple[np.ndarray, list[int]]:
    """The structure of the stage matrix W the integrators factor (the kept rows of :func:`integrator_rows`:
    g I - J_RR - J_RD J_DR / g, in kept positions), and an elimination order of its positions that keeps
    the fill small (greedy minimum degree, ties to the lowest position); the states ``last`` (indices into
    the states) after all the others."""
    keep, elim = integrator_rows(pat)
    pos = {k: a for a, k in enumerate(keep)}
    m = len(keep)
    w = np.zeros((m, m), dtype=bool)
    for a, i in enumerate(keep):
        for b, j in enumerate(keep):
            w[a, b] = bool(pat[i][j]) or a == b
    for d, j in elim:
        for a, i in enumerate(keep):
            if pat[i][d]:
                w[a, pos[j]] = True
    g = w.copy()
    left = list(range(m))
    late = {pos[k] for k in last if k in pos}
    order: list[int] = []
    while left:
        v = min(left, key=lambda i: (i in late, int(g[i, left].sum() + g[left, i].sum()), i))
        order.append(v)
        left.remove(v)
        rows = [i for i in left if g[i, v]]
        cols = [j for j in left if g[v, j]]
        for i in rows:
            g[i, cols] = True
    return w, order


def sparse_lu_c(ordered: list[Assign], states: list[str]) -> str:
    """``rbs_lu_s(a, dinv)``: the LU of the stage matrix (column-major, ``a[col * RBS_NK + row]``, as
    ``rbs_factor`` builds it) without row exchanges, in the order of :func:`stage_structure`, as
    straight-line code over the entries its structure and fill can hold; -1 when a pivot fails the
    threshold :data:`SPARSE_LU_PIVOT_TOL` (or is not finite), a is then spoilt. ``rbs_lusolve_s(a, dinv, b)``
    solves with it in place; ``rbs_stage_s(J, g, a)`` assembles the matrix from J over the same structure
    (the fill's entries zeroed) and ``rbs_reduce_s`` the right-hand side of the kept rows (``rbs_solve``'s
    reduction, over J's structure). ``RBS_LU_S`` tells the integrators they are there."""
    _, pat = jacobian_structure(ordered, states)
    # The displacements last: their columns hold the stiffnesses, large against the diagonal.
    w, order = stage_structure(pat, [k for k, name in enumerate(states) if not name.startswith("p_")])
    m = len(w)
    f = w.copy()
    later: set[int] = set(order)
    lu = ["#define RBS_LU_S 1", "static int rbs_lu_s(double* a, double* dinv) {", "    double big, inv, akj = 0.0;",
          "    (void)akj;"]
    fwd, back = [], []
    for v in order:
        later.discard(v)
        rows = [i for i in order if i in later and f[i, v]]
        cols = [j for j in order if j in later and f[v, j]]
        diag = f"a[{v * m + v}]"
        lu.append("    big = 0.0;" + "".join(f" big = fmax(big, fabs(a[{v * m + i}]));" for i in rows))
        lu.append(f"    if (!(fabs({diag}) >= {SPARSE_LU_PIVOT_TOL!r} * big) || !isfinite({diag}) || {diag} == 0.0) "
                  "return -1;")
        lu.append(f"    inv = 1.0 / {diag}; dinv[{v}] = inv;")
        lu += [f"    a[{v * m + i}] *= inv;" for i in rows]
        for j in cols:
            upd = " ".join(f"a[{j * m + i}] -= a[{v * m + i}] * akj;" for i in rows)
            if upd:
                lu.append(f"    akj = a[{j * m + v}]; {upd}")
            for i in rows:
                f[i, j] = True
        if rows:
            fwd.append(f"    bj = b[{v}];" + "".join(f" b[{i}] -= a[{v * m + i}] * bj;" for i in rows))
    done: list[int] = []
    for v in order:  # U's column v: the rows eliminated before v
        above = [i for i in done if f[i, v]]
        back.append((v, above))
        done.append(v)
    lu += ["    return 0;", "}"]
    sol = ["static void rbs_lusolve_s(const double* a, const double* dinv, double* b) {", "    double bj;", *fwd]
    for v, above in reversed(back):
        sol.append(f"    bj = b[{v}] * dinv[{v}]; b[{v}] = bj;" + "".join(f" b[{i}] -= a[{v * m + i}] * bj;"
                                                                       for i in above))
    sol.append("}")
    # The stage matrix, column-major, from J (row-major n x n) over its structure; the fill's entries zero.
    keep, elim = integrator_rows(pat)
    n, kpos = len(states), {k: a for a, k in enumerate(keep)}
    st = ["static void rbs_stage_s(const double* J, double g, double* a) {", "    double c = 0.0;", "    (void)c;",
          f"    memset(a, 0, sizeof(double) * {m * m});"]
    for b, j in enumerate(keep):
        for a, i in enumerate(keep):
            if pat[i][j] or a == b:
                st.append(f"    a[{b * m + a}] = " + (f"-J[{i * n + j}]" if pat[i][j] else "0.0")
                          + (" + g;" if a == b else ";"))
    red = ["static void rbs_reduce_s(const double* J, const double* rd, const double* r, double* rr) {"]
    terms: dict[int, list[str]] = {a: [] for a in range(m)}
    for e, (d, j) in enumerate(elim):
        rows = [a for a, i in enumerate(keep) if pat[i][d]]
        if rows:
            st.append(f"    c = J[{d * n + j}] / g;")
            st.append("    if (c != 0.0) {" + "".join(f" a[{kpos[j] * m + a}] -= J[{keep[a] * n + d}] * c;"
                                                for a in rows) + " }")
        for a in rows:
            terms[a].append(f" + J[{keep[a] * n + d}] * rd[{e}]")
    st.append("}")
    red += [f"    rr[{a}] = r[{i}]{''.join(terms[a])};" for a, i in enumerate(keep)]
    red.append("}")
    return "\n".join(lu + sol + st + red) + "\n"


def _reduction_source(ordered: list[Assign], states: list[str]) -> str:
    _, pat = jacobian_structure(ordered, states)
    keep, elim = integrator_rows(pat)
    pos = [-1] * len(states)
    for a, k in enumerate(keep):
        pos[k] = a

    def arr(values: list[int]) -> str:
        return "{" + ", ".join(str(v) for v in values or [0]) + "}"

    return (f"#define RBS_NK {len(keep)}\n#define RBS_NE {len(elim)}\n"
            f"static const int RBS_KP[] = {arr(keep)};\n"
            f"static const int RBS_ED[] = {arr([d for d, _ in elim])};\n"
            f"static const int RBS_EJ[] = {arr([j for _, j in elim])};\n"
            f"static const int RBS_POS[] = {arr(pos)};\n")


def geometry_assignments(ordered: list[Assign], states: list[str], inputs: list[str],
                         params: dict[str, float]) -> list[Assign]:
    """The assignments that depend on no momentum (``p_``) state, input or time: the geometry.

    A Jacobian column of a momentum state leaves them unchanged, so the integrator computes
    them once per base point (``rbs_rhs_g``) and reuses them for those columns.
    """
    ok = {s for s in states if not s.startswith("p_")} | set(params)
    geo = []
    for a in ordered:
        if a.targets[0].startswith(("__pr_", "__dx_")):
            continue
        if ok.issuperset(a.names_used()):
            geo.append(a)
            ok.update(a.targets)
    return geo


def _geometry_rhs(ordered: list[Assign], states: list[str], inputs: list[str],
                  params: dict[str, float]) -> tuple[list[str], int]:
    """``rbs_rhs_g``: dx only, the geometry computed and stored in G (reuse 0) or read from G (reuse 1)."""
    need = _live(ordered, ("__dx_",))
    geo = [a for a in geometry_assignments(ordered, states, inputs, params) if need.intersection(a.targets)]
    geo_ids = {id(a) for a in geo}
    targets = [t for a in geo for t in a.targets if t in need]
    lines = ["void rbs_rhs_g(double t, const double* x, const double* u, double* dx, double* G, int reuse, "
             "const double* P, const double* T, int nT) {", "    (void)t; (void)P; (void)T; (void)nT; (void)G;"]
    lines += _c_locals(states, inputs, params, need)
    if targets:
        lines.append(f"    double {', '.join(targets)};")
    lines.append("    if (!reuse) {")
    for a in geo:
        if a.call is not None:
            lines += _c_call(a, "        ", "", need, f"  /* {a.origin} */")
        else:
            lines.append(f"        {a.targets[0]} = {a.expr};  /* {a.origin} */")
    for k, t_name in enumerate(targets):
        lines.append(f"        G[{k}] = {t_name};")
    lines.append("    } else {")
    for k, t_name in enumerate(targets):
        lines.append(f"        {t_name} = G[{k}];")
    lines.append("    }")
    for a in ordered:
        target = a.targets[0]
        if target.startswith("__pr_") or id(a) in geo_ids:
            continue
        if target.startswith("__dx_"):
            lines.append(f"    dx[{target[5:]}] = {a.expr};")
        elif not need.intersection(a.targets):
            continue
        elif a.call is not None:
            lines += _c_call(a, "    ", "const double ", need)
        else:
            lines.append(f"    const double {target} = {a.expr};")
    lines.append("}")
    return lines, len(targets)


def geometry_dependencies(ordered: list[Assign], states: list[str], inputs: list[str],
                          params: dict[str, float]) -> np.ndarray:
    """int32 mask of the states the geometry depends on (a column of these cannot reuse it)."""
    used: set[str] = set()
    for a in geometry_assignments(ordered, states, inputs, params):
        used.update(a.names_used())
    return np.array([1 if st in used or not st.startswith("p_") else 0 for st in states], dtype=np.int32)


def compiler() -> str | None:
    """``$CC``, else ``cc`` or ``gcc`` on ``$PATH`` (looked up once per value of ``PATH``)."""
    return os.environ.get("CC") or _on_path(os.environ.get("PATH", os.defpath))


@functools.lru_cache(maxsize=8)
def _on_path(path: str) -> str | None:
    return shutil.which("cc", path=path) or shutil.which("gcc", path=path)


CACHE_MAX_MB = 256.0
"""Default bound of the compiled-model cache (MiB); ``ROCKER_BOGIE_CACHE_MAX_MB`` overrides it."""


def cache_dir() -> Path:
    """``$ROCKER_BOGIE_CACHE``, else ``$XDG_CACHE_HOME/rocker_bogie_sim``, else ``~/.cache/rocker_bogie_sim``."""
    own = os.environ.get("ROCKER_BOGIE_CACHE")
    if own:
        return Path(own)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rocker_bogie_sim"


def cache_limit_bytes() -> int:
    """The cache's size bound: ``ROCKER_BOGIE_CACHE_MAX_MB`` (MiB, > 0) or :data:`CACHE_MAX_MB`."""
    text = os.environ.get("ROCKER_BOGIE_CACHE_MAX_MB", "")
    try:
        mb = float(text) if text else CACHE_MAX_MB
    except ValueError:
        mb = CACHE_MAX_MB
    return int((mb if math.isfinite(mb) and mb > 0 else CACHE_MAX_MB) * 1024 * 1024)


def _entries(folder: Path) -> list[tuple[Path, Path, int, float]]:
    """(library, source, bytes of both, last use) of every cached model."""
    out = []
    for lib in folder.glob("model_*.so"):
        if lib.stem.count(".") or not lib.is_file():  # a library being written (model_<hash>.<pid>.so)
            continue
        src = lib.with_suffix(".c")
        try:
            size = lib.stat().st_size + (src.stat().st_size if src.exists() else 0)
            used = lib.stat().st_mtime
        except OSError:
            continue
        out.append((lib, src, size, used))
    return out


def cache_info() -> dict[str, str | int]:
    """The cache's ``folder``, how many compiled ``models`` it holds, their size (``bytes``) and its
    bound (``limit_bytes``)."""
    folder = cache_dir()
    entries = _entries(folder) if folder.is_dir() else []
    return {"folder": str(folder), "models": len(entries), "bytes": sum(e[2] for e in entries),
            "limit_bytes": cache_limit_bytes()}


def cache_clear() -> int:
    """Remove every compiled model (library and source); returns how many."""
    folder = cache_dir()
    entries = _entries(folder) if folder.is_dir() else []
    for lib, src, _, _ in entries:
        lib.unlink(missing_ok=True)
        src.unlink(missing_ok=True)
    return len(entries)


def _evict(folder: Path, keep: Path) -> None:
    """Least recently used models first, until the cache is within its bound (``keep`` stays)."""
    entries = sorted(_entries(folder), key=lambda e: e[3])
    total = sum(e[2] for e in entries)
    limit = cache_limit_bytes()
    for lib, src, size, _ in entries:
        if total <= limit:
            break
        if lib == keep:
            continue
        lib.unlink(missing_ok=True)
        src.unlink(missing_ok=True)
        total -= size


@functools.cache
def _load(library: str) -> ctypes.CDLL:
    """The loaded library with its functions' signatures (once per process and library file)."""
    lib = ctypes.CDLL(library)
    lib.rbs_rhs.argtypes = [ctypes.c_double, _P, _P, _P, _P, _P, _P, ctypes.c_int]
    lib.rbs_rhs.restype = None
    lib.rbs_steps.argtypes = [ctypes.c_int, ctypes.c_double, _P, _P, _P, _P, _P, _P, _P, ctypes.c_int, _P,
                              ctypes.c_int, _P, _P, _P, ctypes.c_int, _P, ctypes.c_int]
    lib.rbs_steps.restype = None
    lib.rbs_ros.argtypes = [ctypes.c_int, _P, _P, ctypes.c_double, _P, _P, ctypes.c_int, _P, ctypes.c_int, _P, _P,
                            ctypes.c_double, _P, ctypes.c_double, _P, ctypes.c_int, _P, _P, _P,
                            ctypes.c_int, ctypes.c_double, ctypes.c_long, _P, _P, _P, ctypes.c_int]
    lib.rbs_ros.restype = ctypes.c_int
    lib.rbs_ros_chunks.argtypes = [ctypes.c_int, _P, _P, _P, ctypes.c_int, _P, _P, ctypes.c_int, _P, ctypes.c_int, _P,
                                   _P, ctypes.c_double, _P, ctypes.c_double, _P, ctypes.c_int, _P, _P, _P,
                                   ctypes.c_int, ctypes.c_double, _P, ctypes.c_int, _P, _P, _P, ctypes.c_int]
    lib.rbs_ros_chunks.restype = ctypes.c_int
    lib.rbs_row.argtypes = [_P, _P, ctypes.c_double, _P, _P, ctypes.c_int, _P, ctypes.c_int, _P, _P,
                            ctypes.c_double, _P, ctypes.c_double, _P, ctypes.c_int, _P, _P, _P,
                            ctypes.c_int, ctypes.c_double, ctypes.c_long, ctypes.c_int, _P, _P, _P, ctypes.c_int]
    lib.rbs_row.restype = ctypes.c_int
    return lib


class NativeModel:
    """ctypes wrapper of a compiled model with its data: the numeric parameters (in the order of the
    model's parameter names) and the terrain segments, both passed to the C code as flat arrays.

    The library holds no values: one compiled library serves every parameter value and terrain of a
    model structure (:meth:`with_data`)."""

    def __init__(self, library: Path, terrain_segments: np.ndarray, parameters: Sequence[float] = ()) -> None:
        self.library = Path(library)
        self._lib = _load(str(library))
        self._rhs = self._lib.rbs_rhs
        self._steps = self._lib.rbs_steps
        self._ros = self._lib.rbs_ros
        self._ros_chunks = self._lib.rbs_ros_chunks
        self.terrain = np.ascontiguousarray(terrain_segments, dtype=float)
        self._t_ptr = self.terrain.ctypes.data
        self._n_seg = len(self.terrain) // 7
        values = np.array(list(parameters), dtype=float)
        self.parameters = np.ascontiguousarray(values if len(values) else np.zeros(1))
        self._p_ptr = self.parameters.ctypes.data
        self.rbs_indices: tuple[np.ndarray, ...] | None = None  # cached by the offline runner

    def symbol(self, name: str, argtypes: Sequence[type] = (), restype: type | None = None) -> Any:
        """A function of the library other than the engine's own (a model's helper, such as the planar
        rover's settling search), with its signature set; None when the library has none of that name."""
        fn = getattr(self._lib, name, None)
        if fn is not None:
            fn.argtypes, fn.restype = list(argtypes), restype
        return fn

    @property
    def n_segments(self) -> int:
        """How many terrain segments :attr:`terrain` holds (7 doubles each)."""
        return self._n_seg

    def with_data(self, terrain_segments: np.ndarray, parameters: Sequence[float]) -> NativeModel:
        """The same compiled model with other parameter values and another terrain (no compiling)."""
        other = NativeModel(self.library, terrain_segments, parameters)
        other.rbs_indices = self.rbs_indices
        return other

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, dx: np.ndarray, probes: np.ndarray | None) -> None:
        """f(t, x, u) into dx (and the probes). The C code reads and writes packed float64 arrays: a
        strided view (scipy's finite-difference Jacobians pass columns of a matrix) is copied."""
        if not (x.flags.c_contiguous and x.dtype == np.float64):
            x = np.ascontiguousarray(x, dtype=np.float64)
        if not (u.flags.c_contiguous and u.dtype == np.float64):
            u = np.ascontiguousarray(u, dtype=np.float64)
        out = dx if dx.flags.c_contiguous and dx.dtype == np.float64 else np.empty(len(dx))
        pr = probes
        if probes is not None and not (probes.flags.c_contiguous and probes.dtype == np.float64):
            pr = np.empty(len(probes))
        self._rhs(t, x.ctypes.data, u.ctypes.data, out.ctypes.data, None if pr is None else pr.ctypes.data,
                  self._p_ptr, self._t_ptr, self._n_seg)
        if out is not dx:
            dx[:] = out
        if pr is not probes and probes is not None:
            probes[:] = pr

    def steps(self, n: int, dt: float, t: np.ndarray, x: np.ndarray, u: np.ndarray, dx: np.ndarray,
              probes: np.ndarray, lam: np.ndarray, n_p: int, dk: np.ndarray, dp: np.ndarray, dm: np.ndarray,
              rk: np.ndarray) -> None:
        self._steps(n, dt, t.ctypes.data, x.ctypes.data, u.ctypes.data, dx.ctypes.data, probes.ctypes.data,
                    self._p_ptr, self._t_ptr, self._n_seg, lam.ctypes.data, n_p, dk.ctypes.data, dp.ctypes.data,
                    dm.ctypes.data, len(dk), rk.ctypes.data, len(rk))


    def ros(self, method: int, io: np.ndarray, x: np.ndarray, t_end: float, u_tab: np.ndarray, u_t: np.ndarray,
            ts: np.ndarray, xs: np.ndarray, pr: np.ndarray, rtol: float, atol: np.ndarray, h_max: float,
            cols: np.ndarray, pat: np.ndarray, geo_dep: np.ndarray, pen: np.ndarray, max_pen: float, budget: int,
            stats: np.ndarray) -> int:
        """Integrate from ``io[0]`` to ``t_end`` with the C Rosenbrock integrator (``rbs_ros``).

        ``x`` (in/out) is the state; ``atol`` holds one absolute tolerance per state;
        ``io`` = [t, proposed step, time of a failure] (in/out);
        samples at ``ts`` go to the rows of ``xs`` and ``pr`` (C-contiguous, float64); ``stats``
        (int64, 7) accumulates accepted and rejected steps, rhs calls, Jacobians and LU
        factorisations, and receives the status and the number of good samples. Inputs are
        interpolated linearly in ``u_tab`` (rows at the times ``u_t``; one row: constant).
        ``cols`` (int32): the Jacobian's column groups, each ``[count, col, ...]``; ``pat``
        (int32, n x n): its structural non-zeros (see :func:`jacobian_structure`); ``geo_dep``
        (int32, n): the states the geometry depends on (:func:`geometry_dependencies`).
        """
        return self._ros(method, io.ctypes.data, x.ctypes.data, t_end, u_tab.ctypes.data, u_t.ctypes.data, len(u_t),
                         ts.ctypes.data, len(ts), xs.ctypes.data, pr.ctypes.data, rtol, atol.ctypes.data, h_max,
                         cols.ctypes.data, len(cols), pat.ctypes.data, geo_dep.ctypes.data, pen.ctypes.data, len(pen),
                         max_pen, budget, stats.ctypes.data, self._p_ptr, self._t_ptr, self._n_seg)

    def ros_chunks(self, method: int, io: np.ndarray, x: np.ndarray, ends: np.ndarray, u_tab: np.ndarray,
                   u_t: np.ndarray, ts: np.ndarray, xs: np.ndarray, pr: np.ndarray, rtol: float, atol: np.ndarray,
                   h_max: float, cols: np.ndarray, pat: np.ndarray, geo_dep: np.ndarray, pen: np.ndarray,
                   max_pen: float, budgets: np.ndarray, stats: np.ndarray, max_jac_age: int = 1) -> int:
        """:meth:`ros` through several chunks in one call (``rbs_ros_chunks``): the same steps as one
        :meth:`ros` call per chunk, without the round trips.

        ``ends`` (float64): the chunks' end times, increasing; ``budgets`` (int64): the rhs calls each
        may spend; ``io`` = [t, proposed step, time of a failure, out: the index in ``ts`` of the first
        sample of the last chunk begun] (float64, 4). A chunk over its budget stops the call with
        status 4 (``stats[5]``); the samples before ``io[3]`` are the good ones. ``method`` 2 (``ros34pw2``)
        is :meth:`row`'s W-method, a Jacobian kept for up to ``max_jac_age`` accepted steps (``stats``: 8
        entries); the others take one at every step and ignore ``max_jac_age``.
        """
        return self._ros_chunks(method, io.ctypes.data, x.ctypes.data, ends.ctypes.data, len(ends),
                                u_tab.ctypes.data, u_t.ctypes.data, len(u_t), ts.ctypes.data, len(ts),
                                xs.ctypes.data, pr.ctypes.data, rtol, atol.ctypes.data, h_max, cols.ctypes.data,
                                len(cols), pat.ctypes.data, geo_dep.ctypes.data, pen.ctypes.data, len(pen), max_pen,
                                budgets.ctypes.data, max_jac_age, stats.ctypes.data, self._p_ptr, self._t_ptr,
                                self._n_seg)
    def row(self, io: np.ndarray, x: np.ndarray, t_end: float, u_tab: np.ndarray, u_t: np.ndarray, ts: np.ndarray,
            xs: np.ndarray, pr: np.ndarray, rtol: float, atol: np.ndarray, h_max: float, cols: np.ndarray,
            pat: np.ndarray, geo_dep: np.ndarray, pen: np.ndarray, max_pen: float, budget: int, stats: np.ndarray,
            max_jac_age: int) -> int:
        """As :meth:`ros`, with the Rosenbrock-W method ROS34PW2 (``rbs_row``, ``c/rbs_row.c``), which keeps
        a Jacobian for up to ``max_jac_age`` accepted steps (after a rejection a new one, or new momentum columns
        only); ``stats`` has 8 entries, [7] counting the momentum-only refreshes."""
        return self._lib.rbs_row(io.ctypes.data, x.ctypes.data, t_end, u_tab.ctypes.data, u_t.ctypes.data, len(u_t),
                                 ts.ctypes.data, len(ts), xs.ctypes.data, pr.ctypes.data, rtol, atol.ctypes.data,
                                 h_max, cols.ctypes.data, len(cols), pat.ctypes.data, geo_dep.ctypes.data,
                                 pen.ctypes.data, len(pen), max_pen, budget, max_jac_age, stats.ctypes.data,
                                 self._p_ptr, self._t_ptr, self._n_seg)


def jacobian_structure(ordered: list[Assign], states: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Structural Jacobian of the generated equations, and its columns in groups for finite differences.

    Row i depends on the states reached from ``dx[i]`` through the assignments; columns with
    no row in common share one right-hand-side evaluation (greedy colouring), columns of
    states no equation uses are left out. Returns (groups as int32 ``[count, col, ...]*``,
    pattern as int32 n x n).
    """
    bit = {name: 1 << i for i, name in enumerate(states)}
    dep: dict[str, int] = {}
    for a in ordered:
        d = 0
        for name in a.names_used():
            d |= bit.get(name, 0) | dep.get(name, 0)
        for target in a.targets:
            dep[target] = d
    n = len(states)
    pat = np.zeros((n, n), dtype=np.int32)
    for i in range(n):
        d = dep.get(f"__dx_{i}", 0)
        for j in range(n):
            if d >> j & 1:
                pat[i, j] = 1
    groups: list[tuple[list[int], set[int]]] = []
    for j in range(n):
        rows = set(np.nonzero(pat[:, j])[0].tolist())
        if not rows:
            continue
        for cols, used in groups:
            if not used & rows:
                cols.append(j)
                used |= rows
                break
        else:
            groups.append(([j], rows))
    flat: list[int] = []
    for cols, _ in groups:
        flat += [len(cols), *cols]
    return np.array(flat, dtype=np.int32), pat


def compile_c(cc: str, source_file: Path, library: Path,
              flags: Sequence[str] = CFLAGS) -> subprocess.CompletedProcess[str]:
    """Compile a C source file into a shared library: the compiler's exit status and messages."""
    return subprocess.run([cc, *flags, "-shared", "-fPIC", "-o", str(library), str(source_file), "-lm"],
                          capture_output=True, text=True, timeout=120)


_warned = False
"""Whether a failed compilation has been reported (once per process)."""


def _warn_once(message: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(message, RuntimeWarning, stacklevel=3)


@functools.cache
def compiler_version(cc: str) -> str:
    """The first line of ``cc --version`` (part of the cache key: a new compiler compiles anew)."""
    try:
        proc = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return (proc.stdout.splitlines() or [""])[0]


_compiles = 0
"""Compilations this process ran (:func:`compile_count`)."""


def compile_count() -> int:
    """How many times this process ran the C compiler on a model (a cached library is no compilation):
    with the parameters passed at run time, a sweep over parameter values compiles at most once."""
    return _compiles


def build_native(source: str, terrain_segments: np.ndarray, parameters: Sequence[float] = ()) -> NativeModel | None:
    """Compile (once per source, compiler and flags: cached) and load with the parameter values and
    terrain; None when no C compiler works. A compiler that fails is reported once per process,
    with its messages."""
    global _compiles
    cc = compiler()
    if cc is None:
        return None
    folder = cache_dir()
    known = _BUILT.get((source, cc, str(folder), *CFLAGS))
    if known is not None and known.exists():  # this process built or found it (no hashing, no compiling)
        return NativeModel(known, terrain_segments, parameters)
    digest = hashlib.sha256("\0".join((source, cc, compiler_version(cc), *CFLAGS)).encode()).hexdigest()[:20]
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        folder = Path(tempfile.gettempdir()) / "rocker_bogie_sim"
        folder.mkdir(parents=True, exist_ok=True)
    lib = folder / f"model_{digest}.so"
    if not lib.exists():
        src = folder / f"model_{digest}.c"
        src.write_text(source)
        tmp = folder / f"model_{digest}.{os.getpid()}.so"
        fallback = "the equations run in Python (slower)"
        _compiles += 1
        try:
            proc = compile_c(cc, src, tmp)
        except (OSError, subprocess.TimeoutExpired) as exc:
            _warn_once(f"C compiler {cc} did not run ({exc}); {fallback}")
            return None
        if proc.returncode != 0:
            tmp.unlink(missing_ok=True)
            _warn_once(f"C compiler {cc} failed on {src} (exit status {proc.returncode}); {fallback}:\n"
                       f"{proc.stderr.strip()}")
            return None
        tmp.replace(lib)
        _evict(folder, lib)
    else:
        try:
            os.utime(lib)  # last use, for the eviction (once per process and library)
        except OSError:
            pass
    _BUILT[(source, cc, str(cache_dir()), *CFLAGS)] = lib
    return NativeModel(lib, terrain_segments, parameters)


_BUILT: dict[tuple[str, ...], Path] = {}
"""The library of each (source, compiler, cache folder, flags) this process built or found: a later model of the
same source skips the source's hash (the sources are tens of kB). The file is still checked to exist."""


class EngineChoice:
    """A compiled model's equations: the C engine (``native``) when a compiler works, else the generated
    Python (``compiled``); both from the same assignment sequence. Mixed into the models' dataclasses."""

    compiled: CompiledModel
    native: NativeModel | None

    @property
    def engine(self) -> str:
        return "c" if self.native is not None else "python"

    @property
    def rhs(self) -> Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None], None]:
        return self.native.rhs if self.native is not None else self.compiled.rhs

    @property
    def states(self) -> list[str]:
        return self.compiled.states

    def index(self, state: str) -> int:
        return self.compiled.states.index(state)
