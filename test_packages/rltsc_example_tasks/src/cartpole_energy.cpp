// CartpoleEnergy: cartpole swing-up rewarded by the pole's mechanical
// energy, which a task file's terms cannot express (a square of a sum of a
// velocity term and a height term). An example of a task plugin.

#include <cmath>

#include "rltsc_sim/task_plugin.h"

namespace {

class CartpoleEnergy : public rltsc_sim::Task {
 public:
  explicit CartpoleEnergy(const rltsc_sim::Physics& physics)
      : slider_(physics.joint_id("slider")),
        hinge_(physics.joint_id("hinge_1")),
        pole_(physics.body_id("pole_1")) {}

  void initialize_episode(rltsc_sim::Physics& physics, rltsc_sim::Random& random) const override {
    physics.set_joint_position(slider_, random.uniform(-0.1, 0.1));
    physics.set_joint_position(hinge_, M_PI + random.uniform(-0.1, 0.1));
  }

  // 1 at the upright pole's energy at rest, falling off with the squared error.
  double reward(const rltsc_sim::Physics& physics) const override {
    const double error = energy(physics) - kUprightEnergy;
    return 1.0 / (1.0 + error * error);
  }

  std::vector<double> state_observation(const rltsc_sim::Physics& physics) const override {
    const double* pole = physics.data()->xmat + 9 * pole_;
    return {physics.joint_position(slider_), pole[8], pole[2], physics.joint_velocity(slider_),
            physics.joint_velocity(hinge_)};
  }

  // The cart has left its rail's middle third: end the episode.
  bool terminated(const rltsc_sim::Physics& physics) const override {
    return std::abs(physics.joint_position(slider_)) > 1.2;
  }

  /// Per unit pole mass and length: w^2 / 6 + g cos(theta) / 2 (a uniform
  /// rod about its end), so that upright at rest is g / 2.
  double energy(const rltsc_sim::Physics& physics) const {
    const double w = physics.joint_velocity(hinge_);
    const double cosine = physics.data()->xmat[9 * pole_ + 8];
    return w * w / 6.0 + kGravity * cosine / 2.0;
  }

  static constexpr double kGravity = 9.81;
  static constexpr double kUprightEnergy = kGravity / 2.0;

 private:
  int slider_, hinge_, pole_;
};

}  // namespace

RLTSC_TASK_PLUGIN(CartpoleEnergy)
