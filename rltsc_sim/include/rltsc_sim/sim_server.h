#pragma once

// The simulator's services and command handling without a node handle:
// ROS requests in, responses out, and what happened (episodes started,
// steps taken, episodes ended) reported to a Listener. rltsc_sim_node
// publishes what the listener hears; the request fuzzer (fuzz/) drives
// this same code from bytes.

#include <rltsc_msgs/EpisodeSummary.h>
#include <rltsc_msgs/GetSpec.h>
#include <rltsc_msgs/GetState.h>
#include <rltsc_msgs/LoadTask.h>
#include <rltsc_msgs/Reset.h>
#include <rltsc_msgs/SetState.h>
#include <rltsc_msgs/Step.h>

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/ros_conversions.h"

namespace rltsc_sim {

struct SimServerConfig {
  EnvironmentConfig env;
  std::int64_t seed = 0;          ///< seed of the first reset (and of free-run episodes: seed + n)
  bool free_run = false;          ///< ~mode free_run: no step service, commands held per tick
  double lockstep_timeout = 1.0;  ///< s after a service call during which commands are ignored
  std::string frame_prefix;       ///< tf prefix, for several simulators
  /// free_run: wall seconds without a command after which the safe action is
  /// applied instead of the last one; 0: two agent steps at realtime_factor.
  double command_timeout = 0;
  double realtime_factor = 1.0;     ///< free_run: sim seconds per wall second
  std::vector<double> safe_action;  ///< free_run: applied without a recent command; empty: zeros
  /// What an earlier incarnation of this simulator published last (a
  /// respawned node reads it back): time and episode ids go on after it.
  struct Published {
    double time = 0;               ///< s, the latest stamp
    std::int64_t episode_id = -1;  ///< the latest episode id
  };
  std::optional<Published> continue_after;
};

class SimServer {
 public:
  /// What a node publishes. Called in the order things happen.
  class Listener {
   public:
    virtual ~Listener() = default;
    /// `new_model`: the first episode since a model was loaded.
    virtual void episode_started(const Environment& env, const TimeStep& first,
                                 std::optional<std::uint64_t> seed, bool new_model) = 0;
    virtual void stepped(const Environment& env, const TimeStep& step, const std::vector<double>& action) = 0;
    virtual void episode_ended(const rltsc_msgs::EpisodeSummary& summary) = 0;
  };

  /// Loads config.env; a task that does not load leaves the server up
  /// without one (every request then says why). No episode starts yet.
  SimServer(SimServerConfig config, Listener& listener);

  /// The first episode (seed config.seed), once the listener can publish.
  void start();

  // The services. Each returns true (the call is answered) and puts any
  // failure in res.success / res.message; the server keeps serving.
  bool step(rltsc_msgs::Step::Request& req, rltsc_msgs::Step::Response& res);
  bool reset(rltsc_msgs::Reset::Request& req, rltsc_msgs::Reset::Response& res);
  bool load_task(rltsc_msgs::LoadTask::Request& req, rltsc_msgs::LoadTask::Response& res);
  bool get_spec(rltsc_msgs::GetSpec::Request& req, rltsc_msgs::GetSpec::Response& res);
  bool get_state(rltsc_msgs::GetState::Request& req, rltsc_msgs::GetState::Response& res);
  bool set_state(rltsc_msgs::SetState::Request& req, rltsc_msgs::SetState::Response& res);
  /// Free run: stops or restarts the clock. Returns what the node reports.
  std::string pause(bool paused);

  /// A command topic message. Lockstep: one step unless a service call came
  /// within lockstep_timeout; free run: held from the next tick on.
  /// Errors are returned (the node logs them, throttled). The command is in
  /// the robot's units, as a deployed policy publishes it: a task with a
  /// command map (TaskInfo::command_scale) is stepped with its inverse.
  std::optional<std::string> command(const std::vector<double>& robot_command);
  std::vector<double> action_of_command(const std::vector<double>& command) const;
  /// A load_task request's task file text and compiled model as a task;
  /// TaskFileError (or std::runtime_error) naming the problem.
  TaskInfo received_task(const rltsc_msgs::LoadTask::Request& req);
  static void check_model_apart(const std::string& model_path);
  /// Free run: one agent step with the held command, or the safe action
  /// (before the first command, once none has come for command_timeout_s(),
  /// and zeros instead of a bad one); an episode's end starts the next.
  std::optional<std::string> free_run_tick();
  /// Simulated seconds of one agent step of the loaded task (action repeat x
  /// control timestep); 0.01 while no task is loaded.
  double agent_step_seconds() const;
  /// Free run: the command timeout in wall seconds (config.command_timeout,
  /// or two agent steps of the loaded task at the realtime factor).
  double command_timeout_s() const;
  /// Free run: whether the last tick applied the safe action because the
  /// commands had stopped (not before the first one).
  bool commands_timed_out() const { return commands_timed_out_; }
  /// Wall seconds since the last command (infinity before the first).
  double seconds_since_command() const;
  /// Free run: ticks that applied the safe action, since the node started.
  std::int64_t forced_steps_total() const { return forced_steps_total_; }

  /// The running environment; null while no task is loaded.
  const Environment* environment() const { return env_.get(); }
  const SimServerConfig& config() const { return config_; }
  /// The camera's optical frame of the loaded model ("" without one).
  std::string camera_frame() const;
  const FrameNames& frame_names() const { return names_; }
  bool paused() const { return paused_; }
  /// Why no task is loaded (while none is); the latest failed load.
  const std::string& load_error() const { return load_error_; }
  const std::string& last_load_error() const { return last_load_error_; }
  std::int64_t episode_id() const { return current_.episode_id; }
  /// The latest stamp and episode id this server has handed out (or the
  /// config's continue_after): what a respawn continues after.
  SimServerConfig::Published last_published() const { return last_published_; }
  std::int64_t steps_in_episode() const { return current_.steps; }

 private:
  int received_models_ = 0;  ///< compiled models received by load_task, for their file names
  /// The running episode's score, for its summary.
  struct EpisodeScore {
    std::int64_t episode_id = -1, seed = -1, steps = 0;
    double episode_return = 0;
    std::int64_t commands_received = 0, held_steps = 0, forced_steps = 0;
  };
  using Clock = std::chrono::steady_clock;

  std::optional<std::string> load(const EnvironmentConfig& env_config);
  template <typename Response>
  bool have_env(Response& res);
  template <typename Response, typename Body>
  bool answer(Response& res, Body body);
  TimeStep start_episode(std::optional<std::uint64_t> seed);
  TimeStep advance(const std::vector<double>& action);
  /// `step` as published: time and episode id shifted to run on from what
  /// was published before (another model, a restored state, a respawn).
  TimeStep published(TimeStep step);
  /// After a load or a restore: the offsets that keep published time
  /// increasing and episode ids new. `env_time`: the environment's clock
  /// now; `next_episode`: the environment's id of its next new episode.
  void continue_numbering(double env_time, std::int64_t next_episode);
  std::uint64_t next_free_run_seed() const;

  SimServerConfig config_;
  Listener& listener_;
  FrameNames names_;
  std::unique_ptr<Environment> env_;
  std::string load_error_, last_load_error_;
  Clock::time_point last_service_call_{};
  EpisodeScore current_;
  bool new_model_ = true;               ///< no episode started since the last load
  std::vector<double> latest_command_;  ///< free_run: held until the next command
  bool fresh_command_ = false;          ///< free_run: a command came since the last tick
  std::optional<Clock::time_point> last_command_at_;
  bool commands_timed_out_ = false;
  std::int64_t forced_steps_total_ = 0;
  std::vector<double> safe_action_;  ///< config.safe_action checked against the loaded task, or zeros
  // The environment's own clock and episode ids restart with a new model
  // and jump with a restored state; what is published does not go back.
  double time_offset_ = 0;
  std::int64_t episode_offset_ = 0;
  SimServerConfig::Published last_published_;
  bool paused_ = false;
};

}  // namespace rltsc_sim
