// SimServer without a master: what each service answers, what the
// listener hears and in which order, and that failures keep it serving.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "rltsc_sim/sim_server.h"

namespace {

using namespace rltsc_sim;

struct Heard : SimServer::Listener {
  std::vector<std::string> events;
  double stepped_reward = 0;
  std::vector<rltsc_msgs::EpisodeSummary> summaries;
  void episode_started(const Environment& env, const TimeStep& first, std::optional<std::uint64_t> seed,
                       bool new_model) override {
    events.push_back("start " + env.spec().task + " seed " + (seed ? std::to_string(*seed) : "-") +
                     (new_model ? " new model" : "") + " episode " + std::to_string(first.episode_id));
  }
  void stepped(const Environment&, const TimeStep& step, const std::vector<double>&) override {
    events.push_back("step " + std::to_string(step.step_index));
    stepped_reward += step.reward;
  }
  void episode_ended(const rltsc_msgs::EpisodeSummary& summary) override {
    events.push_back("end " + std::to_string(summary.steps));
    summaries.push_back(summary);
  }
};

SimServerConfig state_only(const std::string& task) {
  SimServerConfig config;
  config.env.task = task;
  config.env.render = false;
  config.seed = 4;
  return config;
}

TEST(SimServer, StepsAreReportedOneByOneAndSummed) {
  Heard heard;
  SimServer server(state_only("cartpole_swingup"), heard);
  EXPECT_TRUE(heard.events.empty()) << "no episode before start()";
  server.start();
  ASSERT_EQ(heard.events, std::vector<std::string>{"start cartpole_swingup seed 4 new model episode 0"});
  rltsc_msgs::Step::Request req;
  rltsc_msgs::Step::Response res;
  req.action = {0.5};
  req.steps = 3;
  ASSERT_TRUE(server.step(req, res));
  ASSERT_TRUE(res.success) << res.message;
  EXPECT_EQ(res.steps_taken, 3);
  EXPECT_EQ(res.step_index, 3);
  EXPECT_EQ(heard.events.size(), 4u);
  EXPECT_EQ(heard.events.back(), "step 3");
  EXPECT_DOUBLE_EQ(res.reward, heard.stepped_reward);
  EXPECT_EQ(res.state.size(), 5u);
}

TEST(SimServer, AnEpisodeEndsWithItsSummaryAndTheStepsStopThere) {
  Heard heard;
  SimServer server(state_only("cartpole_swingup"), heard);
  server.start();
  rltsc_msgs::Step::Request req;
  rltsc_msgs::Step::Response res;
  req.action = {-0.2};
  req.steps = 1000000;  // more than an episode holds: 1000 control steps / repeat 8
  server.step(req, res);
  ASSERT_TRUE(res.success) << res.message;
  EXPECT_EQ(res.steps_taken, 125);
  EXPECT_TRUE(res.episode_end);
  ASSERT_EQ(heard.summaries.size(), 1u);
  EXPECT_EQ(heard.summaries[0].steps, 125);
  EXPECT_EQ(heard.summaries[0].seed, 4);
  EXPECT_NEAR(heard.summaries[0].episode_return, heard.stepped_reward, 1e-9);
  EXPECT_EQ(heard.events.back(), "end 125");
  server.step(req, res);  // no episode running
  EXPECT_FALSE(res.success);
  EXPECT_NE(res.message.find("episode"), std::string::npos) << res.message;
}

TEST(SimServer, FailedRequestsSayWhyAndChangeNothing) {
  Heard heard;
  SimServer server(state_only("cartpole_swingup"), heard);
  server.start();
  rltsc_msgs::Step::Request req;
  rltsc_msgs::Step::Response res;
  req.action = {NAN};
  server.step(req, res);
  EXPECT_FALSE(res.success);
  EXPECT_FALSE(res.message.empty());
  rltsc_msgs::LoadTask::Request load;
  rltsc_msgs::LoadTask::Response loaded;
  load.task = "humanoid_run";
  server.load_task(load, loaded);
  EXPECT_FALSE(loaded.success);
  EXPECT_NE(loaded.message.find("cannot load task 'humanoid_run'"), std::string::npos) << loaded.message;
  EXPECT_NE(loaded.message.find("still serving cartpole_swingup"), std::string::npos) << loaded.message;
  rltsc_msgs::SetState::Request set;
  set.state = {1, 2, 3};
  rltsc_msgs::SetState::Response set_res;
  server.set_state(set, set_res);
  EXPECT_FALSE(set_res.success);
  req.action = {0.0};
  server.step(req, res);
  EXPECT_TRUE(res.success) << res.message;
  EXPECT_EQ(res.step_index, 1);
  EXPECT_EQ(heard.events.size(), 2u) << "only the start and the one good step";
}

TEST(SimServer, LoadTaskStartsANewModelsEpisodeAndStateRoundTrips) {
  Heard heard;
  SimServer server(state_only("cartpole_swingup"), heard);
  server.start();
  rltsc_msgs::LoadTask::Request load;
  rltsc_msgs::LoadTask::Response loaded;
  load.task = "walker_walk";
  server.load_task(load, loaded);
  ASSERT_TRUE(loaded.success) << loaded.message;
  EXPECT_EQ(loaded.spec.action_dim, 6);
  EXPECT_EQ(heard.events.back(), "start walker_walk seed 4 new model episode 0");
  rltsc_msgs::GetState::Request get;
  rltsc_msgs::GetState::Response saved;
  server.get_state(get, saved);
  ASSERT_TRUE(saved.success);
  rltsc_msgs::Step::Request req;
  rltsc_msgs::Step::Response first, again;
  req.action.assign(6, 0.3);
  server.step(req, first);
  rltsc_msgs::SetState::Request set;
  set.state = saved.state;
  rltsc_msgs::SetState::Response restored;
  server.set_state(set, restored);
  ASSERT_TRUE(restored.success) << restored.message;
  server.step(req, again);
  EXPECT_EQ(again.state, first.state);
  EXPECT_EQ(again.reward, first.reward);
  rltsc_msgs::Reset::Request reset;
  rltsc_msgs::Reset::Response reset_res;
  reset.seed = -1;
  server.reset(reset, reset_res);
  EXPECT_EQ(heard.events.back(), "start walker_walk seed - episode 1");
}

TEST(SimServer, AModelWhoseResetFailsDoesNotReplaceTheRunningTask) {
  // ball_in_cup with a ball too big to ever start free of contact
  std::ifstream model(default_mjcf_dir() + "/ball_in_cup.xml");
  std::string xml((std::istreambuf_iterator<char>(model)), {});
  xml.replace(xml.find("size=\".025\""), 12, "size=\"2\"");
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / "server_big_ball";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::filesystem::create_directory_symlink(default_mjcf_dir() + "/common", dir / "common");
  std::ofstream(dir / "ball_in_cup.xml") << xml;

  Heard heard;
  SimServer server(state_only("cartpole_swingup"), heard);
  server.start();
  rltsc_msgs::LoadTask::Request load;
  rltsc_msgs::LoadTask::Response loaded;
  load.task = "ball_in_cup_catch";
  load.mjcf_path = (dir / "ball_in_cup.xml").string();
  server.load_task(load, loaded);
  EXPECT_FALSE(loaded.success);
  EXPECT_NE(loaded.message.find("no contact-free start found in 1000 tries"), std::string::npos)
      << loaded.message;
  EXPECT_NE(loaded.message.find("still serving cartpole_swingup"), std::string::npos) << loaded.message;
  rltsc_msgs::Step::Request req;
  rltsc_msgs::Step::Response res;
  req.action = {0.1};
  server.step(req, res);
  EXPECT_TRUE(res.success) << res.message;
}

TEST(SimServer, WithoutATaskEveryRequestSaysWhy) {
  Heard heard;
  SimServer server(state_only("no_such_task"), heard);
  server.start();
  EXPECT_EQ(server.environment(), nullptr);
  rltsc_msgs::GetSpec::Request req;
  rltsc_msgs::GetSpec::Response res;
  server.get_spec(req, res);
  EXPECT_FALSE(res.success);
  EXPECT_NE(res.message.find("no task loaded"), std::string::npos) << res.message;
  EXPECT_TRUE(heard.events.empty());
}

TEST(SimServer, FreeRunHoldsTheLatestCommandAndZerosInsteadOfABadOne) {
  Heard heard;
  SimServerConfig config = state_only("cartpole_swingup");
  config.free_run = true;
  SimServer server(config, heard);
  server.start();
  rltsc_msgs::Step::Request req;
  rltsc_msgs::Step::Response res;
  server.step(req, res);
  EXPECT_FALSE(res.success) << "no step service while free-running";
  EXPECT_EQ(server.free_run_tick(), std::nullopt);  // zeros before the first command
  EXPECT_EQ(server.command({0.4}), std::nullopt);
  EXPECT_EQ(server.free_run_tick(), std::nullopt);
  EXPECT_EQ(server.command({0.4, 0.4}), std::nullopt);  // held, found wrong at the tick
  const auto problem = server.free_run_tick();
  ASSERT_TRUE(problem.has_value());
  EXPECT_NE(problem->find("holding zeros"), std::string::npos) << *problem;
  EXPECT_EQ(server.free_run_tick(), std::nullopt);
  EXPECT_EQ(server.pause(true), "paused");
  const std::size_t heard_before = heard.events.size();
  EXPECT_EQ(server.free_run_tick(), std::nullopt);
  EXPECT_EQ(heard.events.size(), heard_before) << "paused: no step";
}

}  // namespace
