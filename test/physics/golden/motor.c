#define RBS_N 3
#define RBS_NPR 3
#define RBS_NU 1
#define RBS_NP 1
#define RBS_NG 1
#define RBS_NK 2
#define RBS_NE 1
static const int RBS_KP[] = {0, 1};
static const int RBS_ED[] = {2};
static const int RBS_EJ[] = {1};
static const int RBS_POS[] = {0, 1, -1};
void rbs_rhs(double t, const double* x, const double* u, double* dx, double* probes, const double* P, const double* T, int nT) {
    (void)t; (void)P; (void)T; (void)nT;
    const double p_L = x[0];
    const double p_J = x[1];
    const double V = u[0];
    const double e_b1 = (V);  /* u */
    const double f_b2 = p_L / 0.001;  /* L */
    const double f_b1 = f_b2;  /* 1i */
    const double f_b3 = f_b2;  /* 1i */
    const double f_b4 = f_b2;  /* 1i */
    const double e_b3 = (2.0 * f_b3);  /* Ra */
    const double f_b6 = p_J / 0.0001;  /* J */
    const double f_b5 = f_b6;  /* 1w */
    const double e_b4 = (0.05) * f_b5;  /* gy */
    const double e_b2 = e_b1 - e_b3 - e_b4;  /* 1i */
    const double e_b5 = (0.05) * f_b4;  /* gy */
    const double f_b7 = f_b6;  /* 1w */
    const double f_b8 = f_b6;  /* 1w */
    const double e_b7 = (0.0001 * f_b7);  /* b */
    const double e_b8 = (-0.1);  /* load */
    const double e_b6 = e_b5 - e_b7 + e_b8;  /* 1w */
    dx[0] = e_b2;  /* dp_L/dt */
    dx[1] = e_b6;  /* dp_J/dt */
    dx[2] = f_b5;  /* dtheta/dt */
    if (probes) {
        probes[0] = e_b1 * f_b1 + e_b8 * f_b8;  /* probe P_source */
        probes[1] = e_b3 * f_b3 + e_b7 * f_b7;  /* probe P_dissipated */
        probes[2] = 0.5 * p_L * p_L / 0.001 + 0.5 * p_J * p_J / 0.0001;  /* probe E_stored */
    }
}
void rbs_rhs_g(double t, const double* x, const double* u, double* dx, double* G, int reuse, const double* P, const double* T, int nT) {
    (void)t; (void)P; (void)T; (void)nT; (void)G;
    const double p_L = x[0];
    const double p_J = x[1];
    const double V = u[0];
    double e_b8;
    if (!reuse) {
        e_b8 = (-0.1);  /* load */
        G[0] = e_b8;
    } else {
        e_b8 = G[0];
    }
    const double e_b1 = (V);
    const double f_b2 = p_L / 0.001;
    const double f_b3 = f_b2;
    const double f_b4 = f_b2;
    const double e_b3 = (2.0 * f_b3);
    const double f_b6 = p_J / 0.0001;
    const double f_b5 = f_b6;
    const double e_b4 = (0.05) * f_b5;
    const double e_b2 = e_b1 - e_b3 - e_b4;
    const double e_b5 = (0.05) * f_b4;
    const double f_b7 = f_b6;
    const double e_b7 = (0.0001 * f_b7);
    const double e_b6 = e_b5 - e_b7 + e_b8;
    dx[0] = e_b2;
    dx[1] = e_b6;
    dx[2] = f_b5;
}
