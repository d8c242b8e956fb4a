// rltsc_resim: re-simulates recorded episodes from their bags and checks
// that rewards, discounts, end markers and camera frames match exactly.
//   rltsc_resim BAG [BAG ...]
// Per episode: the first step that differs, if any (a camera frame missing
// from a recording made with images counts). Exit status 0: every
// recorded step matches; 2: something differs; 1: a bag cannot be used
// (missing, truncated, another schema, no episodes).

#include <cstdio>
#include <optional>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/ros_conversions.h"
#include "rltsc_tools/recording.h"

namespace {

using namespace rltsc_sim;

using rltsc_tools::RecordedEpisode;
using rltsc_tools::Recording;

struct Verdict {
  std::size_t steps = 0, frames_compared = 0;
  double recorded_return = 0;
  bool complete = false;
  std::optional<std::string> first_difference;
};

std::string at_step(std::int64_t index, const std::string& what) {
  return "step " + std::to_string(index) + ": " + what;
}

Verdict resimulate(const RecordedEpisode& episode, const Recording& recording) {
  Verdict v;
  const rltsc_msgs::EpisodeStart& start = episode.start;
  EnvironmentConfig config;
  config.task = start.task;
  config.action_repeat = start.action_repeat;
  config.render = start.image_width > 0;
  if (config.render) {
    config.image_width = start.image_width;
    config.image_height = start.image_height;
    config.camera = start.camera;
  }
  Environment env(config);
  env.restore_state(episode_start_state(start));
  auto compare_frame = [&](const ros::Time& stamp, const Image& frame,
                           std::int64_t index) -> std::optional<std::string> {
    if (frame.empty()) return std::nullopt;
    const auto recorded = recording.frames.find(stamp);
    if (recorded == recording.frames.end()) {
      if (episode.frames_recorded) return at_step(index, "camera frame missing from the recording");
      return std::nullopt;  // recorded without images
    }
    ++v.frames_compared;
    if (!(from_image_msg(recorded->second) == frame)) return at_step(index, "camera frame differs");
    return std::nullopt;
  };
  if (!env.frames().empty()) v.first_difference = compare_frame(start.header.stamp, env.frames().back(), 0);
  std::int64_t expected = 1;
  for (const auto& [index, record] : episode.steps) {
    if (v.first_difference) break;
    if (index != expected) {
      v.first_difference = at_step(expected, "missing from the recording");
      break;
    }
    ++expected;
    const TimeStep step = env.step(record.action);
    ++v.steps;
    v.recorded_return += record.reward;
    char text[160];
    if (step.reward != record.reward) {
      std::snprintf(text, sizeof(text), "reward %.17g, recorded %.17g", step.reward, record.reward);
      v.first_difference = at_step(index, text);
    } else if (step.discount != record.discount ||
               static_cast<std::uint8_t>(step.step_type) != record.step_type) {
      v.first_difference = at_step(index, "discount or end marker differs");
    } else {
      v.first_difference = compare_frame(record.header.stamp, step.frame, index);
    }
    v.complete = record.step_type == rltsc_msgs::StepRecord::LAST;
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::fprintf(stderr, "usage: rltsc_resim BAG [BAG ...]\n");
    return argc < 2 ? 1 : 0;
  }
  Recording recording;
  try {
    for (int i = 1; i < argc; ++i) rltsc_tools::read_bag(argv[i], recording);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rltsc_resim: %s\n", error.what());
    return 1;
  }
  int differing = 0;
  std::size_t total_steps = 0;
  std::printf("%-8s %-18s %6s %7s %10s  %s\n", "episode", "task", "steps", "frames", "return",
              "re-simulation");
  for (const auto& [id, episode] : recording.episodes) {
    if (!episode.has_start()) {
      std::printf("%-8ld %-18s %6zu %7s %10s  skipped: its start is not in these bags\n",
                  static_cast<long>(id), "?", episode.steps.size(), "-", "-");
      continue;
    }
    Verdict v;
    try {
      v = resimulate(episode, recording);
    } catch (const std::exception& error) {
      v.first_difference = std::string("cannot re-simulate: ") + error.what();
    }
    total_steps += v.steps;
    if (v.first_difference) ++differing;
    std::printf("%-8ld %-18s %6zu %7zu %10.3f  %s%s\n", static_cast<long>(id), episode.start.task.c_str(),
                v.steps, v.frames_compared, v.recorded_return,
                v.first_difference ? ("DIFFERS at " + *v.first_difference).c_str() : "matches",
                v.complete ? "" : " (episode incomplete in the recording)");
  }
  std::printf("%zu episodes, %zu steps re-simulated, %d differ\n", recording.episodes.size(), total_steps,
              differing);
  return differing > 0 ? 2 : 0;
}
