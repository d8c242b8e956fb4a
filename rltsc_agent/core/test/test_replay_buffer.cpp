#include <gtest/gtest.h>

#include <fstream>

#include "rltsc_agent/replay_buffer.h"

namespace rltsc_agent {
namespace {

constexpr int kH = 4, kW = 5;

// A frame whose every byte is `value`.
std::vector<std::uint8_t> frame(int value) { return std::vector<std::uint8_t>(kH * kW * 3, value); }

// Episodes of `length` steps; frame value = 10 * episode + step, state = same.
void fill(ReplayBuffer& buffer, int episodes, int length) {
  for (int e = 0; e < episodes; ++e) {
    buffer.add_first(frame(10 * e).data(), {10.0 * e});
    // Discount 1 throughout: every episode ends by time limit.
    for (int t = 1; t <= length; ++t) {
      buffer.add_step({0.1 * t}, 1.0 * t, 1.0, frame(10 * e + t).data(), {10.0 * e + t});
    }
  }
}

TEST(ReplayBuffer, StacksNeverCrossEpisodes) {
  ReplayBuffer buffer(1000, {3, kH, kW}, 1, 1, 3);
  fill(buffer, 5, 6);
  EXPECT_EQ(buffer.size(), 5 * 7 - 1);
  std::mt19937_64 rng(0);
  const Batch batch = buffer.sample(256, rng);
  for (int i = 0; i < 256; ++i) {
    const int newest = batch.obs[i][6][0][0].item<int>();
    const int episode = newest / 10, step = newest % 10;
    for (int k = 0; k < 3; ++k) {
      const int expected = 10 * episode + std::max(0, step - 2 + k);  // first frame repeats
      ASSERT_EQ(batch.obs[i][3 * k][0][0].item<int>(), expected);
      ASSERT_EQ(batch.next_obs[i][3 * k][0][0].item<int>(), 10 * episode + std::max(0, step - 1 + k));
    }
    // The transition's own action and reward, and the next state.
    EXPECT_FLOAT_EQ(batch.action[i][0].item<float>(), 0.1f * (step + 1));
    EXPECT_FLOAT_EQ(batch.reward[i][0].item<float>(), step + 1.0f);
    EXPECT_FLOAT_EQ(batch.next_state[i][0].item<float>(), newest + 1.0f);
    EXPECT_LE(step, 5);  // never the last observation of an episode (no next)
  }
}

TEST(ReplayBuffer, TimeLimitIsNotTerminal) {
  ReplayBuffer buffer(100, {}, 1, 1, 1);
  buffer.add_first(nullptr, {0.0});
  buffer.add_step({0.0}, 1.0, 1.0, nullptr, {1.0});  // time-limit end: discount 1
  std::mt19937_64 rng(0);
  EXPECT_FLOAT_EQ(buffer.sample(4, rng).discount[0][0].item<float>(), 1.0f);
}

TEST(ReplayBuffer, TerminalDiscountZeroReadsBackZero) {
  ReplayBuffer buffer(100, {}, 1, 1, 1);
  buffer.add_first(nullptr, {0.0});
  buffer.add_step({0.5}, 2.0, 0.0, nullptr, {1.0});  // a terminal step: no bootstrap
  std::mt19937_64 rng(0);
  const Batch batch = buffer.sample(8, rng);
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(batch.discount[i][0].item<float>(), 0.0f);
    EXPECT_FLOAT_EQ(batch.reward[i][0].item<float>(), 2.0f);
  }
  // And through a save/load round trip.
  const std::string path = ::testing::TempDir() + "/terminal.bin";
  buffer.save(path);
  ReplayBuffer loaded(100, {}, 1, 1, 1);
  loaded.load(path);
  EXPECT_EQ(loaded.sample(4, rng).discount[0][0].item<float>(), 0.0f);
}

TEST(ReplayBuffer, WrapsAroundKeepingOnlyWholeStacks) {
  ReplayBuffer buffer(50, {3, kH, kW}, 1, 1, 3);
  fill(buffer, 20, 9);  // 200 entries through ~55 slots
  std::mt19937_64 rng(1);
  const Batch batch = buffer.sample(200, rng);
  for (int i = 0; i < 200; ++i) {
    const int newest = batch.obs[i][6][0][0].item<int>();
    ASSERT_GE(newest / 10, 13);  // only recent episodes remain
    const int step = newest % 10;
    ASSERT_EQ(batch.obs[i][0][0][0].item<int>(), newest - std::min(step, 2));
  }
}

TEST(ReplayBuffer, SaveLoadRoundTripAndBadFiles) {
  ReplayBuffer buffer(100, {3, kH, kW}, 1, 1, 3);
  fill(buffer, 3, 5);
  const std::string path = ::testing::TempDir() + "/buffer.bin";
  buffer.save(path);
  ReplayBuffer loaded(100, {3, kH, kW}, 1, 1, 3);
  loaded.load(path);
  std::mt19937_64 a(5), b(5);
  EXPECT_TRUE(torch::equal(buffer.sample(32, a).obs, loaded.sample(32, b).obs));

  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string truncated = ::testing::TempDir() + "/truncated.bin";
  std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  ReplayBuffer other(100, {3, kH, kW}, 1, 1, 3);
  fill(other, 1, 3);
  const auto before = other.size();
  EXPECT_THROW(other.load(truncated), std::runtime_error);
  EXPECT_EQ(other.size(), before);  // untouched
  ReplayBuffer different(100, {3, kH, kW}, 2, 1, 3);
  EXPECT_THROW(different.load(path), std::runtime_error);
  EXPECT_THROW(other.load("/nonexistent/buffer.bin"), std::runtime_error);
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void expect_same_samples(const ReplayBuffer& a, const ReplayBuffer& b, std::uint64_t seed) {
  std::mt19937_64 rng_a(seed), rng_b(seed);
  const Batch x = a.sample(64, rng_a), y = b.sample(64, rng_b);
  EXPECT_TRUE(torch::equal(x.obs, y.obs));
  EXPECT_TRUE(torch::equal(x.next_obs, y.next_obs));
  EXPECT_TRUE(torch::equal(x.state, y.state));
  EXPECT_TRUE(torch::equal(x.action, y.action));
  EXPECT_TRUE(torch::equal(x.reward, y.reward));
}

// `buffer` (of `capacity` and the tests' shapes) saved to TempDir()/name and
// loaded into a new buffer.
ReplayBuffer saved_and_loaded(const ReplayBuffer& buffer, int capacity, const std::string& name) {
  const std::string path = ::testing::TempDir() + "/" + name;
  buffer.save(path);
  ReplayBuffer loaded(capacity, {3, kH, kW}, 1, 1, 3);
  loaded.load(path);
  return loaded;
}

// A checkpoint early in a run must not cost the whole buffer's capacity on
// disk (a pixel buffer of 100k transitions is 2.1 GB).
TEST(ReplayBuffer, SavesOnlyTheWrittenSlots) {
  constexpr std::int64_t kFrameBytes = 3 * kH * kW;
  // Bytes per slot: frame, state, action, reward, discount, episode start, has-next.
  constexpr std::int64_t kSlotBytes = kFrameBytes + 4 + 4 + 4 + 4 + 8 + 1;
  ReplayBuffer partial(1000, {3, kH, kW}, 1, 1, 3);
  fill(partial, 2, 4);  // 10 of its 1015 slots
  ReplayBuffer loaded = saved_and_loaded(partial, 1000, "partial.bin");
  const std::int64_t header = 8 + 6 * 8 + 7 * 8;  // magic, shapes and count, the 7 lengths
  EXPECT_EQ(static_cast<std::int64_t>(file_bytes(::testing::TempDir() + "/partial.bin").size()),
            header + 10 * kSlotBytes);
  EXPECT_EQ(loaded.size(), partial.size());
  expect_same_samples(partial, loaded, 3);
  // Both go on the same way after the load.
  fill(partial, 3, 7);
  fill(loaded, 3, 7);
  EXPECT_EQ(loaded.size(), partial.size());
  expect_same_samples(partial, loaded, 4);

  // A wrapped buffer has every slot in use: all of them are saved.
  ReplayBuffer wrapped(50, {3, kH, kW}, 1, 1, 3);
  fill(wrapped, 20, 9);
  expect_same_samples(wrapped, saved_and_loaded(wrapped, 50, "wrapped.bin"), 5);
}

// Version 1 files (checkpoints written before 2026-12-16) stored every slot.
// A wrapped buffer's file is a version-1 file but for the version byte.
TEST(ReplayBuffer, StillReadsVersionOneFiles) {
  ReplayBuffer wrapped(50, {3, kH, kW}, 1, 1, 3);
  fill(wrapped, 20, 9);
  const std::string path = ::testing::TempDir() + "/v2.bin", v1 = ::testing::TempDir() + "/v1.bin";
  wrapped.save(path);
  std::string bytes = file_bytes(path);
  ASSERT_EQ(bytes.substr(0, 8), "RLTSCRB2");
  bytes[7] = '1';
  std::ofstream(v1, std::ios::binary) << bytes;
  ReplayBuffer loaded(50, {3, kH, kW}, 1, 1, 3);
  loaded.load(v1);
  expect_same_samples(wrapped, loaded, 6);

  // Version 1 means every slot: a partial buffer's file read as version 1 is refused.
  ReplayBuffer partial(50, {3, kH, kW}, 1, 1, 3);
  fill(partial, 1, 5);
  partial.save(path);
  bytes = file_bytes(path);
  bytes[7] = '1';
  std::ofstream(v1, std::ios::binary | std::ios::trunc) << bytes;
  ReplayBuffer other(50, {3, kH, kW}, 1, 1, 3);
  EXPECT_THROW(other.load(v1), std::runtime_error);
  EXPECT_EQ(other.size(), 0);
}

TEST(ReplayBuffer, RejectsWrongSizes) {
  ReplayBuffer buffer(100, {}, 2, 1, 1);
  EXPECT_THROW(buffer.add_first(nullptr, {1.0}), std::invalid_argument);
  buffer.add_first(nullptr, {1.0, 2.0});
  EXPECT_THROW(buffer.add_step({1.0, 2.0}, 0, 1, nullptr, {1.0, 2.0}), std::invalid_argument);
}

}  // namespace
}  // namespace rltsc_agent
