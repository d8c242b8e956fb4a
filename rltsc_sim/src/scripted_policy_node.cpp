// rltsc_scripted_policy: drives a simulator node through its Step/Reset
// services with a random, zero or constant policy for a number of episodes,
// prints each return, then exits. The stand-in for a learner in demos.

#include <ros/ros.h>

#include <random>

#include "rltsc_msgs/GetSpec.h"
#include "rltsc_msgs/Reset.h"
#include "rltsc_msgs/Step.h"

namespace {

struct PolicyConfig {
  std::string sim = "sim";        ///< simulator namespace
  std::string policy = "random";  ///< random | zero | constant
  double constant = 0.0;
  int episodes = 3;
  int seed = 0;
  bool realtime = false;  ///< pace steps so sim time follows wall time
};

PolicyConfig read_config(const ros::NodeHandle& params) {
  PolicyConfig c;
  params.param<std::string>("sim", c.sim, c.sim);
  params.param<std::string>("policy", c.policy, c.policy);
  params.param("constant", c.constant, c.constant);
  params.param("episodes", c.episodes, c.episodes);
  params.param("seed", c.seed, c.seed);
  params.param("realtime", c.realtime, c.realtime);
  if (c.policy != "random" && c.policy != "zero" && c.policy != "constant") {
    throw std::invalid_argument("~policy must be random, zero or constant, not '" + c.policy + "'");
  }
  if (c.episodes < 1) throw std::invalid_argument("~episodes must be >= 1");
  return c;
}

// One persistent connection per service for the whole run: a fresh TCP
// connection per step is slower, and roscpp's non-persistent calls in a
// tight loop on a loaded machine now and then fail with "Buffer Overrun"
// (ros/ros_comm#1976).
template <typename Service>
Service call_or_throw(ros::ServiceClient& client, Service srv) {
  if (!client.call(srv)) throw std::runtime_error("service " + client.getService() + " did not answer");
  if (!srv.response.success) throw std::runtime_error(client.getService() + ": " + srv.response.message);
  return srv;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "scripted_policy");
  ros::NodeHandle params("~");
  try {
    const PolicyConfig config = read_config(params);
    if (!ros::service::waitForService(config.sim + "/get_spec", ros::Duration(30))) {
      throw std::runtime_error("no simulator at " + config.sim + " (waited 30 s)");
    }
    ros::NodeHandle node;
    ros::ServiceClient get_spec = node.serviceClient<rltsc_msgs::GetSpec>(config.sim + "/get_spec", true);
    ros::ServiceClient reset_client = node.serviceClient<rltsc_msgs::Reset>(config.sim + "/reset", true);
    ros::ServiceClient step_client = node.serviceClient<rltsc_msgs::Step>(config.sim + "/step", true);
    const auto spec = call_or_throw(get_spec, rltsc_msgs::GetSpec()).response.spec;
    const double step_seconds = spec.control_timestep * spec.action_repeat;
    std::mt19937_64 rng(config.seed);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    double total = 0;
    for (int episode = 0; episode < config.episodes && ros::ok(); ++episode) {
      rltsc_msgs::Reset reset;
      reset.request.seed = episode == 0 ? config.seed : -1;
      call_or_throw(reset_client, reset);
      rltsc_msgs::Step step;
      double episode_return = 0;
      ros::WallRate pace(1.0 / step_seconds);
      do {
        step.request.action.assign(spec.action_dim, config.policy == "constant" ? config.constant : 0.0);
        if (config.policy == "random")
          for (double& a : step.request.action) a = uniform(rng);
        step = call_or_throw(step_client, step);
        episode_return += step.response.reward;
        if (config.realtime) pace.sleep();
      } while (!step.response.episode_end && ros::ok());
      total += episode_return;
      ROS_INFO("%s: episode %d return %.1f (%s policy, %lld agent steps)", spec.task.c_str(), episode,
               episode_return, config.policy.c_str(), static_cast<long long>(step.response.step_index));
    }
    ROS_INFO("%s: mean return over %d episodes: %.1f", spec.task.c_str(), config.episodes,
             total / config.episodes);
  } catch (const std::exception& error) {
    ROS_FATAL("scripted_policy: %s", error.what());
    return 1;
  }
  return 0;
}
