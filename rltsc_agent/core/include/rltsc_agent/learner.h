#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>

#include "rltsc_agent/config.h"
#include "rltsc_agent/networks.h"
#include "rltsc_agent/replay_buffer.h"

namespace rltsc_agent {

/// Sets libtorch's thread count and keeps freed heap memory for reuse: an
/// update allocates and frees tens of 30-40 MB tensors, and glibc's default
/// (mmap and unmap each one) spends much of the update in page faults.
/// Process-wide; called once by the programs that train.
void prepare_training_process(const AgentConfig& config);

/// Sets the size of OpenBLAS's thread pool when libtorch's BLAS is OpenBLAS
/// (found at run time; returns false, changing nothing, for any other BLAS).
/// OpenBLAS's pthreads and the OpenMP threads of oneDNN and ATen do not
/// know about each other: with both at 2 on 2 cores they take turns spinning.
bool set_blas_threads(int threads);

/// Observation and action sizes the learner builds its networks from.
struct ObservationSpec {
  int64_t action_dim = 0;
  int64_t state_dim = 0;       ///< sac_state input
  int64_t channels = 0;        ///< 3 * frame_stack for pixels
  int64_t height = 0, width = 0;
};

/// What one update measured, for the caller to log.
struct UpdateMetrics {
  double critic_loss = 0;
  double contrastive_loss = 0;
  double actor_loss = 0;
  double alpha_loss = 0;
  double alpha = 0;
  double q_mean = 0;
  bool actor_updated = false;
};

/// The augmented views of one batch, on the learner's device.
struct AugmentedBatch {
  torch::Tensor obs_student, obs_teacher;            ///< o_s, o_t (pixels) or the state
  torch::Tensor next_obs_student, next_obs_teacher;  ///< o'_s, o'_t
  torch::Tensor action, reward, discount;
};

/// TSC-SAC (and its ablation modes) as in shared/spec/rltsc-algorithm.md.
///
/// Optimisers, one per parameter group:
/// - representation: critic heads, student encoder, the teacher encoder
///   when TSC trains it by SGD, and the contrastive parts (projection,
///   prediction, W), stepped once on J_Q + J_contrastive;
/// - actor: the policy MLP (its loss never reaches an encoder);
/// - temperature: log alpha.
/// The teacher encoder and teacher projection otherwise follow the student
/// by EMA; the critic targets follow the critic heads by EMA.
class Learner {
 public:
  Learner(const AgentConfig& config, const ObservationSpec& spec, std::uint64_t seed);

  /// One gradient update: augment, encode, critic (+TSC) and contrastive,
  /// then actor and temperature, then the EMAs, each on its own schedule.
  UpdateMetrics update(const Batch& batch);

  /// Action for one observation: pixels uint8 [C, H, W] (unshifted) or a
  /// float state [S]. Deterministic = tanh of the mean.
  std::vector<float> act(const torch::Tensor& observation, bool deterministic);

  // Offline evaluation (batched, unaugmented, no gradient).
  /// Student features of observations [B, ...] (states pass through).
  torch::Tensor encode_observations(const torch::Tensor& observations);
  /// The deterministic action tanh(mu) for features [B, F].
  torch::Tensor deterministic_actions(const torch::Tensor& features);
  /// The critic's estimate min_j q_j for observations and actions, with the
  /// TSC average of student and teacher in the TSC modes.
  torch::Tensor value_estimate(const torch::Tensor& observations, const torch::Tensor& actions);

  /// The pieces of update(), public so that tests can check each equation.
  AugmentedBatch augment(const Batch& batch);
  struct Encodings {
    torch::Tensor student, teacher;  ///< f_s(o_s), f_t(o_t) (teacher undefined if unused)
  };
  Encodings encode(const AugmentedBatch& views);
  /// TD target y (no gradient).
  torch::Tensor critic_target(const AugmentedBatch& views);
  /// q_1, q_2 of the current critic (TSC: mean over student and teacher).
  std::pair<torch::Tensor, torch::Tensor> critic_estimates(const Encodings& h,
                                                           const torch::Tensor& action);
  torch::Tensor critic_loss(const Encodings& h, const AugmentedBatch& views, UpdateMetrics& m);
  torch::Tensor contrastive_loss(const Encodings& h, UpdateMetrics& m);
  void update_actor_and_alpha(const torch::Tensor& feature, UpdateMetrics& m);
  void update_targets();

  torch::Tensor alpha() const { return log_alpha_.exp(); }
  /// The learner's RNG (augmentation shifts, policy noise); tests replay it.
  at::Generator& generator() { return generator_; }
  std::int64_t update_count() const { return update_count_; }
  const AgentConfig& config() const { return config_; }
  const ObservationSpec& spec() const { return spec_; }

  /// Writes/reads networks, optimisers, counters and RNG state. load()
  /// reads everything into fresh objects first and throws
  /// std::runtime_error naming the file on any mismatch, leaving this
  /// learner as it was.
  void save(const std::string& path) const;
  void load(const std::string& path);

  // Networks, exposed read-only for tests and tools.
  Encoder student_encoder{nullptr}, teacher_encoder{nullptr};
  Encoder student_target_encoder{nullptr}, teacher_target_encoder{nullptr};  ///< ema_copy only
  Critic critic{nullptr}, critic_target_net{nullptr};
  Actor actor{nullptr};
  torch::nn::Sequential projection{nullptr}, teacher_projection{nullptr}, prediction{nullptr};
  torch::Tensor bilinear_w;

 private:
  torch::Tensor features(Encoder& encoder, const torch::Tensor& obs);
  torch::Tensor normal_noise(int64_t rows);
  void build_optimizers();

  AgentConfig config_;
  ObservationSpec spec_;
  torch::Device device_;
  std::shared_ptr<torch::nn::Module> modules_;  // owns every network, for save/load
  torch::Tensor log_alpha_;
  double target_entropy_;
  std::unique_ptr<torch::optim::Adam> representation_opt_, actor_opt_, alpha_opt_;
  at::Generator generator_;
  std::int64_t update_count_ = 0;
};

}  // namespace rltsc_agent
