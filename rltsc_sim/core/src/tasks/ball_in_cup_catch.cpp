// Ball in cup (catch): a cup moved in the x-z plane must swing a ball tied
// to it by a string into itself.

#include <cmath>
#include <stdexcept>
#include <string>

#include "tasks/tasks.h"

namespace rltsc_sim::tasks {
namespace {

class BallInCupCatch : public Task {
 public:
  explicit BallInCupCatch(const Physics& physics)
      : ball_x_(physics.joint_id("ball_x")),
        ball_z_(physics.joint_id("ball_z")),
        ball_(physics.body_id("ball")),
        target_(physics.site_id("target")),
        ball_radius_(physics.model()->geom_size[3 * physics.geom_id("ball")]) {}

  void initialize_episode(Physics& physics, Random& random) const override {
    // Redrawn until the ball touches nothing. The suite sets no cap; a
    // model where it always touches would hang the reset (found by fuzz_mjcf).
    for (int attempt = 0; attempt < kMaxResetTries; ++attempt) {
      physics.set_joint_position(ball_x_, random.uniform(-0.2, 0.2));
      physics.set_joint_position(ball_z_, random.uniform(0.2, 0.5));
      physics.forward_without_actuation();
      if (physics.contact_count() == 0) return;
    }
    throw std::runtime_error("ball_in_cup_catch: no contact-free start found in " +
                             std::to_string(kMaxResetTries) + " tries");
  }

  double reward(const Physics& physics) const override {
    const mjData* data = physics.data();
    const double* target = data->site_xpos + 3 * target_;
    const double* ball = data->xpos + 3 * ball_;
    const double* half_size = physics.model()->site_size + 3 * target_;
    const bool in_x = std::abs(target[0] - ball[0]) < half_size[0] - ball_radius_;
    const bool in_z = std::abs(target[2] - ball[2]) < half_size[2] - ball_radius_;
    return in_x && in_z ? 1.0 : 0.0;
  }

  std::vector<double> state_observation(const Physics& physics) const override {
    const mjModel* model = physics.model();
    const mjData* data = physics.data();
    std::vector<double> observation(data->qpos, data->qpos + model->nq);
    observation.insert(observation.end(), data->qvel, data->qvel + model->nv);
    return observation;
  }

 private:
  int ball_x_, ball_z_, ball_, target_;
  double ball_radius_;
};

}  // namespace

TaskInfo ball_in_cup_catch() {
  // name, MJCF file, control timestep (s), action repeat (the pixel-RL
  // literature's), state dim, factory
  return registered_task("ball_in_cup_catch", "ball_in_cup.xml", 0.02, 4, 8,
                         [](const Physics& physics) -> std::unique_ptr<Task> {
                           return std::make_unique<BallInCupCatch>(physics);
                         });
}

}  // namespace rltsc_sim::tasks
