// Finger spin: a two-link planar finger must flick a free hinged spinner so
// that it turns fast (clockwise seen from the camera).

#include <cmath>
#include <stdexcept>

#include "tasks/tasks.h"

namespace rltsc_sim::tasks {
namespace {

constexpr double kSpinVelocity = -15.0;  // rad/s the spinner must reach

class FingerSpin : public Task {
 public:
  explicit FingerSpin(const Physics& physics)
      : proximal_(physics.joint_id("proximal")),
        distal_(physics.joint_id("distal")),
        hinge_(physics.joint_id("hinge")),
        tip_(physics.site_id("tip")),
        target_(physics.site_id("target")),
        spinner_(physics.body_id("spinner")),
        touch_top_(physics.sensor_id("touchtop")),
        touch_bottom_(physics.sensor_id("touchbottom")) {}

  void initialize_episode(Physics& physics, Random& random) const override {
    mjModel* model = physics.model();
    model->site_rgba[4 * tip_ + 3] = 0;
    model->site_rgba[4 * target_ + 3] = 0;
    model->dof_damping[model->jnt_dofadr[hinge_]] = 0.03;
    for (int attempt = 0; attempt < kMaxResetTries; ++attempt) {
      physics.set_joint_position(proximal_, uniform_in_range(physics, random, proximal_));
      physics.set_joint_position(distal_, uniform_in_range(physics, random, distal_));
      physics.set_joint_position(hinge_, random.uniform(-M_PI, M_PI));
      physics.forward_without_actuation();
      if (physics.contact_count() == 0) return;
    }
    throw std::runtime_error("finger_spin: no contact-free start found in 1000 tries");
  }

  double reward(const Physics& physics) const override {
    return physics.joint_velocity(hinge_) <= kSpinVelocity ? 1.0 : 0.0;
  }

  std::vector<double> state_observation(const Physics& physics) const override {
    const mjData* data = physics.data();
    const double* tip = data->site_xpos + 3 * tip_;
    const double* spinner = data->xpos + 3 * spinner_;
    const double* touch = data->sensordata;
    const mjModel* model = physics.model();
    return {physics.joint_position(proximal_),
            physics.joint_position(distal_),
            tip[0] - spinner[0],
            tip[2] - spinner[2],
            physics.joint_velocity(proximal_),
            physics.joint_velocity(distal_),
            physics.joint_velocity(hinge_),
            std::log1p(touch[model->sensor_adr[touch_top_]]),
            std::log1p(touch[model->sensor_adr[touch_bottom_]])};
  }

 private:
  int proximal_, distal_, hinge_, tip_, target_, spinner_, touch_top_, touch_bottom_;
};

}  // namespace

TaskInfo finger_spin() {
  // name, MJCF file, control timestep (s), action repeat (the pixel-RL
  // literature's), state dim, factory
  return registered_task(
      "finger_spin", "finger.xml", 0.02, 2, 9,
      [](const Physics& physics) -> std::unique_ptr<Task> { return std::make_unique<FingerSpin>(physics); });
}

}  // namespace rltsc_sim::tasks
