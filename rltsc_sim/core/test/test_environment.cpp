// Invariants every registered task must satisfy, run through Environment.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

#include "rltsc_sim/binary_io.h"
#include "rltsc_sim/environment.h"
#include "rltsc_sim/pixel_layout.h"
#include "rltsc_sim/quote_input.h"

namespace rltsc_sim {
namespace {

EnvironmentConfig state_only(const std::string& task, int action_repeat = 0) {
  EnvironmentConfig config;
  config.task = task;
  config.action_repeat = action_repeat;
  config.render = false;
  return config;
}

std::vector<double> random_action(std::mt19937_64& rng, int dim) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<double> action(dim);
  for (double& a : action) a = uniform(rng);
  return action;
}

class EveryTask : public ::testing::TestWithParam<std::string> {};

TEST_P(EveryTask, EpisodeLastsThousandControlSteps) {
  Environment env(state_only(GetParam(), 1));
  TimeStep step = env.reset(0);
  EXPECT_EQ(step.step_type, StepType::kFirst);
  int steps = 0;
  std::mt19937_64 rng(1);
  while (!step.last()) {
    step = env.step(random_action(rng, env.spec().action_dim));
    ++steps;
    ASSERT_LE(steps, 1000);
    EXPECT_EQ(step.discount, 1.0);  // time limit, not termination
  }
  EXPECT_EQ(steps, 1000);
  EXPECT_FALSE(env.episode_running());
}

TEST_P(EveryTask, FiniteObservationsAndRewardsInRange) {
  Environment env(state_only(GetParam()));
  TimeStep step = env.reset(2);
  EXPECT_EQ(static_cast<int>(step.state.size()), env.spec().state_dim);
  std::mt19937_64 rng(2);
  const int repeat = env.spec().action_repeat;
  while (!step.last()) {
    step = env.step(random_action(rng, env.spec().action_dim));
    EXPECT_GE(step.reward, 0.0);
    EXPECT_LE(step.reward, repeat + 1e-9);  // each control step in [0, 1]
    for (double v : step.state) ASSERT_TRUE(std::isfinite(v));
  }
  EXPECT_EQ(step.step_index, env.spec().episode_agent_steps);
}

TEST_P(EveryTask, ActionRepeatSumsRewards) {
  // The same constant action with repeat 1 and repeat 3 (1000 = 333*3 + 1)
  // runs identical physics, so the returns agree.
  Environment single(state_only(GetParam(), 1));
  Environment triple(state_only(GetParam(), 3));
  EXPECT_EQ(triple.spec().episode_agent_steps, 334);
  const std::vector<double> action(single.spec().action_dim, 0.3);
  double return_single = 0, return_triple = 0;
  for (TimeStep s = single.reset(5); !s.last(); return_single += s.reward) s = single.step(action);
  int agent_steps = 0;
  for (TimeStep s = triple.reset(5); !s.last(); return_triple += s.reward) {
    s = triple.step(action);
    ++agent_steps;
  }
  EXPECT_EQ(agent_steps, 334);
  EXPECT_NEAR(return_single, return_triple, 1e-9 * (1 + return_single));
}

TEST_P(EveryTask, SameSeedIsBitIdentical) {
  Environment a(state_only(GetParam())), b(state_only(GetParam()));
  TimeStep sa = a.reset(42), sb = b.reset(42);
  std::mt19937_64 rng_a(9), rng_b(9);
  for (int i = 0; i < 60 && !sa.last(); ++i) {
    ASSERT_EQ(sa.state, sb.state);
    ASSERT_EQ(sa.reward, sb.reward);
    sa = a.step(random_action(rng_a, a.spec().action_dim));
    sb = b.step(random_action(rng_b, b.spec().action_dim));
  }
}

TEST_P(EveryTask, ResetsAreRandomised) {
  Environment env(state_only(GetParam()));
  const auto first = env.reset(1).state;
  const auto second = env.reset(2).state;
  const auto continued = env.reset().state;
  EXPECT_NE(first, second);
  EXPECT_NE(second, continued);
  EXPECT_EQ(env.reset(1).state, first);
}

TEST_P(EveryTask, OutOfRangeActionsAreClamped) {
  Environment a(state_only(GetParam())), b(state_only(GetParam()));
  a.reset(3);
  b.reset(3);
  const int dim = a.spec().action_dim;
  for (int i = 0; i < 10; ++i) {
    const double sign = i % 2 ? 1.0 : -1.0;
    const TimeStep sa = a.step(std::vector<double>(dim, 5.0 * sign));
    const TimeStep sb = b.step(std::vector<double>(dim, 1.0 * sign));
    ASSERT_EQ(sa.state, sb.state);
    ASSERT_EQ(sa.reward, sb.reward);
  }
}

TEST_P(EveryTask, SaveRestoreRoundTrip) {
  Environment env(state_only(GetParam()));
  env.reset(11);
  std::mt19937_64 rng(11);
  for (int i = 0; i < 15; ++i) env.step(random_action(rng, env.spec().action_dim));
  const EnvironmentState saved = env.save_state();
  const std::mt19937_64 rng_at_save = rng;
  std::vector<TimeStep> original;
  for (int i = 0; i < 20; ++i) original.push_back(env.step(random_action(rng, env.spec().action_dim)));
  const auto next_reset = env.reset().state;  // continues the reset RNG

  env.restore_state(saved);
  rng = rng_at_save;
  for (int i = 0; i < 20; ++i) {
    const TimeStep replayed = env.step(random_action(rng, env.spec().action_dim));
    ASSERT_EQ(replayed.state, original[i].state) << "step " << i;
    ASSERT_EQ(replayed.reward, original[i].reward);
    ASSERT_EQ(replayed.step_index, original[i].step_index);
    ASSERT_EQ(replayed.sim_time, original[i].sim_time);
  }
  EXPECT_EQ(env.reset().state, next_reset);
}

INSTANTIATE_TEST_SUITE_P(Tasks, EveryTask,
                         ::testing::Values("cartpole_swingup", "finger_spin", "reacher_easy", "cheetah_run",
                                           "walker_walk", "ball_in_cup_catch"));

TEST(Environment, SpecFollowsTaskAndConfig) {
  Environment env(state_only("cheetah_run"));
  EXPECT_EQ(env.spec().action_dim, 6);
  EXPECT_EQ(env.spec().state_dim, 17);
  EXPECT_EQ(env.spec().action_repeat, 4);
  EXPECT_EQ(env.spec().episode_agent_steps, 250);
  EXPECT_EQ(env.spec().image_width, 0);  // rendering off
  EXPECT_EQ(env.spec().actuator_names,
            (std::vector<std::string>{"bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot"}));
  EXPECT_EQ(env.spec().action_low, std::vector<double>(6, -1.0));
  EXPECT_EQ(env.spec().action_high, std::vector<double>(6, 1.0));
}

TEST_P(EveryTask, ActionBoundsAreTheActuatorsControlRanges) {
  Environment env(state_only(GetParam()));
  const EnvironmentSpec& spec = env.spec();
  ASSERT_EQ(spec.actuator_names.size(), static_cast<std::size_t>(spec.action_dim));
  ASSERT_EQ(spec.action_low.size(), static_cast<std::size_t>(spec.action_dim));
  for (int a = 0; a < spec.action_dim; ++a) {
    EXPECT_FALSE(spec.actuator_names[a].empty());
    EXPECT_EQ(spec.action_low[a], -1.0);  // every suite task: ctrlrange -1 1
    EXPECT_EQ(spec.action_high[a], 1.0);
  }
}

TEST(Environment, WrongActionLengthIsRejectedAndStateKept) {
  Environment env(state_only("walker_walk"));
  env.reset(0);
  const auto before = env.save_state();
  try {
    env.step({0.1, 0.2});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("expects 6"), std::string::npos) << error.what();
  }
  EXPECT_EQ(env.save_state().qpos, before.qpos);
  EXPECT_EQ(env.save_state().step_index, before.step_index);
}

TEST(Environment, NonFiniteActionsAreRejected) {
  Environment env(state_only("reacher_easy"));
  env.reset(0);
  EXPECT_THROW(env.step({0.0, NAN}), std::invalid_argument);
  EXPECT_THROW(env.step({INFINITY, 0.0}), std::invalid_argument);
  EXPECT_NO_THROW(env.step({0.0, 0.0}));
}

TEST(Environment, StepOutsideEpisodeIsAnError) {
  Environment env(state_only("cartpole_swingup"));
  EXPECT_THROW(env.step({0.0}), std::logic_error);
  TimeStep step = env.reset(0);
  while (!step.last()) step = env.step({0.0});
  EXPECT_THROW(env.step({0.0}), std::logic_error);
}

TEST(Environment, EpisodeIdAndMonotonicSimTime) {
  Environment env(state_only("cartpole_swingup"));
  TimeStep step = env.reset(0);
  EXPECT_EQ(step.episode_id, 0);
  EXPECT_EQ(step.sim_time, 0.0);
  while (!step.last()) step = env.step({0.0});
  EXPECT_NEAR(step.sim_time, 10.0, 1e-9);  // 1000 x 0.01 s
  const TimeStep next = env.reset();
  EXPECT_EQ(next.episode_id, 1);
  EXPECT_NEAR(next.sim_time, 10.01, 1e-9);         // one control step later, never back
  EXPECT_NEAR(env.reset().sim_time, 10.02, 1e-9);  // even without steps in between
  EXPECT_GT(env.step({0.0}).sim_time, next.sim_time);
}

TEST(Environment, UnknownTaskAndBadConfig) {
  EXPECT_THROW(Environment(state_only("humanoid_run")), std::invalid_argument);
  EnvironmentConfig config = state_only("cartpole_swingup");
  config.frame_stack = 0;
  EXPECT_THROW(Environment{config}, std::invalid_argument);
}

TEST(Environment, MissingMjcfNamesThePath) {
  EnvironmentConfig config = state_only("cartpole_swingup");
  config.mjcf_path = "/nonexistent/cartpole.xml";
  try {
    Environment env(config);
    FAIL() << "no exception";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("MJCF file '/nonexistent/cartpole.xml' does not exist"),
              std::string::npos)
        << error.what();
  }
}

// The suite's model `file` with `from` replaced by `to`, written beside a
// link to its common/ includes; returns its path.
std::string model_variant(const std::string& file, const std::string& from, const std::string& to) {
  std::ifstream model(default_mjcf_dir() + "/" + file);
  std::string xml((std::istreambuf_iterator<char>(model)), {});
  const std::size_t at = xml.find(from);
  if (at == std::string::npos) throw std::logic_error(file + " has no " + from);
  xml.replace(at, from.size(), to);
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / ("variant_" + file);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::filesystem::create_directory_symlink(default_mjcf_dir() + "/common", dir / "common");
  std::ofstream(dir / file) << xml;
  return (dir / file).string();
}

// What a corrupt request or bag could ask for: refused before anything
// runs, each naming the value (found by the fuzzers' review, fuzz/).
std::string error_of(const EnvironmentConfig& config) {
  try {
    Environment env(config);
  } catch (const std::exception& error) {
    return error.what();
  }
  return "";
}

TEST(Environment, ConfigsThatWouldHangOrExhaustMemoryAreRefused) {
  EnvironmentConfig config = state_only("cartpole_swingup");
  config.action_repeat = 2000000000;
  EXPECT_NE(error_of(config).find("action_repeat 2000000000 is not in [0, 1000]"), std::string::npos)
      << error_of(config);
  config.action_repeat = 1000;
  EXPECT_EQ(error_of(config), "");
  config = state_only("cartpole_swingup");
  config.frame_stack = 65;
  EXPECT_NE(error_of(config).find("frame_stack 65 is not in [1, 64]"), std::string::npos) << error_of(config);
  config = EnvironmentConfig{};
  config.image_width = 100000;
  EXPECT_NE(error_of(config).find("image_width 100000 is not within 1..4096"), std::string::npos)
      << error_of(config);
}

TEST(Environment, MjcfPathOfADeviceOrWithATinyTimestepIsRefused) {
  EnvironmentConfig config = state_only("cartpole_swingup");
  config.mjcf_path = "/dev/zero";  // would be read forever
  EXPECT_NE(error_of(config).find("MJCF file '/dev/zero' is not a regular file"), std::string::npos)
      << error_of(config);
  config.mjcf_path = "/";
  EXPECT_NE(error_of(config).find("is not a regular file"), std::string::npos) << error_of(config);
  // The real cartpole with timestep 1e-9 s: 10^7 physics steps per control step.
  config.mjcf_path = model_variant("cartpole.xml", "timestep=\"0.01\"", "timestep=\"1e-9\"");
  EXPECT_NE(error_of(config).find("does not fit the control timestep"), std::string::npos)
      << error_of(config);
}

// Found by fuzz_mjcf: a ball that touches the cup wherever it is drawn made
// the reset redraw it forever.
TEST(Environment, AResetWithNoContactFreeStartGivesUp) {
  EnvironmentConfig config = state_only("ball_in_cup_catch");
  config.mjcf_path = model_variant("ball_in_cup.xml", "<geom name=\"ball\" type=\"sphere\" size=\".025\"",
                                   "<geom name=\"ball\" type=\"sphere\" size=\"2\"");
  Environment env(config);
  try {
    env.reset(0);
    FAIL() << "reset returned";
  } catch (const std::runtime_error& error) {
    EXPECT_STREQ(error.what(), "ball_in_cup_catch: no contact-free start found in 1000 tries");
  }
}

// Found by fuzz_mjcf: a finger_spin cylinder 1e88 m long held a reset past
// 20 s in MuJoCo's collision search. A scene part beyond 1 km is refused by
// name before any step.
TEST(Environment, AModelWithAPartBeyondAKilometreIsRefusedByName) {
  EnvironmentConfig config = state_only("finger_spin");
  config.mjcf_path =
      model_variant("finger.xml", "fromto=\"0 -.045 0 0 .045 0\"", "fromto=\"0 -.045 0 0 .045 1e88\"");
  std::string error = error_of(config);
  EXPECT_NE(error.find("geom 'spinner_decoration' has a size of"), std::string::npos) << error;
  EXPECT_NE(error.find("(at most 1000 m)"), std::string::npos) << error;
  config.mjcf_path = model_variant("finger.xml", "<body name=\"spinner\" pos=\".2 0 .4\">",
                                   "<body name=\"spinner\" pos=\"2e3 0 .4\">");
  error = error_of(config);
  EXPECT_NE(error.find("body 'spinner' has a position of 2000 m"), std::string::npos) << error;
  // The real models load.
  for (const char* task : {"finger_spin", "cartpole_swingup", "walker_walk"}) {
    EXPECT_NO_THROW(Environment env(state_only(task))) << task;
  }
}

// Found by fuzz_mjcf: a cheetah whose rooty joint was garbled into text
// loaded with 8 joints and gave a 15-value state to a 17-value task.
TEST(Environment, AModelWhoseStateIsNotTheTasksSizeIsRefused) {
  EnvironmentConfig config = state_only("cheetah_run");
  config.mjcf_path = model_variant(
      "cheetah.xml",
      "<joint name=\"rooty\" type=\"hinge\" axis=\"0 1 0\" limited=\"false\" armature=\"0\" damping=\"0\" "
      "stiffness=\"0\"/>",
      "");
  const std::string error = error_of(config);
  EXPECT_NE(error.find("gives cheetah_run a state observation of 15 values, not the task's 17"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find(config.mjcf_path), std::string::npos) << error;
}

TEST(QuoteInput, ShortTextsWholeLongOnesCutControlBytesEscaped) {
  EXPECT_EQ(quote_input(""), "''");
  EXPECT_EQ(quote_input("walker_walk"), "'walker_walk'");
  EXPECT_EQ(quote_input(std::string("a\0b\n", 4)), "'a\\x00b\\x0a'");
  const std::string huge(1000000, 'x');
  EXPECT_EQ(quote_input(huge), "'" + std::string(60, 'x') + "...' (1000000 characters)");
}

TEST(Environment, HugeNamesAreNotEchoedWhole) {
  try {
    Environment env(state_only(std::string(100000, 'q')));
    FAIL() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_LT(std::string(error.what()).size(), 400u) << "echoes the name";
    EXPECT_NE(std::string(error.what()).find("(100000 characters)"), std::string::npos) << error.what();
  }
  EnvironmentConfig config;
  config.task = "cartpole_swingup";
  config.camera = "99999999999999999999";  // digits: an index, far out of range
  EXPECT_THROW(Environment{config}, std::invalid_argument);
}

TEST(Environment, BrokenMjcfIsAnError) {
  const std::string path = ::testing::TempDir() + "/broken.xml";
  std::ofstream(path) << "<mujoco><worldbody><body><geom type='sphere'</worldbody>";
  EnvironmentConfig config = state_only("cartpole_swingup");
  config.mjcf_path = path;
  EXPECT_THROW(Environment{config}, std::runtime_error);
}

TEST(Environment, MjcfWithoutTheTasksJointsIsAnError) {
  const std::string path = ::testing::TempDir() + "/not_cartpole.xml";
  std::ofstream(path) << "<mujoco><worldbody><body><joint name='x' type='slide'/>"
                         "<geom type='sphere' size='.1'/></body></worldbody></mujoco>";
  EnvironmentConfig config = state_only("cartpole_swingup");
  config.mjcf_path = path;
  EXPECT_THROW(Environment{config}, std::out_of_range);
}

TEST(Environment, RestoreRejectsStateOfAnotherTask) {
  Environment cartpole(state_only("cartpole_swingup")), walker(state_only("walker_walk"));
  cartpole.reset(0);
  walker.reset(0);
  const auto before = walker.save_state();
  EXPECT_THROW(walker.restore_state(cartpole.save_state()), std::invalid_argument);
  EXPECT_EQ(walker.save_state().qpos, before.qpos);
}

}  // namespace
}  // namespace rltsc_sim

namespace rltsc_sim {
namespace {

TEST(EnvironmentState, SerialisationRoundTripContinuesIdentically) {
  EnvironmentConfig config;
  config.task = "finger_spin";
  Environment env(config);
  env.reset(4);
  for (int i = 0; i < 7; ++i) env.step({0.3, -0.6});
  std::stringstream stream;
  write_environment_state(stream, env.save_state());
  const TimeStep expected = env.step({0.1, 0.2});
  const EnvironmentState read = read_environment_state(stream);
  env.restore_state(read);
  const TimeStep replayed = env.step({0.1, 0.2});
  EXPECT_EQ(replayed.state, expected.state);
  EXPECT_EQ(replayed.frame, expected.frame);
  EXPECT_EQ(read.frames.size(), 3u);
}

TEST(EnvironmentState, TruncatedStreamIsAnError) {
  EnvironmentConfig config;
  config.task = "cartpole_swingup";
  config.render = false;
  Environment env(config);
  env.reset(0);
  std::stringstream stream;
  write_environment_state(stream, env.save_state());
  std::stringstream truncated(stream.str().substr(0, stream.str().size() / 2));
  EXPECT_THROW(read_environment_state(truncated), std::runtime_error);
}

// Found by fuzz_checkpoint: a flag byte of 55 was read as a bool
// (undefined); a length of 10^9 allocated before the bytes were checked.
TEST(EnvironmentState, CorruptFlagsAndLengthsAreNamedErrors) {
  namespace bio = rltsc_sim::binary_io;
  std::stringstream flag(std::string(1, static_cast<char>(55)));
  try {
    bio::take<bool>(flag, "environment state");
    FAIL() << "accepted";
  } catch (const std::runtime_error& error) {
    EXPECT_STREQ(error.what(), "environment state is corrupt: 55 where a flag (0 or 1) belongs");
  }
  std::stringstream ok(std::string(1, '\1'));
  EXPECT_TRUE(bio::take<bool>(ok, "x"));
  std::stringstream length;
  bio::put<std::uint64_t>(length, 1000000000);
  length << "12345678";
  try {
    bio::take_vector<double>(length, "environment state", 1ULL << 32);
    FAIL() << "accepted";
  } catch (const std::runtime_error& error) {
    EXPECT_STREQ(error.what(),
                 "environment state is truncated or corrupt (a length of 1000000000 elements, 8 bytes left)");
  }
}

TEST(EnvironmentState, BlobCarriesMagicAndVersionAndRoundTrips) {
  EnvironmentConfig config;
  config.task = "reacher_easy";
  Environment env(config);
  env.reset(6);
  env.step({0.5, -0.5});
  const std::vector<std::uint8_t> blob = encode_environment_state(env.save_state());
  ASSERT_GT(blob.size(), 12u);
  EXPECT_EQ(std::string(blob.begin(), blob.begin() + 8), "RLTSCENV");
  EXPECT_EQ(blob[8], kEnvironmentStateFormat);  // little-endian uint32 after the magic
  const TimeStep expected = env.step({0.1, 0.2});
  env.restore_state(decode_environment_state(blob));
  EXPECT_EQ(env.step({0.1, 0.2}).state, expected.state);
}

TEST(EnvironmentState, BlobsOfAnotherVersionOrWithoutHeaderAreRefusedByName) {
  Environment env(state_only("cartpole_swingup"));
  env.reset(0);
  std::vector<std::uint8_t> blob = encode_environment_state(env.save_state());
  auto message = [](const std::vector<std::uint8_t>& bytes) -> std::string {
    try {
      decode_environment_state(bytes);
    } catch (const std::runtime_error& error) {
      return error.what();
    }
    return "accepted";
  };
  std::vector<std::uint8_t> newer = blob;
  newer[8] = 7;
  EXPECT_NE(message(newer).find("format version 7"), std::string::npos) << message(newer);
  std::stringstream bare;  // what EpisodeStart carried before version 1
  write_environment_state(bare, env.save_state());
  const std::string bytes = bare.str();
  EXPECT_NE(message(std::vector<std::uint8_t>(bytes.begin(), bytes.end())).find("no RLTSCENV header"),
            std::string::npos);
  EXPECT_NE(
      message(std::vector<std::uint8_t>(blob.begin(), blob.begin() + blob.size() / 2)).find("truncated"),
      std::string::npos);
  std::vector<std::uint8_t> longer = blob;
  longer.push_back(0);
  EXPECT_NE(message(longer).find("bytes after its end"), std::string::npos);
}

TEST(PixelLayout, HwcToChwPutsEachChannelInItsPlane) {
  // 2 x 3 pixels, 3 channels: pixel p's channel c holds 10 p + c.
  std::vector<std::uint8_t> hwc(18), chw(18, 255);
  for (int p = 0; p < 6; ++p) {
    for (int c = 0; c < 3; ++c) hwc[p * 3 + c] = static_cast<std::uint8_t>(10 * p + c);
  }
  hwc_to_chw(hwc.data(), 2, 3, 3, chw.data());
  for (int c = 0; c < 3; ++c) {
    for (int p = 0; p < 6; ++p) EXPECT_EQ(chw[c * 6 + p], 10 * p + c) << "channel " << c << " pixel " << p;
  }
}

}  // namespace
}  // namespace rltsc_sim
