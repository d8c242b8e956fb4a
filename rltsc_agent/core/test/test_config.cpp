#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "rltsc_agent/config.h"
#include "rltsc_agent/conv_weight_grad.h"
#include "rltsc_agent/fused_conv.h"
#include "rltsc_sim/task.h"

namespace rltsc_agent {
namespace {

TEST(Config, DefaultsAndTaskFile) {
  const auto c = resolve_config(default_config_dir(), {"task=cheetah_run"});
  EXPECT_EQ(c.agent.mode, "rltsc");
  EXPECT_EQ(c.agent.batch_size, 512);
  EXPECT_EQ(c.agent.threads, 2);
  EXPECT_EQ(c.agent.blas_threads, 1);
  EXPECT_DOUBLE_EQ(c.agent.encoder_momentum, 0.95);
  EXPECT_TRUE(c.agent.tsc_teacher_grad);
  EXPECT_EQ(c.train.action_repeat, 4);
  EXPECT_DOUBLE_EQ(c.agent.critic_lr, 2e-4);  // cheetah's own learning rate
  const auto cartpole = resolve_config(default_config_dir(), {});
  EXPECT_EQ(cartpole.train.action_repeat, 8);
  EXPECT_DOUBLE_EQ(cartpole.agent.critic_lr, 1e-3);
}

// Found by fuzz_config: the mode and task names become file names, so a
// mode of "." (then "../x", a NUL) read other files before being refused.
TEST(Config, ModeAndTaskNamesThatAreNotKnownAreRefusedBeforeAnyFileIsRead) {
  for (const std::string& mode :
       std::vector<std::string>{".", "../modes/curl", "curl/../curl", std::string("curl\0x", 6)}) {
    try {
      resolve_config(default_config_dir(), {"mode=" + mode});
      FAIL() << "accepted mode " << mode;
    } catch (const std::invalid_argument& error) {
      EXPECT_NE(std::string(error.what()).find("mode must be curl, rltsc_no_tsc, rltsc or sac_state"),
                std::string::npos)
          << error.what();
    }
  }
  EXPECT_THROW(resolve_config(default_config_dir(), {"task=../tasks/walker_walk"}), std::invalid_argument);
  EXPECT_THROW(resolve_config(default_config_dir(), {"task=."}), std::invalid_argument);
}

TEST(Config, OverridesWinAndDottedKeys) {
  const auto c = resolve_config(
      default_config_dir(), {"mode=curl", "tsc.teacher_grad=false", "aug.subpixel=false", "critic_lr=0.5"});
  EXPECT_EQ(c.agent.mode, "curl");
  EXPECT_FALSE(c.agent.tsc_teacher_grad);
  EXPECT_FALSE(c.agent.aug_subpixel);
  EXPECT_DOUBLE_EQ(c.agent.critic_lr, 0.5);
}

TEST(Config, ActionRepeatLivesInTheTaskDefinition) {
  for (const rltsc_sim::TaskInfo& task : rltsc_sim::registered_tasks()) {
    const auto c = resolve_config(default_config_dir(), {"task=" + task.name});
    EXPECT_EQ(c.train.action_repeat, task.default_action_repeat) << task.name;
    // One home: the learner's per-task files do not repeat it.
    std::ifstream file(default_config_dir() + "/tasks/" + task.name + ".yaml");
    const std::string text((std::istreambuf_iterator<char>(file)), {});
    EXPECT_EQ(text.find("\naction_repeat:"), std::string::npos) << task.name;
  }
  EXPECT_EQ(resolve_config(default_config_dir(), {"task=walker_walk"}).train.action_repeat, 2);
  EXPECT_EQ(resolve_config(default_config_dir(), {"task=walker_walk", "action_repeat=1"}).train.action_repeat,
            1);
  EXPECT_THROW(resolve_config(default_config_dir(), {"task=cartpole_balance"}), std::invalid_argument);
}

TEST(Config, CurlModeFileGivesCurlsIntegerShifts) {
  const auto curl = resolve_config(default_config_dir(), {"mode=curl"});
  EXPECT_FALSE(curl.agent.aug_subpixel);
  EXPECT_EQ(curl.agent.aug_pad, 8);
  const auto rltsc = resolve_config(default_config_dir(), {});
  EXPECT_TRUE(rltsc.agent.aug_subpixel);
  EXPECT_EQ(rltsc.agent.aug_pad, 4);
  EXPECT_EQ(rltsc.agent.actor_head, "own");
  EXPECT_EQ(rltsc.agent.contrastive_step, "separate");
  const auto overridden = resolve_config(default_config_dir(), {"mode=curl", "aug.pad=4"});
  EXPECT_EQ(overridden.agent.aug_pad, 4);  // the command line still wins
}

TEST(Config, CurlModeRunsCurlsUpdateAndSacStateCurlsLogProb) {
  const auto curl = resolve_config(default_config_dir(), {"mode=curl"});
  EXPECT_EQ(curl.agent.update_order, "curl");
  EXPECT_EQ(curl.agent.log_prob_squash, "curl");
  const auto sac = resolve_config(default_config_dir(), {"mode=sac_state"});
  EXPECT_EQ(sac.agent.update_order, "one_pass");
  EXPECT_EQ(sac.agent.log_prob_squash, "curl");
  const auto rltsc = resolve_config(default_config_dir(), {});
  EXPECT_EQ(rltsc.agent.update_order, "one_pass");
  EXPECT_EQ(rltsc.agent.log_prob_squash, "exact");
  // CURL's order needs CURL's structure; bad values are named.
  for (const auto& bad : std::vector<std::vector<std::string>>{{"update_order=curl"},
                                                               {"mode=curl", "actor_head=shared"},
                                                               {"mode=curl", "contrastive_step=joint"}}) {
    try {
      resolve_config(default_config_dir(), bad);
      ADD_FAILURE() << bad.back() << " was accepted";
    } catch (const std::invalid_argument& error) {
      EXPECT_NE(std::string(error.what()).find("update_order=curl is CURL's update"), std::string::npos)
          << error.what();
    }
  }
  EXPECT_THROW(resolve_config(default_config_dir(), {"update_order=sideways"}), std::invalid_argument);
  EXPECT_THROW(resolve_config(default_config_dir(), {"log_prob_squash=rough"}), std::invalid_argument);
}

TEST(Config, CheckpointRunWithoutLaterKeysGetsTheBehaviourOfItsTime) {
  namespace fs = std::filesystem;
  const fs::path run = fs::path(::testing::TempDir()) / "old_run";
  fs::create_directories(run / "checkpoint");
  std::ofstream(run / "checkpoint" / "learner.pt") << "placeholder";
  std::ofstream(run / "config.yaml") << "mode: rltsc\ntask: cartpole_swingup\n";
  const CheckpointRun old = checkpoint_run((run / "checkpoint").string());
  EXPECT_EQ(old.config.agent.actor_head, "shared");
  EXPECT_EQ(old.config.agent.contrastive_step, "joint");
  EXPECT_EQ(old.config.agent.update_order, "one_pass");
  EXPECT_EQ(old.config.agent.log_prob_squash, "exact");
  std::ofstream(run / "config.yaml") << "mode: rltsc\nactor_head: own\ncontrastive_step: separate\n";
  const CheckpointRun current = checkpoint_run((run / "checkpoint").string());
  EXPECT_EQ(current.config.agent.actor_head, "own");
  EXPECT_EQ(current.config.agent.contrastive_step, "separate");
}

TEST(Config, BadInputNamesTheProblem) {
  try {
    resolve_config(default_config_dir(), {"batchsize=3"});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("batchsize"), std::string::npos);
  }
  EXPECT_THROW(resolve_config(default_config_dir(), {"batch_size=many"}), std::invalid_argument);
  EXPECT_THROW(resolve_config(default_config_dir(), {"mode=dreamer"}), std::invalid_argument);
  EXPECT_THROW(resolve_config(default_config_dir(), {"gamma"}), std::invalid_argument);
  EXPECT_THROW(resolve_config(default_config_dir(), {"blas_threads=0"}), std::invalid_argument);
  EXPECT_THROW(resolve_config(default_config_dir(), {"bf16=fast"}), std::invalid_argument);
  EXPECT_THROW(resolve_config(default_config_dir(), {"actor_head=mine"}), std::invalid_argument);
  EXPECT_THROW(resolve_config(default_config_dir(), {"contrastive_step=both"}), std::invalid_argument);
  EXPECT_THROW(resolve_config("/nonexistent", {}), std::runtime_error);
}

TEST(Config, Bf16AutoFollowsTheCpuAndChannelsLastFollowsBf16) {
  const auto defaults = resolve_config(default_config_dir(), {});
  EXPECT_EQ(defaults.agent.bf16, "auto");
  EXPECT_EQ(defaults.agent.use_bf16(), cpu_has_native_bf16());
  EXPECT_EQ(defaults.agent.use_channels_last(), cpu_has_native_bf16());
  const auto gpu = resolve_config(default_config_dir(), {"device=cuda"});
  EXPECT_FALSE(gpu.agent.use_bf16());  // CPU autocast only
  const auto forced = resolve_config(default_config_dir(), {"bf16=true"});
  EXPECT_TRUE(forced.agent.use_bf16());
  EXPECT_TRUE(forced.agent.use_channels_last());
  const auto mixed = resolve_config(default_config_dir(), {"bf16=true", "channels_last=false"});
  EXPECT_FALSE(mixed.agent.use_channels_last());
  const auto off = resolve_config(default_config_dir(), {"bf16=false"});
  EXPECT_FALSE(off.agent.use_bf16());
  EXPECT_FALSE(off.agent.use_channels_last());
}

TEST(Config, Bf16MlpFollowsBf16InThePixelModesOnly) {
  EXPECT_EQ(resolve_config(default_config_dir(), {}).agent.bf16_mlp, "auto");
  for (const std::string mode : {"rltsc", "rltsc_no_tsc", "curl"}) {
    EXPECT_TRUE(resolve_config(default_config_dir(), {"mode=" + mode, "bf16=true"}).agent.use_bf16_mlp());
    EXPECT_FALSE(resolve_config(default_config_dir(), {"mode=" + mode, "bf16=false"}).agent.use_bf16_mlp());
  }
  EXPECT_FALSE(resolve_config(default_config_dir(), {"mode=sac_state", "bf16=true"}).agent.use_bf16_mlp());
  EXPECT_TRUE(resolve_config(default_config_dir(), {"mode=sac_state", "bf16_mlp=true"}).agent.use_bf16_mlp());
  EXPECT_FALSE(resolve_config(default_config_dir(), {"bf16=true", "bf16_mlp=false"}).agent.use_bf16_mlp());
  EXPECT_FALSE(resolve_config(default_config_dir(), {"bf16_mlp=true", "device=cuda"}).agent.use_bf16_mlp());
  EXPECT_THROW(resolve_config(default_config_dir(), {"bf16_mlp=half"}), std::invalid_argument);
}

// What resolve_config refuses these settings with ("" where it takes them).
std::string refusal(const std::string& dir, const std::vector<std::string>& settings) {
  try {
    resolve_config(dir, settings);
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  return "";
}

TEST(Config, FusedConvFollowsTheBf16ChannelsLastEncodersWhereBuilt) {
  const auto dir = default_config_dir();
  EXPECT_EQ(resolve_config(dir, {}).agent.fused_conv, "auto");
  EXPECT_EQ(resolve_config(dir, {"bf16=true"}).agent.use_fused_conv(), fused_conv_built());
  EXPECT_FALSE(resolve_config(dir, {"bf16=true", "fused_conv=false"}).agent.use_fused_conv());
  EXPECT_FALSE(resolve_config(dir, {"bf16=false"}).agent.use_fused_conv());
  EXPECT_FALSE(resolve_config(dir, {"bf16=true", "channels_last=false"}).agent.use_fused_conv());
  EXPECT_FALSE(resolve_config(dir, {"device=cuda"}).agent.use_fused_conv());
  EXPECT_THROW(resolve_config(dir, {"fused_conv=yes"}), std::invalid_argument);
  // true where it cannot run says why.
  EXPECT_NE(refusal(dir, {"fused_conv=true", "bf16=false"}).find("fused_conv=true"), std::string::npos);
  if (fused_conv_built()) {
    EXPECT_TRUE(resolve_config(dir, {"fused_conv=true", "bf16=true"}).agent.use_fused_conv());
    EXPECT_NE(refusal(dir, {"fused_conv=true", "bf16=true", "channels_last=false"}).find("channels_last"),
              std::string::npos);
  } else {
    EXPECT_NE(refusal(dir, {"fused_conv=true", "bf16=true"}).find("libdnnl-dev"), std::string::npos);
  }
}

TEST(Config, ConvWeightGradFollowsTheFusedConvolutionsOnAnAvx512Bf16CpuWithoutAmx) {
  const auto dir = default_config_dir();
  EXPECT_EQ(resolve_config(dir, {}).agent.conv_weight_grad, "auto");
  const bool here = conv_weight_grad_runs_here() && !cpu_has_amx_bf16();
  EXPECT_EQ(resolve_config(dir, {"bf16=true"}).agent.use_conv_weight_grad(), fused_conv_built() && here);
  EXPECT_FALSE(resolve_config(dir, {"bf16=true", "conv_weight_grad=false"}).agent.use_conv_weight_grad());
  EXPECT_FALSE(resolve_config(dir, {"bf16=true", "fused_conv=false"}).agent.use_conv_weight_grad());
  EXPECT_FALSE(resolve_config(dir, {"bf16=false"}).agent.use_conv_weight_grad());
  EXPECT_THROW(resolve_config(dir, {"conv_weight_grad=fast"}), std::invalid_argument);
  if (!conv_weight_grad_runs_here()) {
    EXPECT_NE(refusal(dir, {"conv_weight_grad=true", "bf16=true"}).find("AVX512-BF16"), std::string::npos);
    return;
  }
  EXPECT_NE(refusal(dir, {"conv_weight_grad=true", "bf16=true", "fused_conv=false"}).find("fused_conv"),
            std::string::npos);
  if (fused_conv_built()) {  // true also where auto would not (an AMX CPU)
    EXPECT_TRUE(resolve_config(dir, {"conv_weight_grad=true", "bf16=true"}).agent.use_conv_weight_grad());
  }
}

// A run started before a default changed goes on as it started: the
// resumed config is the run's config.yaml (keys it lacks at their legacy
// values), with only the settings given on top.
TEST(Config, ResumeGoesOnWithTheRunsOwnConfig) {
  namespace fs = std::filesystem;
  const fs::path run = fs::path(::testing::TempDir()) / "resumed_run";
  fs::create_directories(run / "checkpoint");
  std::ofstream(run / "checkpoint" / "learner.pt") << "only its presence is checked here";
  auto started = resolve_config(default_config_dir(), {"critic_lr=0.002", "task=walker_walk", "seed=3"});
  std::string yaml = to_yaml(started);
  for (const std::string key :
       {"bf16_mlp:", "fused_conv:", "conv_weight_grad:"}) {  // written before these existed
    const auto line = yaml.find(key);
    ASSERT_NE(line, std::string::npos) << key;
    yaml.erase(line, yaml.find('\n', line) + 1 - line);
  }
  std::ofstream(run / "config.yaml") << yaml;

  const std::string resume = "resume=" + (run / "checkpoint").string();
  const auto resumed = resolve_config(default_config_dir(), {resume, "threads=1"});
  EXPECT_DOUBLE_EQ(resumed.agent.critic_lr, 0.002);
  EXPECT_EQ(resumed.train.task, "walker_walk");
  EXPECT_EQ(resumed.train.seed, 3);
  EXPECT_EQ(resumed.agent.bf16_mlp, "false");  // what the run had
  EXPECT_EQ(resumed.agent.fused_conv, "false");
  EXPECT_EQ(resumed.agent.conv_weight_grad, "false");
  EXPECT_EQ(resumed.agent.threads, 1);  // given now
  EXPECT_EQ(resumed.train.resume, (run / "checkpoint").string());
  EXPECT_THROW(resolve_config(default_config_dir(), {"resume=" + (run / "nothing").string()}),
               std::runtime_error);
}

TEST(Config, MalformedYamlNamesTheFile) {
  const std::string path = ::testing::TempDir() + "/bad.yaml";
  std::ofstream(path) << "gamma: [1, 2\n";
  ResolvedConfig c;
  try {
    apply_yaml_file(c, path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
}

TEST(Config, RandomisationKeysAreCheckedByNameAndRecordedOnlyWhenSet) {
  auto refusal = [](const std::vector<std::string>& settings) -> std::string {
    try {
      resolve_config(default_config_dir(), settings);
    } catch (const std::invalid_argument& error) {
      return error.what();
    }
    return "accepted";
  };
  EXPECT_NE(refusal({"randomize.visual.level=plaid"}).find("randomize.visual.level 'plaid'"),
            std::string::npos);
  EXPECT_NE(refusal({"eval_randomize.visual.strength=2"}).find("eval_randomize.visual.strength"),
            std::string::npos);
  EXPECT_NE(refusal({"randomize.physics.mass=1.2,0.8"}).find("low is above high"), std::string::npos);
  EXPECT_NE(refusal({"randomize.physics.latency=-1"}).find("latency below 0"), std::string::npos);
  EXPECT_NE(refusal({"randomize.visual.colour=1"}).find("unknown randomisation key"), std::string::npos);
  EXPECT_NE(refusal({"eval_levels=none plaid"}).find("eval_levels: unknown level 'plaid'"),
            std::string::npos);
  const auto plain = resolve_config(default_config_dir(), {});
  EXPECT_EQ(to_yaml(plain).find("randomize"), std::string::npos);
  auto c = resolve_config(default_config_dir(),
                          {"randomize.visual.level=color_hard", "randomize.physics.mass=0.8 1.2",
                           "eval_randomize.visual.level=all", "eval_levels=none all"});
  EXPECT_EQ(c.train.randomize.at("visual.level"), "color_hard");
  EXPECT_EQ(c.train.eval_randomize.at("visual.level"), "all");
  const std::string path = ::testing::TempDir() + "/randomised.yaml";
  std::ofstream(path) << to_yaml(c);
  ResolvedConfig back;
  apply_yaml_file(back, path);
  EXPECT_EQ(back.train.randomize, c.train.randomize);
  EXPECT_EQ(back.train.eval_randomize, c.train.eval_randomize);
  EXPECT_EQ(back.train.eval_level_list(), (std::vector<std::string>{"none", "all"}));
}

TEST(Config, YamlRoundTrip) {
  auto c = resolve_config(default_config_dir(), {"seed=7", "mode=sac_state"});
  const std::string path = ::testing::TempDir() + "/resolved.yaml";
  std::ofstream(path) << to_yaml(c);
  ResolvedConfig back;
  apply_yaml_file(back, path);
  EXPECT_EQ(to_yaml(back), to_yaml(c));
  EXPECT_EQ(back.train.seed, 7);
}

}  // namespace
}  // namespace rltsc_agent

namespace rltsc_agent {
namespace {

namespace fs = std::filesystem;

TEST(Config, ATaskFileIsRecordedAndACheckpointRefusesItOnceChanged) {
  const fs::path dir = fs::temp_directory_path() / ("rltsc_config_task_file_" + std::to_string(::getpid()));
  fs::create_directories(dir / "run" / "checkpoint");
  // A copy of the suite's arm task with its model by package://, so it loads from anywhere.
  const std::string source = default_config_dir() + "/task_files/arm_reach.yaml";
  std::ifstream in(source);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const fs::path task = dir / "my_arm.yaml";
  std::ofstream(task) << text;
  const fs::path cwd = fs::current_path();
  fs::current_path(dir);  // a relative path is made absolute
  const ResolvedConfig c = resolve_config(default_config_dir(), {"task=my_arm.yaml", "mode=sac_state"});
  fs::current_path(cwd);
  EXPECT_EQ(c.train.task, task.string());
  EXPECT_EQ(c.train.task_digest.size(), 16u);
  EXPECT_EQ(c.train.action_repeat, 4);  // the file's
  EXPECT_EQ(task_name(c.train.task), "arm_reach");
  EXPECT_EQ(numbers_from_text(c.train.command_scale, "scale").size(), 3u);  // command: ctrl
  std::ofstream(dir / "run" / "config.yaml") << to_yaml(c);
  std::ofstream(dir / "run" / "checkpoint" / "learner.pt") << "x";
  const std::string checkpoint = (dir / "run" / "checkpoint").string();
  EXPECT_EQ(checkpoint_run(checkpoint, {}).config.train.command_scale, c.train.command_scale);
  // A comment is no change; a bound is.
  std::ofstream(task) << "# edited\n" << text;
  EXPECT_NO_THROW(checkpoint_run(checkpoint, {}));
  std::string changed = text;
  changed.replace(changed.find("bounds: [0, 0.04]"), 17, "bounds: [0, 0.05]");
  std::ofstream(task) << changed;
  try {
    checkpoint_run(checkpoint, {});
    FAIL() << "a checkpoint of a changed task file was accepted";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("has changed since"), std::string::npos) << error.what();
  }
  fs::remove(task);
  EXPECT_THROW(checkpoint_run(checkpoint, {}), std::runtime_error);
  fs::remove_all(dir);
}

TEST(Config, NumbersRoundTripExactly) {
  const std::vector<double> values = {0.1, -2.9, 1.0 / 3.0, 1e-300};
  EXPECT_EQ(numbers_from_text(numbers_to_text(values), "x"), values);
  EXPECT_TRUE(numbers_from_text("", "x").empty());
  EXPECT_THROW(numbers_from_text("1 nan", "x"), std::invalid_argument);
  EXPECT_THROW(numbers_from_text("1 two", "x"), std::invalid_argument);
}

}  // namespace
}  // namespace rltsc_agent
