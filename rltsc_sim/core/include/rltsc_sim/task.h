#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "rltsc_sim/physics.h"
#include "rltsc_sim/random.h"
#include "rltsc_sim/randomization.h"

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

  /// True when the state ends the episode early, with discount 0 (a fall,
  /// a collision). None of the six suite tasks terminates.
  virtual bool terminated(const Physics& /*physics*/) const { return false; }

  /// How an action in [-1, 1]^n drives the model's actuators: action[k]
  /// sets ctrl[actuators[k]] = offset[k] + scale[k] * action[k]; actuators
  /// not listed stay at 0. The default drives every actuator over its
  /// ctrlrange (identity for the suite's [-1, 1] ranges).
  struct ActionMap {
    std::vector<int> actuators;
    std::vector<double> offset, scale;
    /// Drives `actuator` with the next action dimension over [low, high].
    void add(int actuator, double low, double high) {
      actuators.push_back(actuator);
      offset.push_back((low + high) / 2);
      scale.push_back((high - low) / 2);
    }
  };
  /// An actuator's ctrlrange, or [-1, 1] if it is not limited.
  static std::pair<double, double> ctrl_range(const mjModel* model, int actuator);
  virtual ActionMap action_map(const Physics& physics) const;
};

/// A task's facts: its name, model file and timing, and for a task file
/// where it came from.
struct TaskInfo {
  std::string name;           ///< e.g. "cartpole_swingup"
  std::string mjcf_file;      ///< file name inside the MJCF folder
  double control_timestep;    ///< seconds per control step
  int default_action_repeat;  ///< pixel-RL literature's action repeat
  int state_dim;              ///< length of state_observation()
  std::function<std::unique_ptr<Task>(const Physics&)> make;
  int episode_control_steps = 1000;       ///< control steps before the time limit
  std::string mjcf_path;                  ///< the model's full path; "" = mjcf_file in the MJCF folder
  std::string camera;                     ///< the task's camera ("" = the config's)
  int image_width = 0, image_height = 0;  ///< the task's image size (0 = the config's)
  int substeps = 0;                       ///< physics steps per control step (0 = from the timesteps)
  std::string file;                       ///< the task file it was loaded from ("" = registered)
  std::string file_text;                  ///< that file's YAML
  std::string digest;                     ///< task_file_digest of the file, its MJCF and assets
  std::string summary;                    ///< the file's terms, as describe_task prints them
  /// The robot's command units: command = offset + scale * action per
  /// dimension, what a deployed policy publishes and the free-running
  /// simulator takes. Empty: the action itself, in [-1, 1].
  std::vector<double> command_scale, command_offset;
  /// An episode whose return reaches this succeeded (NaN: the file sets none).
  double success_return = std::numeric_limits<double>::quiet_NaN();
  /// The task's randomisation defaults (its file's `randomize` block; off
  /// for the registered tasks, whose colour groups are the suite's palette);
  /// EnvironmentConfig::randomize overrides them key by key.
  Randomization randomize;
};

/// All registered tasks, in a fixed order.
const std::vector<TaskInfo>& registered_tasks();

/// Throws std::invalid_argument naming `name` and the known tasks.
const TaskInfo& find_task(const std::string& name);

}  // namespace rltsc_sim
