// Walker walk: a planar biped must stand tall and upright and walk forward
// at 1 m/s or more.

#include <cmath>

#include "rltsc_sim/tolerance.h"
#include "tasks/tasks.h"

namespace rltsc_sim::tasks {
namespace {

constexpr double kStandHeight = 1.2;  // m, torso
constexpr double kWalkSpeed = 1.0;    // m/s

class WalkerWalk : public Task {
 public:
  explicit WalkerWalk(const Physics& physics)
      : torso_(physics.body_id("torso")), speed_sensor_(physics.sensor_id("torso_subtreelinvel")) {
    for (const char* name :
         {"torso", "right_thigh", "right_leg", "right_foot", "left_thigh", "left_leg", "left_foot"}) {
      observed_bodies_.push_back(physics.body_id(name));
    }
  }

  void initialize_episode(Physics& physics, Random& random) const override {
    // Limited joints anywhere in their range, unlimited hinges (rooty) in
    // [-pi, pi]; the root slides stay at 0.
    const mjModel* model = physics.model();
    for (int joint = 0; joint < model->njnt; ++joint) {
      if (model->jnt_limited[joint]) {
        physics.set_joint_position(joint, uniform_in_range(physics, random, joint));
      } else if (model->jnt_type[joint] == mjJNT_HINGE) {
        physics.set_joint_position(joint, random.uniform(-M_PI, M_PI));
      }
    }
  }

  double reward(const Physics& physics) const override {
    const double standing = tolerance(torso_height(physics), kStandHeight, INFINITY, kStandHeight / 2);
    const double upright = (1.0 + body_orientation(physics, torso_)[8]) / 2.0;
    const double stand_reward = (3.0 * standing + upright) / 4.0;
    const double move_reward =
        tolerance(forward_speed(physics), kWalkSpeed, INFINITY, kWalkSpeed / 2, Sigmoid::kLinear, 0.5);
    return stand_reward * (5.0 * move_reward + 1.0) / 6.0;
  }

  std::vector<double> state_observation(const Physics& physics) const override {
    std::vector<double> observation;
    for (int body : observed_bodies_) {
      const double* xmat = body_orientation(physics, body);
      observation.push_back(xmat[0]);  // xx
      observation.push_back(xmat[2]);  // xz
    }
    observation.push_back(torso_height(physics));
    const mjData* data = physics.data();
    observation.insert(observation.end(), data->qvel, data->qvel + physics.model()->nv);
    return observation;
  }

 private:
  double torso_height(const Physics& physics) const { return physics.data()->xpos[3 * torso_ + 2]; }
  double forward_speed(const Physics& physics) const {
    return physics.data()->sensordata[physics.model()->sensor_adr[speed_sensor_]];
  }

  int torso_, speed_sensor_;
  std::vector<int> observed_bodies_;
};

}  // namespace

TaskInfo walker_walk() {
  // name, MJCF file, control timestep (s), action repeat (the pixel-RL
  // literature's), state dim, factory
  return registered_task(
      "walker_walk", "walker.xml", 0.025, 2, 24,
      [](const Physics& physics) -> std::unique_ptr<Task> { return std::make_unique<WalkerWalk>(physics); });
}

}  // namespace rltsc_sim::tasks
