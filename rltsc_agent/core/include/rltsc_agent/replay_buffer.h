#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace rltsc_agent {

/// A sampled minibatch, on the CPU. Pixel observations are uint8
/// [B, 3*stack, H, W] (oldest frame in channels 0-2); state observations
/// float [B, S]. `discount` is 0 only for true terminations (time limits
/// bootstrap).
struct Batch {
  torch::Tensor obs, next_obs;      ///< uint8 pixels, undefined without pixels
  torch::Tensor state, next_state;  ///< float states, undefined without states
  torch::Tensor action;             ///< float [B, A]
  torch::Tensor reward;             ///< float [B, 1]
  torch::Tensor discount;           ///< float [B, 1]
};

/// The rows of several batches as one (fields absent in all stay undefined).
Batch concatenate(const std::vector<Batch>& parts);

/// Transitions stored as a stream of observations: each rendered frame is
/// kept once (uint8, CHW) and frame stacks are rebuilt at sample time, so
/// obs and next_obs are never copied per transition. Stacks never reach
/// across an episode start: the first frame repeats instead, as the
/// environment's own frame stack does.
class ReplayBuffer {
 public:
  /// `capacity` transitions. frame_shape {3, H, W} or empty (no pixels);
  /// state_dim 0 for none.
  ReplayBuffer(int capacity, std::vector<int64_t> frame_shape, int state_dim, int action_dim,
               int frame_stack);

  /// First observation of an episode. `frame` is HWC rgb (H*W*3 bytes).
  void add_first(const std::uint8_t* frame, const std::vector<double>& state);
  /// The transition from the previous observation: action taken, reward,
  /// discount (1 at a time limit), and the observation reached.
  void add_step(const std::vector<double>& action, double reward, double discount, const std::uint8_t* frame,
                const std::vector<double>& state);

  /// Number of transitions that can be sampled.
  std::int64_t size() const;
  /// Uniform over stored transitions; throws std::logic_error if empty.
  Batch sample(int batch_size, std::mt19937_64& rng) const;

  /// The stacked observation ending at absolute entry `entry` (for tests
  /// and acting), uint8 [3*stack, H, W].
  torch::Tensor stacked_frames(std::int64_t entry) const;

  /// Binary save/load; load throws std::runtime_error naming the file if it
  /// is truncated or its shapes differ, leaving this buffer untouched.
  void save(const std::string& path) const;
  void load(const std::string& path);

 private:
  std::int64_t slot(std::int64_t entry) const { return entry % slots_; }
  bool sampleable(std::int64_t entry) const;
  void copy_stack(std::int64_t entry, std::uint8_t* out) const;
  void write_observation(const std::uint8_t* frame, const std::vector<double>& state,
                         std::int64_t episode_start);

  std::int64_t slots_;  // entries kept: capacity + room for episode starts
  std::vector<int64_t> frame_shape_;
  int state_dim_, action_dim_, frame_stack_;
  std::int64_t frame_bytes_;
  std::vector<std::uint8_t> frames_;  // slots x C x H x W
  std::vector<float> states_;         // slots x state_dim
  std::vector<float> actions_;        // slots x action_dim: action taken at this entry
  std::vector<float> rewards_, discounts_;
  std::vector<std::int64_t> episode_start_;  // absolute entry of this entry's episode start
  std::vector<std::uint8_t> has_next_;       // 1 if the next entry continues this episode
  std::int64_t written_ = 0;                 // absolute entries written
};

/// `batch_size` transitions drawn uniformly over all those stored in
/// `buffers` (one per training stream): each buffer in proportion to its
/// size. One buffer: its own sample, the same draws.
Batch sample_across(const std::vector<const ReplayBuffer*>& buffers, int batch_size, std::mt19937_64& rng);

}  // namespace rltsc_agent
