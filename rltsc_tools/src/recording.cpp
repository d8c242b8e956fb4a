#include "rltsc_tools/recording.h"

#include <rltsc_msgs/EpisodeStartV1.h>
#include <rltsc_msgs/StepRecordV1.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <vector>

#include "rltsc_sim/bounded_deserialize.h"

namespace rltsc_tools {

namespace {

// A bag's records (rosbag format 2.0: header length, header fields
// "name=value" each with its length, data length, data), checked before
// rosbag parses them: rosbag_storage reads a header field whose length
// runs past its header (a heap overread in ros::Header::parse, found by
// fuzz_bag), and a connection record's data, a header of its own, the
// same way. Uncompressed chunks are checked record by record inside too.
// Only headers are read (record headers and connection data); other data
// is skipped over.
class BagStructure {
 public:
  explicit BagStructure(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw std::runtime_error("cannot read bag '" + path + "': it cannot be opened");
    in_.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(in_.tellg());
  }

  void check() {
    const std::string magic = "#ROSBAG V2.0\n";
    if (size_ < magic.size() || text_at(0, magic.size()) != magic) fail(0, "not a ROS bag of format 2.0");
    records(magic.size(), size_);
  }

 private:
  std::string text_at(std::uint64_t at, std::size_t length) {
    std::string text(length, '\0');
    in_.seekg(static_cast<std::streamoff>(at));
    if (!in_.read(text.data(), static_cast<std::streamsize>(length))) fail(at, "unreadable");
    return text;
  }
  std::uint32_t u32_at(std::uint64_t at) {
    std::uint32_t v;
    std::memcpy(&v, text_at(at, 4).data(), 4);
    return v;
  }

  void records(std::uint64_t at, std::uint64_t end) {
    while (at < end) {
      const std::uint64_t record = at;
      if (end - at < 4) fail(record, "a record cut short");
      const std::uint32_t header_length = u32_at(at);
      at += 4;
      if (header_length > end - at)
        fail(record, "a header of " + std::to_string(header_length) + " bytes runs past the end");
      const std::vector<std::string> header = fields(record, at, at + header_length, "header");
      at += header_length;
      const auto has = [&header](const std::string& field) {
        return std::find(header.begin(), header.end(), field) != header.end();
      };
      if (end - at < 4) fail(record, "a record without its data length");
      const std::uint32_t data_length = u32_at(at);
      at += 4;
      if (data_length > end - at)
        fail(record, "data of " + std::to_string(data_length) + " bytes runs past the end");
      if (has(std::string("op=\x05", 4)) && has("compression=none")) records(at, at + data_length);
      // A connection record's data is a connection header, parsed the same way.
      if (has(std::string("op=\x07", 4))) fields(record, at, at + data_length, "connection header");
      at += data_length;
    }
  }

  // The "name=value" fields of a header that spans [at, end), each with
  // its length before it; every length must stay inside.
  std::vector<std::string> fields(std::uint64_t record, std::uint64_t at, std::uint64_t end,
                                  const std::string& what) {
    std::vector<std::string> out;
    const std::uint64_t size = end - at;
    while (at < end) {
      if (end - at < 4) fail(record, "a " + what + " field cut short");
      const std::uint32_t field_length = u32_at(at);
      at += 4;
      if (field_length > end - at) {
        fail(record, "a " + what + " field of " + std::to_string(field_length) + " bytes runs past its " +
                         std::to_string(size) + "-byte " + what);
      }
      out.push_back(text_at(at, field_length));
      if (out.back().find('=') == std::string::npos) fail(record, "a " + what + " field without '='");
      at += field_length;
    }
    return out;
  }

  [[noreturn]] void fail(std::uint64_t offset, const std::string& what) {
    throw std::runtime_error("bag '" + path_ + "' is damaged at byte " + std::to_string(offset) + ": " +
                             what + " (a bag cut short by a crash: `rosbag reindex` it first)");
  }

  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
};

}  // namespace

std::string EpisodeKey::text() const {
  return simulator + " episode " + std::to_string(episode_id) +
         (run_id.empty() ? "" : " (run " + run_id + ")");
}

std::string simulator_of(const std::string& topic) {
  for (const std::string camera : {"/camera/image_raw", "/camera/camera_info"}) {
    if (topic.size() > camera.size() &&
        topic.compare(topic.size() - camera.size(), camera.size(), camera) == 0)
      return topic.substr(0, topic.size() - camera.size());
  }
  const std::size_t slash = topic.rfind('/');
  return slash == std::string::npos ? "" : topic.substr(0, slash);
}

const sensor_msgs::Image* Recording::frame(const std::string& simulator, const ros::Time& stamp) const {
  const auto found = frames.find({simulator, stamp});
  return found == frames.end() ? nullptr : &found->second;
}

namespace {

// Bags written before run ids: the same fields but run_id (empty here).
rltsc_msgs::EpisodeStart upgraded(const rltsc_msgs::EpisodeStartV1& old) {
  rltsc_msgs::EpisodeStart msg;
  msg.header = old.header;
  msg.task = old.task;
  msg.action_repeat = old.action_repeat;
  msg.seed = old.seed;
  msg.episode_id = old.episode_id;
  msg.image_width = old.image_width;
  msg.image_height = old.image_height;
  msg.camera = old.camera;
  msg.state = old.state;
  msg.initial_state = old.initial_state;
  return msg;
}

rltsc_msgs::StepRecord upgraded(const rltsc_msgs::StepRecordV1& old) {
  rltsc_msgs::StepRecord msg;
  msg.header = old.header;
  msg.episode_id = old.episode_id;
  msg.step_index = old.step_index;
  msg.action = old.action;
  msg.state = old.state;
  msg.reward = old.reward;
  msg.discount = old.discount;
  msg.step_type = old.step_type;
  return msg;
}

// A message of the current definition, or of the one before run ids (the
// V1 type has the old fields, hence the old MD5 sum).
// rosbag's instantiate<M> lets roscpp resize an array to whatever length
// the bytes claim: a damaged bag's image claiming 4 GB of data was
// allocated whole (fuzz_bag). The message's bytes go through the bounded
// deserializer instead; nothing: another message type (instantiate's test).
template <typename M>
std::optional<M> bounded_instantiate(const rosbag::MessageInstance& m) {
  if (m.getMD5Sum() != ros::message_traits::md5sum<M>() && m.getMD5Sum() != "*") return std::nullopt;
  std::vector<std::uint8_t> bytes(m.size());
  ros::serialization::OStream stream(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
  m.write(stream);
  M message;
  try {
    rltsc_sim::bounded_deserialize(bytes.data(), bytes.size(), message);
  } catch (const std::length_error& error) {
    throw std::runtime_error(m.getTopic() + " holds a damaged " + m.getDataType() + ": " + error.what());
  }
  return message;
}

template <typename Current, typename Before>
Current either_version(const rosbag::MessageInstance& m, const std::string& name) {
  if (auto msg = bounded_instantiate<Current>(m)) return *msg;
  if (auto old = bounded_instantiate<Before>(m)) return upgraded(*old);
  throw std::runtime_error(m.getTopic() + " holds " + name + " of another version");
}

}  // namespace

bool RecordedEpisode::complete() const {
  if (steps.empty() || steps.rbegin()->second.step_type != rltsc_msgs::StepRecord::LAST) return false;
  return steps.begin()->first == 1 && steps.rbegin()->first == static_cast<std::int64_t>(steps.size());
}

void read_bag(const std::string& path, Recording& out) {
  BagStructure(path).check();
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& error) {
    throw std::runtime_error("cannot read bag '" + path + "': " + error.what() +
                             " (a bag cut short by a crash: `rosbag reindex` it first)");
  }
  std::size_t starts = 0, records = 0, frames = 0;
  std::vector<EpisodeKey> started_here;  // an episode lives in one bag: the recorder splits at starts
  try {
    for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
      const std::string& type = m.getDataType();
      const std::string simulator = simulator_of(m.getTopic());
      if (type == "rltsc_msgs/EpisodeStart") {
        const auto msg =
            either_version<rltsc_msgs::EpisodeStart, rltsc_msgs::EpisodeStartV1>(m, "EpisodeStart");
        const EpisodeKey key{simulator, msg.run_id, msg.episode_id};
        out.episodes[key].key = key;
        out.episodes[key].start = msg;
        started_here.push_back(key);
        ++starts;
      } else if (type == "rltsc_msgs/StepRecord") {
        const auto msg = either_version<rltsc_msgs::StepRecord, rltsc_msgs::StepRecordV1>(m, "StepRecord");
        const EpisodeKey key{simulator, msg.run_id, msg.episode_id};
        out.episodes[key].key = key;
        out.episodes[key].steps[msg.step_index] = msg;
        ++records;
      } else if (type == "sensor_msgs/Image") {
        auto msg = bounded_instantiate<sensor_msgs::Image>(m);
        if (msg) out.frames[{simulator, msg->header.stamp}] = *msg;
        ++frames;
      }
    }
  } catch (const rosbag::BagException& error) {
    throw std::runtime_error("bag '" + path + "' is damaged: " + error.what());
  } catch (const std::runtime_error& error) {
    throw std::runtime_error("bag '" + path + "': " + error.what());
  }
  for (const EpisodeKey& key : started_here) {
    RecordedEpisode& episode = out.episodes[key];
    episode.frames_recorded = frames > 0 && episode.start.image_width > 0;
  }
  if (starts == 0) {
    throw std::runtime_error("bag '" + path + "' holds no episodes (no rltsc_msgs/EpisodeStart; " +
                             std::to_string(records) + " step records)");
  }
}

}  // namespace rltsc_tools
