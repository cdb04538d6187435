/* ---- adaptive Rosenbrock-W integrator over rbs_rhs: the Jacobian kept across steps ---- */
/* After rbs_ros.c in the same translation unit: its step loop (rbs_run, w = 1) with the tableau of
 * ROS34PW2 (method 2). A W-method keeps its order with any matrix in place of the Jacobian (Hairer &
 * Wanner IV.7, "W-methods"), so one finite-difference Jacobian serves several steps; the error control
 * sees what a stale one costs. ROS34PW2 (Rang & Angermann, BIT 45, 2005): 4 stages, order 3 with an
 * embedded order 2, stiffly accurate, L-stable, order 3 as a W-method.
 *
 * When a new Jacobian is taken (at the next step's base point):
 *   - it has served max_jac_age accepted steps;
 *   - a step was rejected with a Jacobian older than that step: then, if the whole Jacobian is younger
 *     than RBS_W_GEO_AGE accepted steps, only its momentum columns are taken anew. Those carry what
 *     changes fast along a run (the friction's and the contact damping's slopes, which follow the
 *     slip and the penetration rates); the position columns (the ground's and the stops' stiffness in
 *     the current geometry) change with the pose, slowly. A momentum column reuses the geometry
 *     (rbs_rhs_g): the 19 groups of the spatial rover's 25 momenta cost about 40 % of the whole Jacobian.
 * The factorisation of W = I/(h gamma) - J is kept while the step size stays (a proposal within
 * [0.9, 1.2] of the step keeps the step; rbs_ros.c's RBS_W_KEEP_LO), with predictive step size control.
 * A step cut to land on t_end does not lower the next one.
 * rbs_ros_chunks with method 2 runs the same through several chunks in one call. */
#include "rbs.h"

/* The arguments and io as rbs_ros's; max_jac_age: accepted steps a Jacobian may serve (>= 1); stats as
 * rbs_ros's with [3] the whole Jacobians and [7] the momentum-only ones (8 entries). */
int rbs_row(double* io, double* x, double t_end, const double* u_tab, const double* u_t, int n_ut,
            const double* ts, int n_s, double* xs, double* pr, double rtol, const double* atol, double h_max,
            const int* cols, int ncol, const int* pat, const int* geo_dep, const int* pen, int n_pen, double max_pen,
            long budget, int max_jac_age, long* stats, const double* P, const double* Tseg, int nT) {
    double io4[4] = {io[0], io[1], io[2], 0.0};
    int n_ok = rbs_ros_chunks(RBS_ROS34PW2, io4, x, &t_end, 1, u_tab, u_t, n_ut, ts, n_s, xs, pr, rtol, atol, h_max,
                              cols, ncol, pat, geo_dep, pen, n_pen, max_pen, &budget, max_jac_age, stats, P, Tseg, nT);
    io[0] = io4[0]; io[1] = io4[1]; io[2] = io4[2];
    return n_ok;
}
