/*
 * step_bench.c: the time of one controller tick through the C ABI, measured the way the
 * criterion benchmark `controller_cycle` (benches/benches/core.rs) measures the Rust cycle for
 * n = 2: a recorded closed-loop run (the default robot at q_d = (0, 0.6) rad, the paper's
 * settings with the momentum residual and a 0.2 N·m threshold, a 10 N push normal to link 1
 * at 0.3 m from t = 0) is replayed state by state, starting over with a reset every 1000 steps.
 *
 * Prints the median time per step over batches of 1000 steps (one replay each, its reset
 * included), and the spread. `bench/compare.sh` runs it beside criterion.
 *
 * Build: cc -O2 -Icrates/phri-c/include crates/phri-c/bench/step_bench.c
 *           target/release/libphri_c.a -lm -lpthread -ldl -o step_bench
 * Run:   ./step_bench [BATCHES]
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "phri.h"

enum { N = 2, RECORD = 1000 };

static void check(PhriStatus s, const char *what) {
  if (s != PHRI_STATUS_OK) {
    fprintf(stderr, "%s: %s\n", what, phri_last_error_message());
    exit(1);
  }
}

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void *a, const void *b) {
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double q_log[RECORD][N], qd_log[RECORD][N], tau_log[RECORD][N];

int main(int argc, char **argv) {
  const int batches = argc > 1 ? atoi(argv[1]) : 3000;
  const double q_d[N] = {0.0, 0.6}, zero[N] = {0.0, 0.0};
  PhriArm *arm = NULL;
  check(phri_arm_new_default(&arm), "arm");
  double limit[N];
  check(phri_paper_torque_limit(N, limit), "limit");
  static const double threshold[] = {0.2};
  PhriControllerOptions o = phri_controller_options_default();
  o.residual = PHRI_RESIDUAL_MOMENTUM;
  o.threshold = phri_per_joint(threshold, 1);
  o.torque_limit = phri_per_joint(limit, N);

  /* Record the closed loop. */
  PhriController *ctl = NULL;
  PhriPlant *plant = NULL;
  check(phri_controller_new(arm, &o, &ctl), "controller");
  check(phri_controller_set_reference(ctl, q_d, NULL, NULL, N), "reference");
  check(phri_plant_new(arm, 1e-3, PHRI_INTEGRATOR_RK4, &plant), "plant");
  check(phri_plant_set_state(plant, q_d, zero, N), "state");
  check(phri_controller_reset(ctl, q_d, zero, N), "reset");
  const PhriPointForce push = {1, 0.3, {10.0 * sin(0.6), -10.0 * cos(0.6)}};
  PhriDetection det;
  for (int k = 0; k < RECORD; ++k) {
    check(phri_plant_state(plant, q_log[k], qd_log[k], N), "measure");
    check(phri_controller_step(ctl, q_log[k], qd_log[k], N, tau_log[k]), "step");
    check(phri_plant_step(plant, tau_log[k], N, &push), "plant step");
  }
  check(phri_controller_detection(ctl, &det), "detection");
  if (!det.active || det.link != 1) {
    fprintf(stderr, "the push must be detected on link 1\n");
    return 1;
  }
  phri_controller_destroy(&ctl);
  phri_plant_destroy(&plant);

  /* Replay: the same torques, then time it. */
  check(phri_controller_new(arm, &o, &ctl), "controller");
  check(phri_controller_set_reference(ctl, q_d, NULL, NULL, N), "reference");
  double tau[N];
  check(phri_controller_reset(ctl, q_log[0], qd_log[0], N), "reset");
  for (int k = 0; k < RECORD; ++k) {
    check(phri_controller_step(ctl, q_log[k], qd_log[k], N, tau), "step");
    if (tau[0] != tau_log[k][0] || tau[1] != tau_log[k][1]) {
      fprintf(stderr, "the replay differs from the recording at tick %d\n", k);
      return 1;
    }
  }
  double *per_step = malloc(sizeof(double) * (size_t)batches);
  double sink = 0.0;
  for (int b = -batches / 10; b < batches; ++b) { /* the first tenth warms up */
    const double t0 = now();
    int s = phri_controller_reset(ctl, q_log[0], qd_log[0], N);
    for (int k = 0; k < RECORD; ++k) {
      s |= phri_controller_step(ctl, q_log[k], qd_log[k], N, tau);
    }
    const double t1 = now();
    check((PhriStatus)s, "timed step");
    sink += tau[0];
    if (b >= 0) per_step[b] = (t1 - t0) / RECORD * 1e9;
  }
  qsort(per_step, (size_t)batches, sizeof(double), by_value);
  printf("C ABI phri_controller_step, n = 2: median %.1f ns per step (quartiles %.1f, %.1f; "
         "%d batches of %d)%s\n",
         per_step[batches / 2], per_step[batches / 4], per_step[3 * batches / 4], batches, RECORD,
         sink == 12345.678 ? " " : "");
  free(per_step);
  phri_controller_destroy(&ctl);
  phri_arm_destroy(&arm);
  return 0;
}
