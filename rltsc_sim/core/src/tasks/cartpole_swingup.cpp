// Cartpole swing-up: a pole hinged on a cart starts hanging down and must be
// swung up and balanced, cart centred, with little control and motion.

#include <cmath>

#include "rltsc_sim/tolerance.h"
#include "tasks/tasks.h"

namespace rltsc_sim::tasks {
namespace {

class CartpoleSwingup : public Task {
 public:
  explicit CartpoleSwingup(const Physics& physics)
      : slider_(physics.joint_id("slider")),
        hinge_(physics.joint_id("hinge_1")),
        pole_(physics.body_id("pole_1")) {}

  void initialize_episode(Physics& physics, Random& random) const override {
    physics.set_joint_position(slider_, 0.01 * random.normal());
    physics.set_joint_position(hinge_, M_PI + 0.01 * random.normal());
    mjData* data = physics.data();
    for (int i = 0; i < physics.model()->nv; ++i) data->qvel[i] = 0.01 * random.normal();
  }

  double reward(const Physics& physics) const override {
    const double upright = (pole_cosine(physics) + 1.0) / 2.0;
    const double cart_position = physics.joint_position(slider_);
    const double centered = (1.0 + tolerance(cart_position, 0, 0, 2.0)) / 2.0;
    const double control = physics.data()->ctrl[0];
    const double small_control = (4.0 + tolerance(control, 0, 0, 1.0, Sigmoid::kQuadratic, 0.0)) / 5.0;
    const double angular_velocity = physics.joint_velocity(hinge_);
    const double small_velocity = (1.0 + tolerance(angular_velocity, 0, 0, 5.0)) / 2.0;
    return upright * centered * small_control * small_velocity;
  }

  std::vector<double> state_observation(const Physics& physics) const override {
    return {physics.joint_position(slider_), pole_cosine(physics), pole_sine(physics),
            physics.joint_velocity(slider_), physics.joint_velocity(hinge_)};
  }

 private:
  // The pole's z axis in world coordinates: zz is the cosine of its angle
  // from vertical, xz the sine.
  double pole_cosine(const Physics& physics) const { return body_orientation(physics, pole_)[8]; }
  double pole_sine(const Physics& physics) const { return body_orientation(physics, pole_)[2]; }

  int slider_, hinge_, pole_;
};

}  // namespace

TaskInfo cartpole_swingup() {
  // name, MJCF file, control timestep (s), action repeat (the pixel-RL
  // literature's), state dim, factory
  return registered_task("cartpole_swingup", "cartpole.xml", 0.01, 8, 5,
                         [](const Physics& physics) -> std::unique_ptr<Task> {
                           return std::make_unique<CartpoleSwingup>(physics);
                         });
}

}  // namespace rltsc_sim::tasks
