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

ResolvedConfig tiny_run(const std::string& mode, const std::string& dir) {
  return resolve_config(default_config_dir(),
                        {"mode=" + mode, "task=cartpole_swingup", "env_steps=2400", "eval_every=1200",
                         "eval_episodes=1", "init_random_steps=150", "batch_size=16",
                         "hidden_dim=32", "feature_dim=8", "projection_dim=8",
                         "projection_hidden=16", "residual_blocks=1", "replay_capacity=1000",
                         "threads=1", "output_dir=" + dir});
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
  std::ifstream fa(a + "/train.csv"), fb(b + "/train.csv");
  const std::string ta((std::istreambuf_iterator<char>(fa)), {}), tb((std::istreambuf_iterator<char>(fb)), {});
  // Same losses and returns; only the updates/s column may differ.
  EXPECT_EQ(count_lines(a + "/train.csv"), 3);
  auto strip_rate = [](const std::string& csv) {
    std::string out;
    std::istringstream in(csv);
    for (std::string line; std::getline(in, line);) out += line.substr(0, line.rfind(',')) + "\n";
    return out;
  };
  EXPECT_EQ(strip_rate(ta), strip_rate(tb));
}

}  // namespace
}  // namespace rltsc_agent
