// rltsc_sim_node: serves one simulated task over ROS. Two modes (~mode):
//   lockstep  (default) the simulation advances only through the step
//             service (learners); the command topic steps once per message
//             when no lockstep client is active (teleop, open loop);
//   free_run  the simulation advances on a wall-clock timer at
//             ~realtime_factor, like a robot: every tick applies the newest
//             command (zero-order hold), or ~safe_action (zeros) before the
//             first and once none has come for ~command_timeout wall seconds
//             (0: two agent steps), publishes the camera and a step_record,
//             and an episode's end starts the next with the next seed; the
//             pause service stops the clock.
// In both: camera, camera_info (and camera/image_raw/compressed, PNG, with
// ~publish_compressed), tf, joint_states, /clock, episode_start,
// step_record, episode_summary; services reset, load_task, get_spec,
// get_state, set_state (and step, lockstep only).
// The services' logic is SimServer's (sim_server.h), the simulation the
// core library's; this file only publishes and wires topics.

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/CompressedImage.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_srvs/SetBool.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>

#include <cmath>
#include <ctime>
#include <deque>
#include <memory>
#include <optional>

#include "rltsc_sim/bounded_deserialize.h"
#include "rltsc_sim/png_writer.h"
#include "rltsc_sim/ros_conversions.h"
#include "rltsc_sim/sim_server.h"

namespace rltsc_sim {
namespace {

/// Everything the node reads from its private parameters, read once.
struct SimNodeConfig {
  SimServerConfig server;
  bool publish_images = true;       ///< camera topics (only while subscribed)
  bool publish_compressed = false;  ///< also camera/image_raw/compressed (PNG), as real cameras send
  bool publish_clock = true;        ///< /clock from sim time
};

SimNodeConfig read_config(const ros::NodeHandle& params) {
  SimNodeConfig config;
  EnvironmentConfig& env = config.server.env;
  params.param<std::string>("task", env.task, env.task);
  params.param<std::string>("mjcf_path", env.mjcf_path, "");
  params.param("action_repeat", env.action_repeat, 0);
  params.param("frame_stack", env.frame_stack, env.frame_stack);
  params.param("image_width", env.image_width, env.image_width);
  params.param("image_height", env.image_height, env.image_height);
  params.param<std::string>("camera", env.camera, env.camera);
  // Domain randomisation as KEY=VALUE words; checked when the task loads.
  env.randomize = parse_randomization_words(params.param<std::string>("randomize", ""));
  std::string backend;
  params.param<std::string>("render_backend", backend, to_string(built_render_backend()));
  env.render_backend = parse_render_backend(backend);
  int seed = 0;
  params.param("seed", seed, 0);
  config.server.seed = seed;
  params.param("publish_images", config.publish_images, true);
  params.param("publish_compressed", config.publish_compressed, false);
  params.param("publish_clock", config.publish_clock, true);
  params.param<std::string>("frame_prefix", config.server.frame_prefix, "");
  params.param("lockstep_timeout", config.server.lockstep_timeout, 1.0);
  const std::string mode = params.param<std::string>("mode", "lockstep");
  if (mode != "lockstep" && mode != "free_run")
    throw std::invalid_argument("~mode '" + mode + "' is not lockstep or free_run");
  config.server.free_run = mode == "free_run";
  params.param("realtime_factor", config.server.realtime_factor, 1.0);
  if (!(config.server.realtime_factor > 0) || !std::isfinite(config.server.realtime_factor))
    throw std::invalid_argument("~realtime_factor must be a positive number");
  params.param("command_timeout", config.server.command_timeout, 0.0);
  if (!(config.server.command_timeout >= 0) || !std::isfinite(config.server.command_timeout))
    throw std::invalid_argument(
        "~command_timeout must be 0 (two agent steps) or a positive number of seconds");
  params.param("safe_action", config.server.safe_action, std::vector<double>());
  // Left by an earlier incarnation of this node (a respawn): go on after it.
  double reserved_time = 0;
  int reserved_episode = -1;
  if (params.getParam("reserved/time", reserved_time) &&
      params.getParam("reserved/episode_id", reserved_episode))
    config.server.continue_after = SimServerConfig::Published{reserved_time, reserved_episode};
  return config;
}

// This process's name among the simulator's incarnations (a respawn is a
// new one): host, pid and start time, in EpisodeStart and StepRecord, so
// that a bag reader never merges two incarnations' episodes.
std::string incarnation_id() {
  char host[64] = "";
  gethostname(host, sizeof(host) - 1);
  char started[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(started, sizeof(started), "%Y%m%dT%H%M%S", std::gmtime(&now));
  return std::string(host) + "-" + std::to_string(getpid()) + "-" + started;
}

// Publishes what the server reports; the services call the server directly.
class SimNode : public SimServer::Listener {
 public:
  SimNode(ros::NodeHandle& node, ros::NodeHandle& params, SimNodeConfig config)
      : config_(std::move(config)), server_(config_.server, *this), params_(params), updater_(node, params) {
    if (config_.server.continue_after) {
      reserved_ = *config_.server.continue_after;
      ROS_INFO("rltsc_sim: respawned: published time goes on after %.3f s, episode ids after %lld",
               reserved_.time, static_cast<long long>(reserved_.episode_id));
    }
    updater_.setHardwareID("rltsc_sim");
    updater_.add("simulator", this, &SimNode::diagnose);
    diagnostics_timer_ =
        node.createWallTimer(ros::WallDuration(params.param("diagnostic_period", 1.0)),
                             [this](const ros::WallTimerEvent&) { updater_.force_update(); });
    // Queues deep enough for a recorder that falls a few hundred ms behind.
    image_pub_ = node.advertise<sensor_msgs::Image>("camera/image_raw", 50);
    info_pub_ = node.advertise<sensor_msgs::CameraInfo>("camera/camera_info", 50);
    if (config_.publish_compressed)
      compressed_pub_ = node.advertise<sensor_msgs::CompressedImage>("camera/image_raw/compressed", 50);
    joint_pub_ = node.advertise<sensor_msgs::JointState>("joint_states", 50);
    episode_pub_ = node.advertise<rltsc_msgs::EpisodeStart>("episode_start", 50);
    record_pub_ = node.advertise<rltsc_msgs::StepRecord>("step_record", 1000);
    summary_pub_ = node.advertise<rltsc_msgs::EpisodeSummary>("episode_summary", 50);
    if (config_.publish_clock) clock_pub_ = node.advertise<rosgraph_msgs::Clock>("/clock", 2);
    tf_pub_ = node.advertise<tf2_msgs::TFMessage>("/tf", 100);
    // Latched, and this node's whole set each time: after load_task only the
    // new model's fixed frames are latched (a StaticTransformBroadcaster
    // would keep the old ones too).
    tf_static_pub_ = node.advertise<tf2_msgs::TFMessage>("/tf_static", 1, true);
    // Requests are deserialized with every array length checked first
    // (bounded_deserialize.h): a malformed one is answered, never allocated.
    auto serve = [this](auto method) {
      return [this, method](auto& req, auto& res) { return (server_.*method)(req, res); };
    };
    step_srv_ = advertise_bounded_service<rltsc_msgs::Step>(node, "step", serve(&SimServer::step));
    reset_srv_ = advertise_bounded_service<rltsc_msgs::Reset>(node, "reset", serve(&SimServer::reset));
    load_srv_ =
        advertise_bounded_service<rltsc_msgs::LoadTask>(node, "load_task", serve(&SimServer::load_task));
    spec_srv_ = advertise_bounded_service<rltsc_msgs::GetSpec>(node, "get_spec", serve(&SimServer::get_spec));
    get_state_srv_ =
        advertise_bounded_service<rltsc_msgs::GetState>(node, "get_state", serve(&SimServer::get_state));
    set_state_srv_ =
        advertise_bounded_service<rltsc_msgs::SetState>(node, "set_state", serve(&SimServer::set_state));
    pause_srv_ = node.advertiseService("pause", &SimNode::on_pause, this);
    command_sub_ = subscribe_bounded<const std_msgs::Float64MultiArray&>(
        node, "command", 1, [this](const std_msgs::Float64MultiArray& command) { on_command(command); });
    server_.start();
    const SimServerConfig& server = config_.server;
    if (const Environment* env = server_.environment()) {
      ROS_INFO("rltsc_sim: task %s, action repeat %d, %dx%d from camera %s (%s), seed %lld",
               env->spec().task.c_str(), env->spec().action_repeat, env->spec().image_width,
               env->spec().image_height, server.env.camera.c_str(),
               to_string(server.env.render_backend).c_str(), static_cast<long long>(server.seed));
    }
    if (server.free_run) {
      // A wall-clock timer: the simulation keeps real time (scaled) whatever
      // /use_sim_time says, as a robot's world does.
      const double period = server_.agent_step_seconds() / server.realtime_factor;
      free_run_timer_ = node.createWallTimer(ros::WallDuration(period), &SimNode::on_free_run_tick, this);
      ROS_INFO("rltsc_sim: free-running at %.3g x real time, one agent step every %.4f s",
               server.realtime_factor, period);
    }
  }

 private:
  bool on_pause(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res) {
    res.message = server_.pause(req.data);
    res.success = true;
    ROS_INFO("rltsc_sim: %s", res.message.c_str());
    return true;
  }

  void on_command(const std_msgs::Float64MultiArray& command) {
    if (const auto problem = server_.command(command.data))
      ROS_WARN_THROTTLE(1.0, "rltsc_sim: %s", problem->c_str());
  }

  void on_free_run_tick(const ros::WallTimerEvent&) {
    if (const auto problem = server_.free_run_tick())
      ROS_ERROR_THROTTLE(1.0, "rltsc_sim: %s", problem->c_str());
    if (server_.commands_timed_out()) {
      ROS_WARN_THROTTLE(
          1.0, "rltsc_sim: no command for %.2f s (~command_timeout %.3f s): applying the safe action",
          server_.seconds_since_command(), server_.command_timeout_s());
    }
  }

  // The episode's start, its fixed transforms once per model (latched on
  // /tf_static; again at every episode under camera randomisation, whose
  // camera links move between episodes and stay put within one), the first
  // observation.
  void episode_started(const Environment& env, const TimeStep& first, std::optional<std::uint64_t> seed,
                       bool new_model) override {
    reserve_numbering();
    if (new_model || env.randomization().visual.camera()) {
      tf2_msgs::TFMessage fixed;
      fixed.transforms =
          make_transforms(env.physics().model(), env.physics().data(), to_ros_time(first.sim_time),
                          server_.frame_names(), TransformSet::kFixed);
      tf_static_pub_.publish(fixed);
    }
    if (episode_pub_.getNumSubscribers() > 0) {
      rltsc_msgs::EpisodeStart start = make_episode_start(env, first, seed);
      start.run_id = run_id_;
      episode_pub_.publish(start);
    }
    publish(env, first);
  }

  // Observation topics and, for recorders, the step's record.
  void stepped(const Environment& env, const TimeStep& step, const std::vector<double>& action) override {
    reserve_numbering();
    step_times_.push_back(ros::WallTime::now());
    if (step_times_.size() > 200) step_times_.pop_front();
    publish(env, step);
    if (record_pub_.getNumSubscribers() > 0) {
      rltsc_msgs::StepRecord record = make_step_record(step, action);
      record.run_id = run_id_;
      record_pub_.publish(record);
    }
  }

  void episode_ended(const rltsc_msgs::EpisodeSummary& summary) override {
    ROS_INFO("rltsc_sim: episode %lld ended after %lld steps, return %.2f",
             static_cast<long long>(summary.episode_id), static_cast<long long>(summary.steps),
             summary.episode_return);
    summary_pub_.publish(summary);
  }

  void publish(const Environment& env, const TimeStep& step) {
    const ros::Time stamp = to_ros_time(step.sim_time);
    const mjModel* model = env.physics().model();
    const mjData* data = env.physics().data();
    // Messages are built only for topics someone listens to: a lockstep
    // learner alone pays for nothing but its service calls.
    if (config_.publish_clock && clock_pub_.getNumSubscribers() > 0) {
      rosgraph_msgs::Clock clock;
      clock.clock = stamp;
      clock_pub_.publish(clock);
    }
    if (tf_pub_.getNumSubscribers() > 0) {
      tf2_msgs::TFMessage tf;
      tf.transforms = make_transforms(model, data, stamp, server_.frame_names(), TransformSet::kMoving);
      tf_pub_.publish(tf);
    }
    if (joint_pub_.getNumSubscribers() > 0) joint_pub_.publish(make_joint_state(model, data, stamp));
    const bool compressed = compressed_pub_ && compressed_pub_.getNumSubscribers() > 0;
    const bool watched =
        image_pub_.getNumSubscribers() > 0 || info_pub_.getNumSubscribers() > 0 || compressed;
    if (!config_.publish_images || !watched || step.frame.empty()) return;
    const std::string frame = server_.camera_frame();
    if (compressed) {
      sensor_msgs::CompressedImage png;
      png.header.stamp = stamp;
      png.header.frame_id = frame;
      png.format = "rgb8; png compressed rgb8";  // compressed_image_transport's way of saying it
      png.data = encode_png(step.frame);
      compressed_pub_.publish(png);
    }
    image_pub_.publish(to_image_msg(step.frame, stamp, frame));
    info_pub_.publish(
        make_camera_info(model, env.camera_id(), step.frame.width, step.frame.height, stamp, frame));
  }

  // Before anything stamped later than the last reservation goes out, a
  // new one on the parameter server (which outlives this process): a
  // respawned node starts after it, so /clock and episode ids never go back.
  void reserve_numbering() {
    const SimServerConfig::Published last = server_.last_published();
    if (last.time < reserved_.time && last.episode_id < reserved_.episode_id) return;
    reserved_.time = last.time + 60.0;
    reserved_.episode_id = last.episode_id + 100;
    params_.setParam("reserved/time", reserved_.time);
    params_.setParam("reserved/episode_id", static_cast<int>(reserved_.episode_id));
  }

  // Load state, render backend, step rate (wall clock, last 200 steps).
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
    using diagnostic_msgs::DiagnosticStatus;
    const Environment* env = server_.environment();
    if (!env) {
      status.summary(DiagnosticStatus::ERROR, "no task loaded: " + server_.load_error());
      return;
    }
    const bool free_run = config_.server.free_run;
    if (free_run && server_.commands_timed_out() && !server_.paused()) {
      status.summary(DiagnosticStatus::WARN, "free-running on the safe action: no command for " +
                                                 std::to_string(server_.seconds_since_command()) + " s");
    } else {
      status.summary(DiagnosticStatus::OK,
                     server_.paused() ? "paused" : (free_run ? "free-running" : "lockstep"));
    }
    const double window = step_times_.size() < 2 ? 0 : (step_times_.back() - step_times_.front()).toSec();
    const bool recent = !step_times_.empty() && (ros::WallTime::now() - step_times_.back()).toSec() < 2.0;
    status.add("task", env->spec().task);
    status.add("run id", run_id_);
    status.add("mode", free_run ? "free_run" : "lockstep");
    status.add("render backend", to_string(env->config().render_backend));
    status.add("step rate (steps/s, wall clock)",
               recent && window > 0 ? (step_times_.size() - 1) / window : 0.0);
    status.add("episode", server_.episode_id());
    status.add("step in episode", server_.steps_in_episode());
    if (free_run) {
      status.add("realtime factor", config_.server.realtime_factor);
      status.add("command timeout (s, wall clock)", server_.command_timeout_s());
      status.add("forced steps (safe action, since start)", server_.forced_steps_total());
    }
    status.add("last load error", server_.last_load_error());
  }

  SimNodeConfig config_;
  SimServer server_;
  ros::Publisher image_pub_, info_pub_, joint_pub_, clock_pub_, tf_pub_, episode_pub_, record_pub_,
      summary_pub_;
  ros::ServiceServer step_srv_, reset_srv_, load_srv_, spec_srv_, get_state_srv_, set_state_srv_, pause_srv_;
  ros::Subscriber command_sub_;
  ros::WallTimer free_run_timer_;
  ros::Publisher tf_static_pub_, compressed_pub_;
  ros::NodeHandle params_;
  SimServerConfig::Published reserved_;  ///< what a respawn would continue after
  const std::string run_id_ = incarnation_id();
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
