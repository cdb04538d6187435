/* The fixed part of every generated model: what the generated code provides and what the
 * fixed C (rbs_steps.c, rbs_ros.c, rbs_row.c) exports.
 *
 * native.c_source assembles one translation unit, in this order:
 *   this header; the model's helpers (the rover's terrain contact, physics/terrain_contact.c);
 *   the generated part (native.generated_c): the sizes and the stage-system split below, then
 *   rbs_rhs and rbs_rhs_g; then rbs_steps.c, rbs_ros.c and rbs_row.c.
 *
 * The generated part defines:
 *   RBS_N    number of states                 RBS_NPR  number of probes
 *   RBS_NU   number of inputs                 RBS_NG   geometry values kept by rbs_rhs_g (>= 1)
 *   RBS_NP   number of parameters (>= 1)
 *   RBS_NK   rows kept in the stage system    RBS_NE   integrator rows eliminated from it
 *   RBS_KP[RBS_NK]  the kept rows             RBS_POS[RBS_N]  position of a kept row (-1: none)
 *   RBS_ED[RBS_NE], RBS_EJ[RBS_NE]  each eliminated row d and its single column j(d)
 * The model's numeric parameters are passed as P (RBS_NP doubles, in the order of the model's
 * parameter names), so one compiled library serves every parameter value of a model structure.
 * Terrain segments are passed as T (nT rows of 7 doubles: ax, ay, dx, dy, 1/len^2, n_x, n_y).
 */
#ifndef RBS_H
#define RBS_H
#include <math.h>
#include <string.h>

/* The expressions' when(c, a): a where c > 0, else 0.0; a is evaluated only then (codegen.FUNCTIONS). */
#define when(c, a) ((c) > 0.0 ? (a) : 0.0)

/* f(t, x, u) into dx, and the probes when probes is not NULL. */
void rbs_rhs(double t, const double* x, const double* u, double* dx, double* probes, const double* P,
             const double* T, int nT);
/* dx only; the geometry (what depends on no momentum, input or time) is computed and stored in G
 * (reuse 0), or read from G (reuse 1: x differs from the point G was computed at only in momenta). */
void rbs_rhs_g(double t, const double* x, const double* u, double* dx, double* G, int reuse, const double* P,
               const double* T, int nT);
/* The Jacobian from the equations' derivatives (generated when RBS_JAC_A is defined; G as rbs_rhs_g stored it
 * at x). */
void rbs_jac_a(double t, const double* x, const double* u, const double* G, double* J, const double* P,
               const double* T, int nT);
/* n semi-implicit fixed steps of dt (rbs_steps.c). */
void rbs_steps(int n, double dt, double* t, double* x, const double* u, double* dx, double* pr,
               const double* P, const double* T, int nT, const int* lam, int n_p, const int* dk, const int* dp,
               const double* dm, int n_d, const int* rk, int n_r);
/* The integrators' stage system (g I - J) k = r solved in place (rbs_ros.c): 1 by the sparse LU, 0 the dense
 * one, -1 singular; dense != 0: the dense LU only (tests compare the two). */
int rbs_stage_solve(const double* J, double g, double* r, int dense);
/* The adaptive Rosenbrock integrator (rbs_ros.c). */
int rbs_ros(int method, double* io, double* x, double t_end, const double* u_tab, const double* u_t, int n_ut,
            const double* ts, int n_s, double* xs, double* pr, double rtol, const double* atol, double h_max,
            const int* cols, int ncol, const int* pat, const int* geo_dep, const int* pen, int n_pen, double max_pen,
            long budget, long* stats, const double* P, const double* Tseg, int nT);
/* The same through several chunks in one call (ends, budgets: one per chunk; io: 4 entries, rbs_ros.c);
 * method 2 is the W-method of rbs_row, a Jacobian kept for up to max_jac_age steps (stats: 8 entries). */
int rbs_ros_chunks(int method, double* io, double* x, const double* ends, int n_e, const double* u_tab,
                   const double* u_t, int n_ut, const double* ts, int n_s, double* xs, double* pr, double rtol,
                   const double* atol, double h_max, const int* cols, int ncol, const int* pat, const int* geo_dep,
                   const int* pen, int n_pen, double max_pen, const long* budgets, int max_jac_age, long* stats,
                   const double* P, const double* Tseg, int nT);
/* The adaptive Rosenbrock-W integrator, a Jacobian kept for up to max_jac_age steps (rbs_row.c). */
int rbs_row(double* io, double* x, double t_end, const double* u_tab, const double* u_t, int n_ut,
            const double* ts, int n_s, double* xs, double* pr, double rtol, const double* atol, double h_max,
            const int* cols, int ncol, const int* pat, const int* geo_dep, const int* pen, int n_pen, double max_pen,
            long budget, int max_jac_age, long* stats, const double* P, const double* Tseg, int nT);
#endif
