#include "rltsc_tools/recording.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <stdexcept>
#include <vector>

namespace rltsc_tools {

bool RecordedEpisode::complete() const {
  if (steps.empty() || steps.rbegin()->second.step_type != rltsc_msgs::StepRecord::LAST) return false;
  return steps.begin()->first == 1 && steps.rbegin()->first == static_cast<std::int64_t>(steps.size());
}

void read_bag(const std::string& path, Recording& out) {
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& error) {
    throw std::runtime_error("cannot read bag '" + path + "': " + error.what() +
                             " (a bag cut short by a crash: `rosbag reindex` it first)");
  }
  std::size_t starts = 0, records = 0, frames = 0;
  std::vector<std::int64_t> started_here;  // an episode lives in one bag: the recorder splits at starts
  try {
    for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
      const std::string& type = m.getDataType();
      if (type == "rltsc_msgs/EpisodeStart") {
        auto msg = m.instantiate<rltsc_msgs::EpisodeStart>();
        if (!msg) throw std::runtime_error(m.getTopic() + " holds EpisodeStart of another version");
        out.episodes[msg->episode_id].start = *msg;
        started_here.push_back(msg->episode_id);
        ++starts;
      } else if (type == "rltsc_msgs/StepRecord") {
        auto msg = m.instantiate<rltsc_msgs::StepRecord>();
        if (!msg) throw std::runtime_error(m.getTopic() + " holds StepRecord of another version");
        out.episodes[msg->episode_id].steps[msg->step_index] = *msg;
        ++records;
      } else if (type == "sensor_msgs/Image") {
        auto msg = m.instantiate<sensor_msgs::Image>();
        if (msg) out.frames[msg->header.stamp] = *msg;
        ++frames;
      }
    }
  } catch (const rosbag::BagException& error) {
    throw std::runtime_error("bag '" + path + "' is damaged: " + error.what());
  } catch (const std::runtime_error& error) {
    throw std::runtime_error("bag '" + path + "': " + error.what());
  }
  for (const std::int64_t id : started_here) {
    RecordedEpisode& episode = out.episodes[id];
    episode.frames_recorded = frames > 0 && episode.start.image_width > 0;
  }
  if (starts == 0) {
    throw std::runtime_error("bag '" + path + "' holds no episodes (no rltsc_msgs/EpisodeStart; " +
                             std::to_string(records) + " step records)");
  }
}

}  // namespace rltsc_tools
