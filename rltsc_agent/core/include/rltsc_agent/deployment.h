#pragma once

// A trained policy acting on a world that runs on its own clock (a robot,
// a free-running simulator): observations arrive when they arrive, the
// policy is asked for an action when the controller needs one. ROS-free:
// times are seconds on whatever clock the caller uses.

#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rltsc_agent/config.h"
#include "rltsc_agent/environment_source.h"
#include "rltsc_agent/learner.h"

namespace rltsc_agent {

/// What to send while the newest observation is too old (or none came yet).
enum class StaleAction {
  kZero,  ///< the zero action (every task's actuators are at rest there)
  kHold,  ///< the last command sent (zero before the first and after a stop)
};
StaleAction parse_stale_action(const std::string& name);  ///< "zero" | "hold"

struct DeploymentConfig {
  double max_image_age = 0.5;  ///< s: older observations are stale
  /// s: an observation stamped further ahead of the clock than this is not
  /// acted on either (clock skew between hosts, a /clock that jumped back).
  double max_future = 0.05;
  StaleAction stale_action = StaleAction::kZero;
  /// Rate limit: a command differs from the previous one by at most this
  /// much in each dimension; 0: off. Stops (e-stop, disable, shutdown) are
  /// not limited: they are the zero command at once.
  double max_delta = 0;
  int input_width = 84;  ///< the frame size the policy was trained on (rltsc_train: 84)
  int input_height = 84;
  /// The robot's command units (command = offset + scale * action). Empty:
  /// the checkpoint's (its task file's `command`, or the action itself);
  /// given, they must be the checkpoint's: a policy commands what it trained for.
  std::vector<double> command_scale, command_offset;
};

enum class PolicyStatus {
  kActing,    ///< the action is the policy's, on a fresh observation
  kWaiting,   ///< no observation yet: the stale action
  kStale,     ///< the newest observation is older than max_image_age: the stale action
  kAhead,     ///< the newest observation is stamped over max_future ahead of the clock: the stale action
  kDisabled,  ///< acting is switched off: no action
  kEstopped,  ///< the e-stop is engaged: the zero action, not rate-limited
};
const char* to_string(PolicyStatus status);

struct PolicyDecision {
  PolicyStatus status = PolicyStatus::kWaiting;
  std::vector<double> action;   ///< in [-1, 1] (the learner's units); empty when disabled
  std::vector<double> command;  ///< the action in the robot's units: what is published
  double observation_age = -1;  ///< s; -1 without an observation
};

/// The deterministic policy of a checkpoint, with its own frame stack.
///
/// The stack advances once per act() call (the control rate), with the
/// newest frame at that moment; it restarts (the next frame fills it, as a
/// reset does) at construction, after restart(), after a stale spell and
/// after re-enabling, so frames from before a gap never mix with later ones.
class DeployedPolicy {
 public:
  /// Loads `run`'s learner on the CPU or the device its settings name.
  /// The task spec (action size and bounds, state size, control timestep)
  /// comes from the task the checkpoint's config names.
  DeployedPolicy(const CheckpointRun& run, DeploymentConfig config);

  const rltsc_sim::EnvironmentSpec& task_spec() const { return task_spec_; }
  const ResolvedConfig& run_config() const { return run_config_; }
  const DeploymentConfig& config() const { return config_; }
  bool pixels() const { return run_config_.agent.pixels(); }
  /// Seconds between actions at the trained control rate: control timestep
  /// x action repeat.
  double control_period() const;

  /// The newest camera frame, already of the input size (std::invalid_argument
  /// otherwise); `stamp`: when it was taken.
  void observe_frame(rltsc_sim::Image frame, double stamp);
  /// The newest state observation (sac_state checkpoints); std::invalid_argument
  /// for a wrong length or a non-finite value.
  void observe_state(std::vector<double> state, double stamp);
  /// A new episode whose first frame is stamped `from_stamp`: the stack
  /// restarts at the first frame stamped at or after it (frames of the old
  /// episode that arrive late are pushed as before); by default, at the next frame.
  void restart(double from_stamp = -std::numeric_limits<double>::infinity());
  /// The stamp of the newest observation (-infinity before the first).
  double newest_stamp() const { return newest_stamp_; }
  void set_enabled(bool enabled);
  bool enabled() const { return enabled_; }
  /// Engaged: every act() is the zero action until released; releasing
  /// restarts the frame stack, as re-enabling does.
  void set_estop(bool engaged);
  bool estopped() const { return estopped_; }
  /// What a stop sends: zeros in the robot's units, remembered (as the
  /// action that commands them) so that the rate limit ramps up from it.
  std::vector<double> stop_command();
  /// `action` in the robot's units: offset + scale * action; exactly 0
  /// where the action is the one that commands 0.
  std::vector<double> to_command(const std::vector<double>& action) const;
  const std::vector<double>& command_scale() const { return command_scale_; }
  const std::vector<double>& command_offset() const { return command_offset_; }

  /// The action at time `now`, clamped to the task's action bounds and then
  /// to max_delta of the last command.
  PolicyDecision act(double now);

 private:
  void resolve_command_map(const TrainConfig& trained);
  std::vector<double> stale_action() const;
  std::vector<double> clamp(const std::vector<float>& action) const;
  /// `action` moved at most max_delta from the last command; the result
  /// becomes the last command.
  std::vector<double> rate_limited(std::vector<double> action);

  ResolvedConfig run_config_;
  DeploymentConfig config_;
  rltsc_sim::EnvironmentSpec task_spec_;
  std::unique_ptr<Learner> learner_;
  FrameStack frames_;
  double restart_from_ = -std::numeric_limits<double>::infinity();  ///< pending restart; NaN: none
  bool enabled_ = true;
  bool estopped_ = false;
  std::optional<rltsc_sim::Image> newest_frame_;
  std::optional<std::vector<double>> newest_state_;
  double newest_stamp_ = -std::numeric_limits<double>::infinity();
  std::vector<double> last_command_;  ///< the last command sent, as an action (held by kHold)
  std::vector<double> command_scale_, command_offset_;
  std::vector<double> zero_command_action_;  ///< the action whose command is 0
};

}  // namespace rltsc_agent
