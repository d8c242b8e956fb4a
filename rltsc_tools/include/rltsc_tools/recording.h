#pragma once

// Episodes as rltsc_recorder writes them into bags, read back for
// re-simulation and offline evaluation.

#include <rltsc_msgs/EpisodeStart.h>
#include <rltsc_msgs/StepRecord.h>
#include <sensor_msgs/Image.h>

#include <cstdint>
#include <map>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace rltsc_tools {

/// Which episode: ids restart with every incarnation of a simulator (in bags
/// from before run ids, also after a respawn) and repeat across simulators;
/// the three together do not.
struct EpisodeKey {
  std::string simulator;  ///< the namespace its topics came from ("/sim_0")
  std::string run_id;     ///< the simulator incarnation; "" in bags written before run ids
  std::int64_t episode_id = -1;
  bool operator<(const EpisodeKey& other) const {
    return std::tie(simulator, run_id, episode_id) <
           std::tie(other.simulator, other.run_id, other.episode_id);
  }
  /// "/sim_0 episode 3 (run vm-123-20261218T120000)"
  std::string text() const;
};

struct RecordedEpisode {
  EpisodeKey key;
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
  std::map<EpisodeKey, RecordedEpisode> episodes;
  /// Camera frames by simulator and simulated time.
  std::map<std::pair<std::string, ros::Time>, sensor_msgs::Image> frames;
  /// The frame `simulator` published stamped `stamp`, or null.
  const sensor_msgs::Image* frame(const std::string& simulator, const ros::Time& stamp) const;
};

/// The simulator namespace of one of its topics: "/sim_0/step_record" and
/// "/sim_0/camera/image_raw" are both "/sim_0".
std::string simulator_of(const std::string& topic);

/// Adds one bag's episodes and frames to `recording`. Bags of both message
/// versions read (EpisodeStart and StepRecord with and without run_id).
/// std::runtime_error naming the bag if it is missing, unreadable (an
/// unindexed bag left by a crash: rosbag reindex it), of another message
/// version, or holds no episodes.
void read_bag(const std::string& path, Recording& recording);

}  // namespace rltsc_tools
