#pragma once

// Factories of the registered tasks (one file each) and small helpers they
// share. Internal to the core library.

#include <memory>

#include "rltsc_sim/physics.h"
#include "rltsc_sim/task.h"

namespace rltsc_sim::tasks {

std::unique_ptr<Task> make_cartpole_swingup(const Physics& physics);
std::unique_ptr<Task> make_finger_spin(const Physics& physics);
std::unique_ptr<Task> make_reacher_easy(const Physics& physics);
std::unique_ptr<Task> make_cheetah_run(const Physics& physics);
std::unique_ptr<Task> make_walker_walk(const Physics& physics);
std::unique_ptr<Task> make_ball_in_cup_catch(const Physics& physics);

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
