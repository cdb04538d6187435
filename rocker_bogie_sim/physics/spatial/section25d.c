/* Contact of a wheel with the terrain's section in its plane, for terrains with vertical faces:
 * the planar model's contact (physics/terrain_contact.c, two slots) on the polyline of the section
 * z = h(c + s u) along the wheel's horizontal heading u. The same arithmetic as
 * plant3d.section_contact_function (a test holds the two equal bit for bit). Needs terrain25d.c
 * before it and RB25_SECOND_COS (cos of the least angle between two contacts' normals).
 *
 * The section's polyline, over the window -W < s < W (W > r: nothing farther touches the wheel):
 *   - the face components (code 0 extruded profile, code 1 oblique step) are piecewise linear along
 *     s with jumps; their breakpoints (the profile's vertices, the step's edge) in the window are
 *     sorted, and at each one the left and right limits in s give one vertex, or two at a jump
 *     (a vertical segment: the face);
 *   - the smooth components (rock, rough, heightmap) are added as their tangent: at s = 0 (under
 *     the wheel centre), then, in RB25_SEC_PASSES - 1 more passes, at the last pass's contact point;
 *     the second slot then takes as many passes of its own, the tangent at its own contact point.
 * Output o per slot (8 each): the signed distance d from the centre to the section, the 3D unit
 * normal, and the gradient of d with respect to the centre (gx, gy, gz) and to the heading's angle
 * about z (gpsi), the feature (a plane, a face, an edge line) held fixed in the world. The section's
 * normal (n_s, n_z) is turned into 3D as n_s u + n_z (z - h_t v), normalised, with v = (-u_y, u_x)
 * and h_t = grad h . v at the contact point (the terrain's lateral slope there). The gradient:
 *   - inside a sloped segment (a plane with normal n3): d = (n3 . c - const) / |(n3 . u, n3_z)|, so
 *     grad_c d = n_s u + n_z (z - h_t v) (the normal before normalising), d/dpsi = d n_s n_z h_t;
 *   - inside a vertical segment (a face with horizontal unit normal f): grad_c d = n_s f / (f . u),
 *     d/dpsi = -d (f . v) / (f . u);
 *   - at a vertex (the section's crossing of an edge line along e = (-f_y, f_x, grad h . (-f_y, f_x))):
 *     with m = n_s u + n_z z, grad_c d = m - (m . e) v / (e . v), d/dpsi = -(m . e) s_q / (e . v).
 * The contact's potential is a function of the wheel centre and heading through d, and the generated
 * equations take its normal velocity as that gradient times their rates (docs/spatial.md). */
#if !defined(RB25_SECOND_COS) || !defined(RB25_SEC_PASSES)
#error "RB25_SECOND_COS or RB25_SEC_PASSES is not defined (section25d.section_contact_c defines them)"
#endif

#define RB25_SEC_MAX 256

static double rb25_prof_lim(const double* p, double x, int right) {
    int n = (int)p[0];
    const double* s = p + 1;
    int lo = 0, hi = n;
    if (right) {
        while (lo < hi) { int mid = (lo + hi) / 2; if (s[3 * mid] <= x) lo = mid + 1; else hi = mid; }
    } else {
        while (lo < hi) { int mid = (lo + hi) / 2; if (s[3 * mid] < x) lo = mid + 1; else hi = mid; }
    }
    int i = lo - 1;
    if (i < 0) i = 0;
    if (i > n - 1) i = n - 1;
    const double* r = s + 3 * i;
    return r[1] + (x - r[0]) * r[2];
}

/* The face components' height at s, its limit from the left (right = 0) or the right in s. At the
 * breakpoint of component `own`, its exact abscissa xb (a profile's vertex) or its exact side. */
static double rb25_face_lim(const double* T, double cx, double cy, double ux, double uy, double s, int right,
                            int own, double xb) {
    int count = (int)T[0];
    const double* c = T + 1;
    double z = 0.0;
    for (int k = 0; k < count; ++k) {
        int code = (int)c[0], len = (int)c[1];
        const double* p = c + 2;
        if (code == 0) {
            double x = k == own ? xb : cx + s * ux;
            int rx = ux > 0.0 ? right : (ux < 0.0 ? !right : 1);
            z += rb25_prof_lim(p, x, rx);
        } else if (code == 1) {
            if (k == own) {
                double dd = ux * p[2] + uy * p[3];
                if ((dd > 0.0) == (right != 0)) z += p[0];
            } else if ((cx + s * ux - p[1]) * p[2] + (cy + s * uy) * p[3] >= 0.0) {
                z += p[0];
            }
        }
        c = p + len;
    }
    return z;
}

/* The smooth components' (codes 2, 3, 4) height and gradient at (x, y). */
static void rb25_smooth(const double* T, double x, double y, double* o) { rb25_sum(T, x, y, 0, o); }

#define RB25_SEG 11  /* a segment: a (s, z), (ds, dz), 1 / len^2, unit normal, the plan normals at a and b */

static int rb25_sec_below(const double* S, int nS, double px, double py) {
    for (int i = 0; i < nS; ++i) {
        const double* s = S + RB25_SEG * i;
        if (s[2] > 0.0 && s[0] <= px && px < s[0] + s[2]) return py < s[1] + (px - s[0]) / s[2] * s[3];
    }
    return 0;
}

static void rb25_sec_one(const double* S, int nS, double px, double py, const double* s, double qx, double qy,
                         double d2, int at_end, double* o) {
    double dist = sqrt(d2);
    if (dist > 1e-12) {
        double nx = (px - qx) / dist, ny = (py - qy) / dist;
        int inside = at_end ? rb25_sec_below(S, nS, px, py) : (nx * s[5] + ny * s[6] < 0.0);
        if (inside) { o[0] = -dist; o[1] = -nx; o[2] = -ny; } else { o[0] = dist; o[1] = nx; o[2] = ny; }
    } else { o[0] = 0.0; o[1] = s[5]; o[2] = s[6]; }
}

/* *end: 0 inside the segment, 1 at its start vertex, 2 at its end vertex. */
static void rb25_sec_closest(const double* s, double px, double py, double* qx, double* qy, double* d2, int* end) {
    double t = ((px - s[0]) * s[2] + (py - s[1]) * s[3]) * s[4];
    *end = 0;
    if (t <= 0.0 || t >= 1.0) {
        t = t < 0.0 ? 0.0 : 1.0;
        *end = t == 0.0 ? 1 : 2;
        *qx = s[0] + t * s[2];
        *qy = s[1] + t * s[3];
    } else {
        double h = (px - s[0]) * s[5] + (py - s[1]) * s[6];
        *qx = px - h * s[5];
        *qy = py - h * s[6];
    }
    *d2 = (px - *qx) * (px - *qx) + (py - *qy) * (py - *qy);
}

/* One slot's 3D normal and gradient (header) from the section's (d, ns, nz) at the contact point
 * s_q = -d ns; kind 0 a sloped segment, 1 a vertical one, 2 a vertex; (fx, fy) the plan normal of its
 * face or edge. */
static void rb25_sec_3d(const double* T, double cx, double cy, double ux, double uy, const double* o2,
                        int kind, double fx, double fy, double* o) {
    double sq = -o2[0] * o2[1];
    double g[3];
    terrain25d(T, cx + sq * ux, cy + sq * uy, g);
    double ht = g[2] * ux - g[1] * uy;
    double mx = o2[1] * ux + o2[2] * ht * uy, my = o2[1] * uy - o2[2] * ht * ux, mz = o2[2];
    double inv = 1.0 / sqrt(mx * mx + my * my + mz * mz);
    o[0] = o2[0];
    o[1] = mx * inv;
    o[2] = my * inv;
    o[3] = mz * inv;
    if (kind == 0) {
        o[4] = mx; o[5] = my; o[6] = mz; o[7] = o2[0] * o2[1] * o2[2] * ht;
    } else if (kind == 1) {
        double fu = fx * ux + fy * uy;
        double fv = fy * ux - fx * uy;
        o[4] = o2[1] * fx / fu; o[5] = o2[1] * fy / fu; o[6] = 0.0; o[7] = -o2[0] * fv / fu;
    } else {
        double ex = -fy, ey = fx;
        double ez = g[1] * ex + g[2] * ey;
        double ax = o2[1] * ux, ay = o2[1] * uy, az = o2[2];
        double me = ax * ex + ay * ey + az * ez;
        double q = me / (ey * ux - ex * uy);
        o[4] = ax + q * uy; o[5] = ay - q * ux; o[6] = az; o[7] = -q * sq;
    }
}

/* The slot's feature: the segment s (RB25_SEG doubles) and where on it the closest point lies. */
static void rb25_sec_feature(const double* T, double cx, double cy, double ux, double uy, const double* o2,
                             const double* s, int end, double* o) {
    if (end == 0) rb25_sec_3d(T, cx, cy, ux, uy, o2, s[2] == 0.0 ? 1 : 0, s[7], s[8], o);
    else rb25_sec_3d(T, cx, cy, ux, uy, o2, 2, s[5 + 2 * end], s[6 + 2 * end], o);
}

/* One pass: the section with the smooth components' tangent at s = sl; o as terrain_sec's, sq[0] and
 * sq[1] the section coordinates of the two slots' contact points (sq[1] = 1e300: no second slot). */
static void rb25_sec_pass(const double* T, double cx, double cy, double cz, double ux, double uy, double W,
                          double sl, double* o, double* sq) {
    double bs[RB25_SEC_MAX], bx[RB25_SEC_MAX], bfx[RB25_SEC_MAX], bfy[RB25_SEC_MAX];
    int bk[RB25_SEC_MAX];
    int nb = 0;
    int count = (int)T[0];
    const double* c = T + 1;
    for (int k = 0; k < count; ++k) {
        int code = (int)c[0], len = (int)c[1];
        const double* p = c + 2;
        if (code == 0 && ux != 0.0) {
            int n = (int)p[0];
            const double* r = p + 1;
            double reach = W * fabs(ux);
            double xa = cx - reach, xe = cx + reach;
            int lo = 0, hi = n;  /* first row with x0 > xa */
            while (lo < hi) { int mid = (lo + hi) / 2; if (r[3 * mid] <= xa) lo = mid + 1; else hi = mid; }
            if (lo < 1) lo = 1;  /* row 0 starts the first ray: no breakpoint */
            for (int i = lo; i < n && r[3 * i] < xe; ++i) {
                if (r[3 * i] == r[3 * (i - 1)]) continue;  /* a vertical face: one breakpoint */
                double s = (r[3 * i] - cx) / ux;
                if (s > -W && s < W && nb < RB25_SEC_MAX) {
                    bs[nb] = s; bx[nb] = r[3 * i]; bk[nb] = k; bfx[nb] = 1.0; bfy[nb] = 0.0; ++nb;
                }
            }
        } else if (code == 1) {
            double dd = ux * p[2] + uy * p[3];
            if (dd != 0.0) {
                double s = -((cx - p[1]) * p[2] + cy * p[3]) / dd;
                if (s > -W && s < W && nb < RB25_SEC_MAX) {
                    bs[nb] = s; bx[nb] = 0.0; bk[nb] = k; bfx[nb] = p[2]; bfy[nb] = p[3]; ++nb;
                }
            }
        }
        c = p + len;
    }
    for (int i = 1; i < nb; ++i) {  /* insertion sort by s (stable) */
        double s = bs[i], x = bx[i], fx = bfx[i], fy = bfy[i];
        int k = bk[i], j = i - 1;
        while (j >= 0 && bs[j] > s) {
            bs[j + 1] = bs[j]; bx[j + 1] = bx[j]; bk[j + 1] = bk[j]; bfx[j + 1] = bfx[j]; bfy[j + 1] = bfy[j];
            --j;
        }
        bs[j + 1] = s; bx[j + 1] = x; bk[j + 1] = k; bfx[j + 1] = fx; bfy[j + 1] = fy;
    }
    double sm[3];
    rb25_smooth(T, cx + sl * ux, cy + sl * uy, sm);
    double gs = sm[1] * ux + sm[2] * uy;
    double V[2 * (2 * RB25_SEC_MAX + 2)], VF[2 * (2 * RB25_SEC_MAX + 2)];  /* vertices, their plan normals */
    int nv = 0;
    V[0] = -W; V[1] = rb25_face_lim(T, cx, cy, ux, uy, -W, 1, -1, 0.0); VF[0] = ux; VF[1] = uy; nv = 1;
    for (int i = 0; i < nb; ++i) {
        double zl = rb25_face_lim(T, cx, cy, ux, uy, bs[i], 0, bk[i], bx[i]);
        double zr = rb25_face_lim(T, cx, cy, ux, uy, bs[i], 1, bk[i], bx[i]);
        V[2 * nv] = bs[i]; V[2 * nv + 1] = zl; VF[2 * nv] = bfx[i]; VF[2 * nv + 1] = bfy[i]; ++nv;
        if (zr != zl) { V[2 * nv] = bs[i]; V[2 * nv + 1] = zr; VF[2 * nv] = bfx[i]; VF[2 * nv + 1] = bfy[i]; ++nv; }
    }
    V[2 * nv] = W; V[2 * nv + 1] = rb25_face_lim(T, cx, cy, ux, uy, W, 0, -1, 0.0); VF[2 * nv] = ux;
    VF[2 * nv + 1] = uy; ++nv;
    for (int i = 0; i < nv; ++i) V[2 * i + 1] += sm[0] + gs * (V[2 * i] - sl);
    double S[RB25_SEG * (2 * RB25_SEC_MAX + 2)];
    int nS = 0;
    for (int i = 0; i + 1 < nv; ++i) {
        double ax = V[2 * i], az = V[2 * i + 1], dx = V[2 * i + 2] - ax, dz = V[2 * i + 3] - az;
        if (dx == 0.0 && dz == 0.0) continue;
        double l2 = dx * dx + dz * dz, len = sqrt(l2);
        double* s = S + RB25_SEG * nS++;
        s[0] = ax; s[1] = az; s[2] = dx; s[3] = dz; s[4] = 1.0 / l2; s[5] = -dz / len; s[6] = dx / len;
        s[7] = VF[2 * i]; s[8] = VF[2 * i + 1]; s[9] = VF[2 * i + 2]; s[10] = VF[2 * i + 3];
    }
    /* The planar model's two slots (terrain_contact.c) at P = (0, cz). */
    double px = 0.0, py = cz;
    double best = 1e300, bqx = 0.0, bqy = 0.0;
    double Q[3 * (2 * RB25_SEC_MAX + 2)];  /* each segment's closest point and squared distance */
    int QE[2 * RB25_SEC_MAX + 2];
    int bi = 0, bend = 0;
    for (int i = 0; i < nS; ++i) {
        double* q = Q + 3 * i;
        rb25_sec_closest(S + RB25_SEG * i, px, py, q, q + 1, q + 2, QE + i);
        if (q[2] < best) { best = q[2]; bqx = q[0]; bqy = q[1]; bi = i; bend = QE[i]; }
    }
    double o1[3], o2[3];
    rb25_sec_one(S, nS, px, py, S + RB25_SEG * bi, bqx, bqy, best, bend, o1);
    double second = 1e300, cqx = 0.0, cqy = 0.0;
    int ci = -1, cend = 0;
    double sgn = o1[0] >= 0.0 ? 1.0 : -1.0;
    for (int i = 0; i < nS; ++i) {
        double qx = Q[3 * i], qy = Q[3 * i + 1], d2 = Q[3 * i + 2];
        int end = QE[i];
        if (d2 >= second || d2 > 1.0) continue;
        double dist = sqrt(d2);
        if (dist <= 1e-12) continue;
        if (((px - qx) * o1[1] + (py - qy) * o1[2]) / dist * sgn > RB25_SECOND_COS) continue;
        second = d2; cqx = qx; cqy = qy; ci = i; cend = end;
    }
    rb25_sec_feature(T, cx, cy, ux, uy, o1, S + RB25_SEG * bi, bend, o);
    sq[0] = -o1[0] * o1[1];
    sq[1] = 1e300;
    if (ci < 0) {
        o[8] = 1e3; o[9] = 0.0; o[10] = 0.0; o[11] = 1.0; o[12] = 0.0; o[13] = 0.0; o[14] = 1.0; o[15] = 0.0;
    } else {
        rb25_sec_one(S, nS, px, py, S + RB25_SEG * ci, cqx, cqy, second, cend, o2);
        rb25_sec_feature(T, cx, cy, ux, uy, o2, S + RB25_SEG * ci, cend, o + 8);
        sq[1] = -o2[0] * o2[1];
    }
}

static int rb25_has_smooth(const double* T) {
    int count = (int)T[0];
    const double* c = T + 1;
    for (int k = 0; k < count; ++k) {
        if ((int)c[0] >= 2) return 1;
        c = c + 2 + (int)c[1];
    }
    return 0;
}

static void terrain_sec(const double* T, int nT, double cx, double cy, double cz, double hx, double hy, double W,
                        double* o) {
    (void)nT;
    double hl = sqrt(hx * hx + hy * hy);
    double ux = hx / hl, uy = hy / hl;
    double sq[2];
    rb25_sec_pass(T, cx, cy, cz, ux, uy, W, 0.0, o, sq);
    if (!rb25_has_smooth(T)) return;
    /* Smooth components: more passes, each with their tangent at the last pass's first contact point;
     * then the second slot's own passes, with the tangent at its contact point (its output alone kept). */
    for (int k = 1; k < RB25_SEC_PASSES; ++k) rb25_sec_pass(T, cx, cy, cz, ux, uy, W, sq[0], o, sq);
    double s2 = sq[1], o2[16], q2[2];
    for (int k = 1; k < RB25_SEC_PASSES && s2 < 1e299; ++k) {
        rb25_sec_pass(T, cx, cy, cz, ux, uy, W, s2, o2, q2);
        if (q2[1] >= 1e299) break;
        for (int i = 8; i < 16; ++i) o[i] = o2[i];
        s2 = q2[1];
    }
}
