/* Height field of the 2.5D terrain, z = h(x, y), with its gradient: the same arithmetic as the
 * components of terrain25d.py (test/physics/spatial/test_terrain25d.py holds the two equal on
 * random points). T is Terrain25D.pack(): [count, (code, length, payload...)...] with the codes
 *   0 extruded profile: n, then n x (x0, z0, slope), x0 non-decreasing (the planar profile's rays first and last)
 *   1 oblique step:     height, start, cos a, sin a
 *   2 rock:             x, y, height, radius
 *   3 rough:            n, amplitude, then n x (kx, ky, phase)
 *   4 heightmap:        nx, ny, origin_x, origin_y, 1/res, then ny x nx heights (row j = y, column i = x)
 * Output o: (h, dh/dx, dh/dy); terrain25d_normal: (h, n_x, n_y, n_z), n = (-h_x, -h_y, 1) / |.|.
 * Define RB25_EXPORT for the exported batch functions (rb25_eval, rb25_normal) of the stand-alone build. */
#include <math.h>

#ifndef RB25_PI
#define RB25_PI 3.141592653589793
#endif

static void rb25_profile(const double* p, double x, double* o) {
    int n = (int)p[0];
    const double* s = p + 1;
    /* last segment with x0 <= x (numpy searchsorted side="right" minus one), clamped to [0, n-1] */
    int lo = 0, hi = n;  /* first index with x0 > x lies in [lo, hi] */
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (s[3 * mid] <= x) lo = mid + 1; else hi = mid;
    }
    int i = lo - 1;
    if (i < 0) i = 0;
    if (i > n - 1) i = n - 1;
    const double* r = s + 3 * i;
    o[0] += r[1] + (x - r[0]) * r[2];
    o[1] += r[2];
}

static void rb25_rock(const double* p, double x, double y, double* o) {
    double dx = x - p[0], dy = y - p[1];
    double rho = sqrt(dx * dx + dy * dy);
    if (rho < p[3]) {
        double k = RB25_PI / p[3];
        o[0] += 0.5 * p[2] * (1.0 + cos(k * rho));
        if (rho > 0.0) {
            double g = -0.5 * p[2] * k * sin(k * rho) / rho;
            o[1] += g * dx;
            o[2] += g * dy;
        }
    }
}

static void rb25_rough(const double* p, double x, double y, double* o) {
    int n = (int)p[0];
    double a = p[1], h = 0.0, hx = 0.0, hy = 0.0;
    const double* m = p + 2;
    for (int k = 0; k < n; ++k, m += 3) {
        double arg = m[0] * x + m[1] * y + m[2];
        double s = a * sin(arg);
        h += a * cos(arg);
        hx -= m[0] * s;
        hy -= m[1] * s;
    }
    o[0] += h;
    o[1] += hx;
    o[2] += hy;
}

static void rb25_heightmap(const double* p, double x, double y, double* o) {
    int nx = (int)p[0], ny = (int)p[1];
    double inv = p[4];
    const double* z = p + 5;
    double fx = (x - p[2]) * inv, fy = (y - p[3]) * inv;
    int in_x = fx > 0.0 && fx < nx - 1, in_y = fy > 0.0 && fy < ny - 1;
    if (!(fx > 0.0)) fx = 0.0;  /* also a NaN */
    if (fx > nx - 1.0) fx = nx - 1.0;
    if (!(fy > 0.0)) fy = 0.0;
    if (fy > ny - 1.0) fy = ny - 1.0;
    int i = (int)floor(fx), j = (int)floor(fy);
    if (i > nx - 2) i = nx - 2;
    if (j > ny - 2) j = ny - 2;
    double t = fx - i, u = fy - j;
    const double* r0 = z + (long)j * nx + i;
    const double* r1 = r0 + nx;
    double z00 = r0[0], z10 = r0[1], z01 = r1[0], z11 = r1[1];
    o[0] += (1.0 - u) * ((1.0 - t) * z00 + t * z10) + u * ((1.0 - t) * z01 + t * z11);
    if (in_x) o[1] += ((1.0 - u) * (z10 - z00) + u * (z11 - z01)) * inv;
    if (in_y) o[2] += ((1.0 - t) * (z01 - z00) + t * (z11 - z10)) * inv;
}

/* The components' sum at (x, y): all of them (faces 1), or only the smooth ones (codes 2-4, faces 0). */
static void rb25_sum(const double* T, double x, double y, int faces, double* o) {
    int count = (int)T[0];
    const double* c = T + 1;
    o[0] = 0.0; o[1] = 0.0; o[2] = 0.0;
    for (int k = 0; k < count; ++k) {
        int code = (int)c[0], len = (int)c[1];
        const double* p = c + 2;
        switch (code) {
            case 0: if (faces) rb25_profile(p, x, o); break;
            case 1: if (faces && (x - p[1]) * p[2] + y * p[3] >= 0.0) o[0] += p[0]; break;
            case 2: rb25_rock(p, x, y, o); break;
            case 3: rb25_rough(p, x, y, o); break;
            case 4: rb25_heightmap(p, x, y, o); break;
            default: break;
        }
        c = p + len;
    }
}

static void terrain25d(const double* T, double x, double y, double* o) { rb25_sum(T, x, y, 1, o); }

static inline void terrain25d_normal(const double* T, double x, double y, double* o) {
    double g[3];
    terrain25d(T, x, y, g);
    double inv = 1.0 / sqrt(1.0 + g[1] * g[1] + g[2] * g[2]);
    o[0] = g[0];
    o[1] = -g[1] * inv;
    o[2] = -g[2] * inv;
    o[3] = inv;
}

#ifdef RB25_EXPORT
void rb25_eval(const double* T, long n, const double* xs, const double* ys, double* out) {
    for (long k = 0; k < n; ++k) terrain25d(T, xs[k], ys[k], out + 3 * k);
}
void rb25_normal(const double* T, long n, const double* xs, const double* ys, double* out) {
    for (long k = 0; k < n; ++k) terrain25d_normal(T, xs[k], ys[k], out + 4 * k);
}
#endif
