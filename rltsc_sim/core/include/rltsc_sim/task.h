#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rltsc_sim/physics.h"
#include "rltsc_sim/random.h"

namespace rltsc_sim {

/// What distinguishes one benchmark task from another: how an episode
/// starts, what it rewards and what its physical-state observation is.
/// Tasks hold no mutable state of their own: everything that changes lives in
/// mjData, so saving mjData saves the task.
class Task {
 public:
  virtual ~Task() = default;

  /// Randomises the initial state. Called after mj_resetData and a forward
  /// pass, and followed by another forward pass (both without actuation).
  virtual void initialize_episode(Physics& physics, Random& random) const = 0;

  /// Reward in [0, 1] for the current state; ctrl holds the last action.
  virtual double reward(const Physics& physics) const = 0;

  /// The physical-state observation (what sac_state learns from).
  virtual std::vector<double> state_observation(const Physics& physics) const = 0;
};

/// A registered task: its name, model file and timing.
struct TaskInfo {
  std::string name;           ///< e.g. "cartpole_swingup"
  std::string mjcf_file;      ///< file name inside the MJCF folder
  double control_timestep;    ///< seconds per control step
  int default_action_repeat;  ///< pixel-RL literature's action repeat
  int state_dim;              ///< length of state_observation()
  std::function<std::unique_ptr<Task>(const Physics&)> make;
};

/// All registered tasks, in a fixed order.
const std::vector<TaskInfo>& registered_tasks();

/// Throws std::invalid_argument naming `name` and the known tasks.
const TaskInfo& find_task(const std::string& name);

}  // namespace rltsc_sim
