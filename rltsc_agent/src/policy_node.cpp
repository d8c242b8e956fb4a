// rltsc_policy_node: a checkpoint's deterministic policy driving a robot (or
// a free-running simulator) from its camera. The policy itself is
// rltsc_agent/deployment.h; this file translates. Parameters (private):
//   ~checkpoint      a checkpoint folder or learner.pt                (required)
//   ~trigger         timer: act on a ros::Timer at ~rate; frame: act on
//                    every image (state: every state message)          (timer)
//   ~rate            Hz; 0: the trained rate, 1 / (control timestep x action repeat)   (0)
//   ~max_image_age   s; an older newest observation is stale            (0.5)
//   ~max_future      s; one stamped further ahead of the clock is not acted on (0.05)
//   ~stamped_command topic of a stamped copy of each command (sensor_msgs/JointState:
//                    actuator names, values in effort); empty: none  ("")
//   ~stale_action    zero | hold: what is sent while stale              (zero)
//   ~max_delta       rate limit: the most an action ([-1, 1] units) may change per
//                    dimension from the last one; 0: off (stops are never limited)  (0)
//   ~command_scale, ~command_offset   the robot's command units per dimension
//                    (command = offset + scale * action); must equal the checkpoint's,
//                    which come from its task file's `command` ([] : the checkpoint's)
//   ~fit             crop | stretch: how other image sizes become the input   (crop)
//   ~transport       raw: image (sensor_msgs/Image) | compressed: image/compressed
//                    (sensor_msgs/CompressedImage, JPEG or PNG), as image_transport names it (raw)
//   ~input_width, ~input_height   the policy's frame size               (84, 84)
//   ~enabled         act from the start                                (true)
//   ~device, ~threads   where the policy runs                          (cpu, 1)
//   ~diagnostic_period  s between diagnostics                          (1)
// Topics: image (sensor_msgs/Image) or, for sac_state, state
// (std_msgs/Float64MultiArray) in; episode_start (rltsc_msgs/EpisodeStart,
// optional: restarts the frame stack) in; command (std_msgs/Float64MultiArray)
// out; ~estop (std_msgs/Bool, in; publish it latched: true sends zeros
// every tick until a false arrives); /diagnostics. Service: ~enable
// (std_srvs/SetBool).
// Observation age is now - header.stamp (ROS time: sim time where
// /use_sim_time is set); a zero stamp counts as the arrival time.

#include <diagnostic_updater/diagnostic_updater.h>
#include <rltsc_msgs/EpisodeStart.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <ros/xmlrpc_manager.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_srvs/SetBool.h>

#include <chrono>
#include <csignal>
#include <deque>
#include <opencv2/core.hpp>

#include "rltsc_agent/deployment.h"
#include "rltsc_agent/image_input.h"
#include "rltsc_sim/ros_conversions.h"

namespace rltsc_agent {
namespace {

struct PolicyNodeConfig {
  std::string checkpoint;
  bool act_on_frames = false;
  double rate = 0;
  FitMode fit = FitMode::kCrop;
  bool compressed = false;  ///< ~transport compressed
  bool enabled = true;
  double diagnostic_period = 1.0;
  std::string stamped_command;  ///< topic of a stamped copy of each command; empty: none
  std::vector<std::string> settings;
  DeploymentConfig deployment;
};

PolicyNodeConfig read_config(const ros::NodeHandle& params) {
  PolicyNodeConfig c;
  if (!params.getParam("checkpoint", c.checkpoint) || c.checkpoint.empty())
    throw std::invalid_argument("~checkpoint is required (a checkpoint folder or learner.pt)");
  const std::string trigger = params.param<std::string>("trigger", "timer");
  if (trigger != "timer" && trigger != "frame")
    throw std::invalid_argument("~trigger '" + trigger + "' is not timer or frame");
  c.act_on_frames = trigger == "frame";
  c.rate = params.param("rate", 0.0);
  if (c.rate < 0) throw std::invalid_argument("~rate must be >= 0 (0: the trained rate)");
  c.fit = parse_fit_mode(params.param<std::string>("fit", "crop"));
  const std::string transport = params.param<std::string>("transport", "raw");
  if (transport != "raw" && transport != "compressed")
    throw std::invalid_argument("~transport '" + transport + "' is not raw or compressed");
  c.compressed = transport == "compressed";
  c.enabled = params.param("enabled", true);
  c.diagnostic_period = params.param("diagnostic_period", 1.0);
  c.stamped_command = params.param<std::string>("stamped_command", "");
  c.settings = {"device=" + params.param<std::string>("device", "cpu"),
                "threads=" + std::to_string(params.param("threads", 1))};
  c.deployment.max_image_age = params.param("max_image_age", 0.5);
  c.deployment.max_future = params.param("max_future", 0.05);
  c.deployment.stale_action = parse_stale_action(params.param<std::string>("stale_action", "zero"));
  c.deployment.max_delta = params.param("max_delta", 0.0);
  c.deployment.input_width = params.param("input_width", 84);
  c.deployment.input_height = params.param("input_height", 84);
  c.deployment.command_scale = params.param("command_scale", std::vector<double>{});
  c.deployment.command_offset = params.param("command_offset", std::vector<double>{});
  return c;
}

/// Figures for the diagnostics: inference time, action rate, rejections.
struct PolicyStatistics {
  std::deque<double> inference_ms;    ///< the last 100 act() calls
  std::deque<ros::WallTime> actions;  ///< when the last 100 commands went out
  long rejected = 0;
  std::string last_rejection;
  PolicyDecision last;

  void add(double ms, bool published) {
    inference_ms.push_back(ms);
    if (inference_ms.size() > 100) inference_ms.pop_front();
    if (!published) return;
    actions.push_back(ros::WallTime::now());
    if (actions.size() > 100) actions.pop_front();
  }
  double action_rate() const {
    if (actions.size() < 2) return 0;
    return (actions.size() - 1) / (actions.back() - actions.front()).toSec();
  }
  double mean_inference_ms() const {
    double sum = 0;
    for (double ms : inference_ms) sum += ms;
    return inference_ms.empty() ? 0 : sum / inference_ms.size();
  }
};

class PolicyNode {
 public:
  PolicyNode(ros::NodeHandle& node, ros::NodeHandle& params, PolicyNodeConfig config)
      : config_(std::move(config)),
        policy_(checkpoint_run(config_.checkpoint, config_.settings), config_.deployment),
        updater_(node, params) {
    policy_.set_enabled(config_.enabled);
    command_pub_ = node.advertise<std_msgs::Float64MultiArray>("command", 10);
    if (!config_.stamped_command.empty()) {
      stamped_pub_ = node.advertise<sensor_msgs::JointState>(config_.stamped_command, 10);
    }
    // No Nagle: a small frame (a compressed one, a state) would otherwise
    // wait up to ~40 ms for the previous segment's acknowledgement.
    const ros::TransportHints low_latency = ros::TransportHints().tcpNoDelay();
    if (policy_.pixels() && config_.compressed) {
      // image_transport's naming: the base topic (after remapping) + "/compressed".
      observation_sub_ =
          node.subscribe(node.resolveName("image") + "/compressed", 2,
                         &PolicyNode::on_image<sensor_msgs::CompressedImage>, this, low_latency);
    } else if (policy_.pixels()) {
      observation_sub_ =
          node.subscribe("image", 2, &PolicyNode::on_image<sensor_msgs::Image>, this, low_latency);
    } else {
      observation_sub_ = node.subscribe("state", 2, &PolicyNode::on_state, this, low_latency);
    }
    episode_sub_ = node.subscribe("episode_start", 10, &PolicyNode::on_episode_start, this);
    estop_sub_ = params.subscribe("estop", 10, &PolicyNode::on_estop, this);
    enable_srv_ = params.advertiseService("enable", &PolicyNode::on_enable, this);
    const double period = config_.rate > 0 ? 1.0 / config_.rate : policy_.control_period();
    if (!config_.act_on_frames) timer_ = node.createTimer(ros::Duration(period), &PolicyNode::on_timer, this);
    updater_.setHardwareID("rltsc_policy " + policy_.task_spec().task);
    updater_.add("policy", this, &PolicyNode::diagnose);
    diagnostics_timer_ =
        node.createWallTimer(ros::WallDuration(config_.diagnostic_period),
                             [this](const ros::WallTimerEvent&) { updater_.force_update(); });
    ROS_INFO("rltsc_policy: %s policy for %s from %s, %s, %s; stale after %.3f s: %s action",
             run_mode_name().c_str(), policy_.task_spec().task.c_str(), config_.checkpoint.c_str(),
             config_.act_on_frames ? "acting on every observation" : rate_text(1.0 / period).c_str(),
             policy_.enabled() ? "enabled" : "disabled", config_.deployment.max_image_age,
             config_.deployment.stale_action == StaleAction::kZero ? "zero" : "held");
  }

  /// On SIGINT, SIGTERM or rosnode kill, before the node goes: the zero command, if acting.
  void stop_for_shutdown() {
    if (!policy_.enabled()) return;  // its zero went out when it was disabled
    send_stop();
    ROS_INFO("rltsc_policy: shutting down; sent the zero command");
  }

 private:
  std::string run_mode_name() const { return policy_.run_config().agent.mode; }
  static std::string rate_text(double hz) {
    char text[64];
    std::snprintf(text, sizeof(text), "acting at %.4g Hz", hz);
    return text;
  }

  // Observation time: the stamp, or the arrival time for unstamped messages.
  static double stamp_seconds(const ros::Time& stamp) {
    return (stamp.isZero() ? ros::Time::now() : stamp).toSec();
  }

  // A camera frame, raw or compressed; one that does not decode or fit is
  // counted and the policy goes on with the last good one.
  template <typename ImageMsg>
  void on_image(const boost::shared_ptr<ImageMsg const>& msg) {
    try {
      policy_.observe_frame(
          to_policy_frame(*msg, config_.deployment.input_width, config_.deployment.input_height, config_.fit),
          stamp_seconds(msg->header.stamp));
    } catch (const std::invalid_argument& error) {
      reject(error.what());
    }
    if (config_.act_on_frames) act();
  }

  void on_state(const std_msgs::Float64MultiArrayConstPtr& msg) {
    try {
      // Float64MultiArray has no stamp: the arrival time.
      policy_.observe_state(msg->data, ros::Time::now().toSec());
    } catch (const std::invalid_argument& error) {
      reject(error.what());
    }
    if (config_.act_on_frames) act();
  }

  void reject(const std::string& why) {
    ++statistics_.rejected;
    statistics_.last_rejection = why;
    ROS_ERROR_THROTTLE(1.0,
                       "rltsc_policy: observation rejected (%ld so far), acting on the last good one: %s",
                       statistics_.rejected, why.c_str());
  }

  // The stack restarts at the episode's first frame. That frame may have
  // come (and been acted on with the old episode's frames) before this
  // message: then act on it again, and the newer command supersedes.
  void on_episode_start(const rltsc_msgs::EpisodeStart& msg) {
    const double first = msg.header.stamp.toSec();
    policy_.restart(first);
    if (config_.act_on_frames && policy_.pixels() && policy_.newest_stamp() >= first) act();
    if (msg.task != policy_.task_spec().task) {
      ROS_ERROR_THROTTLE(10.0, "rltsc_policy: the simulator runs %s; this policy was trained on %s",
                         msg.task.c_str(), policy_.task_spec().task.c_str());
    }
  }

  void on_timer(const ros::TimerEvent&) { act(); }

  void on_estop(const std_msgs::Bool& msg) {
    if (msg.data == policy_.estopped()) return;
    policy_.set_estop(msg.data);
    if (msg.data) {
      ROS_WARN("rltsc_policy: e-stop engaged: zero commands until ~estop is false");
      act();  // the zero goes out now, not at the next tick
    } else {
      ROS_INFO("rltsc_policy: e-stop released; acting again");
    }
  }

  void act() {
    const auto start = std::chrono::steady_clock::now();
    const PolicyDecision decision = policy_.act(ros::Time::now().toSec());
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (decision.status == PolicyStatus::kStale) {
      ROS_WARN_THROTTLE(1.0,
                        "rltsc_policy: newest observation is %.3f s old (max %.3f s): sending the %s action",
                        decision.observation_age, config_.deployment.max_image_age,
                        config_.deployment.stale_action == StaleAction::kZero ? "zero" : "held");
    } else if (decision.status == PolicyStatus::kAhead) {
      ROS_WARN_THROTTLE(1.0,
                        "rltsc_policy: newest observation is stamped %.3f s ahead of this clock (max %.3f s; "
                        "clock skew or /clock gone back?): sending the %s action",
                        -decision.observation_age, config_.deployment.max_future,
                        config_.deployment.stale_action == StaleAction::kZero ? "zero" : "held");
    }
    if (decision.status != PolicyStatus::kDisabled) publish_command(decision.command);
    statistics_.add(ms, decision.status != PolicyStatus::kDisabled);
    statistics_.last = decision;
  }

  /// A robot driver holds the newest command: the last one a policy that
  /// stops acting (disabled, or shutting down) sends is "stop", all zeros.
  void send_stop() { publish_command(policy_.stop_command()); }

  /// The command, and its stamped copy (~stamped_command) by which a driver
  /// can judge its age: the actuators' names, the values in `effort`.
  void publish_command(const std::vector<double>& robot_command) {
    std_msgs::Float64MultiArray command;
    command.data = robot_command;
    command_pub_.publish(command);
    if (!stamped_pub_) return;
    sensor_msgs::JointState stamped;
    stamped.header.stamp = ros::Time::now();
    stamped.name = policy_.task_spec().actuator_names;
    stamped.effort = robot_command;
    stamped_pub_.publish(stamped);
  }

  bool on_enable(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res) {
    const bool was_enabled = policy_.enabled();
    policy_.set_enabled(req.data);
    if (was_enabled && !req.data) send_stop();
    res.success = true;
    res.message = req.data ? "acting" : "disabled: one zero command sent, then no commands are published";
    ROS_INFO("rltsc_policy: %s", res.message.c_str());
    return true;
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
    const PolicyDecision& last = statistics_.last;
    using diagnostic_msgs::DiagnosticStatus;
    if (last.status == PolicyStatus::kActing) {
      status.summary(DiagnosticStatus::OK, "acting");
    } else if (last.status == PolicyStatus::kDisabled) {
      status.summary(DiagnosticStatus::OK, "disabled");
    } else {
      status.summary(DiagnosticStatus::WARN, to_string(last.status));
    }
    if (statistics_.rejected > 0 && last.status == PolicyStatus::kActing)
      status.mergeSummary(DiagnosticStatus::WARN, "observations rejected");
    if (policy_.estopped() && last.status != PolicyStatus::kEstopped)
      status.mergeSummary(DiagnosticStatus::WARN, "e-stop engaged");
    status.add("task", policy_.task_spec().task);
    status.add("mode", run_mode_name());
    status.add("e-stop", policy_.estopped() ? "engaged" : "released");
    status.add("rate limit (max change per command)", config_.deployment.max_delta);
    status.add("observation age (s)", last.observation_age);
    status.add("inference time, mean of the last 100 (ms)", statistics_.mean_inference_ms());
    status.add("command rate (Hz)", statistics_.action_rate());
    status.add("transport", config_.compressed ? "compressed" : "raw");
    status.add("observations rejected", statistics_.rejected);
    status.add("last rejection", statistics_.last_rejection);
  }

  PolicyNodeConfig config_;
  DeployedPolicy policy_;
  diagnostic_updater::Updater updater_;
  PolicyStatistics statistics_;
  ros::Publisher command_pub_, stamped_pub_;
  ros::Subscriber observation_sub_, episode_sub_, estop_sub_;
  ros::ServiceServer enable_srv_;
  ros::Timer timer_;
  ros::WallTimer diagnostics_timer_;
};

}  // namespace
}  // namespace rltsc_agent

namespace {
volatile std::sig_atomic_t stop_signal = 0;
void on_stop_signal(int signal) { stop_signal = signal; }

// `rosnode kill` and a master's shutdown call this node's XML-RPC shutdown:
// stop as on SIGTERM, so the zero command still goes out before roscpp
// closes the publishers.
void on_shutdown_request(XmlRpc::XmlRpcValue&, XmlRpc::XmlRpcValue& result) {
  stop_signal = SIGTERM;
  result = ros::xmlrpc::responseInt(1, "", 0);
}
}  // namespace

int main(int argc, char** argv) {
  // SIGINT and SIGTERM are the node's own: it sends its zero command before it goes.
  ros::init(argc, argv, "policy", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  ros::NodeHandle node;
  ros::NodeHandle params("~");
  ros::XMLRPCManager::instance()->unbind("shutdown");
  ros::XMLRPCManager::instance()->bind("shutdown", on_shutdown_request);
  // Decoding and converting an 84x84 frame is microseconds: OpenCV's thread
  // pool would only add wake-ups (and a tail) to every frame.
  cv::setNumThreads(1);
  try {
    rltsc_agent::PolicyNode policy(node, params, rltsc_agent::read_config(params));
    // As ros::spin(), each callback as soon as it is due, but a signal ends the loop.
    while (ros::ok() && stop_signal == 0)
      ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.05));
    if (stop_signal != 0) {
      policy.stop_for_shutdown();
      ros::WallDuration(0.2).sleep();  // its delivery, before the connections close
    }
    ros::shutdown();
  } catch (const std::exception& error) {
    ROS_FATAL("rltsc_policy_node: %s", error.what());
    return 1;
  }
  return 0;
}
