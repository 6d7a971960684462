/*
 * consumer.c: a C program that uses the *installed* phri library, as a project outside the
 * phri repository would: `#include "phri.h"` found through CMake's find_package(phri CONFIG)
 * or pkg-config, linked with -lphri. check.sh builds it both ways and runs it.
 *
 * It checks that the header it was compiled with and the library it runs with are the same
 * version, then holds the default robot's pose under a 10 N push on link 1 from t = 0.5 s and
 * prints when and where the push was detected. Exit status 0 only if every call succeeded and
 * the push was detected on link 1.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "phri.h"

#if !defined(PHRI_VERSION_MAJOR) || !defined(PHRI_VERSION_MINOR) || !defined(PHRI_VERSION_PATCH)
#error "phri.h defines no PHRI_VERSION_* macros"
#endif

#define STR_(x) #x
#define STR(x) STR_(x)
#define HEADER_VERSION STR(PHRI_VERSION_MAJOR) "." STR(PHRI_VERSION_MINOR) "." STR(PHRI_VERSION_PATCH)

static int ok(PhriStatus status, const char *what) {
  if (status != PHRI_STATUS_OK) {
    fprintf(stderr, "%s: %s: %s\n", what, phri_status_name(status), phri_last_error_message());
    return 0;
  }
  return 1;
}

int main(void) {
  enum { N = 2 };
  const double dt = 1e-3, q0[N] = {0.0, 0.6}, qd0[N] = {0.0, 0.0};
  if (strcmp(phri_version(), HEADER_VERSION) != 0) {
    fprintf(stderr, "compiled against phri %s, running with %s\n", HEADER_VERSION,
            phri_version());
    return 1;
  }
  PhriArm *arm = NULL;
  PhriController *ctl = NULL;
  PhriPlant *plant = NULL;
  static const double threshold[] = {0.2};
  PhriControllerOptions options = phri_controller_options_default();
  options.residual = PHRI_RESIDUAL_MOMENTUM;
  options.threshold = phri_per_joint(threshold, 1);
  int good = ok(phri_arm_new_default(&arm), "arm") &&
             ok(phri_controller_new(arm, &options, &ctl), "controller") &&
             ok(phri_plant_new(arm, dt, PHRI_INTEGRATOR_RK4, &plant), "plant") &&
             ok(phri_controller_set_reference(ctl, q0, NULL, NULL, N), "reference") &&
             ok(phri_controller_reset(ctl, q0, qd0, N), "reset") &&
             ok(phri_plant_set_state(plant, q0, qd0, N), "plant state");
  const PhriPointForce push = {1, 0.3, {10.0 * sin(0.6), -10.0 * cos(0.6)}};
  double q[N], qd[N], tau[N], detected_at = -1.0;
  PhriDetection det;
  memset(&det, 0, sizeof det);
  for (int k = 0; good && k < 1000; ++k) {
    good = ok(phri_plant_state(plant, q, qd, N), "state") &&
           ok(phri_controller_step(ctl, q, qd, N, tau), "step") &&
           ok(phri_plant_step(plant, tau, N, k * dt >= 0.5 ? &push : NULL), "plant step") &&
           ok(phri_controller_detection(ctl, &det), "detection");
    if (good && det.active && detected_at < 0.0) {
      detected_at = k * dt;
    }
  }
  phri_controller_destroy(&ctl);
  phri_plant_destroy(&plant);
  phri_arm_destroy(&arm);
  if (!good || detected_at < 0.0 || det.link != 1) {
    fprintf(stderr, "the push was not detected on link 1\n");
    return 1;
  }
  printf("C: phri %s (header %s): push detected at t = %.3f s on link %lld\n", phri_version(),
         HEADER_VERSION, detected_at, (long long)det.link);
  return 0;
}
