// rltsc_sim_node: serves one simulated task over ROS. Two modes (~mode):
//   lockstep  (default) the simulation advances only through the step
//             service (learners); the command topic steps once per message
//             when no lockstep client is active (teleop, open loop);
//   free_run  the simulation advances on a wall-clock timer at
//             ~realtime_factor, like a robot: every tick applies the newest
//             command (zero-order hold, zeros before the first), publishes
//             the camera and a step_record, and an episode's end starts the
//             next with the next seed; the pause service stops the clock.
// In both: camera, camera_info, tf, joint_states, /clock, episode_start,
// step_record, episode_summary; services reset, load_task, get_spec,
// get_state, set_state (and step, lockstep only).
// All simulation logic is in the core library; this file only translates.

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_srvs/SetBool.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <cmath>
#include <deque>
#include <memory>
#include <optional>

#include "rltsc_msgs/EpisodeSummary.h"
#include "rltsc_msgs/GetSpec.h"
#include "rltsc_msgs/GetState.h"
#include "rltsc_msgs/LoadTask.h"
#include "rltsc_msgs/Reset.h"
#include "rltsc_msgs/SetState.h"
#include "rltsc_msgs/Step.h"
#include "rltsc_sim/environment.h"
#include "rltsc_sim/quote_input.h"
#include "rltsc_sim/ros_conversions.h"

namespace rltsc_sim {
namespace {

/// Everything the node reads from its private parameters, read once.
struct SimNodeConfig {
  EnvironmentConfig env;
  std::int64_t seed = 0;          ///< seed of the first reset
  bool publish_images = true;     ///< camera topics (only while subscribed)
  bool publish_clock = true;      ///< /clock from sim time
  std::string frame_prefix;       ///< tf prefix, for several simulators
  double lockstep_timeout = 1.0;  ///< s after a service call during which commands are ignored
  bool free_run = false;          ///< ~mode free_run
  double realtime_factor = 1.0;   ///< free_run: sim seconds per wall second
};

SimNodeConfig read_config(const ros::NodeHandle& params) {
  SimNodeConfig config;
  params.param<std::string>("task", config.env.task, config.env.task);
  params.param<std::string>("mjcf_path", config.env.mjcf_path, "");
  params.param("action_repeat", config.env.action_repeat, 0);
  params.param("frame_stack", config.env.frame_stack, config.env.frame_stack);
  params.param("image_width", config.env.image_width, config.env.image_width);
  params.param("image_height", config.env.image_height, config.env.image_height);
  params.param<std::string>("camera", config.env.camera, config.env.camera);
  std::string backend;
  params.param<std::string>("render_backend", backend, to_string(built_render_backend()));
  config.env.render_backend = parse_render_backend(backend);
  int seed = 0;
  params.param("seed", seed, 0);
  config.seed = seed;
  params.param("publish_images", config.publish_images, true);
  params.param("publish_clock", config.publish_clock, true);
  params.param<std::string>("frame_prefix", config.frame_prefix, "");
  params.param("lockstep_timeout", config.lockstep_timeout, 1.0);
  const std::string mode = params.param<std::string>("mode", "lockstep");
  if (mode != "lockstep" && mode != "free_run")
    throw std::invalid_argument("~mode '" + mode + "' is not lockstep or free_run");
  config.free_run = mode == "free_run";
  params.param("realtime_factor", config.realtime_factor, 1.0);
  if (!(config.realtime_factor > 0) || !std::isfinite(config.realtime_factor))
    throw std::invalid_argument("~realtime_factor must be a positive number");
  return config;
}

class SimNode {
 public:
  SimNode(ros::NodeHandle& node, ros::NodeHandle& params, SimNodeConfig config)
      : config_(std::move(config)), updater_(node, params) {
    names_.prefix = config_.frame_prefix;
    load(config_.env);
    updater_.setHardwareID("rltsc_sim");
    updater_.add("simulator", this, &SimNode::diagnose);
    diagnostics_timer_ =
        node.createWallTimer(ros::WallDuration(params.param("diagnostic_period", 1.0)),
                             [this](const ros::WallTimerEvent&) { updater_.force_update(); });
    // Queues deep enough for a recorder that falls a few hundred ms behind.
    image_pub_ = node.advertise<sensor_msgs::Image>("camera/image_raw", 50);
    info_pub_ = node.advertise<sensor_msgs::CameraInfo>("camera/camera_info", 50);
    joint_pub_ = node.advertise<sensor_msgs::JointState>("joint_states", 50);
    episode_pub_ = node.advertise<rltsc_msgs::EpisodeStart>("episode_start", 50);
    record_pub_ = node.advertise<rltsc_msgs::StepRecord>("step_record", 1000);
    summary_pub_ = node.advertise<rltsc_msgs::EpisodeSummary>("episode_summary", 50);
    if (config_.publish_clock) clock_pub_ = node.advertise<rosgraph_msgs::Clock>("/clock", 2);
    tf_pub_ = node.advertise<tf2_msgs::TFMessage>("/tf", 100);
    step_srv_ = node.advertiseService("step", &SimNode::on_step, this);
    reset_srv_ = node.advertiseService("reset", &SimNode::on_reset, this);
    load_srv_ = node.advertiseService("load_task", &SimNode::on_load_task, this);
    spec_srv_ = node.advertiseService("get_spec", &SimNode::on_get_spec, this);
    get_state_srv_ = node.advertiseService("get_state", &SimNode::on_get_state, this);
    set_state_srv_ = node.advertiseService("set_state", &SimNode::on_set_state, this);
    pause_srv_ = node.advertiseService("pause", &SimNode::on_pause, this);
    command_sub_ = node.subscribe("command", 1, &SimNode::on_command, this);
    if (env_) {
      start_episode(config_.seed);
      ROS_INFO("rltsc_sim: task %s, action repeat %d, %dx%d from camera %s (%s), seed %lld",
               env_->spec().task.c_str(), env_->spec().action_repeat, env_->spec().image_width,
               env_->spec().image_height, config_.env.camera.c_str(),
               to_string(config_.env.render_backend).c_str(), static_cast<long long>(config_.seed));
    }
    if (config_.free_run) {
      // A wall-clock timer: the simulation keeps real time (scaled) whatever
      // /use_sim_time says, as a robot's world does.
      const double period = env_ ? env_->spec().control_timestep * env_->spec().action_repeat : 0.01;
      free_run_timer_ = node.createWallTimer(ros::WallDuration(period / config_.realtime_factor),
                                             &SimNode::on_free_run_tick, this);
      ROS_INFO("rltsc_sim: free-running at %.3g x real time, one agent step every %.4f s",
               config_.realtime_factor, period / config_.realtime_factor);
    }
  }

 private:
  // Replaces the environment only if the new one loads; returns the error.
  std::optional<std::string> load(const EnvironmentConfig& env_config) {
    try {
      auto env = std::make_unique<Environment>(env_config);
      env_ = std::move(env);
      config_.env = env_config;
      load_error_.clear();
      return std::nullopt;
    } catch (const std::exception& error) {
      ROS_ERROR("rltsc_sim: cannot load task '%s': %s", env_config.task.c_str(), error.what());
      if (!env_) load_error_ = error.what();
      last_load_error_ = "'" + env_config.task + "': " + error.what();
      return std::string(error.what());
    }
  }

  // Fails the request with a message if no task could be loaded.
  template <typename Response>
  bool have_env(Response& res) {
    if (env_) return true;
    res.success = false;
    res.message = "no task loaded: " + load_error_;
    return false;
  }

  std::string camera_frame() const {
    return env_ ? names_.camera_optical(env_->physics().model(), env_->camera_id()) : "";
  }

  // A lockstep service call: refused without a task, and an exception from
  // the environment (bad action, NaN, ...) becomes success = false with its
  // message; the node keeps serving.
  template <typename Response, typename Body>
  bool answer(Response& res, const char* failure, Body body) {
    last_service_call_ = ros::WallTime::now();
    if (!have_env(res)) return true;
    try {
      body();
      res.success = true;
    } catch (const std::exception& error) {
      res.success = false;
      res.message = error.what();
      ROS_ERROR("rltsc_sim: %s: %s", failure, error.what());
    }
    return true;
  }

  bool on_step(rltsc_msgs::Step::Request& req, rltsc_msgs::Step::Response& res) {
    if (config_.free_run) {
      res.success = false;
      res.message =
          "the simulator is free-running (~mode free_run): publish commands instead of calling step";
      return true;
    }
    return answer(res, "step rejected", [&] {
      // steps > 1 holds the action; each step is published and recorded as
      // if called one by one, so recorders and resim see every step.
      TimeStep step = advance(req.action);
      double reward = step.reward;
      res.steps_taken = 1;
      for (; res.steps_taken < req.steps && !step.last(); ++res.steps_taken) {
        step = advance(req.action);
        reward += step.reward;
      }
      const ros::Time stamp = to_ros_time(step.sim_time);
      res.image = to_image_msg(step.frame, stamp, camera_frame());
      res.state = step.state;
      res.reward = reward;
      res.discount = step.discount;
      res.step_type = static_cast<std::uint8_t>(step.step_type);
      res.episode_end = step.last();
      res.step_index = step.step_index;
      res.episode_id = step.episode_id;
      res.sim_time = stamp;
    });
  }

  bool on_reset(rltsc_msgs::Reset::Request& req, rltsc_msgs::Reset::Response& res) {
    return answer(res, "reset failed", [&] {
      const auto seed = req.seed >= 0 ? std::optional<std::uint64_t>(req.seed) : std::nullopt;
      const TimeStep first = start_episode(seed);
      const ros::Time stamp = to_ros_time(first.sim_time);
      res.image = to_image_msg(first.frame, stamp, camera_frame());
      res.state = first.state;
      res.episode_id = first.episode_id;
      res.sim_time = stamp;
    });
  }

  bool on_load_task(rltsc_msgs::LoadTask::Request& req, rltsc_msgs::LoadTask::Response& res) {
    last_service_call_ = ros::WallTime::now();
    EnvironmentConfig env_config = config_.env;
    env_config.task = req.task;
    env_config.mjcf_path = req.mjcf_path;
    env_config.action_repeat = req.action_repeat;
    if (const auto error = load(env_config)) {
      res.success = false;
      res.message = "cannot load task " + quote_input(req.task) + ": " + *error;
      if (env_) res.message += " (still serving " + env_->spec().task + ")";
      return true;
    }
    res.success = true;
    res.spec = to_spec_msg(env_->spec(), camera_frame());
    latest_command_.clear();  // another task may have another action size
    static_sent_ = false;     // another model, other fixed transforms
    start_episode(config_.seed);
    ROS_INFO("rltsc_sim: loaded task %s", req.task.c_str());
    return true;
  }

  bool on_get_spec(rltsc_msgs::GetSpec::Request&, rltsc_msgs::GetSpec::Response& res) {
    if (!have_env(res)) return true;
    res.success = true;
    res.spec = to_spec_msg(env_->spec(), camera_frame());
    return true;
  }

  bool on_get_state(rltsc_msgs::GetState::Request&, rltsc_msgs::GetState::Response& res) {
    return answer(res, "get_state failed", [&] {
      const EnvironmentState state = env_->save_state();
      res.state = encode_environment_state(state);
      res.sim_time = state.time_before_episode + state.time;
      res.episode_id = state.episode_id;
      res.step_index = state.step_index;
    });
  }

  // A state that does not decode or fit the model changes nothing.
  bool on_set_state(rltsc_msgs::SetState::Request& req, rltsc_msgs::SetState::Response& res) {
    return answer(res, "set_state refused", [&] {
      const EnvironmentState state = decode_environment_state(req.state);
      env_->restore_state(state);
      current_ = EpisodeScore{state.episode_id, -1, state.step_index, 0.0, 0, 0};
      const ros::Time stamp = to_ros_time(state.time_before_episode + state.time);
      if (!env_->frames().empty()) res.image = to_image_msg(env_->frames().back(), stamp, camera_frame());
      res.observation = env_->state_observation();
      res.episode_id = state.episode_id;
      res.step_index = state.step_index;
      res.episode_running = state.episode_running;
    });
  }

  bool on_pause(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res) {
    paused_ = req.data;
    res.success = true;
    res.message = config_.free_run ? (paused_ ? "paused" : "running")
                                   : "lockstep mode: the simulation advances only when stepped";
    ROS_INFO("rltsc_sim: %s", res.message.c_str());
    return true;
  }

  // Lockstep: open-loop / teleop stepping, a lockstep client has priority.
  // Free run: the newest command, applied from the next tick on.
  void on_command(const std_msgs::Float64MultiArray& command) {
    if (!env_) return;
    if (config_.free_run) {
      latest_command_ = command.data;
      fresh_command_ = true;
      ++current_.commands_received;
      return;
    }
    if ((ros::WallTime::now() - last_service_call_).toSec() < config_.lockstep_timeout) {
      ROS_WARN_THROTTLE(5.0, "rltsc_sim: command ignored, a lockstep client is stepping");
      return;
    }
    try {
      if (!env_->episode_running()) start_episode(std::nullopt);
      advance(command.data);
    } catch (const std::exception& error) {
      ROS_ERROR_THROTTLE(1.0, "rltsc_sim: command rejected: %s", error.what());
    }
  }

  // One agent step with the command held since the last tick; an episode's
  // end starts the next one with the next seed.
  void on_free_run_tick(const ros::WallTimerEvent&) {
    if (!env_ || paused_) return;
    try {
      if (!env_->episode_running()) start_episode(next_free_run_seed());
      if (latest_command_.empty()) latest_command_.assign(env_->spec().action_dim, 0.0);
      if (!fresh_command_) ++current_.held_steps;
      fresh_command_ = false;
      if (advance(latest_command_).last()) start_episode(next_free_run_seed());
    } catch (const std::invalid_argument& error) {
      // A command of the wrong size or with NaN: the zero action instead.
      ROS_ERROR_THROTTLE(1.0, "rltsc_sim: command rejected, holding zeros: %s", error.what());
      latest_command_.assign(env_->spec().action_dim, 0.0);
    } catch (const std::exception& error) {
      ROS_ERROR_THROTTLE(1.0, "rltsc_sim: free-run step failed: %s", error.what());
    }
  }

  // Episode n of a free run has seed ~seed + n.
  std::uint64_t next_free_run_seed() const {
    return static_cast<std::uint64_t>(config_.seed + current_.episode_id + 1);
  }

  // reset() with its messages: the episode's start, the first observation.
  TimeStep start_episode(std::optional<std::uint64_t> seed) {
    const TimeStep first = env_->reset(seed);
    if (!static_sent_) publish_fixed_transforms(first);
    current_ = EpisodeScore{first.episode_id, seed ? static_cast<std::int64_t>(*seed) : -1, 0, 0.0, 0, 0};
    publish_episode_start(first, seed);
    publish(first);
    return first;
  }

  // step() with its messages: observation topics, the step's record, and
  // the episode's summary when it ends.
  TimeStep advance(const std::vector<double>& action) {
    const TimeStep step = env_->step(action);
    step_times_.push_back(ros::WallTime::now());
    if (step_times_.size() > 200) step_times_.pop_front();
    publish(step);
    publish_record(step, action);
    current_.steps = step.step_index;
    current_.episode_return += step.reward;
    if (step.last()) publish_summary(step);
    return step;
  }

  // The model's fixed transforms, latched on /tf_static: once per model.
  void publish_fixed_transforms(const TimeStep& first) {
    static_broadcaster_.sendTransform(make_transforms(env_->physics().model(), env_->physics().data(),
                                                      to_ros_time(first.sim_time), names_,
                                                      TransformSet::kFixed));
    static_sent_ = true;
  }

  // For recorders: the episode's start state, then every action and reward.
  void publish_episode_start(const TimeStep& first, std::optional<std::uint64_t> seed) {
    if (episode_pub_.getNumSubscribers() > 0) episode_pub_.publish(make_episode_start(*env_, first, seed));
  }
  void publish_record(const TimeStep& step, const std::vector<double>& action) {
    if (record_pub_.getNumSubscribers() > 0) record_pub_.publish(make_step_record(step, action));
  }
  void publish_summary(const TimeStep& last) {
    rltsc_msgs::EpisodeSummary summary;
    summary.header.stamp = to_ros_time(last.sim_time);
    summary.task = env_->spec().task;
    summary.episode_id = current_.episode_id;
    summary.seed = current_.seed;
    summary.steps = current_.steps;
    summary.episode_return = current_.episode_return;
    summary.commands_received = current_.commands_received;
    summary.held_steps = current_.held_steps;
    ROS_INFO("rltsc_sim: episode %lld ended after %lld steps, return %.2f",
             static_cast<long long>(summary.episode_id), static_cast<long long>(summary.steps),
             summary.episode_return);
    summary_pub_.publish(summary);
  }

  void publish(const TimeStep& step) {
    const ros::Time stamp = to_ros_time(step.sim_time);
    const mjModel* model = env_->physics().model();
    const mjData* data = env_->physics().data();
    // Messages are built only for topics someone listens to: a lockstep
    // learner alone pays for nothing but its service calls.
    if (config_.publish_clock && clock_pub_.getNumSubscribers() > 0) {
      rosgraph_msgs::Clock clock;
      clock.clock = stamp;
      clock_pub_.publish(clock);
    }
    if (tf_pub_.getNumSubscribers() > 0) {
      tf2_msgs::TFMessage tf;
      tf.transforms = make_transforms(model, data, stamp, names_, TransformSet::kMoving);
      tf_pub_.publish(tf);
    }
    if (joint_pub_.getNumSubscribers() > 0) joint_pub_.publish(make_joint_state(model, data, stamp));
    const bool watched = image_pub_.getNumSubscribers() > 0 || info_pub_.getNumSubscribers() > 0;
    if (!config_.publish_images || !watched || step.frame.empty()) return;
    const std::string frame = camera_frame();
    image_pub_.publish(to_image_msg(step.frame, stamp, frame));
    info_pub_.publish(
        make_camera_info(model, env_->camera_id(), step.frame.width, step.frame.height, stamp, frame));
  }

  // Load state, render backend, step rate (wall clock, last 200 steps).
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
    using diagnostic_msgs::DiagnosticStatus;
    if (!env_) {
      status.summary(DiagnosticStatus::ERROR, "no task loaded: " + load_error_);
      return;
    }
    status.summary(DiagnosticStatus::OK,
                   paused_ ? "paused" : (config_.free_run ? "free-running" : "lockstep"));
    const double window = step_times_.size() < 2 ? 0 : (step_times_.back() - step_times_.front()).toSec();
    const bool recent = !step_times_.empty() && (ros::WallTime::now() - step_times_.back()).toSec() < 2.0;
    status.add("task", env_->spec().task);
    status.add("mode", config_.free_run ? "free_run" : "lockstep");
    status.add("render backend", to_string(config_.env.render_backend));
    status.add("step rate (steps/s, wall clock)",
               recent && window > 0 ? (step_times_.size() - 1) / window : 0.0);
    status.add("episode", current_.episode_id);
    status.add("step in episode", current_.steps);
    if (config_.free_run) status.add("realtime factor", config_.realtime_factor);
    status.add("last load error", last_load_error_);
  }

  /// The running episode's score, for its summary.
  struct EpisodeScore {
    std::int64_t episode_id = -1, seed = -1, steps = 0;
    double episode_return = 0;
    std::int64_t commands_received = 0, held_steps = 0;
  };

  SimNodeConfig config_;
  FrameNames names_;
  std::unique_ptr<Environment> env_;
  std::string load_error_;       ///< why no task is loaded (while none is)
  std::string last_load_error_;  ///< the latest failed load, even if a task is running
  ros::WallTime last_service_call_;
  ros::Publisher image_pub_, info_pub_, joint_pub_, clock_pub_, tf_pub_, episode_pub_, record_pub_,
      summary_pub_;
  ros::ServiceServer step_srv_, reset_srv_, load_srv_, spec_srv_, get_state_srv_, set_state_srv_, pause_srv_;
  ros::Subscriber command_sub_;
  ros::WallTimer free_run_timer_;
  EpisodeScore current_;
  std::vector<double> latest_command_;  ///< free_run: held until the next command
  bool fresh_command_ = false;          ///< free_run: a command came since the last tick
  bool paused_ = false;
  tf2_ros::StaticTransformBroadcaster static_broadcaster_;
  bool static_sent_ = false;
  diagnostic_updater::Updater updater_;
  ros::WallTimer diagnostics_timer_;
  std::deque<ros::WallTime> step_times_;
};

}  // namespace
}  // namespace rltsc_sim

int main(int argc, char** argv) {
  ros::init(argc, argv, "rltsc_sim");
  ros::NodeHandle node;
  ros::NodeHandle params("~");
  try {
    rltsc_sim::SimNode sim(node, params, rltsc_sim::read_config(params));
    // One thread: every callback, and so every GL call, runs here in turn.
    ros::spin();
  } catch (const std::exception& error) {
    ROS_FATAL("rltsc_sim: %s", error.what());
    return 1;
  }
  return 0;
}
