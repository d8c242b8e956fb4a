// Bags from bytes, read the way rltsc_resim and rltsc_offline_eval read
// them (rltsc_tools::read_bag), and every episode with a start
// re-simulated as rltsc_resim does. Seeds: recordings of a cartpole episode
// (episode start, step records; camera frames in one), uncompressed, lz4, bz2.

#include <rosbag/bag.h>

#include <cstdlib>

#include "rltsc_sim/environment.h"
#include "rltsc_sim/ros_conversions.h"
#include "rltsc_tools/recording.h"
#include "rltsc_tools/resimulation.h"
#include "scratch.h"

namespace {

using namespace rltsc_sim;

// What rltsc_recorder writes for one short episode, with 16x16 frames or
// from a simulator without pixels (re-simulated without a GL context: fast).
void write_recording(const std::string& path, rosbag::compression::CompressionType compression, bool frames) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  bag.setCompression(compression);
  bag.setChunkThreshold(4096);  // several chunks
  EnvironmentConfig config;
  config.render = frames;
  config.image_width = config.image_height = 16;
  Environment env(config);
  TimeStep step = env.reset(11);
  const rltsc_msgs::EpisodeStart start = make_episode_start(env, step, 11);
  const ros::Time first = std::max(start.header.stamp, ros::TIME_MIN);  // as the recorder clamps it
  bag.write("/sim/episode_start", first, start);
  if (frames)
    bag.write("/sim/camera/image_raw", first, to_image_msg(step.frame, start.header.stamp, "camera"));
  for (int i = 0; i < 6; ++i) {
    const std::vector<double> action{i % 2 ? 0.7 : -0.4};
    step = env.step(action);
    const rltsc_msgs::StepRecord record = make_step_record(step, action);
    bag.write("/sim/step_record", record.header.stamp, record);
    if (frames) {
      bag.write("/sim/camera/image_raw", record.header.stamp,
                to_image_msg(step.frame, record.header.stamp, "camera"));
    }
  }
  bag.close();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rltsc_fuzz::quiet_ros_logs();
  if (const char* dir = std::getenv("RLTSC_FUZZ_WRITE_SEEDS")) {
    std::filesystem::create_directories(dir);
    write_recording(std::string(dir) + "/episode_frames.bag", rosbag::compression::Uncompressed, true);
    write_recording(std::string(dir) + "/episode.bag", rosbag::compression::Uncompressed, false);
    write_recording(std::string(dir) + "/episode_lz4.bag", rosbag::compression::LZ4, false);
    write_recording(std::string(dir) + "/episode_bz2.bag", rosbag::compression::BZ2, false);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path path = rltsc_fuzz::scratch_dir("bag") / "input.bag";
  rltsc_fuzz::write_file(path, data, size);
  rltsc_tools::Recording recording;
  try {
    rltsc_tools::read_bag(path.string(), recording);
  } catch (const std::runtime_error&) {
    return 0;  // the tools' exit status 1 with this message
  }
  for (const auto& [id, episode] : recording.episodes) {
    episode.complete();
    if (!episode.has_start()) continue;
    try {
      const rltsc_tools::Verdict verdict = rltsc_tools::resimulate(episode, recording);
      if (verdict.steps > episode.steps.size()) std::abort();
    } catch (const std::exception&) {
      // "cannot re-simulate: ..." in rltsc_resim's table
    }
  }
  return 0;
}
