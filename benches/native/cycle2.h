/* The native limit: phri's two-link cycle and closed loop in plain C (see cycle2.c). */
#ifndef PHRI_NATIVE_CYCLE2_H
#define PHRI_NATIVE_CYCLE2_H

#include <stddef.h>
#include <stdint.h>

/* Values per tick written by phri_c_replay: tau (2), r_momentum (2), r_error (2),
 * est_force (2), est_distance, est_moment. */
#define PHRI_C_OUT 10

/* The arm and the controller settings (SI units). Fill the model part with
 * phri_c_params_init, the rest by hand. */
typedef struct {
    /* model */
    double l0, l1, gravity, d01;
    double g_coef[2], diag[2];
    /* controller */
    double dt;
    double kp[2], kd[2];
    double observer_gain[2];
    double threshold[2], release[2];
    double torque_limit[2];
    double q_d[2], qd_d[2], qdd_d[2];
    double estimator_gain, min_force;
} phri_c_params;

/* The controller's state. */
typedef struct {
    double p0[2], integral[2], r[2], beta_prev[2];
    double r_err[2], residual[2], bias[2], tau[2];
    uint64_t steps;
    int active, link, last_link;
    uint64_t detections;
    int64_t onset_step;
    double d_hat;
    int est_valid;
    double est_force[2], est_normal, est_distance, est_moment, est_point[2];
} phri_c_state;

void phri_c_params_init(phri_c_params *p, const double lengths[2], const double masses[2],
                        const double com[2], const double inertias[2], double gravity);
/* Starts over at (q, qd): observer at this sample, no collision, zero torque. */
void phri_c_reset(const phri_c_params *p, phri_c_state *s, const double q[2],
                  const double qd[2]);
/* One tick; the torque is s->tau. */
void phri_c_step(const phri_c_params *p, phri_c_state *s, const double q[2],
                 const double qd[2]);
/* `steps` ticks on recorded states (row-major steps x 2); PHRI_C_OUT outputs per tick into
 * out (or none if out is NULL). */
void phri_c_replay(const phri_c_params *p, phri_c_state *s, const double *q, const double *qd,
                   size_t steps, double *out);
/* The cycle in closed loop with the exact plant (RK4, or semi-implicit Euler if euler != 0)
 * from the state x = (q0, q1, qd0, qd1), the force table forces (steps x 2, base frame, N)
 * at dist on link; q per tick into q_log (or NULL). Returns the ticks done (fewer if the
 * plant state became non-finite). */
long phri_c_closed_loop(const phri_c_params *p, phri_c_state *s, double x[4],
                        const double *forces, size_t steps, int link, double dist, int euler,
                        double *q_log);

#endif
