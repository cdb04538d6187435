/* ---- adaptive linearly implicit (Rosenbrock) integrator over rbs_rhs ---- */
#include "rbs.h"
#define RBS_MAXS 6
#define RBS_ROS34PW2 2  /* the method number of the W-method */
typedef struct {
    int s;               /* stages */
    double elo;          /* order of the error estimate + 1 */
    double ga[RBS_MAXS], al[RBS_MAXS], M[RBS_MAXS], E[RBS_MAXS];
    double A[RBS_MAXS][RBS_MAXS], C[RBS_MAXS][RBS_MAXS];
    int newf[RBS_MAXS];
} rbs_tab;

/* Coefficients in the form of Hairer & Wanner (1996), IV.7 (transformed: K_i = h gamma_ii k_i): */
/* (I/(h g) - J) K_i = f(t + al_i h, y + sum_j A_ij K_j) + sum_j C_ij/h K_j + h ga_i f_t.          */
static void rbs_fill(rbs_tab* T, int s, const double* a, const double* c) {
    int k = 0;
    for (int i = 0; i < s; ++i) for (int j = 0; j < i; ++j) { T->A[i][j] = a[k]; T->C[i][j] = c[k]; ++k; }
}
static int rbs_tableau(int method, rbs_tab* T) {
    memset(T, 0, sizeof *T);
    if (method == 0) {  /* RODAS4: stiffly accurate, L-stable, order 4(3), 6 stages */
        static const double a[15] = {1.544, 0.9466785280815826, 0.2557011698983284, 3.314825187068521,
            2.896124015972201, 0.9986419139977817, 1.221224509226641, 6.019134481288629, 12.53708332932087,
            -0.6878860361058950, 1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0};
        static const double c[15] = {-5.6688, -2.430093356833875, -0.2063599157091915, -0.1073529058151375,
            -9.594562251023355, -20.47028614809616, 7.496443313967647, -10.24680431464352, -33.99990352819905,
            11.70890893206160, 8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
            -6.058818238834054};
        static const double al[6] = {0.0, 0.386, 0.21, 0.63, 1.0, 1.0};
        static const double ga[6] = {0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0};
        T->s = 6; T->elo = 4.0; rbs_fill(T, 6, a, c);
        for (int i = 0; i < 6; ++i) { T->al[i] = al[i]; T->ga[i] = ga[i]; T->newf[i] = 1; }
        T->M[0] = a[6]; T->M[1] = a[7]; T->M[2] = a[8]; T->M[3] = a[9]; T->M[4] = 1.0; T->M[5] = 1.0;
        T->E[5] = 1.0;
        return 0;
    }
    if (method == 1) {  /* RODAS3: stiffly accurate, order 3(2), 4 stages (3 new f evaluations) */
        static const double a[6] = {0.0, 2.0, 0.0, 2.0, 0.0, 1.0};
        static const double c[6] = {4.0, 1.0, -1.0, 1.0, -1.0, -8.0 / 3.0};
        static const double m[4] = {2.0, 0.0, 1.0, 1.0};
        static const double al[4] = {0.0, 0.0, 1.0, 1.0};
        static const double ga[4] = {0.5, 1.5, 0.0, 0.0};
        T->s = 4; T->elo = 3.0; rbs_fill(T, 4, a, c);
        for (int i = 0; i < 4; ++i) { T->al[i] = al[i]; T->ga[i] = ga[i]; T->M[i] = m[i]; T->newf[i] = 1; }
        T->newf[1] = 0; T->E[3] = 1.0;
        return 0;
    }
    if (method == RBS_ROS34PW2) {  /* ROS34PW2 (Rang & Angermann, BIT 45, 2005): 4 stages, order 3(2),
                                     * stiffly accurate, L-stable, order 3 as a W-method (rbs_row.c) */
        static const double a[6] = {2.0, 1.4192173174557652, -0.25923221167296978, 4.1847604823191613,
                                    -0.28519201735549599, 2.2942803602790423};
        static const double c[6] = {-4.5885607205580836, -4.1847604823191613, 0.28519201735549599,
                                    -6.3681792001283597, -6.7956209444668367, 2.8700986043310555};
        static const double m[4] = {4.1847604823191613, -0.28519201735549599, 2.2942803602790423, 1.0};
        static const double e[4] = {0.27774994764796810, -1.4032398951759995, 1.7726301276675510, 0.5};
        static const double al[4] = {0.0, 0.87173304301691801, 0.73157995778885238, 1.0};
        static const double ga[4] = {0.43586652150845900, -0.43586652150845900, -0.41333337623388650, 0.0};
        T->s = 4; T->elo = 3.0; rbs_fill(T, 4, a, c);
        for (int i = 0; i < 4; ++i) { T->al[i] = al[i]; T->ga[i] = ga[i]; T->M[i] = m[i]; T->E[i] = e[i]; T->newf[i] = 1; }
        return 0;
    }
    return -1;
}

typedef struct {
    const double* P; const double* T; int nT;
    const double* u_tab; const double* u_t; int n_ut;  /* input samples (piecewise linear); n_ut == 1: constant */
    int k_u;                                           /* cursor into u_t */
    double u[RBS_NU];
    long calls;
} rbs_ctx;

static void rbs_input(rbs_ctx* c, double t) {
    if (c->n_ut <= 1) return;
    int k = c->k_u;
    while (k > 0 && c->u_t[k] > t) --k;
    while (k < c->n_ut - 2 && c->u_t[k + 1] <= t) ++k;
    c->k_u = k;
    double t0 = c->u_t[k], t1 = c->u_t[k + 1];
    double th = t1 > t0 ? (t - t0) / (t1 - t0) : 0.0;
    th = th < 0.0 ? 0.0 : (th > 1.0 ? 1.0 : th);
    const double* u0 = c->u_tab + k * RBS_NU;
    for (int i = 0; i < RBS_NU; ++i) c->u[i] = (1.0 - th) * u0[i] + th * u0[RBS_NU + i];
}
static void rbs_f(rbs_ctx* c, double t, const double* x, double* dx) {
    rbs_input(c, t);
    rbs_rhs(t, x, c->u, dx, 0, c->P, c->T, c->nT);
    c->calls++;
}
/* f with the geometry stored in G (reuse 0), or taken from G (reuse 1: x differs only in momenta). */
static void rbs_fg(rbs_ctx* c, double t, const double* x, double* dx, double* G, int reuse) {
    rbs_input(c, t);
    rbs_rhs_g(t, x, c->u, dx, G, reuse, c->P, c->T, c->nT);
    c->calls++;
}
static int rbs_lu(double* a, int n, int* piv) {  /* in place, partial pivoting, row-major n x n */
    for (int k = 0; k < n; ++k) {
        int p = k; double big = fabs(a[k * n + k]);
        for (int i = k + 1; i < n; ++i) if (fabs(a[i * n + k]) > big) { big = fabs(a[i * n + k]); p = i; }
        piv[k] = p;
        if (big == 0.0 || !isfinite(big)) return -1;
        if (p != k)
            for (int j = 0; j < n; ++j) { double tmp = a[k * n + j]; a[k * n + j] = a[p * n + j]; a[p * n + j] = tmp; }
        double inv = 1.0 / a[k * n + k];
        for (int i = k + 1; i < n; ++i) {
            double l = a[i * n + k] * inv;
            if (l == 0.0) continue;
            a[i * n + k] = l;
            for (int j = k + 1; j < n; ++j) a[i * n + j] -= l * a[k * n + j];
        }
    }
    return 0;
}
static void rbs_lusolve(const double* a, const int* piv, const double* dinv, double* b) {
    const int n = RBS_NK;
    for (int k = 0; k < n; ++k) { int p = piv[k]; if (p != k) { double tmp = b[k]; b[k] = b[p]; b[p] = tmp; } }
    /* column-oriented substitutions: independent updates, no chain of dependent sums */
    for (int j = 0; j < n; ++j) { double bj = b[j]; for (int i = j + 1; i < n; ++i) b[i] -= a[i * n + j] * bj; }
    for (int j = n - 1; j >= 0; --j) {
        double bj = b[j] * dinv[j];
        b[j] = bj;
        for (int i = 0; i < j; ++i) b[i] -= a[i * n + j] * bj;
    }
}
/* The stage matrix W = g I - J with the integrator rows eliminated: a row d whose only entry is
 * J[d][j(d)] (j(d) kept, no diagonal), as x_G' = p_x / m, gives K_d = (r_d + J[d][j] K_j) / g, and the
 * kept rows RBS_KP solve (g I - J_RR - J_RD J_DR / g) K_R = r_R + J_RD r_D / g. The split (RBS_KP,
 * RBS_ED, RBS_EJ, RBS_POS) comes from the equations' structure, fixed at code generation. */
static void rbs_stage(const double* J, double g, double* Gr) {
    const int m = RBS_NK;
    for (int a = 0; a < m; ++a) {
        const double* Ja = J + RBS_KP[a] * RBS_N;
        for (int b = 0; b < m; ++b) Gr[a * m + b] = -Ja[RBS_KP[b]];
        Gr[a * m + a] += g;
    }
    for (int e = 0; e < RBS_NE; ++e) {
        int d = RBS_ED[e], j = RBS_EJ[e], b = RBS_POS[j];
        double c = J[d * RBS_N + j] / g;
        if (c == 0.0) continue;
        for (int a = 0; a < m; ++a) Gr[a * m + b] -= J[RBS_KP[a] * RBS_N + d] * c;
    }
}
/* Where the model has the sparse LU (RBS_LU_S, native.sparse_lu_c: straight-line code over the stage
 * matrix's structure and fill, column-major, no row exchanges, in a fill-reducing order), it is tried first
 * (unless dense); piv[0] = -1 marks it. A pivot below its threshold sends the matrix to the dense LU. */
static int rbs_factor(const double* J, double g, double* Gr, int* piv, double* dinv, int dense) {
    const int m = RBS_NK;
#ifdef RBS_LU_S
    if (!dense) {
        rbs_stage_s(J, g, Gr);
        if (rbs_lu_s(Gr, dinv) == 0) { piv[0] = -1; return 0; }
    }
#else
    (void)dense;
#endif
    rbs_stage(J, g, Gr);
    if (rbs_lu(Gr, m, piv) != 0) return -1;
    for (int a = 0; a < m; ++a) dinv[a] = 1.0 / Gr[a * m + a];
    return 0;
}
static void rbs_solve(const double* J, double g, const double* Gr, const int* piv, const double* dinv, double* r) {
    const int m = RBS_NK;
    const double ginv = 1.0 / g;
    double rr[RBS_N], rd[RBS_N];
    for (int e = 0; e < RBS_NE; ++e) rd[e] = r[RBS_ED[e]] * ginv;
#ifdef RBS_LU_S
    if (piv[0] < 0) rbs_reduce_s(J, rd, r, rr);
    else
#endif
    for (int a = 0; a < m; ++a) {
        const double* Ja = J + RBS_KP[a] * RBS_N;
        double v = r[RBS_KP[a]];
        for (int e = 0; e < RBS_NE; ++e) v += Ja[RBS_ED[e]] * rd[e];
        rr[a] = v;
    }
#ifdef RBS_LU_S
    if (piv[0] < 0) rbs_lusolve_s(Gr, dinv, rr);
    else
#endif
    rbs_lusolve(Gr, piv, dinv, rr);
    for (int e = 0; e < RBS_NE; ++e) {
        int d = RBS_ED[e], j = RBS_EJ[e];
        r[d] = rd[e] + J[d * RBS_N + j] * rr[RBS_POS[j]] * ginv;
    }
    for (int a = 0; a < m; ++a) r[RBS_KP[a]] = rr[a];
}
/* Forward-difference Jacobian (row-major). cols: groups of columns with no row in common (structurally),
 * each as [count, col, col, ...], one f evaluation per group; pat: the structural non-zeros (row-major).
 * A group no geometry depends on (momenta only) reuses the geometry (rbs_fg, reuse 1; G holds x's).
 * momenta_only: only those groups are taken anew, the other columns of J kept. */
static void rbs_jac(rbs_ctx* c, double t, const double* x, const double* f0, const int* cols, int ncol,
                    const int* pat, const int* geo_dep, double* G, double* J, int momenta_only) {
#ifdef RBS_JAC_A
    /* from the equations' derivatives: one evaluation, counted as one call (momenta_only: all columns anew) */
    (void)f0; (void)cols; (void)ncol; (void)pat; (void)geo_dep; (void)momenta_only;
    rbs_input(c, t);
    rbs_jac_a(t, x, c->u, G, J, c->P, c->T, c->nT);
    c->calls++;
    return;
#endif
    double xp[RBS_N], fp[RBS_N], d[RBS_N];
    memcpy(xp, x, sizeof xp);
    if (!momenta_only) memset(J, 0, sizeof(double) * RBS_N * RBS_N);
    for (int q = 0; q < ncol;) {
        int cnt = cols[q];
        const int* g = cols + q + 1;
        int reuse = 1;
        for (int k = 0; k < cnt; ++k) if (geo_dep[g[k]]) reuse = 0;
        if (momenta_only && !reuse) { q += cnt + 1; continue; }
        for (int k = 0; k < cnt; ++k) {
            int j = g[k];
            double dj = 1.4901161193847656e-08 * fmax(fabs(x[j]), 1e-3);
            xp[j] = x[j] + dj;
            d[j] = xp[j] - x[j];
        }
        if (reuse) rbs_fg(c, t, xp, fp, G, 1); else rbs_f(c, t, xp, fp);
        for (int k = 0; k < cnt; ++k) {
            int j = g[k];
            for (int i = 0; i < RBS_N; ++i) if (pat[i * RBS_N + j]) J[i * RBS_N + j] = (fp[i] - f0[i]) / d[j];
            xp[j] = x[j];
        }
        q += cnt + 1;
    }
}
/* The stage system (g I - J) k = r (J row-major RBS_N x RBS_N), solved in place as the integrators solve it:
 * 1 when the sparse LU served, 0 the dense one, -1 a singular matrix; dense != 0: the dense LU only. */
int rbs_stage_solve(const double* J, double g, double* r, int dense) {
    double Gr[RBS_NK * RBS_NK], dinv[RBS_NK];
    int piv[RBS_NK];
    if (rbs_factor(J, g, Gr, piv, dinv, dense) != 0) return -1;
    rbs_solve(J, g, Gr, piv, dinv, r);
    return piv[0] < 0;
}
static void rbs_hermite(double t0, double h, const double* y0, const double* f0, const double* y1,
                        const double* f1, double t, double* y) {
    double th = (t - t0) / h, th2 = th * th, th3 = th2 * th;
    double h00 = 2 * th3 - 3 * th2 + 1, h10 = th3 - 2 * th2 + th, h01 = -2 * th3 + 3 * th2, h11 = th3 - th2;
    for (int i = 0; i < RBS_N; ++i) y[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i];
}

/* The one step loop of every method (rbs_ros, rbs_ros_chunks, rbs_row).
 * w = 0 (RODAS4, RODAS3): a new Jacobian at each new point (not again after a rejection).
 * w = 1 (the W-method ROS34PW2, rbs_row.c): a Jacobian serves up to max_jac_age accepted steps. A new
 *   one is taken (at the next step's base point) when it has served them, or when a step was rejected
 *   with a Jacobian older than that step: then, while the whole Jacobian is younger than RBS_W_GEO_AGE
 *   accepted steps, only its momentum columns are taken anew (rbs_jac, momenta_only). The factorisation
 *   of W = I/(h gamma) - J is kept while the step size stays (a proposal within [RBS_W_KEEP_LO, 1.2] of the
 *   step keeps the step), and a step cut to land on a chunk's end does not lower the next one. The step
 *   size control is predictive (Gustafsson, as Hairer & Wanner's RODAS): after an accepted step the next
 *   grows no more than the last two errors suggest (on the spatial `step` run at rtol 1e-4: rejections
 *   220 -> 139, rhs calls 11,027 -> 9,831, LUs 1,067 -> 699).
 * Chunk e ends at ends[e] and may spend budgets[e] rhs calls; each chunk starts as a call of its own
 * would (f, the call count and the step state anew, the step size carried over). */
#define RBS_W_GEO_AGE 10
#define RBS_W_KEEP_LO 0.9
static int rbs_run(const rbs_tab* tab, int w, int max_jac_age, double* io, double* x, const double* ends, int n_e,
                   const double* u_tab, const double* u_t, int n_ut, const double* ts, int n_s, double* xs,
                   double* pr, double rtol, const double* atol, double h_max, const int* cols, int ncol,
                   const int* pat, const int* geo_dep, const int* pen, int n_pen, double max_pen,
                   const long* budgets, long* stats, const double* P, const double* Tseg, int nT) {
    rbs_ctx c = {P, Tseg, nT, u_tab, u_t, n_ut, 0, {0}, 0};
    for (int i = 0; i < RBS_NU; ++i) c.u[i] = u_tab[i];
    const int s = tab->s;
    double t = io[0], h = io[1];
    double f0[RBS_N], f1[RBS_N], y1[RBS_N], yi[RBS_N], K[RBS_MAXS][RBS_N], fs[RBS_N], ft[RBS_N];
    double J[RBS_N * RBS_N], G[RBS_N * RBS_N], dxs[RBS_N], prb[RBS_NPR > 0 ? RBS_NPR : 1], geo[RBS_NG];
    int piv[RBS_N];
    const int non_auto = n_ut > 1;
    double dinv[RBS_N] = {0};  /* written by rbs_factor before any use */
    int k_s = 0, status = 0, reject_last = 0;
    int jac_age = -1;  /* accepted steps since the Jacobian (-1: none at this chunk yet) */
    int geo_age = 0;   /* accepted steps since the last whole Jacobian */
    long acc = 0, rej = 0, njac = 0, njac_m = 0, nlu = 0;
    double h_lu = -1.0;
    int e = 0, k_chunk = 0;  /* the chunk, and the first sample of it */
    double t_end = ends[0];
    long calls0 = 0;
    double h_acc = 0.0, err_acc = 1.0;  /* the W-method's last accepted step and its error (h_acc 0: none) */
    if (max_jac_age < 1) max_jac_age = 1;
    rbs_fg(&c, t, x, f0, geo, 0);
    if (h <= 0.0) h = 1e-6;
    while (k_s < n_s && status == 0) {
        if (e < n_e - 1 && ts[k_s] > t_end) {  /* chunk e done (its last sample written) */
            t_end = ends[++e]; k_chunk = k_s; calls0 = c.calls;
            rbs_fg(&c, t, x, f0, geo, 0);
            jac_age = -1; geo_age = 0; reject_last = 0; h_lu = -1.0; h_acc = 0.0;
        }
        if (c.calls - calls0 > budgets[e]) { status = 4; break; }
        double rem = t_end - t;
        if (rem <= 1e-14 * fmax(1.0, fabs(t_end))) {  /* at the chunk's end: its samples left at t_end */
            while (k_s < n_s && (e == n_e - 1 || ts[k_s] <= t_end)) {
                memcpy(xs + (long)k_s * RBS_N, x, sizeof f0);
                k_s++;
            }
            if (e == n_e - 1) break;
            continue;
        }
        if (h > h_max) h = h_max;
        const double h_want = h;
        if (h >= rem || rem - h < 0.01 * h) h = rem;  /* no sliver before the end */
        if (h < 1e-14 * fmax(1.0, fabs(t))) { status = 3; break; }
        int new_jac = w ? (jac_age < 0 || (jac_age > 0 && (reject_last || jac_age >= max_jac_age))) : jac_age != 0;
        if (new_jac) {
            int momenta_only = w && jac_age >= 0 && geo_age < RBS_W_GEO_AGE && reject_last;
            rbs_jac(&c, t, x, f0, cols, ncol, pat, geo_dep, geo, J, momenta_only);
            if (momenta_only) njac_m++;
            else { njac++; geo_age = 0; }
            jac_age = 0; h_lu = -1.0;
        }
        double g = 1.0 / (h * tab->ga[0]);
        if (h != h_lu) {
            nlu++;
            if (rbs_factor(J, g, G, piv, dinv, 0) != 0) { h *= 0.25; reject_last = 1; rej++; h_lu = -1.0; continue; }
            h_lu = h;
        }
        if (non_auto) {  /* f_t by a forward difference in t */
            double dt = 1.4901161193847656e-08 * fmax(fabs(t), 1.0);
            rbs_f(&c, t + dt, x, ft);
            for (int i = 0; i < RBS_N; ++i) ft[i] = (ft[i] - f0[i]) / dt;
        }
        double Ch[RBS_MAXS][RBS_MAXS];
        for (int st = 0; st < s; ++st) for (int j = 0; j < st; ++j) Ch[st][j] = tab->C[st][j] / h;
        for (int st = 0; st < s; ++st) {
            if (st == 0) memcpy(fs, f0, sizeof fs);
            else if (tab->newf[st]) {
                for (int i = 0; i < RBS_N; ++i) {
                    double v = x[i];
                    for (int j = 0; j < st; ++j) v += tab->A[st][j] * K[j][i];
                    yi[i] = v;
                }
                rbs_f(&c, t + tab->al[st] * h, yi, fs);
            }
            for (int i = 0; i < RBS_N; ++i) {
                double v = fs[i];
                for (int j = 0; j < st; ++j) v += Ch[st][j] * K[j][i];
                if (non_auto) v += h * tab->ga[st] * ft[i];
                K[st][i] = v;
            }
            rbs_solve(J, g, G, piv, dinv, K[st]);
        }
        double e2 = 0.0;
        for (int i = 0; i < RBS_N; ++i) {
            double v = x[i], err = 0.0;
            for (int j = 0; j < s; ++j) { v += tab->M[j] * K[j][i]; err += tab->E[j] * K[j][i]; }
            y1[i] = v;
            double sc = atol[i] + rtol * fmax(fabs(x[i]), fabs(v));
            e2 += (err / sc) * (err / sc);
        }
        double en = sqrt(e2 / RBS_N);
        if (!isfinite(en)) en = 1e10;
        double fac = en > 0.0 ? 0.9 * pow(en, -1.0 / tab->elo) : 6.0;
        fac = fac < 0.2 ? 0.2 : (fac > 6.0 ? 6.0 : fac);
        if (en <= 1.0) {
            if (w) {  /* predictive control (Gustafsson): no more growth than the last two errors suggest */
                if (h_acc > 0.0 && en > 0.0) {
                    double fg = 0.9 * (h / h_acc) * pow(err_acc / (en * en), 1.0 / tab->elo);
                    fg = fg < 0.2 ? 0.2 : (fg > 6.0 ? 6.0 : fg);
                    if (fg < fac) fac = fg;
                }
                h_acc = h; err_acc = fmax(1e-2, en);
            }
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
            if (w) {
                if (fac >= RBS_W_KEEP_LO && fac <= 1.2) fac = 1.0;  /* keep the step, and its factorisation */
                h = (h < h_want && fac >= 1.0) ? fmax(h * fac, h_want) : h * fac;
            } else {
                h *= fac;
            }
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
    if (status != 0 && status != 1 && status != 2) io[2] = t;  /* 1, 2: the state at the failure in xs[n_ok] */
    io[0] = t; io[1] = h; io[3] = k_chunk;
    stats[0] += acc; stats[1] += rej; stats[2] += c.calls; stats[3] += njac; stats[4] += nlu;
    stats[5] = status; stats[6] = n_ok;
    if (w) stats[7] += njac_m;
    return n_ok;
}

/* stats: [0] steps accepted, [1] rejected, [2] rhs calls, [3] (whole) Jacobians, [4] LU factorisations,
 *        [5] status (0 ok, 1 not finite, 2 penetration, 3 step too small, 4 call budget), [6] samples written,
 *        and for the W-method (method 2) [7] the momentum-only Jacobians (8 entries)
 * io: [0] t (in/out), [1] h (in: proposed, out: next), [2] time of the failure, [3] out: the first sample
 *     of the last chunk begun
 * method: 0 RODAS4, 1 RODAS3, 2 ROS34PW2 (the W-method: a Jacobian serves up to max_jac_age accepted
 * steps; the others ignore max_jac_age).
 * The run goes through the chunks ending at ends[0..n_e-1] (increasing, the last one the end), landing
 * on each end as if each chunk were a call of its own (the same steps); chunk e may spend budgets[e]
 * rhs calls (over it: status 4; the chunk is to be integrated otherwise from the sample before io[3]).
 * Samples at ts[0..n_s-1] (ts increasing, > t) are written to xs (n_s x N) and pr (n_s x NPR). */
int rbs_ros_chunks(int method, double* io, double* x, const double* ends, int n_e, const double* u_tab, const double* u_t,
                   int n_ut, const double* ts, int n_s, double* xs, double* pr, double rtol, const double* atol,
                   double h_max, const int* cols, int ncol, const int* pat, const int* geo_dep, const int* pen,
                   int n_pen, double max_pen, const long* budgets, int max_jac_age, long* stats, const double* P,
                   const double* Tseg, int nT) {
    rbs_tab tab;
    if (rbs_tableau(method, &tab) != 0) return -1;
    return rbs_run(&tab, method == RBS_ROS34PW2, max_jac_age, io, x, ends, n_e, u_tab, u_t, n_ut, ts, n_s, xs, pr,
                   rtol, atol, h_max, cols, ncol, pat, geo_dep, pen, n_pen, max_pen, budgets, stats, P, Tseg, nT);
}

/* One chunk ending at t_end (io: 3 entries; stats: 7). Method 2 takes a new Jacobian at every step here,
 * as the others (rbs_row keeps one across steps). */
int rbs_ros(int method, double* io, double* x, double t_end, const double* u_tab, const double* u_t, int n_ut,
            const double* ts, int n_s, double* xs, double* pr, double rtol, const double* atol, double h_max,
            const int* cols, int ncol, const int* pat, const int* geo_dep, const int* pen, int n_pen, double max_pen,
            long budget, long* stats, const double* P, const double* Tseg, int nT) {
    double io4[4] = {io[0], io[1], io[2], 0.0};
    long st8[8];
    for (int i = 0; i < 7; ++i) st8[i] = stats[i];
    st8[7] = 0;
    int n_ok = rbs_ros_chunks(method, io4, x, &t_end, 1, u_tab, u_t, n_ut, ts, n_s, xs, pr, rtol, atol, h_max, cols,
                              ncol, pat, geo_dep, pen, n_pen, max_pen, &budget, 1, st8, P, Tseg, nT);
    for (int i = 0; i < 7; ++i) stats[i] = st8[i];
    io[0] = io4[0]; io[1] = io4[1]; io[2] = io4[2];
    return n_ok;
}
