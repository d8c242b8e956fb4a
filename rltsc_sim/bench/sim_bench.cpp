// rltsc_sim_bench: frames per second of (a) the core loop (step with action
// repeat + render) and (b) the same through a running rltsc_sim_node's Step
// service, for every task, with the ratio b/a. Both in one run, alternating
// a and b for several rounds: the ratio is the median of each round's b/a
// (a pair a few seconds apart, so the machine's drift over minutes cancels),
// with the quartiles of those ratios beside it. Then (c) the three suite
// tasks written as task files (config/task_files) against their C++
// classes: physics-only agent steps, the ratio file/class per round the
// same way (target: at most 1.10). Then (d) every task rendered under the
// visual level `all` (and the physical ranges of ~randomize_physics)
// against its fixed look, resets included, the ratio per round the same
// way (target: at least 0.90), with the texture pool's build time apart.

#include <ros/ros.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>

#include "rltsc_msgs/LoadTask.h"
#include "rltsc_msgs/Reset.h"
#include "rltsc_msgs/Step.h"
#include "rltsc_sim/environment.h"
#include "rltsc_sim/share_dir.h"
#include "rltsc_sim/statistics.h"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::vector<double> action_at(int i, int dim) { return std::vector<double>(dim, (i % 7) / 3.5 - 1.0); }

// Agent steps per second of the core loop: with rendering (a), or the
// physics and the task's terms alone (c).
double core_fps(const std::string& task, int steps, bool render = true,
                const std::map<std::string, std::string>& randomize = {}, double* pool_seconds = nullptr) {
  rltsc_sim::EnvironmentConfig config;
  config.task = task;
  config.render = render;
  config.randomize = randomize;
  rltsc_sim::Environment env(config);
  if (pool_seconds) *pool_seconds = env.texture_pool_seconds();
  env.reset(0);
  const int dim = env.spec().action_dim;
  const auto start = Clock::now();
  for (int i = 0; i < steps; ++i) {
    if (env.step(action_at(i, dim)).last()) env.reset();
  }
  return steps / seconds_since(start);
}

double service_fps(ros::ServiceClient& step_client, ros::ServiceClient& reset_client, int dim, int steps) {
  rltsc_msgs::Reset reset;
  reset.request.seed = 0;
  reset_client.call(reset);
  rltsc_msgs::Step step;
  const auto start = Clock::now();
  for (int i = 0; i < steps; ++i) {
    step.request.action = action_at(i, dim);
    if (!step_client.call(step) || !step.response.success) {
      throw std::runtime_error("Step failed: " + step.response.message);
    }
    if (step.response.episode_end) reset_client.call(reset);
  }
  return steps / seconds_since(start);
}

double median(const std::vector<double>& values) { return rltsc_sim::percentile(values, 0.5); }

// Microseconds per agent step without rendering: the task's own cost
// (reward, observation, termination) beside the physics.
double state_step_us(const std::string& task, int steps) { return 1e6 / core_fps(task, steps, false); }

void compare_task_files(const std::string& folder, int steps, int rounds) {
  std::printf("\n%-18s %14s %14s %10s %15s\n", "task", "class us/step", "file us/step", "file/class",
              "quartiles");
  for (const char* task : {"reacher_easy", "cartpole_swingup", "walker_walk"}) {
    const std::string file = folder + "/" + task + ".yaml";
    state_step_us(file, steps / 10);  // warm up (and load errors before timing)
    std::vector<double> by_class, by_file, ratios;
    for (int round = 0; round < rounds; ++round) {
      by_class.push_back(state_step_us(task, steps));
      by_file.push_back(state_step_us(file, steps));
      ratios.push_back(by_file.back() / by_class.back());
    }
    std::printf("%-18s %14.2f %14.2f %10.3f %7.3f-%.3f\n", task, median(by_class), median(by_file),
                median(ratios), rltsc_sim::percentile(ratios, 0.25), rltsc_sim::percentile(ratios, 0.75));
  }
  std::printf("target: a file task's step at most 1.10 x its class's\n");
}

void compare_randomized(const std::map<std::string, std::string>& randomize, int steps, int rounds) {
  std::printf("\n%-18s %12s %12s %10s %15s %10s\n", "task", "fixed fps", "random fps", "rand/fixed",
              "quartiles", "pool s");
  for (const auto& info : rltsc_sim::registered_tasks()) {
    double pool_seconds = 0;
    core_fps(info.name, steps / 10, true, randomize, &pool_seconds);  // warm up
    std::vector<double> fixed, varied, ratios;
    for (int round = 0; round < rounds; ++round) {
      fixed.push_back(core_fps(info.name, steps));
      varied.push_back(core_fps(info.name, steps, true, randomize));
      ratios.push_back(varied.back() / fixed.back());
    }
    std::printf("%-18s %12.1f %12.1f %10.3f %7.3f-%.3f %10.3f\n", info.name.c_str(), median(fixed),
                median(varied), median(ratios), rltsc_sim::percentile(ratios, 0.25),
                rltsc_sim::percentile(ratios, 0.75), pool_seconds);
  }
  std::string keys;
  for (const auto& [key, value] : randomize) keys += " " + key + "=" + value;
  std::printf("randomised with%s; target: at least 0.90 x the fixed look's frames/s\n", keys.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "rltsc_sim_bench");
  ros::NodeHandle node, params("~");
  int steps = 200, rounds = 3;
  params.param("steps", steps, steps);
  params.param("rounds", rounds, rounds);
  const std::string sim = params.param<std::string>("sim", "sim");
  const std::string task_files = params.param<std::string>(
      "task_files", rltsc_sim::find_share_dir("rltsc_agent", "config", "RLTSC_CONFIG_DIR") + "/task_files");
  if (params.param("files_only", false)) {  // (c) alone: no simulator node needed
    compare_task_files(task_files, params.param("file_steps", 5000), std::max(rounds, 5));
    return 0;
  }
  std::map<std::string, std::string> randomize = {
      {"visual.level", params.param<std::string>("randomize_level", "all")}};
  const std::string physics =
      params.param<std::string>("randomize_physics", "");  // e.g. "physics.mass=0.8,1.2"
  for (std::size_t start = 0; start < physics.size();) {
    const std::size_t end = std::min(physics.find(' ', start), physics.size());
    const std::string pair = physics.substr(start, end - start);
    if (const auto equals = pair.find('='); equals != std::string::npos)
      randomize[pair.substr(0, equals)] = pair.substr(equals + 1);
    start = end + 1;
  }
  if (params.param("randomize_only", false)) {  // (d) alone: no simulator node needed
    compare_randomized(randomize, params.param("randomize_steps", 1000), std::max(rounds, 5));
    return 0;
  }
  if (!ros::service::waitForService(sim + "/step", ros::Duration(30))) {
    std::fprintf(stderr, "rltsc_sim_bench: no service %s/step\n", sim.c_str());
    return 1;
  }
  // Persistent connections, as a learner would hold them.
  auto step_client = node.serviceClient<rltsc_msgs::Step>(sim + "/step", true);
  auto reset_client = node.serviceClient<rltsc_msgs::Reset>(sim + "/reset", true);
  std::printf("%-18s %6s %12s %12s %8s %15s\n", "task", "repeat", "core fps", "ros fps", "ros/core",
              "quartiles");
  double ratio_sum = 0;
  int tasks = 0;
  for (const auto& info : rltsc_sim::registered_tasks()) {
    rltsc_msgs::LoadTask load;
    load.request.task = info.name;
    if (!ros::service::call(sim + "/load_task", load) || !load.response.success) {
      std::fprintf(stderr, "rltsc_sim_bench: cannot load %s: %s\n", info.name.c_str(),
                   load.response.message.c_str());
      return 1;
    }
    const int dim = load.response.spec.action_dim;
    service_fps(step_client, reset_client, dim, 20);  // warm up
    std::vector<double> core, ros_path, ratios;
    for (int round = 0; round < rounds; ++round) {
      core.push_back(core_fps(info.name, steps));
      ros_path.push_back(service_fps(step_client, reset_client, dim, steps));
      ratios.push_back(ros_path.back() / core.back());
    }
    const double ratio = median(ratios);
    std::printf("%-18s %6d %12.1f %12.1f %8.3f %7.3f-%.3f\n", info.name.c_str(), info.default_action_repeat,
                median(core), median(ros_path), ratio, rltsc_sim::percentile(ratios, 0.25),
                rltsc_sim::percentile(ratios, 0.75));
    ratio_sum += ratio;
    ++tasks;
  }
  std::printf("mean ros/core ratio: %.3f (target >= 0.9)\n", ratio_sum / tasks);
  compare_task_files(task_files, params.param("file_steps", 5000), std::max(rounds, 5));
  compare_randomized(randomize, params.param("randomize_steps", 1000), std::max(rounds, 5));
  return 0;
}
