/* Terrain contact query of the generated rover model, with two contact slots: the same algorithm
 * as terrain_contact_function in rover_model.py (test/physics/test_terrain_contact_c.py holds the
 * two equal on dense grids of points). rover_model.terrain_contact_c prepends
 *   #define SECOND_CONTACT_COS cos(20 deg)
 * (a second contact must push in a direction more than 20 degrees from the first's).
 * T: nT segments of 7 doubles (ax, ay, dx, dy, 1/len^2, n_x, n_y), rover_model.terrain_segments.
 * Output o: (d1, nx1, ny1, d2, nx2, ny2). */
#ifndef SECOND_CONTACT_COS
#error "SECOND_CONTACT_COS is not defined (rover_model.terrain_contact_c defines it)"
#endif
#include <math.h>

static int rb_start(const double* T, int nT, double px);
/* Below the profile: under the first segment (in index order) whose x span holds px. The segments are in x
 * order, so only those from the last one starting at or left of px down to the first that ends clearly
 * left of it can hold px. */
static int rb_below(const double* T, int nT, double px, double py) {
    int found = -1;
    for (int i = rb_start(T, nT, px); i >= 0; --i) {
        const double* s = T + 7 * i;
        if (s[0] + s[2] < px - 1e-9 * fmax(1.0, fabs(px))) break;
        if (s[2] > 0.0 && s[0] <= px && px < s[0] + s[2]) found = i;
    }
    if (found < 0) return 0;
    const double* s = T + 7 * found;
    return py < s[1] + (px - s[0]) / s[2] * s[3];
}
static void rb_one(const double* T, int nT, double px, double py, const double* s, double qx, double qy,
                   double d2, int at_end, double* o) {
    double dist = sqrt(d2);
    if (dist > 1e-12) {
        double nx = (px - qx) / dist, ny = (py - qy) / dist;
        int inside = at_end ? rb_below(T, nT, px, py) : (nx * s[5] + ny * s[6] < 0.0);
        if (inside) { o[0] = -dist; o[1] = -nx; o[2] = -ny; } else { o[0] = dist; o[1] = nx; o[2] = ny; }
    } else { o[0] = 0.0; o[1] = s[5]; o[2] = s[6]; }
}
static void rb_closest(const double* s, double px, double py, double* qx, double* qy, double* d2, int* end) {
    double t = ((px - s[0]) * s[2] + (py - s[1]) * s[3]) * s[4];
    *end = t <= 0.0 || t >= 1.0;
    if (*end) {
        t = t < 0.0 ? 0.0 : 1.0;
        *qx = s[0] + t * s[2];
        *qy = s[1] + t * s[3];
    } else {  /* foot of the perpendicular from the normal component (no cancellation on long segments) */
        double h = (px - s[0]) * s[5] + (py - s[1]) * s[6];
        *qx = px - h * s[5];
        *qy = py - h * s[6];
    }
    *d2 = (px - *qx) * (px - *qx) + (py - *qy) * (py - *qy);
}
/* The segments are in x order (a profile's x does not decrease): the search starts at the last segment
 * beginning at or left of px and goes outward, each side stopping where the horizontal distance from px
 * to a segment's x span alone exceeds the best distance so far (the first pass; the second: the best
 * second contact so far, or the 1 m reach): the segments it skips could not have been taken. Ties go to the lower index, as in a scan
 * in index order, so the result is that scan's. */
#define RB_MARGIN (1.0 + 1e-9)
static int rb_start(const double* T, int nT, double px) {
    int lo = 0, hi = nT - 1;
    if (T[0] > px) return 0;
    while (lo < hi) {
        int mid = (lo + hi + 1) / 2;
        if (T[7 * mid] <= px) lo = mid; else hi = mid - 1;
    }
    return lo;
}
static double rb_hx2(const double* s, double px) {
    double x0 = s[0], x1 = s[0] + s[2];
    double h = px < x0 ? x0 - px : (px > x1 ? px - x1 : 0.0);
    return h * h;
}
static void terrain_contact(const double* T, int nT, double px, double py, double* o) {
    double best = 1e300, bqx = 0.0, bqy = 0.0, qx, qy, d2;
    int bi = 0, bend = 0, end;
    const int i0 = rb_start(T, nT, px);
    for (int side = 0; side < 2; ++side) {
        for (int i = side ? i0 + 1 : i0; side ? i < nT : i >= 0; i += side ? 1 : -1) {
            if (rb_hx2(T + 7 * i, px) > best * RB_MARGIN) break;
            rb_closest(T + 7 * i, px, py, &qx, &qy, &d2, &end);
            if (d2 < best || (d2 == best && i < bi)) { best = d2; bqx = qx; bqy = qy; bi = i; bend = end; }
        }
    }
    rb_one(T, nT, px, py, T + 7 * bi, bqx, bqy, best, bend, o);
    double second = 1e300, cqx = 0.0, cqy = 0.0;
    int ci = -1, cend = 0;
    double sgn = o[0] >= 0.0 ? 1.0 : -1.0;
    for (int side = 0; side < 2; ++side) {
        for (int i = side ? i0 + 1 : i0; side ? i < nT : i >= 0; i += side ? 1 : -1) {
            if (rb_hx2(T + 7 * i, px) > (ci < 0 ? 1.0 : second) * RB_MARGIN) break;  /* beyond reach, or the second */
            rb_closest(T + 7 * i, px, py, &qx, &qy, &d2, &end);
            if (d2 > second || (d2 == second && i > ci) || d2 > 1.0) continue;
            double dist = sqrt(d2);
            if (dist <= 1e-12) continue;
            if (((px - qx) * o[1] + (py - qy) * o[2]) / dist * sgn > SECOND_CONTACT_COS) continue;
            second = d2; cqx = qx; cqy = qy; ci = i; cend = end;
        }
    }
    if (ci < 0) { o[3] = 1e3; o[4] = 0.0; o[5] = 1.0; }
    else rb_one(T, nT, px, py, T + 7 * ci, cqx, cqy, second, cend, o + 3);
}
