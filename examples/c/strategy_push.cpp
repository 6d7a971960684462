// strategy_push.cpp: phri's controller with a reaction, in a 1 kHz loop against the exact
// plant, from C++.
//
// A 3-link arm of uniform rods (0.5, 0.4, 0.3 m; 8, 3, 1.5 kg) under gravity holds the pose
// q = (0.2, 0.6, -0.4) rad with the paper's motor limits. A hand pushes link 2 with
// (6, -8) N, 0.2 m along it, from t = 0.5 s to 1.5 s. The momentum observer detects and
// isolates the contact; the paper's reaction strategy (K_C at 80 % of its stability bound, the
// default) yields to the push while it lasts and returns to the pose after it.
//
// The phri handles are owned by std::unique_ptr with phri's destroy functions, and a failed
// call throws (outside the loop's success path nothing allocates).
//
// Build (from the repository root, after `cargo build --release -p phri-c`):
//   c++ -std=c++17 -O2 -Icrates/phri-c/include examples/c/strategy_push.cpp
//       target/release/libphri_c.a -lpthread -ldl -o strategy_push
// Run: ./strategy_push [--csv]
#include <array>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

#include "phri.h"

namespace {

// A failed phri call as an exception carrying phri's message.
void check(PhriStatus status, const char *what) {
  if (status != PHRI_STATUS_OK) {
    throw std::runtime_error(std::string(what) + ": " + phri_status_name(status) + ": " +
                             phri_last_error_message());
  }
}

// unique_ptr deleters: phri's destroy functions take the handle's address.
struct Deleter {
  void operator()(PhriArm *p) const { phri_arm_destroy(&p); }
  void operator()(PhriController *p) const { phri_controller_destroy(&p); }
  void operator()(PhriPlant *p) const { phri_plant_destroy(&p); }
};
template <class T> using Owned = std::unique_ptr<T, Deleter>;

template <class T, class F> Owned<T> make(F create, const char *what) {
  T *raw = nullptr;
  check(create(&raw), what);
  return Owned<T>(raw);
}

constexpr std::size_t N = 3;
constexpr int STEPS = 3000;
constexpr double DT = 1e-3;                    // s
constexpr double T_ON = 0.5, T_OFF = 1.5;      // s
using Vec = std::array<double, N>;

}  // namespace

int main(int argc, char **argv) try {
  const bool csv = argc > 1 && std::strcmp(argv[1], "--csv") == 0;
  const Vec lengths{0.5, 0.4, 0.3}, masses{8.0, 3.0, 1.5};
  const Vec q0{0.2, 0.6, -0.4}, zero{};

  auto arm = make<PhriArm>(
      [&](PhriArm **out) {
        return phri_arm_new_uniform_rods(lengths.data(), masses.data(), N, 9.81, out);
      },
      "arm");

  Vec limit{};
  check(phri_paper_torque_limit(N, limit.data()), "torque limit");
  const double threshold[] = {0.5};  // N·m, every joint
  PhriControllerOptions options{};   // zero: every setting at its default
  options.dt = phri_scalar(DT);
  options.residual = PHRI_RESIDUAL_MOMENTUM;
  options.threshold = phri_per_joint(threshold, 1);
  options.reaction = PHRI_REACTION_STRATEGY;
  options.torque_limit = phri_per_joint(limit.data(), N);
  auto ctl = make<PhriController>(
      [&](PhriController **out) { return phri_controller_new(arm.get(), &options, out); },
      "controller");
  check(phri_controller_set_reference(ctl.get(), q0.data(), nullptr, nullptr, N), "reference");

  auto plant = make<PhriPlant>(
      [&](PhriPlant **out) { return phri_plant_new(arm.get(), DT, PHRI_INTEGRATOR_RK4, out); },
      "plant");
  check(phri_plant_set_state(plant.get(), q0.data(), zero.data(), N), "plant state");
  check(phri_controller_reset(ctl.get(), q0.data(), zero.data(), N), "reset");

  const PhriPointForce hand{2, 0.2, {6.0, -8.0}};
  Vec q{}, qd{}, tau{}, r{}, qref{};
  PhriDetection det{};
  PhriEstimate est{};
  double detected_at = -1.0, released_at = -1.0, max_yield = 0.0;
  if (csv) {
    std::puts("t,tau0,tau1,tau2,r0,r1,r2,qref0,qref1,qref2,active,link,fx,fy,distance,valid");
  }
  for (int k = 0; k < STEPS; ++k) {
    const double t = k * DT;
    check(phri_plant_state(plant.get(), q.data(), qd.data(), N), "measure");
    check(phri_controller_step(ctl.get(), q.data(), qd.data(), N, tau.data()), "step");
    const bool pushing = t >= T_ON && t < T_OFF;
    check(phri_plant_step(plant.get(), tau.data(), N, pushing ? &hand : nullptr), "plant step");

    check(phri_controller_signal(ctl.get(), PHRI_SIGNAL_MOMENTUM_RESIDUAL, r.data(), N), "r");
    check(phri_controller_signal(ctl.get(), PHRI_SIGNAL_REFERENCE, qref.data(), N), "q_ref");
    check(phri_controller_detection(ctl.get(), &det), "detection");
    check(phri_controller_estimate(ctl.get(), &est), "estimate");
    if (det.active && detected_at < 0.0) detected_at = t;
    if (!det.active && detected_at >= 0.0 && released_at < 0.0) released_at = t;
    for (std::size_t i = 0; i < N; ++i) {
      const double yield = qref[i] - q0[i];
      if (yield * yield > max_yield * max_yield) max_yield = yield;
    }
    if (csv) {
      std::printf("%.17g", t);
      for (const Vec *v : {&tau, &r, &qref}) {
        for (double x : *v) std::printf(",%.17g", x);
      }
      std::printf(",%d,%lld,%.17g,%.17g,%.17g,%d\n", det.active, static_cast<long long>(det.link),
                  est.force[0], est.force[1], est.distance, est.valid);
    }
  }
  if (!csv) {
    std::printf("hand on link 2 at 0.2 m with (6, -8) N from %.1f s to %.1f s\n", T_ON, T_OFF);
    std::printf("detected at t = %.3f s, released at t = %.3f s\n", detected_at, released_at);
    std::printf("the reaction moved the reference by up to %.4f rad; final q = (%.4f, %.4f, "
                "%.4f) rad\n",
                max_yield, q[0], q[1], q[2]);
  }
  return 0;
} catch (const std::exception &e) {
  std::fprintf(stderr, "%s\n", e.what());
  return 1;
}
