/* The settling's main search in C: steps 1-2 of the rule in settle.py (the rocker turned down about the
 * rear wheel to the lowest angle at which the bogie clears the ground, the bogie at the angle that
 * maximises the smaller rim clearance of A and B), the same algorithm as settle._Rover.settle_from_rear up
 * to its first pose: _lowest_rho's grid and root, bogie_clears, bogie_on_pivot (grid, brentq and the
 * bounded minimisation as scipy's brentq and minimize_scalar(method="bounded") do them), and the gap of
 * Terrain.gap_function. settle.py takes the pose from here and goes on (a hanging wheel: steps 3-4) in
 * Python; test/physics/test_settle.py holds the two paths equal.
 * T: nT segments of 7 doubles (ax, ay, dx, dy, 1/len^2, n_x, n_y), rover_model.terrain_segments. */
#include <float.h>
#include <math.h>

#define RS_BOGIE_GRID 25
#define RS_ROCKER_GRID 29
#define RS_XTOL 1e-13

typedef struct {
    const double* T;
    int nT;
    double ck[2], ka[2], kb[2];  /* link vectors C-K, K-A, K-B (m) */
    double r, rho_lo, rho_hi, beta_lo, beta_hi, cx, cy, arm;
    int bad;  /* a point outside the terrain was asked for */
} rs_ctx;

/* The last segment starting at or left of px (0 when none): bisect.bisect_right(starts, px) - 1. */
static int rs_start(const double* T, int nT, double px) {
    int lo = 0, hi = nT;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (px < T[7 * mid]) hi = mid; else lo = mid + 1;
    }
    return lo > 0 ? lo - 1 : 0;
}

/* Terrain.gap_function's gap: signed rim clearance of a wheel centred at (px, py) (m). */
static double rs_gap(rs_ctx* c, double px, double py) {
    const double* T = c->T;
    const int n = c->nT;
    double best = INFINITY, bx = 0.0, by = 0.0;
    int bi = -1;
    const int i0 = rs_start(T, n, px);
    for (int side = 0; side < 2; ++side) {
        for (int i = side ? i0 + 1 : i0; side ? i < n : i >= 0; i += side ? 1 : -1) {
            const double* s = T + 7 * i;
            double ax = s[0], ay = s[1], dx = s[2], dy = s[3];
            double h = px < ax ? ax - px : (px > ax + dx ? px - ax - dx : 0.0);
            if (h > best * (1.0 + 1e-9)) break;
            double t = ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy);
            t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
            double ex = px - (ax + t * dx), ey = py - (ay + t * dy);
            double d = hypot(ex, ey);
            if (d < best || (d == best && i < bi)) { best = d; bx = ex; by = ey; bi = i; }
        }
    }
    best = hypot(bx, by);
    if (!(T[0] <= px && px < T[7 * (n - 1)] + T[7 * (n - 1) + 2])) { c->bad = 1; return NAN; }
    double height = 0.0;
    for (int k = rs_start(T, n, px); k >= 0; --k) {
        const double* s = T + 7 * k;
        double x0 = s[0], x1 = s[0] + s[2];
        if (x0 <= px && px < x1) { height = s[1] + (px - x0) / (x1 - x0) * s[3]; break; }
        if (x1 < px - 1e-9 * fmax(1.0, fabs(px))) break;
    }
    return (py < height ? -best : best) - c->r;
}

typedef double (*rs_fn)(void* data, double x);

/* scipy.optimize.brentq (its C, scipy/optimize/Zeros/brentq.c) with rtol 4 eps and 100 iterations. */
static double rs_brentq(rs_fn f, void* data, double xa, double xb, double xtol) {
    const double rtol = 4.0 * DBL_EPSILON;
    double xpre = xa, xcur = xb, xblk = 0.0, fblk = 0.0, spre = 0.0, scur = 0.0;
    double fpre = f(data, xpre), fcur = f(data, xcur);
    if (fpre == 0.0) return xpre;
    if (fcur == 0.0) return xcur;
    if (signbit(fpre) == signbit(fcur)) return xcur;  /* no bracket (the grid said there was one) */
    for (int i = 0; i < 100; ++i) {
        if (fpre != 0.0 && fcur != 0.0 && signbit(fpre) != signbit(fcur)) {
            xblk = xpre; fblk = fpre; spre = scur = xcur - xpre;
        }
        if (fabs(fblk) < fabs(fcur)) {
            xpre = xcur; xcur = xblk; xblk = xpre;
            fpre = fcur; fcur = fblk; fblk = fpre;
        }
        double delta = (xtol + rtol * fabs(xcur)) / 2.0;
        double sbis = (xblk - xcur) / 2.0;
        if (fcur == 0.0 || fabs(sbis) < delta) return xcur;
        if (fabs(spre) > delta && fabs(fcur) < fabs(fpre)) {
            double stry;
            if (xpre == xblk) {
                stry = -fcur * (xcur - xpre) / (fcur - fpre);
            } else {
                double dpre = (fpre - fcur) / (xpre - xcur), dblk = (fblk - fcur) / (xblk - xcur);
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre));
            }
            if (2.0 * fabs(stry) < fmin(fabs(spre), 3.0 * fabs(sbis) - delta)) { spre = scur; scur = stry; }
            else { spre = sbis; scur = sbis; }
        } else {
            spre = sbis; scur = sbis;
        }
        xpre = xcur; fpre = fcur;
        xcur += fabs(scur) > delta ? scur : (sbis > 0.0 ? delta : -delta);
        fcur = f(data, xcur);
    }
    return xcur;
}

static double rs_sign(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

/* scipy's minimize_scalar(method="bounded") (_minimize_scalar_bounded) on [x1, x2], xatol, 500 calls:
 * the x of the minimum found, its value in *fmin. */
static double rs_fminbound(rs_fn func, void* data, double x1, double x2, double xatol, double* fmin) {
    const double sqrt_eps = sqrt(2.2e-16), golden_mean = 0.5 * (3.0 - sqrt(5.0));
    double a = x1, b = x2, fulc = a + golden_mean * (b - a), nfc = fulc, xf = fulc, rat = 0.0, e = 0.0, x = xf;
    double fx = func(data, x), fu;
    int num = 1;
    double ffulc = fx, fnfc = fx, xm = 0.5 * (a + b), tol1 = sqrt_eps * fabs(xf) + xatol / 3.0, tol2 = 2.0 * tol1;
    while (fabs(xf - xm) > (tol2 - 0.5 * (b - a))) {
        int golden = 1;
        if (fabs(e) > tol1) {
            golden = 0;
            double r = (xf - nfc) * (fx - ffulc), q = (xf - fulc) * (fx - fnfc), p = (xf - fulc) * q - (xf - nfc) * r;
            q = 2.0 * (q - r);
            if (q > 0.0) p = -p;
            q = fabs(q);
            r = e;
            e = rat;
            if (fabs(p) < fabs(0.5 * q * r) && p > q * (a - xf) && p < q * (b - xf)) {
                rat = (p + 0.0) / q;
                x = xf + rat;
                if ((x - a) < tol2 || (b - x) < tol2) rat = tol1 * (rs_sign(xm - xf) + ((xm - xf) == 0.0));
            } else {
                golden = 1;
            }
        }
        if (golden) {
            e = xf >= xm ? a - xf : b - xf;
            rat = golden_mean * e;
        }
        x = xf + (rs_sign(rat) + (rat == 0.0)) * fmax(fabs(rat), tol1);
        fu = func(data, x);
        num++;
        if (fu <= fx) {
            if (x >= xf) a = xf; else b = xf;
            fulc = nfc; ffulc = fnfc; nfc = xf; fnfc = fx; xf = x; fx = fu;
        } else {
            if (x < xf) a = x; else b = x;
            if (fu <= fnfc || nfc == xf) { fulc = nfc; ffulc = fnfc; nfc = x; fnfc = fu; }
            else if (fu <= ffulc || fulc == xf || fulc == nfc) { fulc = x; ffulc = fu; }
        }
        xm = 0.5 * (a + b);
        tol1 = sqrt_eps * fabs(xf) + xatol / 3.0;
        tol2 = 2.0 * tol1;
        if (num >= 500) break;
    }
    *fmin = fx;
    return xf;
}

/* np.linspace(lo, hi, n)[i] */
static double rs_lin(double lo, double hi, int n, int i) {
    return i == n - 1 ? hi : lo + i * ((hi - lo) / (n - 1));
}

typedef struct { rs_ctx* c; double kx, ky; } rs_pivot;

static void rs_gaps(rs_pivot* p, double psi, double* ga, double* gb) {
    double c = cos(psi), s = sin(psi);
    const double* a = p->c->ka;
    const double* b = p->c->kb;
    *ga = rs_gap(p->c, p->kx + (c * a[0] - s * a[1]), p->ky + (s * a[0] + c * a[1]));
    *gb = rs_gap(p->c, p->kx + (c * b[0] - s * b[1]), p->ky + (s * b[0] + c * b[1]));
}
static double rs_diff(void* data, double psi) {
    double ga, gb;
    rs_gaps((rs_pivot*)data, psi, &ga, &gb);
    return ga - gb;
}
static double rs_neg_clearance(void* data, double psi) {
    double ga, gb;
    rs_gaps((rs_pivot*)data, psi, &ga, &gb);
    return -fmin(ga, gb);
}

/* _Rover._bogie_grid: the bogie angles, gap_A - gap_B and min(gap_A, gap_B). */
static void rs_bogie_grid(rs_pivot* p, double rho, double* grid, double* fs, double* cs) {
    double lo = rho + p->c->beta_lo, hi = rho + p->c->beta_hi;
    for (int i = 0; i < RS_BOGIE_GRID; ++i) {
        double ga, gb;
        grid[i] = rs_lin(lo, hi, RS_BOGIE_GRID, i);
        rs_gaps(p, grid[i], &ga, &gb);
        fs[i] = ga - gb;
        cs[i] = fmin(ga, gb);
    }
}

/* _Rover.bogie_on_pivot: the bogie angle about K = (kx, ky) that maximises the smaller rim clearance. */
static double rs_bogie_on_pivot(rs_ctx* c, double kx, double ky, double rho, double* clearance) {
    rs_pivot p = {c, kx, ky};
    double grid[RS_BOGIE_GRID], fs[RS_BOGIE_GRID], cs[RS_BOGIE_GRID];
    rs_bogie_grid(&p, rho, grid, fs, cs);
    int i = 0;
    for (int k = 1; k < RS_BOGIE_GRID; ++k) if (cs[k] > cs[i]) i = k;
    double best_c = cs[i], best_psi = grid[i];
    int n_cand = 1;
    for (int j = i - 1; j <= i; ++j) {
        if (j >= 0 && j < RS_BOGIE_GRID - 1 && fs[j] * fs[j + 1] < 0.0) {
            double psi = rs_brentq(rs_diff, &p, grid[j], grid[j + 1], RS_XTOL);
            double cl = -rs_neg_clearance(&p, psi);
            n_cand++;
            if (cl > best_c || (cl == best_c && psi > best_psi)) { best_c = cl; best_psi = psi; }
        }
    }
    if (n_cand == 1 && i > 0 && i < RS_BOGIE_GRID - 1) {
        double fmin;
        double psi = rs_fminbound(rs_neg_clearance, &p, grid[i - 1], grid[i + 1], 1e-12, &fmin);
        double cl = -fmin;
        if (cl > best_c || (cl == best_c && psi > best_psi)) { best_c = cl; best_psi = psi; }
    }
    *clearance = best_c;
    return best_psi;
}

static void rs_pivot_at(rs_ctx* c, double rho, double* kx, double* ky) {
    double co = cos(rho), si = sin(rho);
    *kx = c->cx + (co * c->ck[0] - si * c->ck[1]);
    *ky = c->cy + (si * c->ck[0] + co * c->ck[1]);
}

/* _Rover.bogie_clears at the rocker angle rho. */
static int rs_clears(rs_ctx* c, double rho) {
    double kx, ky, grid[RS_BOGIE_GRID], fs[RS_BOGIE_GRID], cs[RS_BOGIE_GRID], cl;
    rs_pivot_at(c, rho, &kx, &ky);
    rs_pivot p = {c, kx, ky};
    rs_bogie_grid(&p, rho, grid, fs, cs);
    double best = cs[0];
    for (int k = 1; k < RS_BOGIE_GRID; ++k) best = fmax(best, cs[k]);
    if (best >= 0.0) return 1;
    if (best + c->arm * 0.5 * (grid[1] - grid[0]) + 1e-9 < 0.0) return 0;
    rs_bogie_on_pivot(c, kx, ky, rho, &cl);
    return cl >= 0.0;
}

static double rs_rocker_clearance(void* data, double rho) {
    rs_ctx* c = (rs_ctx*)data;
    double kx, ky, cl;
    rs_pivot_at(c, rho, &kx, &ky);
    rs_bogie_on_pivot(c, kx, ky, rho, &cl);
    return cl;
}

/* The first pose of settle_from_rear with the rear wheel centre at (cx, cy).
 * g: C-K x, y, K-A x, y, K-B x, y (m), r (m), rocker limits lo, hi, bogie limits lo, hi (rad), cx, cy (m).
 * out: rho, psi (rad). Returns 0: a pose; 1: the bogie clears at no rocker angle within the limits (the
 * rear wheel hangs: settle.py goes on); 2: a point outside the terrain was asked for. */
int rbs_settle_rear(const double* T, int nT, const double* g, double* out) {
    rs_ctx c = {T, nT, {g[0], g[1]}, {g[2], g[3]}, {g[4], g[5]}, g[6], g[7], g[8], g[9], g[10], g[11], g[12], 0.0, 0};
    c.arm = fmax(hypot(g[2], g[3]), hypot(g[4], g[5]));
    int first = -1;
    for (int i = 0; i < RS_ROCKER_GRID && first < 0; ++i) {
        if (rs_clears(&c, rs_lin(c.rho_lo, c.rho_hi, RS_ROCKER_GRID, i))) first = i;
        if (c.bad) return 2;
    }
    if (first < 0) return 1;
    double rho = first == 0 ? c.rho_lo
        : rs_brentq(rs_rocker_clearance, &c, rs_lin(c.rho_lo, c.rho_hi, RS_ROCKER_GRID, first - 1),
                    rs_lin(c.rho_lo, c.rho_hi, RS_ROCKER_GRID, first), RS_XTOL);
    double kx, ky, cl;
    rs_pivot_at(&c, rho, &kx, &ky);
    out[0] = rho;
    out[1] = rs_bogie_on_pivot(&c, kx, ky, rho, &cl);
    return c.bad ? 2 : 0;
}
