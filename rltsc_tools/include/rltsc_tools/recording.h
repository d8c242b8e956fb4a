#pragma once

// Episodes as rltsc_recorder writes them into bags, read back for
// re-simulation and offline evaluation.

#include <rltsc_msgs/EpisodeStart.h>
#include <rltsc_msgs/StepRecord.h>
#include <sensor_msgs/Image.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace rltsc_tools {

struct RecordedEpisode {
  rltsc_msgs::EpisodeStart start;                        ///< empty task if not in the bags
  std::map<std::int64_t, rltsc_msgs::StepRecord> steps;  ///< by step_index (1, 2, ...)
  /// The start says the simulator renders and the episode's bag holds camera
  /// frames (a recorder with ~images false writes none): every step's frame
  /// must then be there.
  bool frames_recorded = false;
  bool has_start() const { return !start.task.empty(); }
  /// Steps 1..n all present and the last one ends the episode.
  bool complete() const;
};

struct Recording {
  std::map<std::int64_t, RecordedEpisode> episodes;  ///< by episode_id
  std::map<ros::Time, sensor_msgs::Image> frames;    ///< camera frames by simulated time
};

/// Adds one bag's episodes and frames to `recording`. std::runtime_error
/// naming the bag if it is missing, unreadable (an unindexed bag left by a
/// crash: rosbag reindex it), of another message version, or holds no
/// episodes.
void read_bag(const std::string& path, Recording& recording);

}  // namespace rltsc_tools
