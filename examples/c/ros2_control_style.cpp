// ros2_control_style.cpp: phri's cycle inside a controller shaped like a ros2_control
// `controller_interface::ControllerInterface`, with no ROS dependency.
//
// `PhriCollisionController` has the life cycle and the methods a ros2_control controller has:
// on_init (declare parameters), command_interface_configuration and
// state_interface_configuration (which joint interfaces it claims), on_configure (create
// everything, the only place that allocates), on_activate (hold the current pose, start the
// observer there), update (one tick: read the loaned state interfaces, step, write the loaned
// command interfaces; allocates nothing and takes no lock), on_deactivate. The few
// ros2_control types it uses are stood in for by minimal structs in namespace `ros2_control`
// below, with the same names and member functions, so that moving the class into a real
// controller package is a matter of deleting them and including
// <controller_interface/controller_interface.hpp>.
//
// main() plays the controller manager and the hardware: phri's exact plant (the default
// two-link robot, horizontal plane) behind the state and command interfaces at 1 kHz, holding
// q = (0, 0.6) rad, with a 10 N push normal to link 1, 0.3 m along it, from t = 0.5 s. The
// settings are those of hold_push.c, so the two print the same ticks.
//
// Build (from the repository root, after `cargo build --release -p phri-c`):
//   c++ -std=c++17 -O2 -Icrates/phri-c/include examples/c/ros2_control_style.cpp
//       target/release/libphri_c.a -lpthread -ldl -o ros2_control_style
// Run: ./ros2_control_style [--csv]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "phri.h"

// ---- Stand-ins for the ros2_control and rclcpp_lifecycle types the controller uses. ----------
namespace ros2_control {

enum class return_type { OK, ERROR };
enum class CallbackReturn { SUCCESS, FAILURE, ERROR };
enum class interface_configuration_type { ALL, INDIVIDUAL, NONE };

struct InterfaceConfiguration {
  interface_configuration_type type;
  std::vector<std::string> names;  // "<joint>/<interface>", e.g. "joint0/effort"
};

struct State {};  // rclcpp_lifecycle::State: the life-cycle state being left
struct Time {
  double seconds;
};
struct Duration {
  double seconds;
};

// A hardware interface lent to the controller by the controller manager: a name and a value
// owned by the hardware.
class LoanedStateInterface {
 public:
  LoanedStateInterface(std::string name, const double *value)
      : name_(std::move(name)), value_(value) {}
  const std::string &get_name() const { return name_; }
  double get_value() const { return *value_; }

 private:
  std::string name_;
  const double *value_;
};

class LoanedCommandInterface {
 public:
  LoanedCommandInterface(std::string name, double *value)
      : name_(std::move(name)), value_(value) {}
  const std::string &get_name() const { return name_; }
  bool set_value(double v) {
    *value_ = v;
    return true;
  }

 private:
  std::string name_;
  double *value_;
};

}  // namespace ros2_control

namespace {

using ros2_control::CallbackReturn;
using ros2_control::return_type;

struct Deleter {
  void operator()(PhriArm *p) const { phri_arm_destroy(&p); }
  void operator()(PhriController *p) const { phri_controller_destroy(&p); }
  void operator()(PhriPlant *p) const { phri_plant_destroy(&p); }
};
template <class T> using Owned = std::unique_ptr<T, Deleter>;

// Logs a failed phri call with phri's message (outside update: update must not allocate).
bool ok(PhriStatus status, const char *what) {
  if (status != PHRI_STATUS_OK) {
    std::fprintf(stderr, "%s: %s: %s\n", what, phri_status_name(status),
                 phri_last_error_message());
    return false;
  }
  return true;
}

// ---- The controller. ---------------------------------------------------------------------
// Claims "<joint>/position" and "<joint>/velocity" of every joint as state, "<joint>/effort"
// as command; holds the pose it was activated at and reports collisions.
class PhriCollisionController {
 public:
  // Parameters, declared in on_init (a ROS controller reads them from its node).
  struct Params {
    std::vector<std::string> joints{"joint0", "joint1"};
    double threshold = 0.2;  // N·m, every joint
    PhriReaction reaction = PHRI_REACTION_NONE;
    double dt = 1e-3;  // s: the controller manager's update period
  };

  CallbackReturn on_init() {
    params_ = Params{};
    return CallbackReturn::SUCCESS;
  }

  ros2_control::InterfaceConfiguration command_interface_configuration() const {
    ros2_control::InterfaceConfiguration c{ros2_control::interface_configuration_type::INDIVIDUAL,
                                           {}};
    for (const auto &j : params_.joints) c.names.push_back(j + "/effort");
    return c;
  }

  ros2_control::InterfaceConfiguration state_interface_configuration() const {
    ros2_control::InterfaceConfiguration c{ros2_control::interface_configuration_type::INDIVIDUAL,
                                           {}};
    for (const auto &j : params_.joints) {
      c.names.push_back(j + "/position");
      c.names.push_back(j + "/velocity");
    }
    return c;
  }

  // Creates the model and the cycle and sizes every buffer: all allocation happens here.
  CallbackReturn on_configure(const ros2_control::State &) {
    PhriArm *arm = nullptr;
    if (!ok(phri_arm_new_default(&arm), "arm")) return CallbackReturn::ERROR;
    Owned<PhriArm> owned_arm(arm);
    size_t n = 0;
    if (!ok(phri_arm_n(arm, &n), "arm") || n != params_.joints.size()) {
      std::fprintf(stderr, "the model has %zu joints, the parameters name %zu\n", n,
                   params_.joints.size());
      return CallbackReturn::ERROR;
    }
    const double threshold[] = {params_.threshold};
    PhriControllerOptions options = phri_controller_options_default();
    options.dt = phri_scalar(params_.dt);
    options.residual = PHRI_RESIDUAL_MOMENTUM;
    options.threshold = phri_per_joint(threshold, 1);
    options.reaction = params_.reaction;
    PhriController *ctl = nullptr;
    if (!ok(phri_controller_new(arm, &options, &ctl), "controller")) {
      return CallbackReturn::ERROR;
    }
    ctl_.reset(ctl);
    q_.assign(n, 0.0);
    qd_.assign(n, 0.0);
    tau_.assign(n, 0.0);
    return CallbackReturn::SUCCESS;
  }

  // The interfaces are lent by the controller manager between on_activate and on_deactivate,
  // in the order of the configurations above.
  void assign_interfaces(std::vector<ros2_control::LoanedCommandInterface> command,
                         std::vector<ros2_control::LoanedStateInterface> state) {
    command_interfaces_ = std::move(command);
    state_interfaces_ = std::move(state);
  }

  // Holds the current pose and starts the observer at the current state (no bump).
  CallbackReturn on_activate(const ros2_control::State &) {
    read_state();
    const size_t n = q_.size();
    if (!ok(phri_controller_set_reference(ctl_.get(), q_.data(), nullptr, nullptr, n),
            "reference") ||
        !ok(phri_controller_reset(ctl_.get(), q_.data(), qd_.data(), n), "reset")) {
      return CallbackReturn::ERROR;
    }
    return CallbackReturn::SUCCESS;
  }

  // One control period. No allocation, no lock, no system call; a refused step (a state that
  // is not finite, say) commands zero torque and reports an error to the controller manager.
  return_type update(const ros2_control::Time &, const ros2_control::Duration &) {
    read_state();
    const size_t n = q_.size();
    if (phri_controller_step(ctl_.get(), q_.data(), qd_.data(), n, tau_.data()) !=
        PHRI_STATUS_OK) {
      for (auto &c : command_interfaces_) c.set_value(0.0);
      return return_type::ERROR;
    }
    for (size_t i = 0; i < n; ++i) command_interfaces_[i].set_value(tau_[i]);
    phri_controller_detection(ctl_.get(), &detection_);
    return return_type::OK;
  }

  CallbackReturn on_deactivate(const ros2_control::State &) {
    for (auto &c : command_interfaces_) c.set_value(0.0);
    command_interfaces_.clear();
    state_interfaces_.clear();
    return CallbackReturn::SUCCESS;
  }

  // What the last update found (a ROS controller would publish it from a real-time publisher).
  const PhriDetection &detection() const { return detection_; }
  const std::vector<double> &command() const { return tau_; }

 private:
  void read_state() {
    for (size_t i = 0; i < q_.size(); ++i) {
      q_[i] = state_interfaces_[2 * i].get_value();
      qd_[i] = state_interfaces_[2 * i + 1].get_value();
    }
  }

  Params params_;
  Owned<PhriController> ctl_;
  std::vector<double> q_, qd_, tau_;
  PhriDetection detection_{};
  std::vector<ros2_control::LoanedCommandInterface> command_interfaces_;
  std::vector<ros2_control::LoanedStateInterface> state_interfaces_;
};

}  // namespace

// ---- The controller manager and the hardware (phri's exact plant). ----------------------------
int main(int argc, char **argv) {
  const bool csv = argc > 1 && std::strcmp(argv[1], "--csv") == 0;
  constexpr size_t n = 2;
  constexpr double dt = 1e-3, t_on = 0.5;
  const double q0[n] = {0.0, 0.6}, qd0[n] = {0.0, 0.0};

  // The hardware: the plant, and the memory its interfaces expose.
  PhriArm *arm = nullptr;
  PhriPlant *raw_plant = nullptr;
  if (!ok(phri_arm_new_default(&arm), "arm") ||
      !ok(phri_plant_new(arm, dt, PHRI_INTEGRATOR_RK4, &raw_plant), "plant")) {
    return 1;
  }
  phri_arm_destroy(&arm);
  Owned<PhriPlant> plant(raw_plant);
  if (!ok(phri_plant_set_state(plant.get(), q0, qd0, n), "plant state")) return 1;
  double position[n], velocity[n], effort[n] = {0.0, 0.0};
  if (!ok(phri_plant_state(plant.get(), position, velocity, n), "plant state")) return 1;

  // The controller manager: load, configure, lend the interfaces it asks for, activate.
  PhriCollisionController controller;
  const ros2_control::State state{};
  if (controller.on_init() != CallbackReturn::SUCCESS ||
      controller.on_configure(state) != CallbackReturn::SUCCESS) {
    return 1;
  }
  std::vector<ros2_control::LoanedCommandInterface> command;
  std::vector<ros2_control::LoanedStateInterface> states;
  const auto commands = controller.command_interface_configuration().names;
  const auto wanted = controller.state_interface_configuration().names;
  for (size_t i = 0; i < n; ++i) {
    command.emplace_back(commands[i], &effort[i]);
    states.emplace_back(wanted[2 * i], &position[i]);
    states.emplace_back(wanted[2 * i + 1], &velocity[i]);
  }
  controller.assign_interfaces(std::move(command), std::move(states));
  if (controller.on_activate(state) != CallbackReturn::SUCCESS) return 1;

  // The push, in the base frame: normal to link 1 at the held pose (absolute angle 0.6 rad).
  const double theta = q0[0] + q0[1];
  const PhriPointForce push = {1, 0.3, {10.0 * std::sin(theta), -10.0 * std::cos(theta)}};
  double detected_at = -1.0;
  if (csv) std::puts("t,tau0,tau1,active,link");
  for (int k = 0; k < 2000; ++k) {
    const double t = k * dt;
    if (controller.update({t}, {dt}) != return_type::OK) {
      std::fprintf(stderr, "update failed at t = %.3f s: %s\n", t, phri_last_error_message());
      return 1;
    }
    // The hardware applies the commanded effort over the period and is read back.
    if (!ok(phri_plant_step(plant.get(), effort, n, t >= t_on ? &push : nullptr), "plant") ||
        !ok(phri_plant_state(plant.get(), position, velocity, n), "plant state")) {
      return 1;
    }
    const PhriDetection &d = controller.detection();
    if (d.active && detected_at < 0.0) detected_at = t;
    if (csv) {
      std::printf("%.17g,%.17g,%.17g,%d,%lld\n", t, controller.command()[0],
                  controller.command()[1], d.active, static_cast<long long>(d.link));
    }
  }
  controller.on_deactivate(state);
  if (!csv) {
    std::printf("claimed %s, %s; commands %s, %s\n", wanted[0].c_str(), wanted[1].c_str(),
                commands[0].c_str(), commands[1].c_str());
    std::printf("detected at t = %.3f s on link %lld\n", detected_at,
                static_cast<long long>(controller.detection().link));
  }
  return 0;
}
