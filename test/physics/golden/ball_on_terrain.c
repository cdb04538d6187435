#define RBS_N 2
#define RBS_NPR 5
#define RBS_NU 1
#define RBS_NP 1
#define RBS_NG 4
#define RBS_NK 1
#define RBS_NE 1
static const int RBS_KP[] = {0};
static const int RBS_ED[] = {1};
static const int RBS_EJ[] = {0};
static const int RBS_POS[] = {0, -1};
void rbs_rhs(double t, const double* x, const double* u, double* dx, double* probes, const double* P, const double* T, int nT) {
    (void)t; (void)P; (void)T; (void)nT;
    const double p_m = x[0];
    const double y = x[1];
    const double F = u[0];
    const double x_ball = P[0];
    double _o_dist1[6];  /* terrain contact */
    terrain_contact(T, nT, x_ball, y, _o_dist1);
    const double dist1 = _o_dist1[0];
    const double ny1 = _o_dist1[2];
    const double pen = fmax(0.1 - dist1, 0.0);  /* penetration */
    const double f_b3 = p_m / 2.0;  /* m */
    const double f_b1 = f_b3;  /* 1v */
    const double f_b2 = f_b3;  /* 1v */
    const double f_b5 = f_b3;  /* 1v */
    const double e_b1 = (-19.6);  /* w */
    const double e_b2 = (F);  /* push */
    const double e_b4 = (-10000.0 * pen);  /* k */
    const double e_b5 = (50.0 * pen * f_b5);  /* c */
    const double e_b3 = e_b1 + e_b2 - e_b4 - e_b5;  /* 1v */
    dx[0] = e_b3;  /* dp_m/dt */
    dx[1] = f_b1;  /* dy/dt */
    if (probes) {
        probes[0] = pen;  /* probe pen */
        probes[1] = ny1;  /* probe ny */
        probes[2] = e_b1 * f_b1 + e_b2 * f_b2;  /* probe P_source */
        probes[3] = e_b5 * f_b5;  /* probe P_dissipated */
        probes[4] = 0.5 * p_m * p_m / 2.0 + (0.5 * 10000.0 * pen * pen);  /* probe E_stored */
    }
}
void rbs_rhs_g(double t, const double* x, const double* u, double* dx, double* G, int reuse, const double* P, const double* T, int nT) {
    (void)t; (void)P; (void)T; (void)nT; (void)G;
    const double p_m = x[0];
    const double y = x[1];
    const double F = u[0];
    const double x_ball = P[0];
    double dist1, pen, e_b1, e_b4;
    if (!reuse) {
        double _o_dist1[6];  /* terrain contact */
        terrain_contact(T, nT, x_ball, y, _o_dist1);
        dist1 = _o_dist1[0];
        pen = fmax(0.1 - dist1, 0.0);  /* penetration */
        e_b1 = (-19.6);  /* w */
        e_b4 = (-10000.0 * pen);  /* k */
        G[0] = dist1;
        G[1] = pen;
        G[2] = e_b1;
        G[3] = e_b4;
    } else {
        dist1 = G[0];
        pen = G[1];
        e_b1 = G[2];
        e_b4 = G[3];
    }
    const double f_b3 = p_m / 2.0;
    const double f_b1 = f_b3;
    const double f_b5 = f_b3;
    const double e_b2 = (F);
    const double e_b5 = (50.0 * pen * f_b5);
    const double e_b3 = e_b1 + e_b2 - e_b4 - e_b5;
    dx[0] = e_b3;
    dx[1] = f_b1;
}
