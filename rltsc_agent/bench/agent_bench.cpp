// rltsc_agent_bench: environment steps per second of the trainer with
// learning off (random actions, frames stored, no updates), through
// simulator nodes vs in-process, with 1, 2 and 4 training simulators.
// Needs sim_0 ... sim_3 and sim_eval running (launch/agent_bench.launch).
//   ~env_steps (8000 per simulator), ~mode (rltsc: pixels), ~rounds (1),
//   ~counts ("1,2,4")

#include <ros/ros.h>

#include <chrono>
#include <cstdio>

#include "rltsc_agent/ros_environment.h"
#include "rltsc_agent/trainer.h"

namespace {

using namespace rltsc_agent;
using Clock = std::chrono::steady_clock;

std::atomic<bool> never{false};

// Steps per second between the first progress report (after the opening
// evaluation) and the last one before the closing evaluation.
double measure(const ResolvedConfig& config, std::vector<std::unique_ptr<EnvironmentSource>> training,
               std::unique_ptr<EnvironmentSource> evaluation) {
  Trainer trainer(config, std::move(training), std::move(evaluation));
  std::vector<std::pair<Clock::time_point, long>> reports;
  trainer.set_progress_callback(
      [&](const TrainerProgress& p) { reports.emplace_back(Clock::now(), p.env_steps); });
  trainer.run();
  if (reports.size() < 3) throw std::runtime_error("too few progress reports to time");
  const auto& first = reports.front();
  const auto& last = reports[reports.size() - 2];
  return (last.second - first.second) / std::chrono::duration<double>(last.first - first.first).count();
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "agent_bench");
  ros::NodeHandle params("~");
  const long per_sim = params.param("env_steps", 8000);
  const std::string mode = params.param<std::string>("mode", "rltsc");
  const int rounds = params.param("rounds", 1);
  std::vector<int> counts;
  for (const char c : params.param<std::string>("counts", "1,2,4")) {
    if (c >= '1' && c <= '9') counts.push_back(c - '0');
  }
  try {
    std::printf("%-5s %12s %12s %8s   (%s, env steps/s, learning off)\n", "sims", "in-process", "ROS",
                "ratio", mode.c_str());
    for (int round = 0; round < rounds; ++round) {
      for (int n : counts) {
        const long steps = per_sim * n;
        const ResolvedConfig config = resolve_config(
            default_config_dir(),
            {"mode=" + mode, "env_steps=" + std::to_string(steps), "init_random_steps=100000000",
             "eval_episodes=1", "eval_every=100000000", "log_every=" + std::to_string(steps / 8),
             "checkpoint_every=0", "replay_capacity=" + std::to_string(std::max(10000L, steps)),
             "output_dir=/tmp/rltsc_agent_bench"});
        rltsc_sim::EnvironmentConfig local;
        local.task = config.train.task;
        local.action_repeat = config.train.action_repeat;
        local.render = config.agent.pixels();
        std::vector<std::unique_ptr<EnvironmentSource>> in_process, through_ros;
        for (int i = 0; i < n; ++i) {
          in_process.push_back(std::make_unique<LocalEnvironment>(local));
          through_ros.push_back(
              std::make_unique<RosEnvironment>("sim_" + std::to_string(i), SimulatorWaits(), never));
        }
        const double a = measure(config, std::move(in_process), std::make_unique<LocalEnvironment>(local));
        const double b = measure(config, std::move(through_ros),
                                 std::make_unique<RosEnvironment>("sim_eval", SimulatorWaits(), never));
        std::printf("%-5d %12.0f %12.0f %8.3f\n", n, a, b, b / a);
        std::fflush(stdout);
      }
    }
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rltsc_agent_bench: %s\n", error.what());
    return 1;
  }
  return 0;
}
