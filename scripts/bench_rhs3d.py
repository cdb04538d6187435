"""Cost of one right-hand side of the spatial plant: python scripts/bench_rhs3d.py [--callgrind]

For the bench's flat, slope30 and step cases (``rocker-bogie bench --model spatial``): the run's
states (200 Hz samples of the offline run) go through the model's C functions in a small C driver,
compiled with the engine's flags against the model's generated source (the compiled-model cache):
``rbs_rhs`` (the derivatives, no probes: what a stage of the integrator calls), ``rbs_rhs_g`` with
the geometry computed and stored (a new base point) and with the geometry reused (a Jacobian
column of a momentum). Printed: microseconds per call, the fastest of ``--batches`` passes over
the states, measured in this run. ``--callgrind`` runs the driver under valgrind's callgrind
instead (one pass) and prints instructions per call, a count that does not depend on the load:
the whole call, and the terrain section contact (``terrain_sec``, six wheels) inside it.
``--analytic-jacobian`` builds the models with ``rbs_jac_a`` (minutes of compiling the first time on
terrain with faces); ``--callgrind`` then also counts one Jacobian per state.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this source tree, not an installed copy

import argparse
import re
import shutil
import subprocess
import tempfile

import numpy as np

from rocker_bogie_sim.cli.bench3d import _volts, cases
from rocker_bogie_sim.physics.bondgraph.native import CFLAGS, compiler
from rocker_bogie_sim.physics.spatial.params3d import load_params3d
from rocker_bogie_sim.physics.spatial.plant3d import build_model3d
from rocker_bogie_sim.physics.spatial.run3d import inputs3d, run_spatial, start_state3d
from rocker_bogie_sim.physics.spatial.terrain25d import parse_terrain25d

DRIVER = r"""
#include MODEL_C
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
static double now(void) {
    struct timespec ts; clock_gettime(CLOCK_MONOTONIC, &ts); return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
static double* load(const char* path, long* n) {
    FILE* f = fopen(path, "rb"); fseek(f, 0, SEEK_END); long b = ftell(f); fseek(f, 0, SEEK_SET);
    double* a = malloc(b); if (fread(a, 1, b, f) != (size_t)b) exit(3); fclose(f); *n = b / 8; return a;
}
/* argv: states u T P batches only_rhs; prints the states and the microseconds per call (fastest batch) of
 * rbs_rhs, rbs_rhs_g with a new geometry, rbs_rhs_g reusing one */
__attribute__((noinline)) static void run_rhs(const double* X, int ns, const double* u, const double* P,
                                              const double* T, int nT, double* acc) {
    double dx[RBS_N];
    for (int k = 0; k < ns; ++k) { rbs_rhs(0.0, X + (long)k * RBS_N, u, dx, 0, P, T, nT); *acc += dx[0]; }
}
__attribute__((noinline)) static void run_rhs_g(const double* X, int ns, const double* u, const double* P,
                                                const double* T, int nT, int reuse, double* acc) {
    static double G[RBS_NG];
    double dx[RBS_N];
    if (reuse) rbs_rhs_g(0.0, X, u, dx, G, 0, P, T, nT);  /* one geometry (the first state's) for every call */
    for (int k = 0; k < ns; ++k) { rbs_rhs_g(0.0, X + (long)k * RBS_N, u, dx, G, reuse, P, T, nT); *acc += dx[0]; }
}
#ifdef RBS_JAC_A
/* the analytic Jacobian at each state, the geometry stored by rbs_rhs_g at the same state first */
__attribute__((noinline)) static void run_jac(const double* X, int ns, const double* u, const double* P,
                                              const double* T, int nT, double* acc) {
    static double G[RBS_NG], J[RBS_N * RBS_N];
    double dx[RBS_N];
    for (int k = 0; k < ns; ++k) {
        rbs_rhs_g(0.0, X + (long)k * RBS_N, u, dx, G, 0, P, T, nT);
        rbs_jac_a(0.0, X + (long)k * RBS_N, u, G, J, P, T, nT);
        *acc += J[0];
    }
}
#endif
int main(int argc, char** argv) {
    long nx, nu, nT, nP;
    double* X = load(argv[1], &nx); double* u = load(argv[2], &nu); double* T = load(argv[3], &nT);
    double* P = load(argv[4], &nP);
    int batches = atoi(argv[5]), only_rhs = atoi(argv[6]), ns = (int)(nx / RBS_N), nt = (int)(nT / 7);
    double acc = 0.0, best[3] = {1e9, 1e9, 1e9};
    for (int b = 0; b < batches; ++b) {
        double t0 = now(); run_rhs(X, ns, u, P, T, nt, &acc);
        double t1 = now(); if (!only_rhs) run_rhs_g(X, ns, u, P, T, nt, 0, &acc);
        double t2 = now(); if (!only_rhs) run_rhs_g(X, ns, u, P, T, nt, 1, &acc);
        double t3 = now();
        if (t1 - t0 < best[0]) best[0] = t1 - t0;
        if (t2 - t1 < best[1]) best[1] = t2 - t1;
        if (t3 - t2 < best[2]) best[2] = t3 - t2;
    }
#ifdef RBS_JAC_A
    if (only_rhs) run_jac(X, ns, u, P, T, nt, &acc);
#endif
    printf("%d %.4f %.4f %.4f %g\n", ns, 1e6 * best[0] / ns, 1e6 * best[1] / ns, 1e6 * best[2] / ns, acc);
    return 0;
}
"""


def _inclusive(report: str, function: str) -> int:
    """Instructions of ``function`` with its callees, from callgrind_annotate --inclusive=yes."""
    for line in report.splitlines():
        m = re.match(r"\s*([\d,]+)\s.*:" + re.escape(function) + r"(\.[a-z0-9.]+)? ", line)
        if m:
            return int(m.group(1).replace(",", ""))
    return 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batches", type=int, default=20)
    ap.add_argument("--callgrind", action="store_true", help="instructions per call under valgrind (no timing)")
    ap.add_argument("--analytic-jacobian", action="store_true",
                    help="the models with the analytic Jacobian (rbs_jac_a); --callgrind counts it too")
    args = ap.parse_args()
    cc = compiler()
    if cc is None:
        raise SystemExit("bench_rhs3d: no C compiler")
    if args.callgrind and not (shutil.which("valgrind") and shutil.which("callgrind_annotate")):
        raise SystemExit("bench_rhs3d: --callgrind needs valgrind and callgrind_annotate")
    p = load_params3d()
    what = "instructions per call (callgrind, one pass)" if args.callgrind else \
        f"microseconds per call, fastest of {args.batches} passes"
    print(f"spatial plant, one right-hand side in C over each run's 200 Hz states; {what}:")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for case in cases(p):
            if case.name not in ("flat", "slope30", "step"):
                continue
            model = build_model3d(p, parse_terrain25d(case.terrain), analytic_jacobian=args.analytic_jacobian)
            assert model.native is not None
            volts, steer = _volts(p, case)
            u = inputs3d(volts, steer)
            run = run_spatial(model, u, case.duration_s, start_state3d(model, 0.0, steer=steer))
            files = {}
            for name, arr in (("x", run.x), ("u", u), ("T", model.native.terrain), ("P", model.native.parameters)):
                files[name] = folder / f"{name}.bin"
                np.ascontiguousarray(arr, dtype=float).tofile(files[name])
            src = folder / "driver.c"
            src.write_text(DRIVER)
            exe = folder / "driver"
            model_c = model.native.library.with_suffix(".c")
            subprocess.run([cc, *CFLAGS, "-g", f'-DMODEL_C="{model_c}"', "-o", str(exe), str(src), "-lm"],
                           check=True, capture_output=True, text=True)
            argv = [str(exe), *(str(files[k]) for k in ("x", "u", "T", "P"))]
            if not args.callgrind:
                out = subprocess.run([*argv, str(args.batches), "0"], check=True, capture_output=True,
                                     text=True).stdout
                ns, rhs, geo_new, geo_reuse = out.split()[:4]
                print(f"  {case.name:<8} {ns} states: rbs_rhs {float(rhs):.3f} us; rbs_rhs_g with a new geometry "
                      f"{float(geo_new):.3f} us, with the geometry reused {float(geo_reuse):.3f} us")
                continue
            cg = folder / "cg.out"
            subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}", *argv, "1", "1"], check=True,
                           capture_output=True, text=True)
            rep = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(cg)], check=True, capture_output=True,
                                 text=True).stdout
            ns = len(run.x)
            rhs = _inclusive(rep, "run_rhs")
            sec = _inclusive(rep, "terrain_sec")  # with the Jacobian's queries too, when it runs
            jac = _inclusive(rep, "rbs_jac_a")
            print(f"  {case.name:<8} {ns} states: rbs_rhs {rhs / ns:,.0f} instructions per call"
                  + (f", of which the section contact {sec / ns:,.0f} (six wheels)" if sec and not jac else "")
                  + (f"; rbs_jac_a {jac / ns:,.0f} ({jac / max(rhs, 1):.1f} right-hand sides)" if jac else ""))


if __name__ == "__main__":
    main()
