// rltsc_rollout: roll out a task with random, zero or constant actions and
// print each episode's return and the agent steps per second; optionally
// render (and save) frames. No ROS.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <random>
#include <stdexcept>
#include <string>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/png_writer.h"
#include "rltsc_sim/statistics.h"

namespace {

struct Options {
  rltsc_sim::EnvironmentConfig env;
  std::string policy = "random";  // random | zero | constant
  double constant = 0.0;
  int episodes = 1;
  std::uint64_t seed = 0;
  std::string frames_dir;  // empty: no PNGs
  int frame_every = 1;
  bool render = false;  // frames rendered (and timed) even when none is saved
};

void print_usage() {
  std::cout << "usage: rltsc_rollout [options]\n"
               "  --task NAME|FILE      a registered task or a task file (.yaml; default cartpole_swingup);\n"
               "                        --list-tasks lists the registered ones\n"
               "  --policy P            random | zero | constant (default random)\n"
               "  --constant V          action value for --policy constant (default 0)\n"
               "  --episodes N          episodes to run (default 1)\n"
               "  --seed S              seed for resets and random actions (default 0)\n"
               "  --action-repeat K     control steps per action (default: the task's)\n"
               "  --save-frames DIR     write the camera frame of every agent step as PNG\n"
               "  --frame-every N       only every Nth frame (default 1)\n"
               "  --render              render every agent step's frame without saving it (for frames/s)\n"
               "  --width W --height H  image size (default: the task's, 84 x 84 unless its file says)\n"
               "  --camera C            camera name or index (default: the task's, else camera 0)\n"
               "  --backend B           osmesa | egl (default: the one this build has)\n"
               "  --randomize LEVEL     visual randomisation: none color_easy color_hard camera lights\n"
               "                        textures all (default: the task's, none for the suite)\n"
               "  --strength S          the level's strength in [0, 1] (default 1)\n"
               "  --visual-seed N       randomize.seed: which worlds (default 0)\n"
               "  --held-out            draw held-out (test) worlds instead of training ones\n"
               "  --randomize-key K=V   any randomize key, e.g. physics.mass=0.8,1.2 or physics.latency=2\n";
}

Options parse(int argc, char** argv) {
  Options options;
  options.env.render = false;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument("missing value after " + flag);
      return argv[++i];
    };
    if (flag == "--help" || flag == "-h") {
      print_usage();
      std::exit(0);
    } else if (flag == "--list-tasks") {
      for (const auto& info : rltsc_sim::registered_tasks()) std::cout << info.name << "\n";
      std::exit(0);
    } else if (flag == "--task")
      options.env.task = value();
    else if (flag == "--policy")
      options.policy = value();
    else if (flag == "--constant")
      options.constant = std::stod(value());
    else if (flag == "--episodes")
      options.episodes = std::stoi(value());
    else if (flag == "--seed")
      options.seed = std::stoull(value());
    else if (flag == "--action-repeat")
      options.env.action_repeat = std::stoi(value());
    else if (flag == "--save-frames")
      options.frames_dir = value();
    else if (flag == "--frame-every")
      options.frame_every = std::stoi(value());
    else if (flag == "--render")
      options.render = true;
    else if (flag == "--width")
      options.env.image_width = std::stoi(value());
    else if (flag == "--height")
      options.env.image_height = std::stoi(value());
    else if (flag == "--camera")
      options.env.camera = value();
    else if (flag == "--backend")
      options.env.render_backend = rltsc_sim::parse_render_backend(value());
    else if (flag == "--randomize")
      options.env.randomize["visual.level"] = value();
    else if (flag == "--strength")
      options.env.randomize["visual.strength"] = value();
    else if (flag == "--visual-seed")
      options.env.randomize["seed"] = value();
    else if (flag == "--held-out")
      options.env.randomize["held_out"] = "true";
    else if (flag == "--randomize-key") {
      const std::string pair = value();
      const auto equals = pair.find('=');
      if (equals == std::string::npos || equals == 0)
        throw std::invalid_argument("--randomize-key takes KEY=VALUE, not '" + pair + "'");
      options.env.randomize[pair.substr(0, equals)] = pair.substr(equals + 1);
    } else
      throw std::invalid_argument("unknown option " + flag + " (see --help)");
  }
  if (options.policy != "random" && options.policy != "zero" && options.policy != "constant") {
    throw std::invalid_argument("unknown policy '" + options.policy + "' (random, zero, constant)");
  }
  if (options.episodes < 1 || options.frame_every < 1) {
    throw std::invalid_argument("--episodes and --frame-every must be >= 1");
  }
  options.env.render = options.render || !options.frames_dir.empty();
  return options;
}

void save_frame(const Options& options, const rltsc_sim::TimeStep& step) {
  if (options.frames_dir.empty() || step.step_index % options.frame_every != 0) return;
  char name[64];
  std::snprintf(name, sizeof(name), "/ep%03lld_step%04lld.png", static_cast<long long>(step.episode_id),
                static_cast<long long>(step.step_index));
  rltsc_sim::write_png(options.frames_dir + name, step.frame);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options options = parse(argc, argv);
    if (!options.frames_dir.empty()) std::filesystem::create_directories(options.frames_dir);
    rltsc_sim::Environment env(options.env);
    if (env.texture_pool_seconds() > 0)
      std::printf("texture pool: %d variants per texture built in %.3f s\n",
                  env.randomization().visual.texture_pool, env.texture_pool_seconds());
    const int action_dim = env.spec().action_dim;
    std::mt19937_64 action_rng(options.seed ^ 0x9e3779b97f4a7c15ULL);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    std::vector<double> returns;
    long agent_steps = 0;
    const auto start = std::chrono::steady_clock::now();
    for (int episode = 0; episode < options.episodes; ++episode) {
      rltsc_sim::TimeStep step =
          env.reset(episode == 0 ? std::optional<std::uint64_t>(options.seed) : std::nullopt);
      save_frame(options, step);
      double episode_return = 0;
      while (!step.last()) {
        std::vector<double> action(action_dim, options.policy == "constant" ? options.constant : 0.0);
        if (options.policy == "random")
          for (double& a : action) a = uniform(action_rng);
        step = env.step(action);
        ++agent_steps;
        episode_return += step.reward;
        save_frame(options, step);
      }
      returns.push_back(episode_return);
      if (env.randomization().active())
        std::printf("episode %d return %.3f (world %llu)\n", episode, episode_return,
                    static_cast<unsigned long long>(env.world()));
      else
        std::printf("episode %d return %.3f\n", episode, episode_return);
    }
    const rltsc_sim::MeanStd stats = rltsc_sim::mean_and_std(returns);
    std::printf("mean return over %d episodes: %.3f (std %.3f)\n", options.episodes, stats.mean, stats.std);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // With frames, an agent step is the task's action repeat of physics and one render.
    std::printf("%ld agent steps (action repeat %d) in %.2f s: %.1f %s\n", agent_steps,
                env.spec().action_repeat, seconds, agent_steps / seconds,
                options.env.render ? "frames/s" : "agent steps/s (no rendering)");
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rltsc_rollout: %s\n", error.what());
    return 1;
  }
  return 0;
}
