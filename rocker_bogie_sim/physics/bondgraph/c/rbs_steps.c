/* Fixed-step semi-implicit stepper over rbs_rhs (the real-time plant, simulate.Stepper): the
 * momenta x[0..n_p-1] first, each with its stiff rate (probe lam[i], -1: none) taken implicitly;
 * then the displacements x[dk] += dt x[dp] / dm from the new momenta; then the other states rk
 * by explicit Euler. */
#include "rbs.h"

void rbs_steps(int n, double dt, double* t, double* x, const double* u, double* dx, double* pr,
               const double* P, const double* T, int nT, const int* lam, int n_p, const int* dk, const int* dp,
               const double* dm, int n_d, const int* rk, int n_r) {
    for (int s = 0; s < n; ++s) {
        rbs_rhs(*t, x, u, dx, pr, P, T, nT);
        for (int i = 0; i < n_p; ++i) {
            double l = lam[i] >= 0 ? pr[lam[i]] : 0.0;
            x[i] += dt * dx[i] / (1.0 + dt * l);
        }
        for (int i = 0; i < n_d; ++i) x[dk[i]] += dt * x[dp[i]] / dm[i];
        for (int i = 0; i < n_r; ++i) x[rk[i]] += dt * dx[rk[i]];
        *t += dt;
    }
}
