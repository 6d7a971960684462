// consumer.cpp: a C++ program that uses the *installed* phri library, as a project outside
// the phri repository would (found by CMake's find_package(phri CONFIG) or pkg-config;
// check.sh builds it both ways and runs it). The same loop as consumer.c, with the handles
// owned by std::unique_ptr and the version checked at compile time as well.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

#include "phri.h"

static_assert(PHRI_VERSION_MAJOR > 0 || PHRI_VERSION_MINOR >= 1, "needs phri 0.1 or newer");

namespace {

void check(PhriStatus status, const char *what) {
  if (status != PHRI_STATUS_OK) {
    throw std::runtime_error(std::string(what) + ": " + phri_status_name(status) + ": " +
                             phri_last_error_message());
  }
}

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

}  // namespace

int main() try {
  const std::string header = std::to_string(PHRI_VERSION_MAJOR) + "." +
                             std::to_string(PHRI_VERSION_MINOR) + "." +
                             std::to_string(PHRI_VERSION_PATCH);
  if (header != phri_version()) {
    throw std::runtime_error("compiled against phri " + header + ", running with " +
                             phri_version());
  }
  constexpr std::size_t n = 2;
  constexpr double dt = 1e-3;
  const double q0[n] = {0.0, 0.6}, qd0[n] = {0.0, 0.0};
  auto arm = make<PhriArm>([](PhriArm **out) { return phri_arm_new_default(out); }, "arm");
  const double threshold[] = {0.2};
  PhriControllerOptions options{};
  options.residual = PHRI_RESIDUAL_MOMENTUM;
  options.threshold = phri_per_joint(threshold, 1);
  auto ctl = make<PhriController>(
      [&](PhriController **out) { return phri_controller_new(arm.get(), &options, out); },
      "controller");
  auto plant = make<PhriPlant>(
      [&](PhriPlant **out) { return phri_plant_new(arm.get(), dt, PHRI_INTEGRATOR_RK4, out); },
      "plant");
  check(phri_controller_set_reference(ctl.get(), q0, nullptr, nullptr, n), "reference");
  check(phri_controller_reset(ctl.get(), q0, qd0, n), "reset");
  check(phri_plant_set_state(plant.get(), q0, qd0, n), "plant state");
  const PhriPointForce push = {1, 0.3, {10.0 * std::sin(0.6), -10.0 * std::cos(0.6)}};
  double q[n], qd[n], tau[n], detected_at = -1.0;
  PhriDetection det{};
  for (int k = 0; k < 1000; ++k) {
    check(phri_plant_state(plant.get(), q, qd, n), "state");
    check(phri_controller_step(ctl.get(), q, qd, n, tau), "step");
    check(phri_plant_step(plant.get(), tau, n, k * dt >= 0.5 ? &push : nullptr), "plant step");
    check(phri_controller_detection(ctl.get(), &det), "detection");
    if (det.active && detected_at < 0.0) {
      detected_at = k * dt;
    }
  }
  if (detected_at < 0.0 || det.link != 1) {
    throw std::runtime_error("the push was not detected on link 1");
  }
  std::printf("C++: phri %s (header %s): push detected at t = %.3f s on link %lld\n",
              phri_version(), header.c_str(), detected_at, static_cast<long long>(det.link));
  return 0;
} catch (const std::exception &e) {
  std::fprintf(stderr, "%s\n", e.what());
  return 1;
}
