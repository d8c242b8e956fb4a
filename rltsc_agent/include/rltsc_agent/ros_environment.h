#pragma once

// An EnvironmentSource that is a simulator node (rltsc_sim_node) reached
// through its get_spec, reset and step services.

#include <ros/ros.h>

#include <atomic>
#include <string>

#include "rltsc_agent/environment_source.h"

namespace rltsc_agent {

class RosEnvironment : public EnvironmentSource {
 public:
  /// `ns`: the simulator's namespace (its services are <ns>/step, ...).
  /// Waits up to `timeout_s` for it; std::runtime_error naming `ns` if it
  /// does not come. While `give_up` is set (shutting down), calls fail at
  /// once instead of waiting for a simulator that is going away too.
  RosEnvironment(const std::string& ns, double timeout_s, const std::atomic<bool>& give_up);

  const rltsc_sim::EnvironmentSpec& spec() const override { return spec_; }
  rltsc_sim::TimeStep reset(std::optional<std::uint64_t> seed) override;
  /// A simulator that stops answering is waited for (timeout_s); when it is
  /// back the episode is gone: EpisodeInterrupted. Not back: runtime_error.
  /// An action it refuses: std::invalid_argument with its message.
  rltsc_sim::TimeStep step(const std::vector<double>& action) override;
  std::string name() const override { return ns_; }
  /// Makes the simulator load `task` (action_repeat 0: the task's default);
  /// std::runtime_error with the simulator's message if it cannot.
  void load_task(const std::string& task, int action_repeat);

 private:
  void connect();
  void wait_for_simulator(const std::string& why);

  std::string ns_;
  double timeout_s_;
  const std::atomic<bool>& give_up_;
  ros::NodeHandle node_;
  ros::ServiceClient step_client_, reset_client_;
  rltsc_sim::EnvironmentSpec spec_;
  std::int64_t episode_id_ = -1;
};

}  // namespace rltsc_agent
