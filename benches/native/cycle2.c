/*
 * The native limit: phri's 1 kHz cycle for a two-link arm, and the closed loop with phri's
 * exact plant, in plain C.
 *
 * The same algorithm as phri-core runs per tick for n = 2 with the momentum residual, no
 * reaction and the adaptive contact estimator (what `phri.Controller` does per tick in the
 * benchmarks), the same formulas in the same order, so that its outputs equal phri's to the
 * last bit or to rounding (checked by the benchmark crate's tests and by the Python harness):
 *
 *   kinematics: sincos of the absolute angles, joint origins
 *   terms:      M qd, C qd, C^T qd, g (absolute-angle closed forms, docs/dynamics.md)
 *   residuals:  momentum observer (trapezoid on beta = C^T qd - g), error residual M K_P (q - q_d)
 *   gate:       bias subtraction; detection and isolation with release levels
 *   estimate:   contact force and adaptive point on link 1 (normal-force model), torque only
 *               on link 0
 *   control:    computed torque to the fixed reference, saturation
 *
 * The plant (docs/simulation.md): classical RK4 over one period with the torque held, the
 * contact force's joint torque J^T F re-evaluated at each stage, the first stage reusing the
 * kinematics the controller has just evaluated at the same state and later stages rotating
 * them by their small increment (Taylor series, as phri); or semi-implicit Euler with one
 * evaluation. Non-finite states are refused as phri refuses them.
 *
 * Nothing here is shared with phri's source: it is a second implementation, for measuring
 * how far phri is from what a compiler makes of the algorithm written by hand. Build with
 * -O3 -ffp-contract=off (no FMA contraction: phri's Rust never contracts either).
 */
#define _GNU_SOURCE
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "cycle2.h"

void phri_c_params_init(phri_c_params *p, const double lengths[2], const double masses[2],
                        const double com[2], const double inertias[2], double gravity) {
    /* G_a = m_a c_a + l_a sum_{k>a} m_k; M^theta_aa = I_a + m_a c_a^2 + l_a^2 sum_{k>a} m_k */
    double outboard = 0.0;
    for (int a = 1; a >= 0; a--) {
        p->g_coef[a] = masses[a] * com[a] + lengths[a] * outboard;
        p->diag[a] = inertias[a] + masses[a] * com[a] * com[a] + lengths[a] * lengths[a] * outboard;
        outboard += masses[a];
    }
    p->l0 = lengths[0];
    p->l1 = lengths[1];
    p->d01 = lengths[0] * p->g_coef[1];
    p->gravity = gravity;
}

/* Kinematics and dynamics terms of one configuration. */
typedef struct {
    double c0, s0, c1, s1; /* absolute angles */
    double o1x, o1y;       /* joint 1 */
    double cq1, sq1;       /* relative angle */
} kin2;

static inline void kinematics(const phri_c_params *p, double q0, double q1, kin2 *k) {
    double theta = 0.0;
    theta += q0;
    sincos(theta, &k->s0, &k->c0);
    double x = 0.0 + p->l0 * k->c0, y = 0.0 + p->l0 * k->s0;
    theta += q1;
    sincos(theta, &k->s1, &k->c1);
    k->o1x = x;
    k->o1y = y;
    k->cq1 = k->c0 * k->c1 + k->s0 * k->s1;
    k->sq1 = k->s1 * k->c0 - k->c1 * k->s0;
}

/* The kinematics of q + dq from those of q (base), rotating each absolute angle by its
 * increment: the plant's RK4 stages 2-4. */
static inline void kinematics_rotated(const phri_c_params *p, double q0, double q1,
                                      const kin2 *base, double dq0, double dq1, kin2 *k) {
    double theta = 0.0, delta = 0.0;
    const double bc[2] = {base->c0, base->c1}, bs[2] = {base->s0, base->s1};
    const double qq[2] = {q0, q1}, dd[2] = {dq0, dq1};
    double c[2], s[2];
    for (int a = 0; a < 2; a++) {
        theta += qq[a];
        delta += dd[a];
        if (fabs(delta) <= 0.01) {
            double d2 = delta * delta;
            double sd =
                delta * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0) * (1.0 - d2 * (1.0 / 42.0))));
            double cm1 = -d2 * 0.5 * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0)));
            double s0 = bs[a], c0 = bc[a];
            s[a] = s0 + (s0 * cm1 + c0 * sd);
            c[a] = c0 + (c0 * cm1 - s0 * sd);
        } else {
            sincos(theta + delta, &s[a], &c[a]);
        }
    }
    k->c0 = c[0];
    k->s0 = s[0];
    k->c1 = c[1];
    k->s1 = s[1];
    k->o1x = 0.0 + p->l0 * c[0];
    k->o1y = 0.0 + p->l0 * s[0];
    k->cq1 = c[0] * c[1] + s[0] * s[1];
    k->sq1 = s[1] * c[0] - c[1] * s[0];
}

/* out = M x (absolute-angle form). */
static inline void mass_times(const phri_c_params *p, const kin2 *k, double x0, double x1,
                              double out[2]) {
    double w0 = x0, w1 = x0 + x1;
    double y1 = p->d01 * k->cq1 * w0 + p->diag[1] * w1;
    double y0 = p->diag[0] * w0 + p->d01 * k->cq1 * w1;
    out[0] = y0 + y1;
    out[1] = y1;
}

static inline void coriolis(const phri_c_params *p, const kin2 *k, double qd0, double qd1,
                            double c_qd[2], double ct_qd[2]) {
    double w0 = qd0, w1 = qd0 + qd1;
    double kk = p->d01 * k->sq1;
    double v1 = kk * w0 * w0;
    c_qd[0] = v1 - kk * w1 * w1;
    c_qd[1] = v1;
    ct_qd[0] = 0.0;
    ct_qd[1] = -kk * w0 * w1;
}

static inline void gravity(const phri_c_params *p, const kin2 *k, double g[2]) {
    double g0 = p->gravity;
    g[1] = g0 * k->c1 * p->g_coef[1];
    g[0] = g0 * k->c0 * p->g_coef[0] + g[1];
}

void phri_c_reset(const phri_c_params *p, phri_c_state *s, const double q[2],
                  const double qd[2]) {
    kin2 k;
    kinematics(p, q[0], q[1], &k);
    double pm[2], c_qd[2], ct_qd[2], g[2];
    mass_times(p, &k, qd[0], qd[1], pm);
    coriolis(p, &k, qd[0], qd[1], c_qd, ct_qd);
    gravity(p, &k, g);
    for (int i = 0; i < 2; i++) {
        s->p0[i] = pm[i];
        s->beta_prev[i] = ct_qd[i] - g[i];
        s->integral[i] = 0.0;
        s->r[i] = 0.0;
        s->r_err[i] = 0.0;
        s->residual[i] = 0.0;
        s->tau[i] = 0.0;
        s->bias[i] = 0.0;
    }
    s->steps = 0;
    s->active = 0;
    s->link = -1;
    s->detections = 0;
    s->onset_step = -1;
    s->last_link = -1;
    s->d_hat = 0.0;
    s->est_valid = 0;
    s->est_force[0] = s->est_force[1] = 0.0;
    s->est_normal = s->est_distance = s->est_moment = 0.0;
    s->est_point[0] = s->est_point[1] = 0.0;
}

/* The contact estimate on link k (0 or 1) from residual r, the kinematics k. */
static inline void estimate(const phri_c_params *p, phri_c_state *s, const kin2 *kn, int k,
                            const double r[2]) {
    double l = k == 0 ? p->l0 : p->l1;
    if (s->last_link != k) {
        s->d_hat = 0.5 * l; /* mid-link start */
        s->last_link = k;
    }
    double c = k == 0 ? kn->c0 : kn->c1, sn = k == 0 ? kn->s0 : kn->s1;
    double ox = k == 0 ? 0.0 : kn->o1x, oy = k == 0 ? 0.0 : kn->o1y;
    double d_p = s->d_hat; /* adaptive: the moment about the current estimate */
    s->est_force[0] = s->est_force[1] = 0.0;
    s->est_normal = 0.0;
    s->est_distance = s->d_hat;
    s->est_point[0] = ox + s->d_hat * c;
    s->est_point[1] = oy + s->d_hat * sn;
    s->est_moment = 0.0;
    if (k == 0) { /* one joint torque: only the torque is observable */
        s->est_moment = r[0];
        s->est_valid = 0;
        return;
    }
    double det = kn->o1x * c + kn->o1y * sn; /* (o1 - o0).x1 = l0 cos q1 */
    if (fabs(det) < 1e-6 * p->l0) {
        s->est_valid = 0;
        return;
    }
    double f_n = (r[0] - r[1]) * (1.0 / det);
    double moment = r[1] - d_p * f_n;
    double fx = -f_n * sn, fy = f_n * c;
    s->est_force[0] = fx;
    s->est_force[1] = fy;
    s->est_moment = moment;
    s->est_normal = -fx * sn + fy * c;
    double f_abs = sqrt(fx * fx + fy * fy);
    s->est_valid = 1;
    if (f_abs < p->min_force || f_abs == 0.0) {
        s->est_valid = 0;
    } else if (fabs(s->est_normal) <= 1e-9 * f_abs) {
        s->est_valid = 0;
    } else {
        double target = s->d_hat + p->dt * p->estimator_gain * moment / s->est_normal;
        double clamped = target < 0.0 ? 0.0 : (target > l ? l : target);
        s->d_hat = clamped;
    }
    s->est_distance = s->d_hat;
    s->est_point[0] = ox + s->d_hat * c;
    s->est_point[1] = oy + s->d_hat * sn;
}

static inline double clamp(double x, double lo, double hi) {
    return x < lo ? lo : (x > hi ? hi : x);
}

/* One tick; the kinematics of q are left in *kin (the closed loop's plant starts from them). */
static inline void cycle(const phri_c_params *p, phri_c_state *s, const double q[2],
                         const double qd[2], kin2 *kin) {
    kin2 k;
    kinematics(p, q[0], q[1], &k);
    *kin = k;
    double pm[2], c_qd[2], ct_qd[2], g[2];
    mass_times(p, &k, qd[0], qd[1], pm);
    coriolis(p, &k, qd[0], qd[1], c_qd, ct_qd);
    gravity(p, &k, g);

    /* Momentum observer (the first tick after a reset: r = 0). */
    if (s->steps > 0) {
        double dt = p->dt;
        for (int i = 0; i < 2; i++) {
            double beta = ct_qd[i] - g[i];
            s->integral[i] += dt * (s->tau[i] + s->r[i]) + 0.5 * dt * (s->beta_prev[i] + beta);
            s->r[i] = p->observer_gain[i] * (pm[i] - s->p0[i] - s->integral[i]);
            s->beta_prev[i] = beta;
        }
    }
    /* Error residual M K_P (q - q_d). */
    double v[2];
    for (int i = 0; i < 2; i++)
        v[i] = p->kp[i] * (q[i] - p->q_d[i]);
    mass_times(p, &k, v[0], v[1], s->r_err);

    /* Detection on the momentum residual minus its bias. */
    for (int i = 0; i < 2; i++)
        s->residual[i] = s->r[i] - s->bias[i];
    const double *r = s->residual;
    int highest = fabs(r[1]) > p->threshold[1] ? 1 : (fabs(r[0]) > p->threshold[0] ? 0 : -1);
    if (!s->active) {
        if (highest >= 0) {
            s->active = 1;
            s->detections += 1;
            s->onset_step = (int64_t)s->steps;
            s->link = highest;
        }
    } else {
        if (highest >= 0)
            s->link = highest;
        if (fabs(r[0]) < p->release[0] && fabs(r[1]) < p->release[1])
            s->active = 0;
    }

    /* Contact estimate while a collision is in progress. */
    if (s->active) {
        estimate(p, s, &k, s->link, r);
    } else {
        s->last_link = -1;
        s->est_valid = 0;
        s->est_force[0] = s->est_force[1] = 0.0;
        s->est_normal = s->est_distance = s->est_moment = 0.0;
        s->est_point[0] = s->est_point[1] = 0.0;
    }

    /* Computed torque to the fixed reference, saturated. */
    for (int i = 0; i < 2; i++)
        v[i] = p->qdd_d[i] + p->kd[i] * (p->qd_d[i] - qd[i]) + p->kp[i] * (p->q_d[i] - q[i]);
    mass_times(p, &k, v[0], v[1], s->tau);
    for (int i = 0; i < 2; i++) {
        s->tau[i] += c_qd[i] + g[i];
        s->tau[i] = clamp(s->tau[i], -p->torque_limit[i], p->torque_limit[i]);
    }
    s->steps += 1;
}

void phri_c_step(const phri_c_params *p, phri_c_state *s, const double q[2],
                 const double qd[2]) {
    kin2 k;
    cycle(p, s, q, qd, &k);
}

void phri_c_replay(const phri_c_params *p, phri_c_state *s, const double *q, const double *qd,
                   size_t steps, double *out) {
    kin2 k;
    for (size_t t = 0; t < steps; t++) {
        cycle(p, s, q + 2 * t, qd + 2 * t, &k);
        if (out) {
            double *o = out + PHRI_C_OUT * t;
            o[0] = s->tau[0];
            o[1] = s->tau[1];
            o[2] = s->r[0];
            o[3] = s->r[1];
            o[4] = s->r_err[0];
            o[5] = s->r_err[1];
            o[6] = s->est_force[0];
            o[7] = s->est_force[1];
            o[8] = s->est_distance;
            o[9] = s->est_moment;
        }
    }
}

/* qdd of the plant with torque tau and the force (fx, fy) at dist on link (-1: none); the
 * contact torque at this stage into ext when ext != NULL. */
static inline int plant_qdd(const phri_c_params *p, const kin2 *k, double v0, double v1,
                            const double tau[2], int link, double dist, double fx, double fy,
                            double ext[2], double qdd[2]) {
    double t0 = tau[0], t1 = tau[1];
    if (link >= 0) {
        double c = link == 0 ? k->c0 : k->c1, sn = link == 0 ? k->s0 : k->s1;
        double ox = link == 0 ? 0.0 : k->o1x, oy = link == 0 ? 0.0 : k->o1y;
        double px = ox + dist * c, py = oy + dist * sn;
        /* joint 0: (P - o0) x F; joint 1 (link 1 only): (P - o1) x F */
        double e0 = (px - 0.0) * fy - (py - 0.0) * fx;
        double e1 = link == 1 ? (px - k->o1x) * fy - (py - k->o1y) * fx : 0.0;
        if (ext) {
            ext[0] = 0.0 + e0;
            ext[1] = link == 1 ? 0.0 + e1 : 0.0;
        }
        t0 += e0;
        if (link == 1)
            t1 += e1;
    } else if (ext) {
        ext[0] = ext[1] = 0.0;
    }
    double c_qd[2], ct_qd[2], g[2];
    coriolis(p, k, v0, v1, c_qd, ct_qd);
    gravity(p, k, g);
    double b0 = t0 - c_qd[0] - g[0], b1 = t1 - c_qd[1] - g[1];
    double m11 = p->diag[1];
    double m01 = m11 + p->d01 * k->cq1;
    double m00 = p->diag[0] + m11 + 2.0 * p->d01 * k->cq1;
    double det = m00 * m11 - m01 * m01;
    if (!(det > 0.0))
        return -1;
    double inv_det = 1.0 / det;
    qdd[0] = (m11 * b0 - m01 * b1) * inv_det;
    qdd[1] = (m00 * b1 - m01 * b0) * inv_det;
    return 0;
}

static inline int finite4(double a, double b, double c, double d) {
    return isfinite(a) && isfinite(b) && isfinite(c) && isfinite(d);
}

/* One RK4 period of the plant from the state x, whose kinematics are *start; 0 on success,
 * -1 if a state became non-finite. */
static inline int plant_rk4(const phri_c_params *p, double x[4], const kin2 *start,
                            const double tau[2], int link, double dist, double fx, double fy,
                            double ext[2]) {
    const double h = p->dt;
    const double A[4] = {0.0, 0.5, 0.5, 1.0};
    double kq[4][2], kv[4][2];
    kin2 base, k;
    for (int st = 0; st < 4; st++) {
        double dq0 = 0.0, dq1 = 0.0, dv0 = 0.0, dv1 = 0.0;
        if (st > 0) {
            dq0 = kq[st - 1][0];
            dq1 = kq[st - 1][1];
            dv0 = kv[st - 1][0];
            dv1 = kv[st - 1][1];
        }
        double sdq0 = A[st] * h * dq0, sdq1 = A[st] * h * dq1;
        double q0 = x[0] + sdq0, q1 = x[1] + sdq1;
        double v0 = x[2] + A[st] * h * dv0, v1 = x[3] + A[st] * h * dv1;
        if (!finite4(q0, q1, v0, v1))
            return -1;
        const kin2 *kk;
        if (st == 0) {
            base = *start; /* the first stage is at x itself */
            kk = &base;
        } else {
            kinematics_rotated(p, x[0], x[1], &base, sdq0, sdq1, &k);
            kk = &k;
        }
        kq[st][0] = v0;
        kq[st][1] = v1;
        if (plant_qdd(p, kk, v0, v1, tau, link, dist, fx, fy, st == 0 ? ext : NULL, kv[st]))
            return -1;
    }
    double n[4];
    const double h_sixth = h / 6.0;
    for (int i = 0; i < 2; i++) {
        double dq = kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + kq[3][i];
        double dv = kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i];
        n[i] = x[i] + h_sixth * dq;
        n[2 + i] = x[2 + i] + h_sixth * dv;
    }
    if (!finite4(n[0], n[1], n[2], n[3]))
        return -1;
    for (int i = 0; i < 4; i++)
        x[i] = n[i];
    return 0;
}

/* One semi-implicit Euler period from the state x, whose kinematics are *k:
 * qd += h qdd(q, qd), then q += h qd. */
static inline int plant_euler(const phri_c_params *p, double x[4], const kin2 *k,
                              const double tau[2], int link, double dist, double fx, double fy,
                              double ext[2]) {
    const double h = p->dt;
    if (!finite4(x[0], x[1], x[2], x[3]))
        return -1;
    double qdd[2];
    if (plant_qdd(p, k, x[2], x[3], tau, link, dist, fx, fy, ext, qdd))
        return -1;
    double v0 = x[2] + h * qdd[0], v1 = x[3] + h * qdd[1];
    double q0 = x[0] + h * v0, q1 = x[1] + h * v1;
    if (!finite4(q0, q1, v0, v1))
        return -1;
    x[0] = q0;
    x[1] = q1;
    x[2] = v0;
    x[3] = v1;
    return 0;
}

long phri_c_closed_loop(const phri_c_params *p, phri_c_state *s, double x[4],
                        const double *forces, size_t steps, int link, double dist, int euler,
                        double *q_log) {
    double ext[2];
    for (size_t t = 0; t < steps; t++) {
        double q[2] = {x[0], x[1]}, qd[2] = {x[2], x[3]};
        if (q_log) {
            q_log[2 * t] = q[0];
            q_log[2 * t + 1] = q[1];
        }
        kin2 k;
        cycle(p, s, q, qd, &k);
        double tau[2] = {s->tau[0], s->tau[1]};
        double fx = forces[2 * t], fy = forces[2 * t + 1];
        int rc = euler ? plant_euler(p, x, &k, tau, link, dist, fx, fy, ext)
                       : plant_rk4(p, x, &k, tau, link, dist, fx, fy, ext);
        if (rc != 0)
            return (long)t;
    }
    return (long)steps;
}
