#include "rltsc_tools/resimulation.h"

#include <cstdio>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/ros_conversions.h"

namespace rltsc_tools {

using namespace rltsc_sim;

namespace {

std::string at_step(std::int64_t index, const std::string& what) {
  return "step " + std::to_string(index) + ": " + what;
}

}  // namespace

Verdict resimulate(const RecordedEpisode& episode, const Recording& recording,
                   const std::map<std::string, std::string>& task_files) {
  Verdict v;
  const rltsc_msgs::EpisodeStart& start = episode.start;
  EnvironmentConfig config;
  const auto file = task_files.find(start.task);
  config.task = file != task_files.end() ? file->second : start.task;
  config.action_repeat = start.action_repeat;
  config.render = start.image_width > 0;
  if (config.render) {
    config.image_width = start.image_width;
    config.image_height = start.image_height;
    config.camera = start.camera;
  }
  const EnvironmentState initial = episode_start_state(start);
  // A randomised episode names the settings that drew its world: the same
  // simulator draws it again from the recorded world seed.
  if (initial.randomization) config.randomize = parse_randomization_words(initial.randomization->settings);
  Environment env(config);
  env.restore_state(initial);
  auto compare_frame = [&](const ros::Time& stamp, const Image& frame,
                           std::int64_t index) -> std::optional<std::string> {
    if (frame.empty()) return std::nullopt;
    const sensor_msgs::Image* recorded = recording.frame(episode.key.simulator, stamp);
    if (!recorded) {
      if (episode.frames_recorded) return at_step(index, "camera frame missing from the recording");
      return std::nullopt;  // recorded without images
    }
    ++v.frames_compared;
    if (!(from_image_msg(*recorded) == frame)) return at_step(index, "camera frame differs");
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

}  // namespace rltsc_tools
