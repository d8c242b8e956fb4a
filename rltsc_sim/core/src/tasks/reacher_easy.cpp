// Reacher (easy): a two-link planar arm must put its fingertip on a large
// target placed at random in the arena.

#include <array>
#include <cmath>

#include "tasks/tasks.h"

namespace rltsc_sim::tasks {
namespace {

constexpr double kTargetRadius = 0.05;  // the "easy" target
constexpr double kFingerRadius = 0.01;

class ReacherEasy : public Task {
 public:
  explicit ReacherEasy(const Physics& physics)
      : shoulder_(physics.joint_id("shoulder")),
        wrist_(physics.joint_id("wrist")),
        finger_(physics.body_id("finger")),
        target_mocap_(physics.model()->body_mocapid[physics.body_id("target")]) {}

  void initialize_episode(Physics& physics, Random& random) const override {
    physics.set_joint_position(shoulder_, random.uniform(-M_PI, M_PI));
    physics.set_joint_position(wrist_, uniform_in_range(physics, random, wrist_));
    const double angle = random.uniform(0, 2 * M_PI);
    const double radius = random.uniform(0.05, 0.20);
    // The target is a mocap body, so its position is part of mjData and is
    // saved and restored with the rest of the state.
    double* target = physics.data()->mocap_pos + 3 * target_mocap_;
    target[0] = radius * std::sin(angle);
    target[1] = radius * std::cos(angle);
  }

  double reward(const Physics& physics) const override {
    const auto offset = finger_to_target(physics);
    return std::hypot(offset[0], offset[1]) <= kTargetRadius + kFingerRadius ? 1.0 : 0.0;
  }

  std::vector<double> state_observation(const Physics& physics) const override {
    const auto offset = finger_to_target(physics);
    return {physics.joint_position(shoulder_), physics.joint_position(wrist_), offset[0], offset[1],
            physics.joint_velocity(shoulder_), physics.joint_velocity(wrist_)};
  }

 private:
  std::array<double, 2> finger_to_target(const Physics& physics) const {
    const double* target = physics.data()->mocap_pos + 3 * target_mocap_;
    const double* finger = physics.data()->xpos + 3 * finger_;
    return {target[0] - finger[0], target[1] - finger[1]};
  }

  int shoulder_, wrist_, finger_, target_mocap_;
};

}  // namespace

TaskInfo reacher_easy() {
  // name, MJCF file, control timestep (s), action repeat (the pixel-RL
  // literature's), state dim, factory
  return registered_task(
      "reacher_easy", "reacher.xml", 0.02, 4, 6,
      [](const Physics& physics) -> std::unique_ptr<Task> { return std::make_unique<ReacherEasy>(physics); });
}

}  // namespace rltsc_sim::tasks
