#include "rltsc_agent/ros_environment.h"

#include <rltsc_msgs/GetSpec.h>
#include <rltsc_msgs/LoadTask.h>
#include <rltsc_msgs/Reset.h>
#include <rltsc_msgs/Step.h>

#include "rltsc_sim/ros_conversions.h"

namespace rltsc_agent {

RosEnvironment::RosEnvironment(const std::string& ns, double timeout_s, const std::atomic<bool>& give_up)
    : ns_(ros::names::resolve(ns)), timeout_s_(timeout_s), give_up_(give_up), node_(ns_) {
  if (!ros::service::waitForService(ns_ + "/get_spec", ros::Duration(timeout_s_))) {
    throw std::runtime_error("no simulator at '" + ns_ + "': " + ns_ + "/get_spec did not appear within " +
                             std::to_string(timeout_s_) + " s");
  }
  rltsc_msgs::GetSpec get_spec;
  if (!ros::service::call(ns_ + "/get_spec", get_spec)) {
    throw std::runtime_error("simulator '" + ns_ + "' did not answer get_spec");
  }
  if (!get_spec.response.success) {
    throw std::runtime_error("simulator '" + ns_ + "' has no task: " + get_spec.response.message);
  }
  spec_ = rltsc_sim::from_spec_msg(get_spec.response.spec);
  connect();
}

void RosEnvironment::load_task(const std::string& task, int action_repeat) {
  rltsc_msgs::LoadTask call;
  call.request.task = task;
  call.request.action_repeat = action_repeat;
  if (!ros::service::call(ns_ + "/load_task", call)) {
    throw std::runtime_error("simulator '" + ns_ + "' did not answer load_task");
  }
  if (!call.response.success) {
    throw std::runtime_error("simulator '" + ns_ + "' cannot load task '" + task +
                             "': " + call.response.message);
  }
  spec_ = rltsc_sim::from_spec_msg(call.response.spec);
  episode_id_ = -1;
}

void RosEnvironment::connect() {
  // Persistent connections: one TCP connection for a whole run, not one per step.
  step_client_ = node_.serviceClient<rltsc_msgs::Step>("step", true);
  reset_client_ = node_.serviceClient<rltsc_msgs::Reset>("reset", true);
}

void RosEnvironment::wait_for_simulator(const std::string& why) {
  if (give_up_ || !ros::ok())
    throw std::runtime_error("simulator '" + ns_ + "' " + why + " while shutting down");
  ROS_WARN("simulator '%s' %s; waiting up to %.0f s for it to come back", ns_.c_str(), why.c_str(),
           timeout_s_);
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(timeout_s_);
  while (!give_up_ && ros::ok() && ros::WallTime::now() < deadline) {
    if (ros::service::waitForService(ns_ + "/step", ros::Duration(0.5))) {
      connect();
      ROS_INFO("simulator '%s' is back", ns_.c_str());
      return;
    }
  }
  throw std::runtime_error("simulator '" + ns_ + "' " + why + " and did not come back within " +
                           std::to_string(static_cast<int>(timeout_s_)) + " s");
}

rltsc_sim::TimeStep RosEnvironment::reset(std::optional<std::uint64_t> seed) {
  rltsc_msgs::Reset call;
  call.request.seed = seed ? static_cast<std::int64_t>(*seed) : -1;
  while (!reset_client_.call(call)) wait_for_simulator("stopped answering reset");
  if (!call.response.success) {
    throw std::runtime_error("simulator '" + ns_ + "' refused reset: " + call.response.message);
  }
  episode_id_ = call.response.episode_id;
  rltsc_sim::TimeStep first;
  first.step_type = rltsc_sim::StepType::kFirst;
  first.episode_id = call.response.episode_id;
  first.sim_time = call.response.sim_time.toSec();
  first.state = call.response.state;
  first.frame = rltsc_sim::from_image_msg(call.response.image);
  return first;
}

rltsc_sim::TimeStep RosEnvironment::step(const std::vector<double>& action) {
  rltsc_msgs::Step call;
  call.request.action = action;
  if (!step_client_.call(call)) {
    wait_for_simulator("stopped answering step");
    throw EpisodeInterrupted("simulator '" + ns_ + "' restarted mid-episode");
  }
  if (!call.response.success) {
    // A restarted simulator that was reached before we noticed has no episode.
    if (call.response.message.find("no running episode") != std::string::npos) {
      throw EpisodeInterrupted("simulator '" + ns_ + "' lost its episode: " + call.response.message);
    }
    throw std::invalid_argument("simulator '" + ns_ + "' refused the action: " + call.response.message);
  }
  if (call.response.episode_id != episode_id_) {
    throw EpisodeInterrupted("simulator '" + ns_ + "' is in another episode than this agent");
  }
  rltsc_sim::TimeStep step;
  step.step_type = static_cast<rltsc_sim::StepType>(call.response.step_type);
  step.reward = call.response.reward;
  step.discount = call.response.discount;
  step.step_index = call.response.step_index;
  step.episode_id = call.response.episode_id;
  step.sim_time = call.response.sim_time.toSec();
  step.state = call.response.state;
  step.frame = rltsc_sim::from_image_msg(call.response.image);
  return step;
}

}  // namespace rltsc_agent
