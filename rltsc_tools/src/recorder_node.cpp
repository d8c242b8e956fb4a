// rltsc_recorder: writes a simulator's episodes into rosbags, or a deployed
// policy's session (~mode deploy). Parameters:
//   ~mode              sim | deploy                             (sim)
//   ~sim               simulator namespace                      (sim_0)
//   ~camera            deploy: the camera topic; <camera>/compressed too   (/camera/image_raw)
//   ~command           deploy: the policy's command topic       (/command)
//   ~stamped_command   deploy: its stamped copy, if any         ("")
//   ~output_dir        where bags go                            (required)
//   ~prefix            bag names: <prefix>_<YYYYmmdd-HHMMSS>_<n>.bag   (rltsc)
//   ~episodes_per_bag  a new bag every N episodes; 0: one per session (0)
//   ~compression       lz4 | bz2 | none                         (lz4)
//   ~images            record camera images and camera_info     (true)
// Sets ~connected to true once linked to every publisher (for scripts that
// must not start a session before the recorder listens).
// Recorded topics (names as published): <sim>/episode_start (metadata and
// the initial simulator state), <sim>/step_record (action, reward, end
// marker), <sim>/camera/image_raw, <sim>/camera/camera_info,
// <sim>/joint_states, /tf, /tf_static. Bag time is each message's stamp
// (simulated time), so `rosbag play --clock` replays /clock in step with the
// stamps. Episodes carry their simulator incarnation's run id: a respawned
// simulator's episodes never merge with the earlier ones'.

#include <diagnostic_msgs/DiagnosticArray.h>
#include <rltsc_msgs/EpisodeStart.h>
#include <rltsc_msgs/StepRecord.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Float64MultiArray.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <csignal>
#include <ctime>
#include <filesystem>
#include <memory>
#include <type_traits>

#include "rltsc_sim/bounded_deserialize.h"

namespace {

rosbag::compression::CompressionType compression_from(const std::string& name) {
  if (name == "lz4") return rosbag::compression::LZ4;
  if (name == "bz2") return rosbag::compression::BZ2;
  if (name == "none") return rosbag::compression::Uncompressed;
  throw std::invalid_argument("~compression '" + name + "' is not lz4, bz2 or none");
}

class Recorder {
 public:
  explicit Recorder(ros::NodeHandle& params) {
    sim_ = ros::names::resolve(params.param<std::string>("sim", "sim_0"));
    if (!params.getParam("output_dir", output_dir_)) throw std::invalid_argument("~output_dir is not set");
    prefix_ = params.param<std::string>("prefix", "rltsc");
    episodes_per_bag_ = params.param("episodes_per_bag", 0);
    if (episodes_per_bag_ < 0) throw std::invalid_argument("~episodes_per_bag must be >= 0");
    compression_ = compression_from(params.param<std::string>("compression", "lz4"));
    std::filesystem::create_directories(output_dir_);
    char stamp[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", std::localtime(&now));
    session_ = stamp;

    ros::NodeHandle node;
    const std::string mode = params.param<std::string>("mode", "sim");
    if (mode == "sim") {
      subscribe_simulator(node, params.param("images", true));
    } else if (mode == "deploy") {
      subscribe_deployment(node, params);
    } else {
      throw std::invalid_argument("~mode '" + mode + "' is not sim or deploy");
    }
    subscribe<tf2_msgs::TFMessage>(node, "/tf", [this](const auto& e) { write(e); });
    // Latched: each simulator's set of fixed frames arrives once a connection (and again after load_task).
    subscribe<tf2_msgs::TFMessage>(node, "/tf_static", [this](const auto& e) { write(e); });
    ROS_INFO("rltsc_recorder: recording %s into %s/%s_%s_*.bag", sim_.c_str(), output_dir_.c_str(),
             prefix_.c_str(), session_.c_str());
    // ~connected turns true once every subscription has its publisher linked:
    // from then on nothing the simulator publishes is missed.
    params.setParam("connected", false);
    connection_check_ =
        node.createWallTimer(ros::WallDuration(0.1), [this, params](const ros::WallTimerEvent&) {
          if (!connected()) return;
          params.setParam("connected", true);
          ROS_INFO("rltsc_recorder: connected to %s", sim_.c_str());
          connection_check_.stop();
        });
  }

  ~Recorder() { close(); }

  void close() {
    if (!bag_) return;
    bag_->close();
    std::filesystem::rename(path_ + ".active", path_);
    ROS_INFO("rltsc_recorder: closed %s (%d complete episodes)", path_.c_str(), episodes_in_bag_);
    bag_.reset();
  }

 private:
  // Every message is deserialized with its array lengths checked first
  // (rltsc_sim/bounded_deserialize.h): a malformed one is dropped, logged.
  void subscribe_simulator(ros::NodeHandle& node, bool images) {
    subscribe<rltsc_msgs::EpisodeStart>(node, sim_ + "/episode_start",
                                        [this](const auto& e) { on_episode_start(e); });
    subscribe<rltsc_msgs::StepRecord>(node, sim_ + "/step_record",
                                      [this](const auto& e) { on_step_record(e); });
    subscribe<sensor_msgs::JointState>(node, sim_ + "/joint_states", [this](const auto& e) { write(e); });
    if (images) {
      subscribe<sensor_msgs::Image>(node, sim_ + "/camera/image_raw", [this](const auto& e) { write(e); });
      subscribe<sensor_msgs::CameraInfo>(node, sim_ + "/camera/camera_info",
                                         [this](const auto& e) { write(e); });
    }
  }

  // A camera may publish raw, compressed or both; the connection check waits
  // for the command topic and the camera's raw stream or compressed stream.
  void subscribe_deployment(ros::NodeHandle& node, const ros::NodeHandle& params) {
    const std::string camera = ros::names::resolve(params.param<std::string>("camera", "/camera/image_raw"));
    sim_ = camera;  // what the log lines name
    subscribe<std_msgs::Float64MultiArray>(node, params.param<std::string>("command", "/command"),
                                           [this](const auto& e) { write(e); });
    subscribe<sensor_msgs::Image>(node, camera, [this](const auto& e) { write(e); });
    subscribe<sensor_msgs::CompressedImage>(node, camera + "/compressed",
                                            [this](const auto& e) { write(e); });
    deploy_required_ = {subs_[0], subs_[1], subs_[2]};
    const std::string stamped = params.param<std::string>("stamped_command", "");
    if (!stamped.empty()) {
      subscribe<sensor_msgs::JointState>(node, stamped, [this](const auto& e) { write(e); });
    }
    subscribe<diagnostic_msgs::DiagnosticArray>(node, "/diagnostics", [this](const auto& e) { write(e); });
  }

  // Every publisher linked (simulator mode), or the commands' and one of the
  // camera's streams (deploy mode: a robot need not publish everything).
  bool connected() const {
    if (!deploy_required_.empty()) {
      return deploy_required_[0].getNumPublishers() > 0 &&
             (deploy_required_[1].getNumPublishers() > 0 || deploy_required_[2].getNumPublishers() > 0);
    }
    for (const ros::Subscriber& sub : subs_) {
      if (sub.getNumPublishers() == 0) return false;
    }
    return true;
  }

  // Queues deep enough never to drop a record because the disk was slow for a moment.
  template <typename M, typename Callback>
  void subscribe(ros::NodeHandle& node, const std::string& topic, Callback callback) {
    using Event = const ros::MessageEvent<M const>&;
    subs_.push_back(rltsc_sim::subscribe_bounded<Event>(node, topic, 1000, callback));
  }

  void on_episode_start(const ros::MessageEvent<rltsc_msgs::EpisodeStart const>& event) {
    // A new bag begins with an episode, never in the middle of one.
    if (episodes_per_bag_ > 0 && episodes_in_bag_ >= episodes_per_bag_) close();
    write(event);
  }

  void on_step_record(const ros::MessageEvent<rltsc_msgs::StepRecord const>& event) {
    write(event);
    if (event.getMessage()->step_type == rltsc_msgs::StepRecord::LAST) ++episodes_in_bag_;
  }

  // The message's own (simulated) time; a bag cannot hold time 0, the
  // stamp of a simulator's very first observation.
  template <typename M>
  static ros::Time bag_time(const M& msg) {
    ros::Time stamp;
    if constexpr (std::is_same_v<M, tf2_msgs::TFMessage>) {
      if (!msg.transforms.empty()) stamp = msg.transforms.front().header.stamp;
    } else if constexpr (std::is_same_v<M, std_msgs::Float64MultiArray>) {
      stamp = ros::Time::now();  // a command has no stamp: when it arrived
    } else {
      stamp = msg.header.stamp;
    }
    return std::max(stamp, ros::TIME_MIN);
  }

  template <typename M>
  void write(const ros::MessageEvent<M const>& event) {
    if (!bag_) open();
    bag_->write(event.getConnectionHeader().at("topic"), bag_time(*event.getMessage()), event.getMessage());
  }

  void open() {
    path_ = output_dir_ + "/" + prefix_ + "_" + session_ + "_" + std::to_string(bag_index_++) + ".bag";
    bag_ = std::make_unique<rosbag::Bag>();
    bag_->setCompression(compression_);
    bag_->setChunkThreshold(256 * 1024);  // what a crash can lose: the chunk being written
    // Written as .bag.active and renamed when closed with its index, as rosbag
    // record does: a .active file is a bag cut short (rosbag reindex it).
    bag_->open(path_ + ".active", rosbag::bagmode::Write);
    episodes_in_bag_ = 0;
    ROS_INFO("rltsc_recorder: writing %s", path_.c_str());
  }

  std::string sim_, output_dir_, prefix_, session_, path_;
  int episodes_per_bag_ = 0, episodes_in_bag_ = 0, bag_index_ = 0;
  rosbag::compression::CompressionType compression_ = rosbag::compression::LZ4;
  std::unique_ptr<rosbag::Bag> bag_;
  std::vector<ros::Subscriber> subs_;
  std::vector<ros::Subscriber> deploy_required_;  ///< deploy mode: command, camera raw, camera compressed
  ros::WallTimer connection_check_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "recorder");
  ros::NodeHandle params("~");
  try {
    Recorder recorder(params);
    ros::spin();  // SIGINT / rosnode kill end the spin; the bag is closed with its index
    recorder.close();
  } catch (const std::exception& error) {
    ROS_FATAL("rltsc_recorder: %s", error.what());
    return 1;
  }
  return 0;
}
