// The deployed policy against the lockstep path: same frames, same actions;
// staleness, enabling and stack restarts on a clock the test controls.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "rltsc_agent/deployment.h"
#include "rltsc_agent/evaluation.h"

namespace rltsc_agent {
namespace {

namespace fs = std::filesystem;

ResolvedConfig tiny_config(const std::string& mode) {
  ResolvedConfig c;
  c.agent.mode = mode;
  c.agent.hidden_dim = 16;
  c.agent.feature_dim = 8;
  c.agent.projection_dim = 8;
  c.agent.projection_hidden = 16;
  c.agent.residual_blocks = 1;
  c.agent.batch_size = 4;
  c.agent.replay_capacity = 100;
  c.agent.threads = 1;
  c.train.task = "cartpole_swingup";
  c.train.action_repeat = 8;
  return c;
}

// The observation spec of cartpole, with 84x84 frames for pixel modes.
ObservationSpec cartpole_spec(bool pixels) {
  rltsc_sim::EnvironmentConfig env;
  env.render = false;
  rltsc_sim::EnvironmentSpec spec = rltsc_sim::Environment(env).spec();
  if (pixels) spec.image_width = spec.image_height = 84;
  return observation_spec(spec, 3);
}

// A learner of `mode` saved where a checkpoint's learner.pt would be.
CheckpointRun saved_run(const std::string& mode, const std::string& name) {
  CheckpointRun run;
  run.config = tiny_config(mode);
  const fs::path dir = fs::temp_directory_path() / ("rltsc_deploy_test_" + name);
  fs::create_directories(dir);
  run.learner_path = (dir / "learner.pt").string();
  Learner(run.config.agent, cartpole_spec(mode != "sac_state"), 5).save(run.learner_path);
  return run;
}

std::unique_ptr<Learner> load_learner(const CheckpointRun& run, bool pixels) {
  auto learner = std::make_unique<Learner>(run.config.agent, cartpole_spec(pixels), 0);
  learner->load(run.learner_path);
  return learner;
}

TEST(DeployedPolicy, TaskSpecFromTheCheckpointsTask) {
  DeployedPolicy policy(saved_run("rltsc", "spec"), {});
  EXPECT_EQ(policy.task_spec().task, "cartpole_swingup");
  EXPECT_EQ(policy.task_spec().action_dim, 1);
  EXPECT_EQ(policy.task_spec().actuator_names, std::vector<std::string>{"slide"});
  EXPECT_EQ(policy.task_spec().action_low, std::vector<double>{-1.0});
  EXPECT_EQ(policy.task_spec().action_high, std::vector<double>{1.0});
  EXPECT_NEAR(policy.control_period(), 0.01 * 8, 1e-12);
  EXPECT_TRUE(policy.pixels());
}

TEST(DeployedPolicy, SameFramesGiveTheLockstepActions) {
  const CheckpointRun run = saved_run("rltsc", "same");
  const auto reference = load_learner(run, true);
  DeployedPolicy policy(run, {});
  rltsc_sim::EnvironmentConfig env_config;
  env_config.task = "cartpole_swingup";
  rltsc_sim::Environment env(env_config);
  FrameStack frames(3);
  rltsc_sim::TimeStep step = env.reset(4);
  frames.start(step.frame);
  double t = 0;
  for (int k = 0; k < 12; ++k, t += 0.08) {
    const std::vector<float> expected = reference->act(frames.observation(), true);
    policy.observe_frame(step.frame, t);
    const PolicyDecision decision = policy.act(t + 0.01);
    ASSERT_EQ(decision.status, PolicyStatus::kActing);
    ASSERT_EQ(decision.action.size(), 1u);
    EXPECT_FLOAT_EQ(decision.action[0], expected[0]) << "step " << k;
    EXPECT_NEAR(decision.observation_age, 0.01, 1e-9);
    step = env.step({static_cast<double>(expected[0])});
    frames.push(step.frame);
  }
}

TEST(DeployedPolicy, StaleObservationsGiveTheSafeActionAndActingResumesWithAFreshStack) {
  const CheckpointRun run = saved_run("rltsc", "stale");
  rltsc_sim::EnvironmentConfig env_config;
  rltsc_sim::Environment env(env_config);
  const rltsc_sim::Image a = env.reset(1).frame, b = env.step({1.0}).frame;
  for (const StaleAction mode : {StaleAction::kZero, StaleAction::kHold}) {
    DeploymentConfig config;
    config.max_image_age = 0.5;
    config.stale_action = mode;
    DeployedPolicy policy(run, config);
    const PolicyDecision waiting = policy.act(0.0);
    EXPECT_EQ(waiting.status, PolicyStatus::kWaiting);
    EXPECT_EQ(waiting.action, std::vector<double>{0.0});
    policy.observe_frame(a, 1.0);
    const PolicyDecision acting = policy.act(1.2);
    ASSERT_EQ(acting.status, PolicyStatus::kActing);
    const PolicyDecision stale = policy.act(1.51);
    EXPECT_EQ(stale.status, PolicyStatus::kStale);
    EXPECT_NEAR(stale.observation_age, 0.51, 1e-9);
    EXPECT_EQ(stale.action, mode == StaleAction::kZero ? std::vector<double>{0.0} : acting.action);
    // Back: the stack holds only the new frame, as a fresh policy's would.
    policy.observe_frame(b, 2.0);
    const PolicyDecision resumed = policy.act(2.0);
    ASSERT_EQ(resumed.status, PolicyStatus::kActing);
    DeployedPolicy fresh(run, config);
    fresh.observe_frame(b, 2.0);
    EXPECT_EQ(resumed.action, fresh.act(2.0).action);
  }
}

// A frame stamped ahead of the clock (another host's clock, a /clock that
// went back) is not fresh: beyond max_future the policy sends the stale
// action; within it, it acts.
TEST(DeployedPolicy, AFrameFromTheFutureIsNotActedOn) {
  const CheckpointRun run = saved_run("rltsc", "future");
  rltsc_sim::EnvironmentConfig env_config;
  rltsc_sim::Environment env(env_config);
  const rltsc_sim::Image frame = env.reset(1).frame;
  for (const StaleAction mode : {StaleAction::kZero, StaleAction::kHold}) {
    DeploymentConfig config;
    config.max_future = 0.05;
    config.stale_action = mode;
    DeployedPolicy policy(run, config);
    policy.observe_frame(frame, 10.0);
    const PolicyDecision acting = policy.act(10.0);
    ASSERT_EQ(acting.status, PolicyStatus::kActing);
    policy.observe_frame(frame, 10.04);  // 0.04 s ahead: within max_future
    EXPECT_EQ(policy.act(10.0).status, PolicyStatus::kActing);
    policy.observe_frame(frame, 10.06);  // 0.06 s ahead: refused
    const PolicyDecision ahead = policy.act(10.0);
    EXPECT_EQ(ahead.status, PolicyStatus::kAhead);
    EXPECT_NEAR(ahead.observation_age, -0.06, 1e-9);
    EXPECT_EQ(ahead.action.size(), 1u);
    if (mode == StaleAction::kZero) EXPECT_EQ(ahead.action, std::vector<double>{0.0});
    EXPECT_STREQ(to_string(ahead.status), "observation stamped ahead of the clock");
    // The clock catches up: acting again.
    EXPECT_EQ(policy.act(10.07).status, PolicyStatus::kActing);
  }
  DeploymentConfig strict;
  strict.max_future = 0;
  DeployedPolicy policy(run, strict);
  policy.observe_frame(frame, 5.001);
  EXPECT_EQ(policy.act(5.0).status, PolicyStatus::kAhead);
}

TEST(DeployedPolicy, TheStackAdvancesOncePerActionAndRestartsOnRequest) {
  const CheckpointRun run = saved_run("rltsc", "stack");
  const auto reference = load_learner(run, true);
  rltsc_sim::Environment env(rltsc_sim::EnvironmentConfig{});
  const rltsc_sim::Image a = env.reset(2).frame, b = env.step({-1.0}).frame;
  DeployedPolicy policy(run, {});
  policy.observe_frame(a, 0.0);
  policy.act(0.0);
  policy.observe_frame(b, 0.05);
  policy.act(0.08);
  const PolicyDecision twice = policy.act(0.16);  // no new frame: b pushed again
  FrameStack frames(3);
  frames.start(a);
  frames.push(b);
  frames.push(b);
  EXPECT_FLOAT_EQ(twice.action[0], reference->act(frames.observation(), true)[0]);
  policy.restart();
  const PolicyDecision restarted = policy.act(0.2);
  frames.start(b);
  EXPECT_FLOAT_EQ(restarted.action[0], reference->act(frames.observation(), true)[0]);
}

TEST(DeployedPolicy, ARestartWaitsForTheFirstFrameOfTheNewEpisode) {
  const CheckpointRun run = saved_run("rltsc", "restart_at");
  const auto reference = load_learner(run, true);
  rltsc_sim::Environment env(rltsc_sim::EnvironmentConfig{});
  const rltsc_sim::Image a = env.reset(3).frame, b = env.step({0.5}).frame, c = env.reset(4).frame;
  DeployedPolicy policy(run, {});
  policy.observe_frame(a, 1.0);
  policy.act(1.0);
  policy.restart(2.0);           // the next episode starts with the frame stamped 2.0
  policy.observe_frame(b, 1.5);  // a late frame of the old episode: pushed
  const PolicyDecision late = policy.act(1.6);
  FrameStack frames(3);
  frames.start(a);
  frames.push(b);
  EXPECT_FLOAT_EQ(late.action[0], reference->act(frames.observation(), true)[0]);
  policy.observe_frame(c, 2.0);  // the new episode's first frame fills the stack
  const PolicyDecision first = policy.act(2.0);
  frames.start(c);
  EXPECT_FLOAT_EQ(first.action[0], reference->act(frames.observation(), true)[0]);
  EXPECT_EQ(policy.newest_stamp(), 2.0);
}

TEST(DeployedPolicy, DisabledGivesNoActionUntilEnabledAgain) {
  DeployedPolicy policy(saved_run("rltsc", "enable"), {});
  rltsc_sim::Environment env(rltsc_sim::EnvironmentConfig{});
  policy.observe_frame(env.reset(0).frame, 0.0);
  policy.set_enabled(false);
  const PolicyDecision off = policy.act(0.1);
  EXPECT_EQ(off.status, PolicyStatus::kDisabled);
  EXPECT_TRUE(off.action.empty());
  policy.set_enabled(true);
  EXPECT_EQ(policy.act(0.1).status, PolicyStatus::kActing);
}

// max_delta: each command at most d from the last one sent, whoever chose
// it; the policy's own action is reached in steps of d. Hand-computed from
// the unlimited policy's action v on the same frame: d = |v| / 3.5 gives
// d, 2d, 3d, then v.
TEST(DeployedPolicy, TheRateLimitRampsEveryCommandAndStopsAreImmediate) {
  const CheckpointRun run = saved_run("rltsc", "rate_limit");
  rltsc_sim::Environment env(rltsc_sim::EnvironmentConfig{});
  const rltsc_sim::Image frame = env.reset(3).frame;
  DeployedPolicy unlimited(run, {});
  unlimited.observe_frame(frame, 0.0);
  const double v = unlimited.act(0.0).action.at(0);
  ASSERT_GT(std::abs(v), 1e-3) << "the test needs a non-zero action";
  const double d = std::abs(v) / 3.5, sign = v > 0 ? 1 : -1;
  DeploymentConfig config;
  config.max_delta = d;
  DeployedPolicy policy(run, config);
  policy.observe_frame(frame, 0.0);
  for (int k = 1; k <= 3; ++k) EXPECT_NEAR(policy.act(0.0).action.at(0), sign * k * d, 1e-12) << k;
  EXPECT_DOUBLE_EQ(policy.act(0.0).action.at(0), v);
  EXPECT_DOUBLE_EQ(policy.act(0.0).action.at(0), v);  // there: no more change
  // Stale: the zero action, ramped down too.
  EXPECT_NEAR(policy.act(1.0).action.at(0), v - sign * d, 1e-12);
  // The e-stop: zero at once, for as long as it is engaged, whatever comes in.
  policy.observe_frame(frame, 1.0);
  policy.set_estop(true);
  EXPECT_TRUE(policy.estopped());
  for (int k = 0; k < 2; ++k) {
    const PolicyDecision stopped = policy.act(1.0);
    EXPECT_EQ(stopped.status, PolicyStatus::kEstopped);
    EXPECT_EQ(stopped.action, std::vector<double>{0.0});
  }
  // Released: the ramp starts again from the zero that was sent.
  policy.set_estop(false);
  const PolicyDecision released = policy.act(1.0);
  EXPECT_EQ(released.status, PolicyStatus::kActing);
  EXPECT_NEAR(released.action.at(0), sign * d, 1e-12);
  // A stop command (disable, shutdown) is zero at once and the ramp restarts from it.
  policy.act(1.0);
  EXPECT_EQ(policy.stop_command(), std::vector<double>{0.0});
  EXPECT_NEAR(policy.act(1.0).action.at(0), sign * d, 1e-12);
  DeploymentConfig negative;
  negative.max_delta = -1;
  EXPECT_THROW(DeployedPolicy(run, negative), std::invalid_argument);
}

TEST(DeployedPolicy, TheEstopOverridesEverythingButDisabling) {
  DeployedPolicy policy(saved_run("rltsc", "estop"), {});
  rltsc_sim::Environment env(rltsc_sim::EnvironmentConfig{});
  policy.set_estop(true);
  EXPECT_EQ(policy.act(0.0).status, PolicyStatus::kEstopped);  // before any frame too
  policy.observe_frame(env.reset(0).frame, 0.0);
  EXPECT_EQ(policy.act(0.0).status, PolicyStatus::kEstopped);
  policy.set_enabled(false);
  EXPECT_EQ(policy.act(0.0).status, PolicyStatus::kDisabled);  // disabled sends nothing at all
  policy.set_enabled(true);
  EXPECT_EQ(policy.act(0.0).status, PolicyStatus::kEstopped);  // still engaged
  policy.set_estop(false);
  EXPECT_EQ(policy.act(0.0).status, PolicyStatus::kActing);
  EXPECT_STREQ(to_string(PolicyStatus::kEstopped), "e-stop engaged");
}

TEST(DeployedPolicy, StatePolicyActsOnTheNewestState) {
  const CheckpointRun run = saved_run("sac_state", "state");
  const auto reference = load_learner(run, false);
  DeployedPolicy policy(run, {});
  EXPECT_FALSE(policy.pixels());
  const std::vector<double> state = {0.1, -0.9, 0.2, 0.3, -0.4};
  policy.observe_state(state, 3.0);
  const PolicyDecision decision = policy.act(3.1);
  ASSERT_EQ(decision.status, PolicyStatus::kActing);
  const std::vector<float> expected =
      reference->act(torch::tensor(std::vector<float>(state.begin(), state.end())), true);
  EXPECT_FLOAT_EQ(decision.action[0], expected[0]);
}

TEST(DeployedPolicy, CommandsAreInTheRobotsUnitsTheCheckpointRecords) {
  // A cartpole run trained with commands of 0.5 + 2 a (robot units); stops
  // are exactly 0 in those units, and the rate limit ramps in action units.
  CheckpointRun run = saved_run("sac_state", "command_map");
  run.config.train.command_scale = "2";
  run.config.train.command_offset = "0.5";
  const auto reference = load_learner(run, false);
  DeploymentConfig config;
  config.max_delta = 0.1;
  DeployedPolicy policy(run, config);
  EXPECT_EQ(policy.stop_command(), std::vector<double>{0.0});
  const std::vector<double> state = {0.1, -0.9, 0.2, 0.3, -0.4};
  policy.observe_state(state, 3.0);
  const PolicyDecision first = policy.act(3.1);
  ASSERT_EQ(first.status, PolicyStatus::kActing);
  // From the stop (the action -0.25 commands 0) at most 0.1 further.
  const double wanted =
      reference->act(torch::tensor(std::vector<float>(state.begin(), state.end())), true)[0];
  const double expected_action = std::clamp(wanted, -0.25 - 0.1, -0.25 + 0.1);
  EXPECT_DOUBLE_EQ(first.action[0], expected_action);
  EXPECT_DOUBLE_EQ(first.command[0], 0.5 + 2 * expected_action);
  policy.set_estop(true);
  const PolicyDecision stopped = policy.act(3.2);
  EXPECT_EQ(stopped.command, std::vector<double>{0.0});
  // The node's parameters may restate the mapping, not change it.
  config.command_scale = {2.0};
  config.command_offset = {0.5};
  EXPECT_NO_THROW(DeployedPolicy(run, config));
  config.command_scale = {3.0};
  try {
    DeployedPolicy other(run, config);
    FAIL() << "a ~command_scale other than the checkpoint's was taken";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("not the mapping this checkpoint was trained with [2]"),
              std::string::npos)
        << error.what();
  }
  // A checkpoint without a mapping commands the action itself.
  DeployedPolicy plain(saved_run("sac_state", "no_command_map"), {});
  EXPECT_EQ(plain.to_command({0.25}), std::vector<double>{0.25});
}

TEST(DeployedPolicy, BadObservationsAreRefusedByName) {
  DeployedPolicy pixels(saved_run("rltsc", "bad"), {});
  rltsc_sim::Image small;
  small.width = small.height = 10;
  small.rgb.assign(300, 0);
  try {
    pixels.observe_frame(small, 0);
    FAIL() << "a 10x10 frame was accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("84x84"), std::string::npos) << error.what();
  }
  DeployedPolicy state(saved_run("sac_state", "bad_state"), {});
  EXPECT_THROW(state.observe_state({1.0, 2.0}, 0), std::invalid_argument);
  EXPECT_THROW(state.observe_state({0, 0, std::nan(""), 0, 0}, 0), std::invalid_argument);
  EXPECT_EQ(state.act(0).status, PolicyStatus::kWaiting);  // nothing stored from them
  DeploymentConfig zero_age;
  zero_age.max_image_age = 0;
  EXPECT_THROW(DeployedPolicy(saved_run("rltsc", "bad_age"), zero_age), std::invalid_argument);
  DeploymentConfig negative_future;
  negative_future.max_future = -0.1;
  EXPECT_THROW(DeployedPolicy(saved_run("rltsc", "bad_future"), negative_future), std::invalid_argument);
  EXPECT_EQ(parse_stale_action("hold"), StaleAction::kHold);
  EXPECT_THROW(parse_stale_action("brake"), std::invalid_argument);
}

}  // namespace
}  // namespace rltsc_agent
