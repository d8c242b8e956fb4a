// Simulator requests from bytes: each record is one service call (tag:
// step, reset, load_task, get_spec, get_state, set_state; payload: the
// request as roscpp receives it, ROS-serialized), deserialized the way
// rltsc_sim_node's service helper does and handed to the SimServer it serves, with
// a listener that builds every message the node would publish.
// Every input starts from the same state: cartpole_swingup (without
// pixels), just reset with seed 3.

#include <ros/serialization.h>

#include <cstdlib>
#include <memory>

#include "rltsc_sim/bounded_deserialize.h"
#include "rltsc_sim/ros_conversions.h"
#include "rltsc_sim/sim_server.h"
#include "scratch.h"

namespace {

using namespace rltsc_sim;

// Builds what the node publishes, and checks what must hold for it.
class PublishingListener : public SimServer::Listener {
 public:
  void episode_started(const Environment& env, const TimeStep& first, std::optional<std::uint64_t> seed,
                       bool new_model) override {
    if (new_model) transforms(env, first, TransformSet::kFixed);
    const rltsc_msgs::EpisodeStart start = make_episode_start(env, first, seed);
    if (start.task != env.spec().task) std::abort();
    transforms(env, first, TransformSet::kMoving);
  }
  void stepped(const Environment& env, const TimeStep& step, const std::vector<double>& action) override {
    if (static_cast<int>(step.state.size()) != env.spec().state_dim) std::abort();
    make_step_record(step, action);
    transforms(env, step, TransformSet::kMoving);
    make_joint_state(env.physics().model(), env.physics().data(), to_ros_time(step.sim_time));
  }
  void episode_ended(const rltsc_msgs::EpisodeSummary& summary) override {
    if (summary.steps <= 0) std::abort();
  }

 private:
  void transforms(const Environment& env, const TimeStep& step, TransformSet set) {
    make_transforms(env.physics().model(), env.physics().data(), to_ros_time(step.sim_time), names_, set);
  }
  FrameNames names_;
};

SimServerConfig initial_config() {
  SimServerConfig config;
  config.env.task = "cartpole_swingup";
  config.env.render = false;  // the request code is the same; a frame per step would cost most of the time
  config.seed = 3;
  config.lockstep_timeout = 0;
  return config;
}

PublishingListener listener;
std::unique_ptr<SimServer> server;
std::vector<std::uint8_t> initial_state;

// The server as it was after its first reset (a load_task changed it: a new one).
void reset_server() {
  const Environment* env = server ? server->environment() : nullptr;
  if (!env || env->config().task != "cartpole_swingup" || !env->config().mjcf_path.empty() ||
      env->config().action_repeat != 0) {
    server = std::make_unique<SimServer>(initial_config(), listener);
    server->start();
    rltsc_msgs::GetState::Request req;
    rltsc_msgs::GetState::Response res;
    server->get_state(req, res);
    initial_state = res.state;
  }
  rltsc_msgs::SetState::Request req;
  req.state = initial_state;
  rltsc_msgs::SetState::Response res;
  server->set_state(req, res);
  if (!res.success) std::abort();
}

// What the node's service helper does (BoundedServiceHelper): bounded
// deserialization, a malformed request answered with an error; then the
// server's answer, which must say why it failed.
template <typename Service, typename Call>
void call(const std::uint8_t* bytes, std::size_t length, Call handler) {
  typename Service::Request req;
  typename Service::Response res;
  try {
    bounded_deserialize(bytes, length, req);
  } catch (const std::length_error&) {
    return;
  }
  if (!handler(req, res)) std::abort();  // the server always answers
  if (!res.success && res.message.empty()) std::abort();
  ros::serialization::serializeServiceResponse(true, res);  // what goes back on the wire
}

// Seed inputs: the calls a learner and a user make.
template <typename Request>
void add_record(std::vector<std::uint8_t>& input, std::uint8_t tag, const Request& req) {
  const std::uint32_t length = ros::serialization::serializationLength(req);
  std::vector<std::uint8_t> bytes(length);
  ros::serialization::OStream stream(bytes.data(), length);
  ros::serialization::serialize(stream, req);
  input.push_back(tag);
  input.push_back(length & 0xff);
  input.push_back((length >> 8) & 0xff);
  input.insert(input.end(), bytes.begin(), bytes.end());
}

void write_seeds(const std::filesystem::path& dir) {
  rltsc_msgs::Step::Request step;
  step.action = {0.3};
  rltsc_msgs::Reset::Request reset;
  reset.seed = 7;
  rltsc_msgs::LoadTask::Request load;
  load.task = "walker_walk";
  std::vector<std::vector<std::uint8_t>> seeds(5);
  for (int i = 0; i < 3; ++i) add_record(seeds[0], 0, step);
  add_record(seeds[1], 1, reset);
  step.action = {-1.0};
  step.steps = 50;
  add_record(seeds[1], 0, step);
  add_record(seeds[2], 2, load);
  load.randomize = "visual.level=all physics.mass=0.8,1.2 physics.latency=1 seed=2";
  add_record(seeds[2], 2, load);
  step.action.assign(6, 0.5);
  step.steps = 2;
  add_record(seeds[2], 0, step);
  add_record(seeds[3], 4, rltsc_msgs::GetState::Request());
  rltsc_msgs::SetState::Request set;
  set.state = initial_state;
  add_record(seeds[3], 5, set);
  add_record(seeds[3], 0, step);
  add_record(seeds[4], 3, rltsc_msgs::GetSpec::Request());
  step.action = {0.1, 0.2};  // the wrong length
  add_record(seeds[4], 0, step);
  for (std::size_t i = 0; i < seeds.size(); ++i)
    rltsc_fuzz::write_file(dir / ("seed_" + std::to_string(i)), seeds[i].data(), seeds[i].size());
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rltsc_fuzz::quiet_ros_logs();
  if (const char* dir = std::getenv("RLTSC_FUZZ_WRITE_SEEDS")) {
    reset_server();
    std::filesystem::create_directories(dir);
    write_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  reset_server();
  rltsc_fuzz::Records records(data, size);
  std::uint8_t tag;
  const std::uint8_t* bytes;
  std::size_t length;
  SimServer& s = *server;
  while (records.next(tag, bytes, length)) {
    switch (tag % 6) {
      case 0:
        call<rltsc_msgs::Step>(bytes, length, [&](auto& q, auto& r) { return s.step(q, r); });
        break;
      case 1:
        call<rltsc_msgs::Reset>(bytes, length, [&](auto& q, auto& r) { return s.reset(q, r); });
        break;
      case 2:
        call<rltsc_msgs::LoadTask>(bytes, length, [&](auto& q, auto& r) { return s.load_task(q, r); });
        break;
      case 3:
        call<rltsc_msgs::GetSpec>(bytes, length, [&](auto& q, auto& r) { return s.get_spec(q, r); });
        break;
      case 4:
        call<rltsc_msgs::GetState>(bytes, length, [&](auto& q, auto& r) { return s.get_state(q, r); });
        break;
      case 5:
        call<rltsc_msgs::SetState>(bytes, length, [&](auto& q, auto& r) { return s.set_state(q, r); });
        break;
    }
  }
  return 0;
}
