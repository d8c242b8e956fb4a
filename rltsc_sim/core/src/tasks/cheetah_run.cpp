// Cheetah run: a planar half-cheetah is rewarded for forward speed, linearly
// up to 10 m/s.

#include <algorithm>

#include "tasks/tasks.h"

namespace rltsc_sim::tasks {
namespace {

constexpr double kRunSpeed = 10.0;  // m/s for full reward
constexpr int kSettleSteps = 200;   // physics steps after the random pose

class CheetahRun : public Task {
 public:
  explicit CheetahRun(const Physics& physics) : speed_sensor_(physics.sensor_id("torso_subtreelinvel")) {}

  void initialize_episode(Physics& physics, Random& random) const override {
    const mjModel* model = physics.model();
    for (int joint = 0; joint < model->njnt; ++joint) {
      if (model->jnt_limited[joint]) {
        physics.set_joint_position(joint, uniform_in_range(physics, random, joint));
      }
    }
    // Let the random pose settle onto the ground so episodes start in contact.
    for (int i = 0; i < kSettleSteps; ++i) mj_step(model, physics.data());
    physics.data()->time = 0;
  }

  double reward(const Physics& physics) const override {
    return std::clamp(forward_speed(physics) / kRunSpeed, 0.0, 1.0);
  }

  std::vector<double> state_observation(const Physics& physics) const override {
    const mjModel* model = physics.model();
    const mjData* data = physics.data();
    std::vector<double> observation(data->qpos + 1, data->qpos + model->nq);  // without rootx
    observation.insert(observation.end(), data->qvel, data->qvel + model->nv);
    return observation;
  }

 private:
  double forward_speed(const Physics& physics) const {
    return physics.data()->sensordata[physics.model()->sensor_adr[speed_sensor_]];
  }

  int speed_sensor_;
};

}  // namespace

TaskInfo cheetah_run() {
  // name, MJCF file, control timestep (s), action repeat (the pixel-RL
  // literature's), state dim, factory
  return registered_task(
      "cheetah_run", "cheetah.xml", 0.01, 4, 17,
      [](const Physics& physics) -> std::unique_ptr<Task> { return std::make_unique<CheetahRun>(physics); });
}

}  // namespace rltsc_sim::tasks
