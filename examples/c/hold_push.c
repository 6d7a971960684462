/*
 * hold_push.c: phri's controller in a 1 kHz loop against the exact plant, from C.
 *
 * The default robot (two links, 0.5 m and 0.4 m, 8 kg and 3 kg, horizontal plane) holds the
 * pose q = (0, 0.6) rad under computed torque. From t = 0.5 s a constant 10 N push, normal to
 * link 1 at that pose, acts 0.3 m along the link. The momentum observer (K_I = 200 1/s) sees
 * it, the detector flags it on link 1, and the adaptive estimator converges on the force and
 * the point. The controller does not react: it keeps holding the pose, which the push
 * deflects. With `--residual dob` or `--residual super_twisting` the disturbance observer
 * (bandwidth 300 1/s) or the super-twisting observer (K1 = 300 1/s, K2 = 22,500 1/s^2,
 * T1 = 3, T2 = 10 N·m/s) is the residual instead, its gains given in a PhriGeneratorGains.
 *
 * Build (from the repository root, after `cargo build --release -p phri-c`):
 *   cc -O2 -Icrates/phri-c/include examples/c/hold_push.c \
 *      target/release/libphri_c.a -lm -lpthread -ldl -o hold_push
 * Run: ./hold_push          prints a summary
 *      ./hold_push --csv    prints every tick as CSV (what the test compares with Python)
 *      ./hold_push --csv --residual dob    the same with the disturbance observer
 * The CSV's r0, r1 are the residual in use (bias removed; no bias is captured here).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "phri.h"

enum { N = 2, STEPS = 2000 };

static const double DT = 1e-3;      /* s */
static const double T_ON = 0.5;     /* s: the push starts */
static const double PUSH = 10.0;    /* N, normal to link 1 */
static const double AT = 0.3;       /* m along link 1 */

/* Stops the program with phri's message when a call fails. */
static void check(PhriStatus status, const char *what) {
  if (status != PHRI_STATUS_OK) {
    fprintf(stderr, "%s: %s: %s\n", what, phri_status_name(status), phri_last_error_message());
    exit(1);
  }
}

int main(int argc, char **argv) {
  int csv = 0;
  int32_t residual = PHRI_RESIDUAL_MOMENTUM;
  for (int i = 1; i < argc; ++i) {
    if (strcmp(argv[i], "--csv") == 0) {
      csv = 1;
    } else if (strcmp(argv[i], "--residual") == 0 && i + 1 < argc) {
      ++i;
      if (strcmp(argv[i], "dob") == 0) {
        residual = PHRI_RESIDUAL_DOB;
      } else if (strcmp(argv[i], "super_twisting") == 0) {
        residual = PHRI_RESIDUAL_SUPER_TWISTING;
      } else if (strcmp(argv[i], "momentum") != 0) {
        fprintf(stderr, "--residual: expected momentum, dob or super_twisting, got %s\n", argv[i]);
        return 2;
      }
    } else {
      fprintf(stderr, "usage: %s [--csv] [--residual momentum|dob|super_twisting]\n", argv[0]);
      return 2;
    }
  }
  const double q0[N] = {0.0, 0.6}, qd0[N] = {0.0, 0.0};

  /* Everything is created (and allocated) before the loop. */
  PhriArm *arm = NULL;
  check(phri_arm_new_default(&arm), "arm");

  static const double threshold[] = {0.2}; /* N·m, every joint */
  PhriControllerOptions options = phri_controller_options_default();
  options.dt = phri_scalar(DT);
  options.residual = residual;
  options.threshold = phri_per_joint(threshold, 1);
  /* The generators' gains (each read by its own generator only; zero fields: the defaults). */
  static const double bandwidth[] = {300.0};        /* 1/s */
  static const double k1[] = {300.0}, k2[] = {22500.0}; /* 1/s, 1/s^2 */
  static const double t1[] = {3.0}, t2[] = {10.0};  /* sqrt(N·m/s), N·m/s */
  PhriGeneratorGains gains = phri_generator_gains_default();
  gains.bandwidth = phri_per_joint(bandwidth, 1);
  gains.k1 = phri_per_joint(k1, 1);
  gains.k2 = phri_per_joint(k2, 1);
  gains.t1 = phri_per_joint(t1, 1);
  gains.t2 = phri_per_joint(t2, 1);
  PhriController *ctl = NULL;
  check(phri_controller_new_with_gains(arm, &options, &gains, &ctl), "controller");
  check(phri_controller_set_reference(ctl, q0, NULL, NULL, N), "reference");

  PhriPlant *plant = NULL;
  check(phri_plant_new(arm, DT, PHRI_INTEGRATOR_RK4, &plant), "plant");
  phri_arm_destroy(&arm); /* the controller and the plant keep their own copy */
  check(phri_plant_set_state(plant, q0, qd0, N), "plant state");
  check(phri_controller_reset(ctl, q0, qd0, N), "reset");

  /* The push, in the base frame: normal to link 1 at the held pose (absolute angle 0.6). */
  const double theta = q0[0] + q0[1];
  const PhriPointForce push = {1, AT, {PUSH * sin(theta), -PUSH * cos(theta)}};

  double q[N], qd[N], tau[N], r[N];
  PhriDetection det;
  PhriEstimate est;
  double detected_at = -1.0;
  if (csv) {
    puts("t,tau0,tau1,r0,r1,active,link,fx,fy,distance,valid");
  }
  for (int k = 0; k < STEPS; ++k) {
    const double t = k * DT;
    /* One tick: measure, control, actuate. */
    check(phri_plant_state(plant, q, qd, N), "measure");
    check(phri_controller_step(ctl, q, qd, N, tau), "step");
    check(phri_plant_step(plant, tau, N, t >= T_ON ? &push : NULL), "plant step");

    /* What the tick found (reading it is optional in a real loop). */
    check(phri_controller_signal(ctl, PHRI_SIGNAL_RESIDUAL, r, N), "residual");
    check(phri_controller_detection(ctl, &det), "detection");
    check(phri_controller_estimate(ctl, &est), "estimate");
    if (det.active && detected_at < 0.0) {
      detected_at = t;
    }
    if (csv) {
      printf("%.17g,%.17g,%.17g,%.17g,%.17g,%d,%lld,%.17g,%.17g,%.17g,%d\n", t, tau[0], tau[1],
             r[0], r[1], det.active, (long long)det.link, est.force[0], est.force[1],
             est.distance, est.valid);
    }
  }
  if (!csv) {
    /* The true contact torque J(q)^T F and the push's component along link 1's normal at the
     * current (pushed) pose: on link 1 only that component is observable. */
    double tau_ext[N];
    check(phri_plant_external_torque(plant, tau_ext, N), "external torque");
    const double th = q[0] + q[1];
    const double normal = -push.force[0] * sin(th) + push.force[1] * cos(th);
    printf("push of %.1f N on link 1 at %.2f m from t = %.3f s\n", PUSH, AT, T_ON);
    printf("detected at t = %.3f s on link %lld\n", detected_at, (long long)det.link);
    printf("residual (%.4f, %.4f) N·m, true contact torque (%.4f, %.4f) N·m\n", r[0], r[1],
           tau_ext[0], tau_ext[1]);
    const double tangential = push.force[0] * cos(th) + push.force[1] * sin(th);
    printf("link 1 deflected by %.4f rad: the push has %.4f N along the link, which one joint\n"
           "torque beyond link 0 cannot separate from the normal force and biases the estimate\n",
           q[1] - q0[1], tangential);
    printf("estimated normal force %.4f N, true %.4f N\n", est.normal_force, normal);
    printf("estimated point %.4f m along link %lld (%s), true %.4f m\n", est.distance,
           (long long)est.link, phri_estimate_status_reason(est.status), AT);
  }
  phri_controller_destroy(&ctl);
  phri_plant_destroy(&plant);
  return 0;
}
