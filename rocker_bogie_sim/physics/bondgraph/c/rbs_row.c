/* ---- adaptive Rosenbrock-W integrator over rbs_rhs: the Jacobian kept across steps ---- */
/* After rbs_ros.c in the same translation unit: it uses its tableau form, stage solve, Jacobian,
 * context and interpolant. A W-method keeps its order with any matrix in place of the Jacobian
 * (Hairer & Wanner IV.7, "W-methods"), so one finite-difference Jacobian serves several steps; the
 * error control sees what a stale one costs. ROS34PW2 (Rang & Angermann, BIT 45, 2005): 4 stages,
 * order 3 with an embedded order 2, stiffly accurate, L-stable, order 3 as a W-method.
 *
 * When a new Jacobian is taken (at the next step's base point):
 *   - it has served max_jac_age accepted steps;
 *   - a step was rejected with a Jacobian older than that step: then, if the whole Jacobian is younger
 *     than RBS_W_GEO_AGE accepted steps, only its momentum columns are taken anew. Those carry what
 *     changes fast along a run (the friction's and the contact damping's slopes, which follow the
 *     slip and the penetration rates); the position columns (the ground's and the stops' stiffness in
 *     the current geometry) change with the pose, slowly. A momentum column reuses the geometry
 *     (rbs_rhs_g): the 19 groups of the rover's 25 momenta cost about 40 % of the whole Jacobian.
 * The factorisation of W = I/(h gamma) - J is kept while the step size stays (a proposal within
 * [1, 1.2] of the step keeps the step). A step cut to land on t_end does not lower the next one. */
#include "rbs.h"

/* The Jacobian's columns of the momenta only (the groups no geometry depends on), the others kept:
 * one f evaluation per group with the geometry reused (rbs_fg, reuse 1; G holds x's geometry). */
static void rbs_jac_momenta(rbs_ctx* c, double t, const double* x, const double* f0, const int* cols, int ncol,
                            const int* pat, const int* geo_dep, double* G, double* J) {
    double xp[RBS_N], fp[RBS_N], d[RBS_N];
    memcpy(xp, x, sizeof xp);
    for (int q = 0; q < ncol;) {
        int cnt = cols[q];
        const int* g = cols + q + 1;
        int reuse = 1;
        for (int k = 0; k < cnt; ++k) if (geo_dep[g[k]]) reuse = 0;
        if (reuse) {
            for (int k = 0; k < cnt; ++k) {
                int j = g[k];
                double dj = 1.4901161193847656e-08 * fmax(fabs(x[j]), 1e-3);
                xp[j] = x[j] + dj;
                d[j] = xp[j] - x[j];
            }
            rbs_fg(c, t, xp, fp, G, 1);
            for (int k = 0; k < cnt; ++k) {
                int j = g[k];
                for (int i = 0; i < RBS_N; ++i) if (pat[i * RBS_N + j]) J[i * RBS_N + j] = (fp[i] - f0[i]) / d[j];
                xp[j] = x[j];
            }
        }
        q += cnt + 1;
    }
}

#define RBS_W_GEO_AGE 10

static void rbs_w_tableau(rbs_tab* T) {
    static const double a[6] = {2.0, 1.4192173174557652, -0.25923221167296978, 4.1847604823191613,
                                -0.28519201735549599, 2.2942803602790423};
    static const double c[6] = {-4.5885607205580836, -4.1847604823191613, 0.28519201735549599,
                                -6.3681792001283597, -6.7956209444668367, 2.8700986043310555};
    static const double m[4] = {4.1847604823191613, -0.28519201735549599, 2.2942803602790423, 1.0};
    static const double e[4] = {0.27774994764796810, -1.4032398951759995, 1.7726301276675510, 0.5};
    static const double al[4] = {0.0, 0.87173304301691801, 0.73157995778885238, 1.0};
    static const double ga[4] = {0.43586652150845900, -0.43586652150845900, -0.41333337623388650, 0.0};
    memset(T, 0, sizeof *T);
    T->s = 4; T->elo = 3.0; rbs_fill(T, 4, a, c);
    for (int i = 0; i < 4; ++i) { T->al[i] = al[i]; T->ga[i] = ga[i]; T->M[i] = m[i]; T->E[i] = e[i]; T->newf[i] = 1; }
}

/* The arguments and io as rbs_ros's; max_jac_age: accepted steps a Jacobian may serve (>= 1); stats as
 * rbs_ros's with [3] the whole Jacobians and [7] the momentum-only ones (8 entries). */
int rbs_row(double* io, double* x, double t_end, const double* u_tab, const double* u_t, int n_ut,
            const double* ts, int n_s, double* xs, double* pr, double rtol, const double* atol, double h_max,
            const int* cols, int ncol, const int* pat, const int* geo_dep, const int* pen, int n_pen, double max_pen,
            long budget, int max_jac_age, long* stats, const double* P, const double* Tseg, int nT) {
    rbs_tab tab;
    rbs_w_tableau(&tab);
    rbs_ctx c = {P, Tseg, nT, u_tab, u_t, n_ut, 0, {0}, 0};
    for (int i = 0; i < RBS_NU; ++i) c.u[i] = u_tab[i];
    const int s = tab.s;
    double t = io[0], h = io[1];
    double f0[RBS_N], f1[RBS_N], y1[RBS_N], yi[RBS_N], K[RBS_MAXS][RBS_N], fs[RBS_N], ft[RBS_N];
    double J[RBS_N * RBS_N], G[RBS_N * RBS_N], dxs[RBS_N], prb[RBS_NPR > 0 ? RBS_NPR : 1], geo[RBS_NG];
    int piv[RBS_N];
    const int non_auto = n_ut > 1;
    double dinv[RBS_N] = {0};  /* written by rbs_factor before any use */
    int k_s = 0, status = 0, reject_last = 0;
    int jac_age = -1;  /* accepted steps since the Jacobian (-1: none yet) */
    int geo_age = 0;   /* accepted steps since the last whole Jacobian */
    long njac_m = 0;
    long acc = 0, rej = 0, njac = 0, nlu = 0;
    double h_lu = -1.0;
    if (max_jac_age < 1) max_jac_age = 1;
    rbs_fg(&c, t, x, f0, geo, 0);
    if (h <= 0.0) h = 1e-6;
    while (k_s < n_s && status == 0) {
        if (c.calls > budget) { status = 4; break; }
        double rem = t_end - t;
        if (rem <= 1e-14 * fmax(1.0, fabs(t_end))) {  /* at the end: samples at t_end */
            while (k_s < n_s) {
                memcpy(xs + (long)k_s * RBS_N, x, sizeof f0);
                k_s++;
            }
            break;
        }
        if (h > h_max) h = h_max;
        const double h_want = h;
        if (h >= rem || rem - h < 0.01 * h) h = rem;  /* no sliver before the end */
        if (h < 1e-14 * fmax(1.0, fabs(t))) { status = 3; break; }
        if (jac_age < 0 || (jac_age > 0 && (reject_last || jac_age >= max_jac_age))) {
            if (jac_age >= 0 && geo_age < RBS_W_GEO_AGE && reject_last) {
                rbs_jac_momenta(&c, t, x, f0, cols, ncol, pat, geo_dep, geo, J);
                njac_m++;
            } else {
                rbs_jac(&c, t, x, f0, cols, ncol, pat, geo_dep, geo, J);
                njac++; geo_age = 0;
            }
            jac_age = 0; h_lu = -1.0;
        }
        double g = 1.0 / (h * tab.ga[0]);
        if (h != h_lu) {
            nlu++;
            if (rbs_factor(J, g, G, piv, dinv) != 0) { h *= 0.25; reject_last = 1; rej++; h_lu = -1.0; continue; }
            h_lu = h;
        }
        if (non_auto) {  /* f_t by a forward difference in t */
            double dt = 1.4901161193847656e-08 * fmax(fabs(t), 1.0);
            rbs_f(&c, t + dt, x, ft);
            for (int i = 0; i < RBS_N; ++i) ft[i] = (ft[i] - f0[i]) / dt;
        }
        double Ch[RBS_MAXS][RBS_MAXS];
        for (int st = 0; st < s; ++st) for (int j = 0; j < st; ++j) Ch[st][j] = tab.C[st][j] / h;
        for (int st = 0; st < s; ++st) {
            if (st == 0) memcpy(fs, f0, sizeof fs);
            else {
                for (int i = 0; i < RBS_N; ++i) {
                    double v = x[i];
                    for (int j = 0; j < st; ++j) v += tab.A[st][j] * K[j][i];
                    yi[i] = v;
                }
                rbs_f(&c, t + tab.al[st] * h, yi, fs);
            }
            for (int i = 0; i < RBS_N; ++i) {
                double v = fs[i];
                for (int j = 0; j < st; ++j) v += Ch[st][j] * K[j][i];
                if (non_auto) v += h * tab.ga[st] * ft[i];
                K[st][i] = v;
            }
            rbs_solve(J, g, G, piv, dinv, K[st]);
        }
        double e2 = 0.0;
        for (int i = 0; i < RBS_N; ++i) {
            double v = x[i], e = 0.0;
            for (int j = 0; j < s; ++j) { v += tab.M[j] * K[j][i]; e += tab.E[j] * K[j][i]; }
            y1[i] = v;
            double sc = atol[i] + rtol * fmax(fabs(x[i]), fabs(v));
            e2 += (e / sc) * (e / sc);
        }
        double en = sqrt(e2 / RBS_N);
        if (!isfinite(en)) en = 1e10;
        double fac = en > 0.0 ? 0.9 * pow(en, -1.0 / tab.elo) : 6.0;
        fac = fac < 0.2 ? 0.2 : (fac > 6.0 ? 6.0 : fac);
        if (en <= 1.0) {
            double t1 = (h >= rem) ? t_end : t + h;
            rbs_fg(&c, t1, y1, f1, geo, 0);
            /* samples in (t, t1] from the cubic Hermite interpolant */
            while (k_s < n_s && ts[k_s] <= t1 + 1e-12 * fmax(1.0, fabs(t1))) {
                double* xo = xs + (long)k_s * RBS_N;
                if (ts[k_s] >= t1) memcpy(xo, y1, sizeof y1);
                else rbs_hermite(t, t1 - t, x, f0, y1, f1, ts[k_s], xo);
                k_s++;
            }
            memcpy(x, y1, sizeof y1);
            memcpy(f0, f1, sizeof f1);
            t = t1;
            acc++; jac_age++; geo_age++;
            if (reject_last && fac > 1.0) fac = 1.0;
            reject_last = 0;
            if (fac >= 1.0 && fac <= 1.2) fac = 1.0;  /* keep the step, and its factorisation */
            h = (h < h_want && fac >= 1.0) ? fmax(h * fac, h_want) : h * fac;
        } else {
            rej++;
            reject_last = 1;
            h *= (en >= 1e10 ? 0.1 : fac);
        }
    }
    /* probes and blow-up checks at the samples written */
    int n_ok = 0;
    for (int k = 0; k < k_s; ++k) {
        double* xo = xs + (long)k * RBS_N;
        int bad = 0;
        for (int i = 0; i < RBS_N; ++i) if (!isfinite(xo[i])) bad = 1;
        if (bad) { status = 1; io[2] = ts[k]; break; }
        rbs_input(&c, ts[k]);
        rbs_rhs(ts[k], xo, c.u, dxs, pr ? pr + (long)k * RBS_NPR : prb, P, Tseg, nT);
        const double* p = pr ? pr + (long)k * RBS_NPR : prb;
        for (int q = 0; q < n_pen; ++q) if (p[pen[q]] > max_pen) bad = 1;
        if (bad) { status = 2; io[2] = ts[k]; break; }
        n_ok++;
    }
    if (status != 0 && status != 1 && status != 2) io[2] = t;
    io[0] = t; io[1] = h;
    stats[0] += acc; stats[1] += rej; stats[2] += c.calls; stats[3] += njac; stats[4] += nlu;
    stats[5] = status; stats[6] = n_ok;
    stats[7] += njac_m;
    return n_ok;
}
