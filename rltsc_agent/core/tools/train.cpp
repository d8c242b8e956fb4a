// rltsc_train: trains any mode on any task in process (no ROS).
//   rltsc_train [--config-dir DIR] [--check] [--sections] key=value ...
// e.g. rltsc_train task=cartpole_swingup mode=sac_state env_steps=100000 output_dir=runs/sac

#include <torch/cuda.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rltsc_agent/trainer.h"
#include "rltsc_agent/update_sections.h"

namespace {

rltsc_agent::Trainer* running_trainer = nullptr;

// Ctrl-C or a kill: finish the agent step, checkpoint, exit. A second signal
// is left to the default action, for a run that must die now.
void stop_training(int signal) {
  if (running_trainer) running_trainer->request_stop();
  std::signal(signal, SIG_DFL);
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_dir;  // --config-dir, else found in try below (a failed search is an error message)
  std::vector<std::string> overrides;
  bool check_only = false, sections = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::printf(
          "usage: rltsc_train [--config-dir DIR] [--check] [--sections] key=value ...\n"
          "keys: see config/defaults.yaml (mode, task, seed, env_steps, device,\n"
          "      output_dir, eval_every, batch_size, tsc.teacher_grad, ...)\n"
          "--check: resolve and validate the settings, print them, train nothing\n"
          "--sections: at the end, print where this session's time went, part by part\n");
      return 0;
    }
    if (arg == "--check") {
      check_only = true;
    } else if (arg == "--sections") {
      sections = true;
    } else if (arg == "--config-dir" && i + 1 < argc) {
      config_dir = argv[++i];
    } else {
      overrides.push_back(arg);
    }
  }
  try {
    if (config_dir.empty()) config_dir = rltsc_agent::default_config_dir();
    const auto config = rltsc_agent::resolve_config(config_dir, overrides);
    if (check_only) {  // what a sweep asks before it submits anything
      std::printf("%s", rltsc_agent::to_yaml(config).c_str());
      return 0;
    }
    rltsc_agent::Trainer trainer(config);
    running_trainer = &trainer;
    std::signal(SIGINT, stop_training);
    std::signal(SIGTERM, stop_training);
    const auto start = std::chrono::steady_clock::now();
    std::unique_ptr<rltsc_agent::SectionTimer> timer;
    if (sections) {
      // On a GPU each part waits for its kernels, as in rltsc_learner_bench.
      const bool cuda = torch::Device(config.agent.device).is_cuda();
      timer = std::make_unique<rltsc_agent::SectionTimer>(
          cuda ? std::function<void()>([] { torch::cuda::synchronize(); }) : std::function<void()>());
    }
    const auto result = trainer.run();
    running_trainer = nullptr;
    if (timer) {
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::printf("where this session's time went:\n%s",
                  timer->table(wall, 1, 1, "part (s over the session)", "  ").c_str());
    }
    if (trainer.stop_requested()) {
      std::printf("resume with: rltsc_train resume=%s/checkpoint (and the same settings)\n",
                  config.train.output_dir.c_str());
      return 130;
    }
    std::printf("final evaluation: %.1f +- %.1f over %zu episodes\n", result.mean, result.std,
                result.returns.size());
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rltsc_train: %s\n", error.what());
    return 1;
  }
  return 0;
}
