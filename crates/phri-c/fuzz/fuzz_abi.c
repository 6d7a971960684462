/*
 * fuzz_abi.c: random sequences of calls into the phri C ABI with NULL pointers, misaligned
 * pointers, wrong and huge lengths, NaN/inf and garbage values, unknown enum values, and
 * handles of the wrong type. Every call must return a valid status (never
 * PHRI_STATUS_INTERNAL, which would be a caught panic), leave a message when it fails, change
 * nothing when it is refused, and report only finite numbers when it succeeds; the process
 * must never crash.
 *
 * Handles are never dangling: the fuzzer only passes live handles, NULL, or live handles cast
 * to another type. A pointer to freed memory cannot be detected by any C library; phri's
 * destroy functions clear the caller's pointer so that such a pointer does not arise from
 * normal use. Array lengths the fuzzer passes either describe its buffers or are ones the
 * library must refuse before reading (a length that does not match the model, or above
 * PHRI_MAX_LINKS).
 *
 * Two builds of the same cases:
 * - a deterministic driver (default): `fuzz_abi SECONDS SEED` runs random inputs from a
 *   fixed-seed generator for SECONDS and prints what it ran;
 * - libFuzzer (-DPHRI_LIBFUZZER, clang -fsanitize=fuzzer,address): coverage-guided.
 * See crates/phri-c/README.md for the commands.
 */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "phri.h"

/* ---- input bytes ---- */

typedef struct {
  const uint8_t *p;
  size_t n;
} Bytes;

static uint8_t u8(Bytes *b) {
  if (b->n == 0) return 0;
  b->n--;
  return *b->p++;
}

static uint32_t u32(Bytes *b) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 8) | u8(b);
  return v;
}

static double raw_double(Bytes *b) {
  uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits = (bits << 8) | u8(b);
  double d;
  memcpy(&d, &bits, sizeof d);
  return d;
}

/* A value: mostly plausible, sometimes special or raw bits. */
static double value(Bytes *b) {
  switch (u8(b) % 8) {
    case 0: {
      static const double special[] = {NAN, INFINITY, -INFINITY, 0.0, -0.0, DBL_MAX,
                                        -DBL_MAX, DBL_MIN, 1e-300, 1e300, -1.0};
      return special[u8(b) % (sizeof special / sizeof special[0])];
    }
    case 1:
      return raw_double(b);
    case 2:
      return (u8(b) - 128) * 0.05; /* [-6.4, 6.35] */
    default:
      return 0.01 + u8(b) * 0.004; /* [0.01, 1.03]: a plausible length, mass, gain */
  }
}

/* ---- buffers ---- */

enum { CAP = 8192 };
static double IN[CAP + 1];
static double OUT[CAP + 1];

static void fill_inputs(Bytes *b) {
  const int plausible = u8(b) % 4 != 0;
  for (int i = 0; i < 64; ++i) {
    IN[i] = plausible ? 0.05 + u8(b) * 0.003 : value(b);
  }
  for (int i = 64; i < CAP; ++i) IN[i] = IN[i % 64];
}

/* A length: usually the model's n, sometimes another (all within the buffers or refused). */
static size_t length(Bytes *b, size_t n) {
  switch (u8(b) % 10) {
    case 0: return 0;
    case 1: return 1;
    case 2: return n + 1;
    case 3: return (size_t)-1;
    case 4: return (size_t)1 << 40;
    case 5: return u8(b) % 9;
    default: return n;
  }
}

/* An input array pointer: the buffer, NULL or misaligned. */
static const double *in_ptr(Bytes *b) {
  switch (u8(b) % 16) {
    case 0: return NULL;
    case 1: return (const double *)((const char *)IN + 1);
    default: return IN + (u8(b) % 8);
  }
}

static double *out_ptr(Bytes *b) {
  switch (u8(b) % 16) {
    case 0: return NULL;
    case 1: return (double *)((char *)OUT + 1);
    default: return OUT;
  }
}

/* ---- checks ---- */

static unsigned long long calls, refused, histogram[16];

static void fail(const char *what, const char *detail) {
  fprintf(stderr, "fuzz_abi: %s: %s (last error: %s)\n", what, detail,
          phri_last_error_message());
  abort();
}

/* Every status is valid; a failure leaves a message; none is an internal error. */
static PhriStatus check(PhriStatus s, const char *what) {
  ++calls;
  if ((int)s < 0 || (int)s > PHRI_STATUS_INTERNAL) fail(what, "status out of range");
  histogram[s]++;
  if (s == PHRI_STATUS_INTERNAL) fail(what, "internal error (a caught panic)");
  if (s != PHRI_STATUS_OK) {
    ++refused;
    size_t len = strlen(phri_last_error_message());
    if (len == 0 || len >= 512) fail(what, "failure without a message");
  }
  return s;
}

static void all_finite(const double *v, size_t n, const char *what) {
  for (size_t i = 0; i < n; ++i)
    if (!isfinite(v[i])) fail(what, "non-finite value reported");
}

static void check_estimate(const PhriEstimate *e, size_t n, const char *what) {
  const double v[] = {e->force[0], e->force[1], e->normal_force, e->distance,
                      e->point[0], e->point[1], e->moment};
  all_finite(v, sizeof v / sizeof v[0], what);
  if (e->link < -1 || e->link >= (int64_t)n) fail(what, "link out of range");
  if (e->valid != 0 && e->valid != 1) fail(what, "valid not 0/1");
  if (e->status < 0 || e->status > PHRI_ESTIMATE_STATUS_NON_FINITE)
    fail(what, "estimate status out of range");
}

/* ---- handle pools ---- */

enum { SLOTS = 3 };
static PhriArm *arms[SLOTS];
static PhriController *ctls[SLOTS];
static PhriPlant *plants[SLOTS];
static PhriObserver *observers[SLOTS];
static PhriEstimator *estimators[SLOTS];

/* A handle argument: mostly slot 0's live handle; another slot's (NULL when empty), NULL, or
 * a live handle of another type. */
#define PICK(b, pool, T)                                                   \
  ((u8(b) % 12 == 0) ? (T *)(void *)arms[u8(b) % SLOTS]                    \
   : (u8(b) % 12 == 1) ? (T *)(void *)plants[u8(b) % SLOTS]                \
   : (u8(b) % 12 == 2) ? (T *)NULL                                         \
                       : pool[u8(b) % 4 == 0 ? u8(b) % SLOTS : 0])

static size_t arm_n(const PhriArm *a) {
  size_t n = 0;
  if (phri_arm_n(a, &n) != PHRI_STATUS_OK) return 2;
  return n;
}
static size_t ctl_n(const PhriController *c) {
  size_t n = 0;
  if (phri_controller_n(c, &n) != PHRI_STATUS_OK) return 2;
  return n;
}
static size_t plant_n(const PhriPlant *p) {
  size_t n = 0;
  if (phri_plant_n(p, &n) != PHRI_STATUS_OK) return 2;
  return n;
}
static size_t observer_n(const PhriObserver *o) {
  size_t n = 0;
  if (phri_observer_n(o, &n) != PHRI_STATUS_OK) return 2;
  return n;
}
static size_t estimator_n(const PhriEstimator *e) {
  size_t n = 0;
  if (phri_estimator_n(e, &n) != PHRI_STATUS_OK) return 2;
  return n;
}

static PhriPerJoint per_joint(Bytes *b, size_t n) {
  PhriPerJoint p = {NULL, 0};
  switch (u8(b) % 4) {
    case 0: p = phri_per_joint(in_ptr(b), length(b, n)); break;
    case 1: p = phri_per_joint(IN + (u8(b) % 8), 1); break;
    default: break; /* default */
  }
  return p;
}

static PhriScalar scalar(Bytes *b) {
  PhriScalar s = {0, 0.0};
  if (u8(b) % 3 == 0) {
    s.given = u8(b) | 1;
    s.value = value(b);
  }
  return s;
}

static int32_t enum_value(Bytes *b) {
  return u8(b) % 4 == 0 ? (int32_t)u32(b) : (int32_t)(u8(b) % 8) - 1;
}

static PhriControllerOptions options(Bytes *b, size_t n) {
  PhriControllerOptions o = phri_controller_options_default();
  if (u8(b) % 2) return o; /* defaults half of the time */
  o.dt = scalar(b);
  o.kp = per_joint(b, n);
  o.kd = per_joint(b, n);
  if (u8(b) % 2) o.residual = enum_value(b);
  o.observer_gain = per_joint(b, n);
  o.threshold = per_joint(b, n);
  o.release = per_joint(b, n);
  if (u8(b) % 4 == 0) o.norm_threshold = scalar(b);
  if (u8(b) % 4 == 0) o.norm_release = scalar(b);
  if (u8(b) % 4 == 0) o.contact_threshold = per_joint(b, n);
  if (u8(b) % 4 == 0) o.threshold_velocity_gain = per_joint(b, n);
  if (u8(b) % 2) o.reaction = enum_value(b);
  o.kc = per_joint(b, n);
  o.stiffness = per_joint(b, n);
  o.damping = per_joint(b, n);
  o.reflex_gain = per_joint(b, n);
  o.reflex_duration = scalar(b);
  o.torque_limit = per_joint(b, n);
  if (u8(b) % 2) o.estimator = enum_value(b);
  o.estimator_gain = scalar(b);
  o.min_force = scalar(b);
  o.initial_distance = scalar(b);
  if (u8(b) % 4 == 0) o.error_kd = enum_value(b);
  if (u8(b) % 4 == 0) o.bias_window = scalar(b);
  return o;
}

static PhriGeneratorGains generator_gains(Bytes *b, size_t n) {
  PhriGeneratorGains g = phri_generator_gains_default();
  if (u8(b) % 2) return g;
  g.bandwidth = per_joint(b, n);
  g.k1 = per_joint(b, n);
  g.k2 = per_joint(b, n);
  g.t1 = per_joint(b, n);
  g.t2 = per_joint(b, n);
  return g;
}

/* A plausible state near the reference pose (or a garbage one). */
static void state(Bytes *b, double *q, double *qd, size_t n) {
  const int garbage = u8(b) % 8 == 0;
  for (size_t i = 0; i < n && i < 64; ++i) {
    q[i] = garbage ? value(b) : 0.3 + (u8(b) - 128) * 0.001;
    qd[i] = garbage ? value(b) : (u8(b) - 128) * 0.01;
  }
}

static double Q[CAP], QD[CAP], TAU[CAP];

/* ---- one input: a sequence of calls ---- */

static void one_call(Bytes *b) {
  const unsigned op = u8(b) % 24;
  const unsigned slot = u8(b) % SLOTS;
  PhriStatus s;
  switch (op) {
    case 0: { /* arm from parameters */
      fill_inputs(b);
      size_t n = u8(b) % 6 == 0 ? length(b, 2) : (size_t)(1 + u8(b) % 5);
      PhriArm *a = NULL;
      s = check(phri_arm_new(in_ptr(b), in_ptr(b), in_ptr(b), in_ptr(b), n, value(b), &a),
                "arm_new");
      if (s == PHRI_STATUS_OK) {
        phri_arm_destroy(&arms[slot]);
        arms[slot] = a;
      } else if (a != NULL) {
        fail("arm_new", "out written on failure");
      }
      break;
    }
    case 1: { /* uniform rods */
      fill_inputs(b);
      size_t n = u8(b) % 6 == 0 ? length(b, 3) : (size_t)(1 + u8(b) % 6);
      PhriArm *a = NULL;
      s = check(phri_arm_new_uniform_rods(in_ptr(b), in_ptr(b), n, value(b), &a), "rods");
      if (s == PHRI_STATUS_OK) {
        phri_arm_destroy(&arms[slot]);
        arms[slot] = a;
      }
      break;
    }
    case 2:
      phri_arm_destroy(&arms[slot]);
      if (arms[slot] != NULL) fail("arm_destroy", "pointer not cleared");
      s = check(phri_arm_new_default(&arms[slot]), "arm_default");
      break;
    case 3: { /* arm queries */
      const PhriArm *a = PICK(b, arms, PhriArm);
      size_t n = arm_n(a), k = length(b, n);
      const double *q = in_ptr(b);
      double *o = out_ptr(b);
      size_t want = u8(b) % 3 ? n * n : length(b, n);
      if (want > CAP) want = (size_t)-1;
      s = check(phri_arm_mass_matrix(a, q, k, o, want), "mass_matrix");
      if (s == PHRI_STATUS_OK) all_finite(o, n * n, "mass_matrix");
      s = check(phri_arm_gravity_torque(a, q, k, o), "gravity");
      if (s == PHRI_STATUS_OK) all_finite(o, n, "gravity");
      s = check(phri_arm_joint_positions(a, q, k, o, u8(b) % 3 ? 2 * (n + 1) : 5), "positions");
      s = check(phri_arm_point_jacobian(a, q, k, (int64_t)(u8(b) % 6) - 1, value(b), o,
                                        u8(b) % 3 ? 3 * n : 4),
                "jacobian");
      /* The same through a workspace: made for this arm or for another (of another size),
       * or a handle of the wrong type in its place. */
      PhriArmWorkspace *ws = NULL;
      const PhriArm *wa = u8(b) % 4 ? a : PICK(b, arms, PhriArm);
      s = check(phri_arm_workspace_new(wa, &ws), "workspace_new");
      if (s != PHRI_STATUS_OK && ws != NULL) fail("workspace_new", "out written on failure");
      PhriArmWorkspace *w = u8(b) % 8 ? ws : (PhriArmWorkspace *)(void *)arms[slot];
      s = check(phri_arm_mass_matrix_with(a, w, q, k, o, want), "mass_matrix_with");
      if (s == PHRI_STATUS_OK) all_finite(o, n * n, "mass_matrix_with");
      s = check(phri_arm_gravity_torque_with(a, w, q, k, o), "gravity_with");
      if (s == PHRI_STATUS_OK) all_finite(o, n, "gravity_with");
      s = check(phri_arm_joint_positions_with(a, w, q, k, o, u8(b) % 3 ? 2 * (n + 1) : 5),
                "positions_with");
      s = check(phri_arm_point_jacobian_with(a, w, q, k, (int64_t)(u8(b) % 6) - 1, value(b), o,
                                             u8(b) % 3 ? 3 * n : 4),
                "jacobian_with");
      phri_arm_workspace_destroy(&ws);
      if (ws != NULL) fail("workspace_destroy", "pointer not cleared");
      break;
    }
    case 4: case 5: { /* controller */
      const PhriArm *a = PICK(b, arms, PhriArm);
      fill_inputs(b);
      PhriControllerOptions o = options(b, arm_n(a));
      PhriController *c = NULL;
      if (u8(b) % 2) {
        PhriGeneratorGains g = generator_gains(b, arm_n(a));
        s = check(phri_controller_new_with_gains(a, u8(b) % 16 ? &o : NULL,
                                                 u8(b) % 16 ? &g : NULL, &c),
                  "controller_new_with_gains");
      } else {
        s = check(phri_controller_new(a, u8(b) % 16 ? &o : NULL, &c), "controller_new");
      }
      if (s == PHRI_STATUS_OK) {
        phri_controller_destroy(&ctls[slot]);
        ctls[slot] = c;
      } else if (c != NULL) {
        fail("controller_new", "out written on failure");
      }
      break;
    }
    case 6:
      if (u8(b) % 4 == 0) {
        /* the wrong type: nothing happens */
        PhriController *wrong = (PhriController *)(void *)plants[slot];
        phri_controller_destroy(&wrong);
        if (wrong != (PhriController *)(void *)plants[slot]) fail("destroy", "wrong type");
      }
      phri_controller_destroy(&ctls[slot]);
      if (ctls[slot] != NULL) fail("controller_destroy", "pointer not cleared");
      break;
    case 7: case 8: case 9: case 10: case 11: case 12: { /* step: the hot path */
      PhriController *c = PICK(b, ctls, PhriController);
      size_t n = ctl_n(c);
      PhriDetection before, after;
      int had = phri_controller_detection(c, &before) == PHRI_STATUS_OK;
      state(b, Q, QD, n);
      const double *q = u8(b) % 16 ? Q : in_ptr(b);
      double *tau = u8(b) % 16 ? TAU : out_ptr(b);
      size_t k = u8(b) % 8 ? n : length(b, n);
      if (u8(b) % 5 == 0) {
        s = check(phri_controller_step_with_applied(c, q, QD, TAU, k, tau), "step_applied");
      } else {
        s = check(phri_controller_step(c, q, QD, k, tau), "step");
      }
      if (s == PHRI_STATUS_OK) {
        all_finite(tau, n, "step torque");
      }
      if (had && phri_controller_detection(c, &after) == PHRI_STATUS_OK) {
        /* A refused step changes nothing; one that ran (even into the fault hold of a state
         * that overflows) advanced the clock by one. */
        unsigned long long expect = before.steps + (s == PHRI_STATUS_OK);
        if (after.steps != expect) fail("step", "a refused step changed the controller");
        if (after.link < -1 || after.link >= (int64_t)n) fail("detection", "link out of range");
        if (!isfinite(after.time) || !isfinite(after.detection_time))
          fail("detection", "non-finite time");
      }
      PhriEstimate e;
      if (check(phri_controller_estimate(c, &e), "estimate") == PHRI_STATUS_OK)
        check_estimate(&e, n, "controller estimate");
      break;
    }
    case 13: { /* controller signals, reset, reference, resume */
      PhriController *c = PICK(b, ctls, PhriController);
      size_t n = ctl_n(c);
      double *o = out_ptr(b);
      s = check(phri_controller_signal(c, enum_value(b), o, length(b, n)), "signal");
      if (s == PHRI_STATUS_OK) all_finite(o, n, "signal");
      state(b, Q, QD, n);
      switch (u8(b) % 3) {
        case 0: check(phri_controller_reset(c, Q, in_ptr(b), length(b, n)), "reset"); break;
        case 1:
          check(phri_controller_set_reference(c, Q, u8(b) % 2 ? NULL : in_ptr(b),
                                              u8(b) % 2 ? NULL : QD, length(b, n)),
                "reference");
          break;
        default: check(phri_controller_resume(c), "resume"); break;
      }
      PhriDetection d;
      check(phri_controller_detection(c, u8(b) % 8 ? &d : NULL), "detection");
      break;
    }
    case 14: case 15: { /* plant */
      if (u8(b) % 4 == 0 || plants[slot] == NULL) {
        PhriPlant *p = NULL;
        s = check(phri_plant_new(PICK(b, arms, PhriArm), u8(b) % 4 ? 1e-3 : value(b),
                                 enum_value(b), &p),
                  "plant_new");
        if (s == PHRI_STATUS_OK) {
          phri_plant_destroy(&plants[slot]);
          plants[slot] = p;
        }
        break;
      }
      PhriPlant *p = PICK(b, plants, PhriPlant);
      const size_t n = plant_n(p);
      double t;
      check(phri_plant_time(p, &t), "time");
      state(b, Q, QD, n);
      PhriPointForce f = {(int64_t)(u8(b) % 5) - 1, value(b), {value(b), value(b)}};
      if (u8(b) % 2) f.distance = 0.1;
      switch (u8(b) % 4) {
        case 0: check(phri_plant_set_state(p, Q, in_ptr(b), length(b, n)), "set_state"); break;
        case 1: check(phri_plant_external_torque(p, out_ptr(b), length(b, n)), "ext"); break;
        default:
          for (size_t i = 0; i < n; ++i) TAU[i] = (u8(b) - 128) * 0.05;
          s = check(phri_plant_step(p, u8(b) % 8 ? TAU : in_ptr(b), length(b, n),
                                    u8(b) % 2 ? &f : NULL),
                    "plant_step");
          if (s == PHRI_STATUS_OK) {
            check(phri_plant_state(p, Q, QD, n), "plant_state");
            all_finite(Q, n, "plant q");
            all_finite(QD, n, "plant qd");
          }
      }
      break;
    }
    case 16: case 17: { /* observer */
      if (u8(b) % 4 == 0 || observers[slot] == NULL) {
        PhriObserver *o = NULL;
        const PhriArm *a = PICK(b, arms, PhriArm);
        fill_inputs(b);
        s = check(phri_observer_new(a, per_joint(b, arm_n(a)), u8(b) % 4 ? 1e-3 : value(b), &o),
                  "observer_new");
        if (s == PHRI_STATUS_OK) {
          phri_observer_destroy(&observers[slot]);
          observers[slot] = o;
        }
        break;
      }
      PhriObserver *o = PICK(b, observers, PhriObserver);
      const size_t n = observer_n(o);
      check(phri_observer_residual(o, out_ptr(b), length(b, n)), "observer_residual");
      state(b, Q, QD, n);
      for (size_t i = 0; i < n; ++i) TAU[i] = (u8(b) - 128) * 0.05;
      if (u8(b) % 4 == 0) {
        check(phri_observer_reset(o, Q, in_ptr(b), length(b, n)), "observer_reset");
      } else {
        double *r = u8(b) % 4 ? OUT : NULL;
        s = check(phri_observer_update(o, Q, QD, u8(b) % 8 ? TAU : in_ptr(b), length(b, n), r),
                  "observer_update");
        if (s == PHRI_STATUS_OK && r) all_finite(r, n, "residual");
      }
      break;
    }
    case 18: case 19: { /* estimator */
      if (u8(b) % 4 == 0 || estimators[slot] == NULL) {
        PhriEstimatorOptions eo = phri_estimator_options_default();
        if (u8(b) % 2) {
          eo.method = enum_value(b);
          eo.gain = scalar(b);
          eo.dt = scalar(b);
          eo.min_force = scalar(b);
          eo.initial_distance = scalar(b);
        }
        PhriEstimator *e = NULL;
        s = check(phri_estimator_new(PICK(b, arms, PhriArm), u8(b) % 8 ? &eo : NULL, &e),
                  "estimator_new");
        if (s == PHRI_STATUS_OK) {
          phri_estimator_destroy(&estimators[slot]);
          estimators[slot] = e;
        }
        break;
      }
      PhriEstimator *e = PICK(b, estimators, PhriEstimator);
      if (u8(b) % 8 == 0) {
        check(phri_estimator_reset(e), "estimator_reset");
        break;
      }
      const size_t n = estimator_n(e);
      state(b, Q, QD, n);
      PhriEstimate est;
      s = check(phri_estimator_update(e, Q, u8(b) % 8 ? QD : in_ptr(b), length(b, n),
                                      (int64_t)(u8(b) % 6) - 2, u8(b) % 16 ? &est : NULL),
                "estimator_update");
      if (s == PHRI_STATUS_OK) check_estimate(&est, n, "estimator");
      break;
    }
    case 20: /* destroy anything */
      phri_plant_destroy(&plants[slot]);
      phri_observer_destroy(&observers[slot]);
      phri_estimator_destroy(&estimators[slot]);
      phri_arm_destroy(u8(b) % 2 ? &arms[slot] : NULL);
      if (plants[slot] || observers[slot] || estimators[slot]) fail("destroy", "not cleared");
      break;
    default: { /* static functions */
      const char *name = phri_status_name(enum_value(b));
      const char *reason = phri_estimate_status_reason(enum_value(b));
      if (name == NULL || reason == NULL || phri_version() == NULL) fail("names", "NULL");
      size_t n = length(b, 3);
      s = check(phri_paper_torque_limit(n, u8(b) % 8 ? OUT : NULL),
                "paper_torque_limit");
      break;
    }
  }
}

static void destroy_all(void) {
  for (int i = 0; i < SLOTS; ++i) {
    phri_arm_destroy(&arms[i]);
    phri_controller_destroy(&ctls[i]);
    phri_plant_destroy(&plants[i]);
    phri_observer_destroy(&observers[i]);
    phri_estimator_destroy(&estimators[i]);
  }
}

static void run_input(const uint8_t *data, size_t size) {
  Bytes b = {data, size};
  /* Start from a usable state so that the hot paths are reached. */
  if (phri_arm_new_default(&arms[0]) != PHRI_STATUS_OK) fail("setup", "default arm");
  if (phri_controller_new(arms[0], NULL, &ctls[0]) != PHRI_STATUS_OK ||
      phri_plant_new(arms[0], 1e-3, PHRI_INTEGRATOR_DEFAULT, &plants[0]) != PHRI_STATUS_OK ||
      phri_observer_new(arms[0], phri_per_joint(NULL, 0), 1e-3, &observers[0]) !=
          PHRI_STATUS_OK ||
      phri_estimator_new(arms[0], NULL, &estimators[0]) != PHRI_STATUS_OK) {
    fail("setup", "objects of the default arm");
  }
  while (b.n > 0) one_call(&b);
  destroy_all();
}

#ifdef PHRI_LIBFUZZER
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  run_input(data, size);
  return 0;
}
#else
/* xorshift64*: the same inputs on every machine. */
static uint64_t rng_state;
static uint64_t next(void) {
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  return rng_state * 0x2545F4914F6CDD1DULL;
}

int main(int argc, char **argv) {
  const double seconds = argc > 1 ? atof(argv[1]) : 5.0;
  rng_state = argc > 2 ? strtoull(argv[2], NULL, 10) : 0x9E3779B97F4A7C15ULL;
  if (rng_state == 0) rng_state = 1;
  static uint8_t input[4096];
  struct timespec t0, t;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  unsigned long long inputs = 0;
  double elapsed = 0.0;
  do {
    size_t size = 1 + next() % sizeof input;
    for (size_t i = 0; i < size; ++i) input[i] = (uint8_t)(next() >> 56);
    run_input(input, size);
    ++inputs;
    clock_gettime(CLOCK_MONOTONIC, &t);
    elapsed = (double)(t.tv_sec - t0.tv_sec) + 1e-9 * (double)(t.tv_nsec - t0.tv_nsec);
  } while (elapsed < seconds);
  printf("fuzz_abi: %llu inputs, %llu calls (%llu refused) in %.1f s, no crash\n", inputs, calls,
         refused, elapsed);
  printf("statuses:");
  for (int i = 0; i <= PHRI_STATUS_INTERNAL; ++i) printf(" %s=%llu", phri_status_name(i), histogram[i]);
  printf("\n");
  return 0;
}
#endif
