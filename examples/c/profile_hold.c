/*
 * profile_hold.c: a controller configured from a robot profile, from C.
 *
 * Reads the robot profile given on the command line (the TOML `phri analyze --save-profile`
 * and `phri.io.save_profile` write), prints what it holds, and runs phri's controller made
 * from it (the profile's model and drives, observer gain, thresholds, release levels, torque
 * limits and friction, the momentum residual) in a 1 kHz loop against the exact plant of the
 * profile's arm: it holds the pose q = 0.3 rad on every joint, and from t = 0.5 s a 5 N push
 * acts normal to the last link at its middle.
 *
 * Build (from the repository root, after `cargo build --release -p phri-c`):
 *   cc -O2 -Icrates/phri-c/include examples/c/profile_hold.c \
 *      target/release/libphri_c.a -lm -lpthread -ldl -o profile_hold
 * Run: ./profile_hold crates/phri-c/tests/data/profile.toml         prints a summary
 *      ./profile_hold crates/phri-c/tests/data/profile.toml --csv   every tick as CSV
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "phri.h"

enum { MAX_JOINTS = 8, STEPS = 1500 };

static const double DT = 1e-3;   /* s */
static const double T_ON = 0.5;  /* s: the push starts */
static const double PUSH = 5.0;  /* N, normal to the last link */
static const double POSE = 0.3;  /* rad, every joint */

/* Stops the program with phri's message when a call fails. */
static void check(PhriStatus status, const char *what) {
  if (status != PHRI_STATUS_OK) {
    fprintf(stderr, "%s: %s: %s\n", what, phri_status_name(status), phri_last_error_message());
    exit(1);
  }
}

static void print_values(const PhriProfile *profile, const char *name, int32_t which,
                         size_t n) {
  double v[MAX_JOINTS];
  int32_t given = 0;
  check(phri_profile_values(profile, which, v, n, &given), name);
  printf("%-14s", name);
  if (!given) {
    puts(" (not in the profile)");
    return;
  }
  for (size_t j = 0; j < n; ++j) {
    printf(" %g", v[j]);
  }
  putchar('\n');
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s PROFILE.toml [--csv]\n", argv[0]);
    return 2;
  }
  const int csv = argc > 2 && strcmp(argv[2], "--csv") == 0;

  PhriProfile *profile = NULL;
  check(phri_profile_load(argv[1], &profile), "profile");
  size_t n = 0;
  check(phri_profile_n(profile, &n), "joints");
  if (n > MAX_JOINTS) {
    fprintf(stderr, "%s: %zu joints; this example takes at most %d\n", argv[1], n, MAX_JOINTS);
    return 1;
  }
  if (!csv) {
    printf("%s: %zu joints\n", argv[1], n);
    print_values(profile, "signs", PHRI_PROFILE_VALUE_SIGNS, n);
    print_values(profile, "offsets", PHRI_PROFILE_VALUE_OFFSETS, n);
    print_values(profile, "torque limits", PHRI_PROFILE_VALUE_TORQUE_LIMITS, n);
    print_values(profile, "thresholds", PHRI_PROFILE_VALUE_THRESHOLDS, n);
    print_values(profile, "release", PHRI_PROFILE_VALUE_RELEASE, n);
  }

  /* Everything is created (and allocated) before the loop. */
  PhriArm *arm = NULL;
  check(phri_profile_arm(profile, &arm), "arm");
  PhriControllerOptions options = phri_controller_options_default();
  options.dt = phri_scalar(DT);
  PhriController *ctl = NULL;
  check(phri_profile_controller_new(profile, &options, &ctl), "controller");
  phri_profile_destroy(&profile); /* the controller keeps its own copy */

  double q[MAX_JOINTS], qd[MAX_JOINTS], tau[MAX_JOINTS], r[MAX_JOINTS], xy[2 * MAX_JOINTS + 2];
  for (size_t j = 0; j < n; ++j) {
    q[j] = POSE;
    qd[j] = 0.0;
  }
  check(phri_controller_set_reference(ctl, q, NULL, NULL, n), "reference");
  PhriPlant *plant = NULL;
  check(phri_plant_new(arm, DT, PHRI_INTEGRATOR_RK4, &plant), "plant");
  check(phri_plant_set_state(plant, q, qd, n), "plant state");
  check(phri_controller_reset(ctl, q, qd, n), "reset");

  /* The push: normal to the last link at the held pose, at its middle. */
  check(phri_arm_joint_positions(arm, q, n, xy, 2 * (n + 1)), "positions");
  const double dx = xy[2 * n] - xy[2 * n - 2], dy = xy[2 * n + 1] - xy[2 * n - 1];
  const double length = hypot(dx, dy);
  const PhriPointForce push = {
      (int64_t)n - 1, 0.5 * length, {PUSH * dy / length, -PUSH * dx / length}};
  phri_arm_destroy(&arm);

  PhriDetection det;
  double detected_at = -1.0;
  if (csv) {
    fputs("t", stdout);
    for (size_t j = 0; j < n; ++j) {
      printf(",tau%zu", j);
    }
    for (size_t j = 0; j < n; ++j) {
      printf(",r%zu", j);
    }
    puts(",active,link");
  }
  for (int k = 0; k < STEPS; ++k) {
    const double t = k * DT;
    check(phri_plant_state(plant, q, qd, n), "measure");
    check(phri_controller_step(ctl, q, qd, n, tau), "step");
    check(phri_plant_step(plant, tau, n, t >= T_ON ? &push : NULL), "plant step");
    check(phri_controller_signal(ctl, PHRI_SIGNAL_MOMENTUM_RESIDUAL, r, n), "residual");
    check(phri_controller_detection(ctl, &det), "detection");
    if (det.active && detected_at < 0.0) {
      detected_at = t;
    }
    if (csv) {
      printf("%.17g", t);
      for (size_t j = 0; j < n; ++j) {
        printf(",%.17g", tau[j]);
      }
      for (size_t j = 0; j < n; ++j) {
        printf(",%.17g", r[j]);
      }
      printf(",%d,%lld\n", det.active, (long long)det.link);
    }
  }
  if (!csv) {
    printf("push of %.1f N on link %lld from t = %.3f s: ", PUSH, (long long)push.link, T_ON);
    if (detected_at >= 0.0) {
      printf("detected at t = %.3f s; isolated on link %lld at the end\n", detected_at,
             (long long)det.link);
    } else {
      puts("not detected");
    }
  }
  phri_controller_destroy(&ctl);
  phri_plant_destroy(&plant);
  return 0;
}
