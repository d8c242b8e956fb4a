#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "rltsc_agent/trainer.h"

namespace rltsc_agent {
namespace {

int count_lines(const std::string& path) {
  std::ifstream in(path);
  int lines = 0;
  for (std::string line; std::getline(in, line);) ++lines;
  return lines;
}

ResolvedConfig tiny_run(const std::string& mode, const std::string& dir,
                        std::vector<std::string> extra = {}) {
  std::vector<std::string> settings = {
      "mode=" + mode, "task=cartpole_swingup", "env_steps=2400", "eval_every=1200",
      "eval_episodes=1", "init_random_steps=150", "batch_size=16", "hidden_dim=32",
      "feature_dim=8", "projection_dim=8", "projection_hidden=16", "residual_blocks=1",
      "replay_capacity=1000", "threads=1", "output_dir=" + dir};
  settings.insert(settings.end(), extra.begin(), extra.end());
  return resolve_config(default_config_dir(), settings);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// train.csv without its last column (updates/s, a wall-clock figure).
std::string without_rates(const std::string& csv) {
  std::string out;
  std::istringstream in(csv);
  for (std::string line; std::getline(in, line);) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

TEST(Trainer, StateRunWritesLogsAndCheckpoint) {
  const std::string dir = ::testing::TempDir() + "/trainer_state";
  std::filesystem::remove_all(dir);
  Trainer trainer(tiny_run("sac_state", dir));
  const EvalResult result = trainer.run();
  EXPECT_EQ(result.returns.size(), 1u);
  EXPECT_GE(result.mean, 0.0);
  EXPECT_LE(result.mean, 1000.0);
  // 2400 env steps = 300 agent steps (repeat 8): header + 2 whole 125-step episodes.
  EXPECT_EQ(count_lines(dir + "/train.csv"), 3);
  EXPECT_EQ(count_lines(dir + "/eval.csv"), 1 + 3);             // at 0, 1200 and the end
  EXPECT_GT(trainer.learner().update_count(), 0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/learner.pt"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/config.yaml"));
}

TEST(Trainer, PixelRunUpdatesFromRenderedFrames) {
  const std::string dir = ::testing::TempDir() + "/trainer_pixels";
  std::filesystem::remove_all(dir);
  Trainer trainer(tiny_run("rltsc", dir));
  trainer.run();
  // 300 agent steps, 150 random: 150 updates.
  EXPECT_EQ(trainer.learner().update_count(), 150);
}

TEST(Trainer, SameSeedSameRun) {
  const std::string a = ::testing::TempDir() + "/trainer_a", b = ::testing::TempDir() + "/trainer_b";
  std::filesystem::remove_all(a);
  std::filesystem::remove_all(b);
  const EvalResult ra = Trainer(tiny_run("sac_state", a)).run();
  const EvalResult rb = Trainer(tiny_run("sac_state", b)).run();
  EXPECT_EQ(ra.returns, rb.returns);
  EXPECT_EQ(count_lines(a + "/train.csv"), 3);
  // Same losses and returns; only the updates/s column may differ.
  EXPECT_EQ(without_rates(read_file(a + "/train.csv")), without_rates(read_file(b + "/train.csv")));
}

TEST(Trainer, ResumeEqualsUninterruptedRun) {
  for (const std::string mode : {"sac_state", "rltsc"}) {
    const std::string a = ::testing::TempDir() + "/resume_a_" + mode;
    const std::string b = ::testing::TempDir() + "/resume_b_" + mode;
    std::filesystem::remove_all(a);
    std::filesystem::remove_all(b);
    const EvalResult uninterrupted = Trainer(tiny_run(mode, a, {"checkpoint_every=600"})).run();
    Trainer(tiny_run(mode, b, {"env_steps=1200"})).run();  // stops at 1200, checkpointed
    const EvalResult resumed =
        Trainer(tiny_run(mode, b, {"resume=" + b + "/checkpoint"})).run();
    EXPECT_EQ(resumed.returns, uninterrupted.returns) << mode;
    EXPECT_EQ(read_file(b + "/eval.csv"), read_file(a + "/eval.csv")) << mode;
    EXPECT_EQ(without_rates(read_file(b + "/train.csv")), without_rates(read_file(a + "/train.csv")))
        << mode;
  }
}

TEST(Trainer, BadCheckpointIsRefused) {
  const std::string dir = ::testing::TempDir() + "/bad_checkpoint";
  std::filesystem::remove_all(dir);
  Trainer(tiny_run("sac_state", dir, {"env_steps=1200"})).run();
  // Another mode's learner does not fit: refused, naming the file.
  Trainer pixels(tiny_run("rltsc", dir + "_pixels", {"resume=" + dir + "/checkpoint"}));
  EXPECT_THROW(pixels.load_checkpoint(dir + "/checkpoint"), std::runtime_error);
  // A truncated trainer state.
  const std::string state = read_file(dir + "/checkpoint/trainer.state");
  std::ofstream(dir + "/checkpoint/trainer.state", std::ios::binary) << state.substr(0, 40);
  Trainer same_mode(tiny_run("sac_state", dir + "_again"));
  try {
    same_mode.load_checkpoint(dir + "/checkpoint");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("trainer.state"), std::string::npos) << e.what();
  }
  EXPECT_THROW(same_mode.load_checkpoint("/nonexistent/checkpoint"), std::runtime_error);
}

}  // namespace
}  // namespace rltsc_agent
