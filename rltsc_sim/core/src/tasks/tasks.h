#pragma once

// The registered tasks, each defined in its own file beside its class
// (facts and factory), and small helpers they share. Internal to the core
// library.

#include <functional>
#include <memory>
#include <string>
#include <utility>

#include "rltsc_sim/physics.h"
#include "rltsc_sim/task.h"

namespace rltsc_sim::tasks {

/// Redraws of a contact-free start before a reset gives up: a model of the
/// user's own (load_task) may have none, and a reset must not hang.
constexpr int kMaxResetTries = 1000;

/// A registered task's facts: name, MJCF file, control timestep (s), the
/// pixel-RL literature's action repeat, state dim, factory. The rest of
/// TaskInfo (task files' own) keeps its defaults.
inline TaskInfo registered_task(std::string name, std::string mjcf_file, double control_timestep,
                                int default_action_repeat, int state_dim,
                                std::function<std::unique_ptr<Task>(const Physics&)> make) {
  TaskInfo info{};
  info.name = std::move(name);
  info.mjcf_file = std::move(mjcf_file);
  info.control_timestep = control_timestep;
  info.default_action_repeat = default_action_repeat;
  info.state_dim = state_dim;
  info.make = std::move(make);
  return info;
}

TaskInfo cartpole_swingup();
TaskInfo finger_spin();
TaskInfo reacher_easy();
TaskInfo cheetah_run();
TaskInfo walker_walk();
TaskInfo ball_in_cup_catch();

/// Row-major 3x3 world orientation of a body (mjData::xmat).
inline const double* body_orientation(const Physics& physics, int body) {
  return physics.data()->xmat + 9 * body;
}

/// Uniform draw in a limited joint's range (radians or metres).
inline double uniform_in_range(const Physics& physics, Random& random, int joint) {
  const double* range = physics.model()->jnt_range + 2 * joint;
  return random.uniform(range[0], range[1]);
}

}  // namespace rltsc_sim::tasks
