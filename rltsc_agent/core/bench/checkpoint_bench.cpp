// rltsc_checkpoint_bench: how long a whole checkpoint takes to write and to
// read back with a full pixel replay (cheetah's shapes: 84x84 frames, 17
// state numbers, 6 actions), the checkpoint a Ctrl-C must write inside
// roslaunch's SIGINT window. The baseline, measured in the same run: the
// same number of bytes written to the same disk as one plain file.
//   rltsc_checkpoint_bench [capacity=100000] [repeats=3] [dir=/tmp/rltsc_checkpoint_bench]

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "rltsc_agent/checkpoint.h"
#include "rltsc_agent/config.h"

namespace {

using namespace rltsc_agent;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::uintmax_t folder_bytes(const std::string& dir) {
  std::uintmax_t total = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) total += entry.file_size();
  }
  return total;
}

// `bytes` in 8 MiB writes, closed (flushed to the page cache, as the checkpoint is).
double plain_write_seconds(const std::string& path, std::uintmax_t bytes) {
  std::vector<char> block(8 << 20, 1);
  const auto start = Clock::now();
  std::ofstream out(path, std::ios::binary);
  for (std::uintmax_t left = bytes; left > 0;) {
    const std::size_t n = static_cast<std::size_t>(std::min<std::uintmax_t>(left, block.size()));
    out.write(block.data(), static_cast<std::streamsize>(n));
    left -= n;
  }
  out.close();
  const double seconds = seconds_since(start);
  std::filesystem::remove(path);
  return seconds;
}

}  // namespace

int main(int argc, char** argv) {
  int capacity = 100000, repeats = 3;
  std::string dir = "/tmp/rltsc_checkpoint_bench";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const std::size_t eq = arg.find('=');
    const std::string key = arg.substr(0, eq), value = eq == std::string::npos ? "" : arg.substr(eq + 1);
    if (key == "capacity") {
      capacity = std::stoi(value);
    } else if (key == "repeats") {
      repeats = std::stoi(value);
    } else if (key == "dir") {
      dir = value;
    } else {
      std::fprintf(stderr, "unknown argument '%s' (capacity=, repeats=, dir=)\n", arg.c_str());
      return 2;
    }
  }
  const ResolvedConfig config = resolve_config(default_config_dir(), {"task=cheetah_run", "mode=rltsc"});
  const int height = 84, width = 84, state_dim = 17, action_dim = 6;
  ObservationSpec spec;
  spec.action_dim = action_dim;
  spec.state_dim = state_dim;
  spec.channels = 3 * config.agent.frame_stack;
  spec.height = height;
  spec.width = width;
  Learner learner(config.agent, spec, 1);

  // A full buffer of noise frames in 1000-step episodes.
  ReplayBuffer buffer(capacity, {3, height, width}, state_dim, action_dim, config.agent.frame_stack);
  std::mt19937_64 rng(1);
  std::vector<std::uint8_t> frame(3 * height * width);
  std::vector<double> state(state_dim, 0.5), action(action_dim, 0.1);
  auto noise = [&] {
    for (std::size_t b = 0; b < frame.size(); b += 8) {
      const std::uint64_t r = rng();
      std::memcpy(frame.data() + b, &r, std::min<std::size_t>(8, frame.size() - b));
    }
  };
  for (int step = 0; step < capacity; ++step) {
    noise();
    if (step % 1000 == 0) buffer.add_first(frame.data(), state);
    noise();
    buffer.add_step(action, 1.0, 1.0, frame.data(), state);
  }
  RunState state_of_run;
  state_of_run.env_steps = capacity;
  state_of_run.streams.resize(1);

  std::filesystem::create_directories(dir);
  const std::string checkpoint = dir + "/checkpoint";
  std::printf("checkpoint of a %d-transition pixel replay (84x84, cheetah's sizes) in %s\n", capacity,
              dir.c_str());
  std::printf("%6s %10s %10s %10s %10s %10s\n", "repeat", "GB", "write s", "read s", "plain s",
              "write/plain");
  for (int r = 0; r < repeats; ++r) {
    auto start = Clock::now();
    write_checkpoint(checkpoint, learner, {&buffer}, state_of_run);
    const double write_s = seconds_since(start);
    const std::uintmax_t bytes = folder_bytes(checkpoint);
    ReplayBuffer read_back(capacity, {3, height, width}, state_dim, action_dim, config.agent.frame_stack);
    Learner read_learner(config.agent, spec, 2);
    start = Clock::now();
    read_checkpoint(checkpoint, read_learner, {&read_back}, config.train.eval_every);
    const double read_s = seconds_since(start);
    const double plain_s = plain_write_seconds(dir + "/plain.bin", bytes);
    std::printf("%6d %10.2f %10.2f %10.2f %10.2f %10.2f\n", r, bytes / 1e9, write_s, read_s, plain_s,
                write_s / plain_s);
  }
  std::filesystem::remove_all(dir);
  return 0;
}
